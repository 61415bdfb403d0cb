//! Demo timelines: a scene that moves. A demo file (RON, beside its scene file) names the
//! scene, a duration and frame rate, a camera path (Catmull–Rom through keyed positions and
//! look-at points), keyframed tracks for entity transforms, light and material parameters,
//! steps of the shading mode, and optionally a colour-harmony palette whose base hue sweeps.
//! Documented in docs/SCENE_FORMAT.md ("Demos").

use std::path::Path;

use bevy_ecs::prelude::*;
use glam::{DVec3, Vec3};
use serde::de::Error as _;
use serde::{Deserialize, Deserializer};

use super::scene_file::{Finite, Positive, Vector};
use super::{AssetError, did_you_mean};
use crate::lighting::{LightKind, ShadingMode};
use crate::limits::MAX_FPS;
use crate::palette::{Scheme, palette};
use crate::scene::{
    Camera, LightComponentVisitor, LightSource, Material, Name, Shading, SpotLight, Transform,
    WarnLight, for_each_light_component,
};

/// A keyed value: a number or three.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum Value {
    Scalar(f64),
    Vector((f64, f64, f64)),
}

impl Value {
    fn vector(self) -> DVec3 {
        match self {
            Value::Scalar(s) => DVec3::splat(s),
            Value::Vector((x, y, z)) => DVec3::new(x, y, z),
        }
    }
}

/// Keyframes `(time, value)`, in order of time: out-of-order keys are refused where written.
#[derive(Clone, Debug, PartialEq)]
pub struct Keys<T>(pub Vec<(f64, T)>);

impl<'de, T: Deserialize<'de>> Deserialize<'de> for Keys<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let keys = Vec::<(Finite, T)>::deserialize(d)?;
        if keys.is_empty() {
            return Err(D::Error::custom("a track needs at least one keyframe"));
        }
        for pair in keys.windows(2) {
            if pair[1].0.0 <= pair[0].0.0 {
                return Err(D::Error::custom(format!(
                    "keyframes out of order: time {} comes after {}",
                    pair[1].0.0, pair[0].0.0
                )));
            }
        }
        Ok(Self(keys.into_iter().map(|(t, v)| (t.0, v)).collect()))
    }
}

/// What a track animates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
pub enum Property {
    Translation,
    /// Euler angles in degrees, as in the scene format.
    Rotation,
    Scale,
    /// A light's colour.
    Colour,
    Intensity,
    /// A light's (a0, a1, a2).
    Attenuation,
    /// A spot's cone half-angle, or a Warn light's cone, in degrees.
    ConeDegrees,
    /// A spot's exponent αc.
    Exponent,
    /// A Warn light's concentration p.
    Concentration,
    /// A Warn light's flap bounds, as (x, y, z).
    FlapsMin,
    FlapsMax,
    Kd,
    Ks,
    Shininess,
    Opacity,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackDef {
    pub entity: String,
    pub property: Property,
    pub keys: Keys<Value>,
}

#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraKey {
    pub position: Vector,
    pub look_at: Vector,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaletteDef {
    pub scheme: Scheme,
    /// The base hue in degrees over time.
    pub base_hue: Keys<f64>,
    /// Entities whose materials take the palette's colours in turn (kd, and ka alike).
    pub entities: Vec<String>,
}

/// What a model's animation does from a key of a clip track on: plays a clip (cross-fading
/// from what played before over `fade` seconds), stops where it is, or scrubs a clip's time
/// from `from` to `to` seconds by the next key.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub enum ClipKey {
    Play {
        clip: String,
        #[serde(default)]
        fade: Option<Positive>,
        #[serde(default)]
        speed: Option<Finite>,
        #[serde(default)]
        start: Option<Finite>,
    },
    Stop,
    Scrub {
        clip: String,
        from: Finite,
        to: Finite,
    },
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClipTrackDef {
    pub entity: String,
    pub keys: Keys<ClipKey>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DemoFile {
    /// The scene file, relative to the demo file.
    pub scene: String,
    pub duration: Positive,
    #[serde(default = "thirty")]
    pub fps: Fps,
    #[serde(default)]
    pub camera: Option<Keys<CameraKey>>,
    #[serde(default)]
    pub tracks: Vec<TrackDef>,
    #[serde(default)]
    pub shading: Option<Keys<ShadingMode>>,
    #[serde(default)]
    pub palette: Option<PaletteDef>,
    /// A model's clips on the demo's time: the entity whose `model` has the clips.
    #[serde(default)]
    pub clips: Vec<ClipTrackDef>,
}

fn thirty() -> Fps {
    Fps(30)
}

/// A frame rate, 1 to [`MAX_FPS`], refused where written rather than clamped (a clamped value
/// would render a demo other than the one written).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Fps(pub u32);

impl<'de> Deserialize<'de> for Fps {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = u64::deserialize(d)?;
        if v == 0 || v > MAX_FPS as u64 {
            return Err(D::Error::custom(format!(
                "fps {v} is not a frame rate: it must be 1 to {MAX_FPS}"
            )));
        }
        Ok(Self(v as u32))
    }
}

struct Track {
    entity: Entity,
    property: Property,
    keys: Vec<(f64, Value)>,
}

/// A clip key with its clip found: play (clip, fade, speed, start), stop, scrub (clip, from,
/// to).
#[derive(Clone, Copy, Debug)]
enum ClipAction {
    Play {
        clip: usize,
        fade: Option<f64>,
        speed: f64,
        start: f64,
    },
    Stop,
    Scrub {
        clip: usize,
        from: f64,
        to: f64,
    },
}

struct ClipTrack {
    entity: Entity,
    keys: Vec<(f64, ClipAction)>,
}

impl ClipTrack {
    /// The clip and its time at demo time `t` under key `k`, and whether it plays on.
    fn state(
        &self,
        k: usize,
        t: f64,
        before: &crate::scene::AnimationPlayer,
    ) -> (usize, f64, bool) {
        let (t_k, action) = self.keys[k];
        match action {
            ClipAction::Play {
                clip, speed, start, ..
            } => (clip, start + (t - t_k) * speed, true),
            ClipAction::Stop => match k.checked_sub(1) {
                Some(p) => {
                    let (clip, time, _) = self.state(p, t_k, before);
                    (clip, time, false)
                }
                None => (before.clip, before.time(), false),
            },
            ClipAction::Scrub { clip, from, to } => {
                let u = match self.keys.get(k + 1) {
                    Some(&(t_next, _)) => ((t - t_k) / (t_next - t_k)).clamp(0.0, 1.0),
                    None => 0.0,
                };
                (clip, from + (to - from) * u, false)
            }
        }
    }

    /// Sets the player to what the track says at demo time `t` (before its first key, the
    /// player as the scene file set it, `initial`).
    fn apply(
        &self,
        player: &mut crate::scene::AnimationPlayer,
        initial: &crate::scene::AnimationPlayer,
        t: f64,
    ) {
        let i = self.keys.partition_point(|(k, _)| *k <= t);
        let Some(k) = i.checked_sub(1) else {
            *player = *initial;
            return;
        };
        let (clip, time, playing) = self.state(k, t, initial);
        let speed = match self.keys[k].1 {
            ClipAction::Play { speed, .. } => speed,
            _ => player.speed,
        };
        let blend = match (self.keys[k].1, k.checked_sub(1)) {
            (
                ClipAction::Play {
                    fade: Some(fade), ..
                },
                Some(p),
            ) if t - self.keys[k].0 < fade => {
                let (from_clip, from_time, _) = self.state(p, t, initial);
                Some(crate::scene::Blend {
                    clip: from_clip,
                    // The fading clip's time now, running on at the player's speed.
                    start: from_time - t * speed,
                    weight: 1.0,
                    fade: Some(crate::scene::Fade {
                        seconds: fade,
                        from_clock: self.keys[k].0,
                    }),
                })
            }
            _ => None,
        };
        let next = crate::scene::AnimationPlayer {
            clip,
            start: if playing { time - t * speed } else { time },
            speed,
            playing,
            clock: if playing { t } else { 0.0 },
            blend,
            ..*player
        };
        if *player != next {
            *player = next;
        }
    }
}

/// A loaded demo: its timeline bound to the entities of its World.
pub struct Timeline {
    pub duration: f64,
    pub fps: u32,
    camera: Option<Vec<(f64, DVec3, DVec3)>>,
    tracks: Vec<Track>,
    shading: Option<Vec<(f64, ShadingMode)>>,
    palette: Option<BoundPalette>,
    /// Clip tracks, each with its player as the scene file set it.
    clips: Vec<(ClipTrack, crate::scene::AnimationPlayer)>,
}

/// A palette bound to the World: its scheme, its keyed base hue, and the entities it colours.
type BoundPalette = (Scheme, Vec<(f64, f64)>, Vec<Entity>);

/// Linear interpolation of keyed values at `t`, held constant outside the keys.
fn sample<T: Copy>(keys: &[(f64, T)], t: f64, lerp: impl Fn(T, T, f64) -> T) -> T {
    let i = keys.partition_point(|(k, _)| *k <= t);
    if i == 0 {
        return keys[0].1;
    }
    if i == keys.len() {
        return keys[i - 1].1;
    }
    let (t0, a) = keys[i - 1];
    let (t1, b) = keys[i];
    lerp(a, b, (t - t0) / (t1 - t0))
}

/// Catmull–Rom through keyed points (uniform within each segment, ends held).
fn catmull_rom(keys: &[(f64, DVec3)], t: f64) -> DVec3 {
    let i = keys.partition_point(|(k, _)| *k <= t);
    if i == 0 {
        return keys[0].1;
    }
    if i == keys.len() {
        return keys[i - 1].1;
    }
    let p = |j: isize| keys[j.clamp(0, keys.len() as isize - 1) as usize].1;
    let j = i as isize - 1;
    let (p0, p1, p2, p3) = (p(j - 1), p(j), p(j + 1), p(j + 2));
    let u = (t - keys[i - 1].0) / (keys[i].0 - keys[i - 1].0);
    let (u2, u3) = (u * u, u * u * u);
    0.5 * (2.0 * p1
        + (p2 - p0) * u
        + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * u2
        + (3.0 * p1 - p0 - 3.0 * p2 + p3) * u3)
}

impl Timeline {
    /// Whether a camera path moves the camera.
    pub fn drives_camera(&self) -> bool {
        self.camera.is_some()
    }

    /// How many frames the demo has.
    pub fn frame_count(&self) -> u32 {
        (self.duration * self.fps as f64).round().max(1.0) as u32
    }

    /// Sets everything the timeline animates to its value at `t` seconds.
    pub fn apply(&self, world: &mut World, t: f64) {
        // The demo's time is the animation players' clock: a frame depends on it alone.
        crate::scene::set_animation_clock(world, t);
        for (track, initial) in &self.clips {
            if let Some(mut player) = world.get_mut::<crate::scene::AnimationPlayer>(track.entity) {
                let mut p = *player;
                track.apply(&mut p, initial, t);
                player.set_if_neq(p);
            }
        }
        for track in &self.tracks {
            let v = sample(&track.keys, t, |a, b, u| match (a, b) {
                (Value::Scalar(a), Value::Scalar(b)) => Value::Scalar(a + (b - a) * u),
                (a, b) => Value::Vector({
                    let v = a.vector().lerp(b.vector(), u);
                    (v.x, v.y, v.z)
                }),
            });
            apply_value(world, track.entity, track.property, v);
        }
        if let Some(steps) = &self.shading {
            let mode = sample(steps, t, |a, _, _| a);
            for mut camera in world.query::<&mut Camera>().iter_mut(world) {
                camera.shading = Shading::Fixed(mode);
            }
        }
        if let Some(keys) = &self.camera {
            let positions: Vec<(f64, DVec3)> = keys.iter().map(|(t, p, _)| (*t, *p)).collect();
            let targets: Vec<(f64, DVec3)> = keys.iter().map(|(t, _, l)| (*t, *l)).collect();
            let (position, target) = (catmull_rom(&positions, t), catmull_rom(&targets, t));
            let camera =
                crate::systems::render_camera(world.query::<(Entity, &Camera)>().iter(world));
            if let Some(camera) = camera
                && let Some(mut transform) = world.get_mut::<Transform>(camera)
            {
                *transform = Transform::from_translation(position).looking_at(target, DVec3::Y);
            }
        }
        if let Some((scheme, hues, entities)) = &self.palette {
            let hue = sample(hues, t, |a, b, u| a + (b - a) * u);
            let colours = palette(hue as f32, *scheme);
            for (i, &e) in entities.iter().enumerate() {
                if let Some(mut m) = world.get_mut::<Material>(e) {
                    let c = colours[i % colours.len()];
                    m.kd = c;
                    m.ka = c;
                }
            }
        }
    }
}

fn apply_value(world: &mut World, e: Entity, property: Property, v: Value) {
    let v3 = v.vector();
    let s = match v {
        Value::Scalar(s) => s,
        Value::Vector(_) => v3.x,
    };
    let f = v3.as_vec3();
    let mut entity = world.entity_mut(e);
    match property {
        Property::Translation => entity.get_mut::<Transform>().expect("checked").translation = v3,
        Property::Rotation => {
            let r = v3 * std::f64::consts::PI / 180.0;
            entity.get_mut::<Transform>().expect("checked").rotation =
                glam::DQuat::from_euler(glam::EulerRot::ZYX, r.z, r.y, r.x);
        }
        Property::Scale => entity.get_mut::<Transform>().expect("checked").scale = v3,
        Property::Colour | Property::Intensity | Property::Attenuation => {
            /// Sets the property on whichever kind of light the entity has.
            struct Edit<'a, 'w> {
                entity: &'a mut EntityWorldMut<'w>,
                property: Property,
                value: Vec3,
            }
            impl LightComponentVisitor for Edit<'_, '_> {
                fn visit<L: LightSource>(&mut self) {
                    let Some(mut light) = self.entity.get_mut::<L>() else {
                        return;
                    };
                    let (colour, intensity) = light.emission_mut();
                    match self.property {
                        Property::Colour => *colour = self.value,
                        Property::Intensity => *intensity = self.value.x,
                        _ => {
                            if let Some(a) = light.attenuation_mut() {
                                let [a0, a1, a2] = self.value.to_array();
                                *a = crate::scene::Attenuation { a0, a1, a2 };
                            }
                        }
                    }
                }
            }
            let value = match property {
                Property::Intensity => Vec3::splat(s as f32),
                _ => f,
            };
            for_each_light_component(&mut Edit {
                entity: &mut entity,
                property,
                value,
            });
        }
        Property::ConeDegrees => {
            let angle = (s as f32)
                .clamp(0.01, crate::limits::MAX_CONE_DEGREES)
                .to_radians();
            if let Some(mut l) = entity.get_mut::<SpotLight>() {
                l.cone_half_angle = angle;
            } else if let Some(mut l) = entity.get_mut::<WarnLight>() {
                l.cone_half_angle = Some(angle);
            }
        }
        Property::Exponent => {
            entity.get_mut::<SpotLight>().expect("checked").exponent = s.max(0.0) as f32
        }
        Property::Concentration => {
            entity
                .get_mut::<WarnLight>()
                .expect("checked")
                .concentration = s.max(0.0) as f32
        }
        Property::FlapsMin => {
            entity.get_mut::<WarnLight>().expect("checked").flaps.min = f.to_array().map(Some)
        }
        Property::FlapsMax => {
            entity.get_mut::<WarnLight>().expect("checked").flaps.max = f.to_array().map(Some)
        }
        Property::Kd => {
            entity.get_mut::<Material>().expect("checked").kd = f.clamp(Vec3::ZERO, Vec3::ONE)
        }
        Property::Ks => {
            entity.get_mut::<Material>().expect("checked").ks = f.clamp(Vec3::ZERO, Vec3::ONE)
        }
        Property::Shininess => {
            entity.get_mut::<Material>().expect("checked").shininess = s.max(0.0) as f32
        }
        Property::Opacity => {
            entity.get_mut::<Material>().expect("checked").opacity = s.clamp(0.0, 1.0) as f32
        }
    }
}

/// Whether `entity` has what `property` animates; the name of what it needs otherwise.
fn check_property(world: &World, entity: Entity, property: Property) -> Result<(), &'static str> {
    let e = world.entity(entity);
    /// The kind of light the entity has, if any.
    struct KindOf<'a>(EntityRef<'a>, Option<LightKind>);
    impl LightComponentVisitor for KindOf<'_> {
        fn visit<L: LightSource>(&mut self) {
            if self.0.contains::<L>() {
                self.1 = Some(L::KIND);
            }
        }
    }
    let mut kind = KindOf(e, None);
    for_each_light_component(&mut kind);
    let ok = match property {
        Property::Translation | Property::Rotation | Property::Scale => e.contains::<Transform>(),
        Property::Colour | Property::Intensity => kind.1.is_some(),
        Property::Attenuation => kind.1.is_some_and(LightKind::is_positional),
        Property::ConeDegrees => e.contains::<SpotLight>() || e.contains::<WarnLight>(),
        Property::Exponent => e.contains::<SpotLight>(),
        Property::Concentration | Property::FlapsMin | Property::FlapsMax => {
            e.contains::<WarnLight>()
        }
        Property::Kd | Property::Ks | Property::Shininess | Property::Opacity => {
            e.contains::<Material>()
        }
    };
    let needs = match property {
        Property::Translation | Property::Rotation | Property::Scale => "a transform",
        Property::Colour | Property::Intensity => "a light",
        Property::Attenuation => "a point, spot or Warn light",
        Property::ConeDegrees => "a spot or Warn light",
        Property::Exponent => "a spot light",
        Property::Concentration | Property::FlapsMin | Property::FlapsMax => "a Warn light",
        Property::Kd | Property::Ks | Property::Shininess | Property::Opacity => "a material",
    };
    if ok { Ok(()) } else { Err(needs) }
}

/// A keyed value must be usable where the property is applied: finite (in f32 for properties
/// the engine keeps in f32), a scale within the scene format's range, a colour, intensity or
/// attenuation ≥ 0. The message quotes the value as written.
fn check_key(property: Property, v: Value) -> Result<(), String> {
    let values = match v {
        Value::Scalar(s) => vec![s],
        Value::Vector((x, y, z)) => vec![x, y, z],
    };
    let f32_used = !matches!(
        property,
        Property::Translation | Property::Rotation | Property::Scale
    );
    for x in values {
        let shown = crate::scene::written(x);
        if !x.is_finite() {
            return Err(format!("{shown} is not a finite number"));
        }
        if f32_used && !(x as f32).is_finite() {
            return Err(format!(
                "{shown} is too large: {property:?} is used as a 32-bit float"
            ));
        }
        if property == Property::Scale && !crate::limits::is_scale_factor(x) {
            return Err(format!(
                "{shown} is not a scale factor: its magnitude must be in [1e-9, 1e9]"
            ));
        }
        if matches!(
            property,
            Property::Colour | Property::Intensity | Property::Attenuation
        ) && x < 0.0
        {
            return Err(format!("{shown} must be ≥ 0"));
        }
    }
    Ok(())
}

/// Loads a demo file: its scene as a World and the timeline bound to it.
pub fn load(path: &Path) -> Result<(World, Timeline), AssetError> {
    let source = crate::assets::files::read_text(path)?;
    let demo: DemoFile = super::ron_options().from_str(&source).map_err(|e| {
        let mut message = e.code.to_string();
        if let ron::Error::NoSuchStructField {
            expected, found, ..
        }
        | ron::Error::NoSuchEnumVariant {
            expected, found, ..
        } = &e.code
            && let Some(hint) = did_you_mean(found, expected.iter().copied())
        {
            message += &format!(" (did you mean `{hint}`?)");
        }
        AssetError::invalid(
            path,
            format!("{}:{}", e.span.start.line, e.span.start.col),
            message,
        )
    })?;
    let frames = (demo.duration.0 * demo.fps.0 as f64).round();
    if frames > crate::limits::MAX_DEMO_FRAMES as f64 {
        let at = source.find("duration").unwrap_or(0);
        let before = &source[..at];
        let line = before.matches('\n').count() + 1;
        let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        return Err(AssetError::invalid(
            path,
            format!("{line}:{column}"),
            format!(
                "duration {} s at {} fps is {} frames; the limit is {}",
                crate::scene::written(demo.duration.0),
                demo.fps.0,
                crate::scene::written(frames),
                crate::limits::MAX_DEMO_FRAMES
            ),
        ));
    }
    let base = path.parent().unwrap_or(Path::new("."));
    let scene_path = base.join(&demo.scene);
    crate::assets::files::check_regular_file(&scene_path, crate::limits::MAX_SCENE_FILE_BYTES)
        .map_err(|e| {
            AssetError::invalid(
                path,
                super::scene_file::place_of(&source, "scene", &demo.scene),
                format!("scene file {e}"),
            )
        })?;
    let mut world = super::scene_file::load(&scene_path)?;
    let names: Vec<(String, Entity)> = world
        .query::<(Entity, &Name)>()
        .iter(&world)
        .map(|(e, n)| (n.0.clone(), e))
        .collect();
    let mut by_name: std::collections::HashMap<&str, Entity> =
        names.iter().map(|(n, e)| (n.as_str(), *e)).collect();
    // The scene file's own entities first: a glTF model's nodes may repeat their names.
    let file_entities = world
        .get_resource::<super::scene_file::FileEntities>()
        .cloned()
        .unwrap_or_default();
    for (name, &entity) in &file_entities.0 {
        by_name.insert(name.as_str(), entity);
    }
    let find = |name: &str| -> Result<Entity, AssetError> {
        by_name.get(name).copied().ok_or_else(|| {
            let hint = did_you_mean(name, names.iter().map(|(n, _)| n.as_str()))
                .map_or(String::new(), |h| format!(" (did you mean \"{h}\"?)"));
            AssetError::invalid(
                path,
                super::scene_file::place_of(&source, "entity", name),
                format!("the scene has no entity named \"{name}\"{hint}"),
            )
        })
    };
    let mut tracks = Vec::new();
    for track in &demo.tracks {
        let entity = find(&track.entity)?;
        check_property(&world, entity, track.property).map_err(|needs| {
            AssetError::invalid(
                path,
                super::scene_file::place_of(&source, "entity", &track.entity),
                format!(
                    "a {:?} track needs {needs}, which \"{}\" does not have",
                    track.property, track.entity
                ),
            )
        })?;
        for &(t, v) in &track.keys.0 {
            check_key(track.property, v).map_err(|e| {
                AssetError::invalid(
                    path,
                    super::scene_file::place_of(&source, "entity", &track.entity),
                    format!(
                        "the {:?} track of \"{}\" at t = {}: {e}",
                        track.property,
                        track.entity,
                        crate::scene::written(t)
                    ),
                )
            })?;
        }
        tracks.push(Track {
            entity,
            property: track.property,
            keys: track.keys.0.clone(),
        });
    }
    let palette = match &demo.palette {
        Some(p) => {
            let entities = p
                .entities
                .iter()
                .map(|n| find(n))
                .collect::<Result<Vec<_>, _>>()?;
            for (name, &e) in p.entities.iter().zip(&entities) {
                if !world.entity(e).contains::<Material>() {
                    return Err(AssetError::invalid(
                        path,
                        super::scene_file::place_of(&source, "entities", name),
                        format!("palette entity \"{name}\" has no material"),
                    ));
                }
            }
            Some((p.scheme, p.base_hue.0.clone(), entities))
        }
        None => None,
    };
    let mut clips = Vec::new();
    for track in &demo.clips {
        let entity = find(&track.entity)?;
        let place = super::scene_file::place_of(&source, "entity", &track.entity);
        let (Some(owned), Some(player)) = (
            world.get::<crate::scene::AnimationClips>(entity),
            world.get::<crate::scene::AnimationPlayer>(entity),
        ) else {
            return Err(AssetError::invalid(
                path,
                place,
                format!(
                    "a clip track needs a model with animation clips, which \"{}\" does not have",
                    track.entity
                ),
            ));
        };
        let find_clip = |name: &str| {
            owned.find(name).ok_or_else(|| {
                let names: Vec<String> = owned
                    .clips
                    .iter()
                    .map(|c| format!("\"{}\"", c.name))
                    .collect();
                AssetError::invalid(
                    path,
                    super::scene_file::place_of(&source, "clip", name),
                    format!(
                        "\"{}\" has no clip \"{name}\"; its clips are {}",
                        track.entity,
                        names.join(", ")
                    ),
                )
            })
        };
        let mut keys = Vec::new();
        for (t, key) in &track.keys.0 {
            keys.push((
                *t,
                match key {
                    ClipKey::Play {
                        clip,
                        fade,
                        speed,
                        start,
                    } => ClipAction::Play {
                        clip: find_clip(clip)?,
                        fade: fade.map(|f| f.0),
                        speed: speed.map_or(1.0, |s| s.0),
                        start: start.map_or(0.0, |s| s.0),
                    },
                    ClipKey::Stop => ClipAction::Stop,
                    ClipKey::Scrub { clip, from, to } => ClipAction::Scrub {
                        clip: find_clip(clip)?,
                        from: from.0,
                        to: to.0,
                    },
                },
            ));
        }
        clips.push((ClipTrack { entity, keys }, *player));
    }
    let timeline = Timeline {
        clips,
        duration: demo.duration.0,
        fps: demo.fps.0,
        camera: demo.camera.map(|keys| {
            keys.0
                .iter()
                .map(|(t, k)| {
                    (
                        *t,
                        DVec3::new(k.position.0.0, k.position.1.0, k.position.2.0),
                        DVec3::new(k.look_at.0.0, k.look_at.1.0, k.look_at.2.0),
                    )
                })
                .collect()
        }),
        tracks,
        shading: demo
            .shading
            .map(|keys| keys.0.iter().map(|(t, s)| (*t, *s)).collect()),
        palette,
    };
    timeline.apply(&mut world, 0.0);
    Ok((world, timeline))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sampling_interpolates_and_holds_the_ends() {
        let keys = [(0.0, 1.0), (2.0, 3.0)];
        let lerp = |a: f64, b: f64, u: f64| a + (b - a) * u;
        assert_eq!(sample(&keys, -1.0, lerp), 1.0);
        assert_eq!(sample(&keys, 1.0, lerp), 2.0);
        assert_eq!(sample(&keys, 5.0, lerp), 3.0);
    }

    #[test]
    fn catmull_rom_passes_through_its_keys() {
        let keys = [
            (0.0, DVec3::ZERO),
            (1.0, DVec3::X),
            (2.0, DVec3::new(1.0, 1.0, 0.0)),
            (3.0, DVec3::Y),
        ];
        for (t, p) in keys {
            assert!((catmull_rom(&keys, t) - p).length() < 1e-12);
        }
        let mid = catmull_rom(&keys, 1.5);
        assert!(
            mid.x > 1.0,
            "the curve should bulge outward, smoothly: {mid}"
        );
    }
}
