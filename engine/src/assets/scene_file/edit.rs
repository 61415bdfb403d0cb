//! Live edits of a loaded scene: each one changes the parsed [`SceneFile`] and the World it
//! was built from together, so that the World shows it on the next frame and
//! `write.rs` saves a file that loads as the edited World.
//!
//! Every value goes through the check the loader applies to it: the schema's checked numbers
//! (`Unit::new`, `ConeDegrees::new`, [`AttenuationDef::new`], ...), then the World part is
//! rebuilt by the loader's own code (`insert_light`, `TransformDef::to_transform`) and the
//! whole-scene checks ([`crate::scene::scene_problems`]) run on it. A value the file would
//! refuse (a0 = a1 = a2 = 0, a cone past 90°, NaN) is refused here with the same message, and
//! nothing changes. Rejected: checks of their own in the viewer's panel (they would drift from
//! the loader's, and the saved file would then fail to load).
//!
//! Names are those of the file: a light or an object is an entity's `name`, a material a key
//! of `materials` (or an entity's name, meaning its material). A material is shared: editing it
//! changes every object that uses it, as the file would. What the file does not describe (an
//! object of a glTF model, a material from glTF) cannot be edited, with a message saying so.

use bevy_ecs::prelude::*;
use glam::Vec3;

use super::build::insert_light;
use super::schema::*;
use crate::lighting::ShadingMode;
use crate::scene::{
    AmbientLight, Material, Name, ShadingOverride, ShadowQuality, SpecularModel, Transform,
    scene_problems,
};

/// Why an edit was refused; nothing was changed.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("{0}")]
pub struct EditError(pub String);

type Result<T> = std::result::Result<T, EditError>;

fn refuse<T>(message: impl Into<String>) -> Result<T> {
    Err(EditError(message.into()))
}

/// A light's editable values (the scene file's names).
#[derive(Clone, Debug, PartialEq)]
pub enum LightParam {
    Colour([f64; 3]),
    Intensity(f64),
    /// a0, a1, a2 one at a time (index 0, 1, 2).
    Attenuation(usize, f64),
    /// None: no range.
    Range(Option<f64>),
    /// A spot light's cone, or a Warn light's optional one (None removes it).
    ConeDegrees(Option<f64>),
    /// A spot light's αc.
    Exponent(f64),
    /// A Warn light's p.
    Concentration(f64),
    /// A Warn light's flap: axis 0, 1, 2 (x, y, z), the max bound when true, None: no bound.
    Flap {
        axis: usize,
        max: bool,
        value: Option<f64>,
    },
    Enabled(bool),
    Shadows(bool),
}

/// A material's editable values; a preset becomes `Phong(...)` with the preset's values.
#[derive(Clone, Debug, PartialEq)]
pub enum MaterialParam {
    Ka([f64; 3]),
    Kd([f64; 3]),
    Ks([f64; 3]),
    Shininess(f64),
    Opacity(f64),
    Specular(SpecularModel),
    TwoSided(bool),
    /// The mirror coefficient kr.
    Kr(f64),
    /// The transmission coefficient kt.
    Kt(f64),
    /// The index of refraction.
    Ior(f64),
    Fresnel(bool),
}

/// An object's editable values.
#[derive(Clone, Debug, PartialEq)]
pub enum ObjectParam {
    /// None: the camera's (or auto shading's) choice.
    Shading(Option<ShadingMode>),
    Translation([f64; 3]),
    /// Euler angles in degrees, applied X then Y then Z; replaces a `look_at`.
    RotationDegrees([f64; 3]),
    Scale([f64; 3]),
    /// A model's animation.
    Animation(AnimationParam),
}

/// A model's editable animation values (the file's `model.animation` and its player).
#[derive(Clone, Debug, PartialEq)]
pub enum AnimationParam {
    /// The clip it plays (its name, or its number from 0).
    Clip(String),
    /// Holds the clip at this time (seconds): a pose, paused.
    Time(f64),
    /// Clip seconds per second.
    Speed(f64),
    /// Plays (from where the clip is) or pauses.
    Playing(bool),
}

/// One edit, as the panel and the script `set` command give it.
#[derive(Clone, Debug, PartialEq)]
pub enum Edit {
    Ambient([f64; 3]),
    Light { name: String, param: LightParam },
    Material { name: String, param: MaterialParam },
    Object { name: String, param: ObjectParam },
}

/// Applies one edit to the scene file and the World together; on an error neither changed.
pub fn apply(world: &mut World, scene: &mut SceneFile, edit: &Edit) -> Result<()> {
    match edit {
        Edit::Ambient(c) => set_ambient(world, scene, *c),
        Edit::Light { name, param } => set_light_param(world, scene, name, param),
        Edit::Material { name, param } => set_material_param(world, scene, name, param),
        Edit::Object { name, param } => set_object_param(world, scene, name, param),
    }
}

fn light_colour_of(c: [f64; 3]) -> Result<LightColour> {
    let n = |v| NonNegative::new(v).map_err(EditError);
    Ok((n(c[0])?, n(c[1])?, n(c[2])?))
}

fn coefficients_of(c: [f64; 3]) -> Result<Coefficients> {
    let u = |v| Unit::new(v).map_err(EditError);
    Ok((u(c[0])?, u(c[1])?, u(c[2])?))
}

fn vector_of(v: [f64; 3]) -> Result<Vector> {
    let f = |v| Finite::new(v).map_err(EditError);
    Ok((f(v[0])?, f(v[1])?, f(v[2])?))
}

/// Ia.
pub fn set_ambient(world: &mut World, scene: &mut SceneFile, c: [f64; 3]) -> Result<()> {
    let colour = light_colour_of(c).map_err(|e| EditError(format!("ambient: {e}")))?;
    scene.ambient = colour;
    world.insert_resource(AmbientLight(light_colour(colour)));
    Ok(())
}

/// The World entity the file's entity `name` became (`FileEntities`, recorded by the
/// loader); in a World built otherwise, the first spawned of that name.
pub fn entity_named(world: &mut World, name: &str) -> Option<Entity> {
    if let Some(file) = world.get_resource::<super::build::FileEntities>() {
        return file.0.get(name).copied();
    }
    let mut query = world.query::<(Entity, &Name)>();
    query
        .iter(world)
        .filter(|(_, n)| n.0 == name)
        .map(|(e, _)| e)
        .min_by_key(|e| e.index())
}

fn file_entity<'s>(scene: &'s mut SceneFile, name: &str) -> Result<&'s mut EntityDef> {
    let known: Vec<String> = scene.entities.iter().map(|e| e.name.clone()).collect();
    match scene.entities.iter_mut().find(|e| e.name == name) {
        Some(def) => Ok(def),
        None => {
            let hint = crate::assets::did_you_mean(name, known.iter().map(String::as_str))
                .map_or(String::new(), |h| format!(" (did you mean \"{h}\"?)"));
            refuse(format!(
                "no entity named \"{name}\" in the scene file{hint}"
            ))
        }
    }
}

/// The problems the whole-scene checks find with `entity`, as one message.
fn problems_of(world: &mut World, entity: Entity) -> Option<String> {
    let problems: Vec<String> = scene_problems(world)
        .into_iter()
        .filter(|(e, _)| *e == entity)
        .map(|(_, p)| p)
        .collect();
    (!problems.is_empty()).then(|| problems.join("; "))
}

/// A check's message, prefixed with the value's name.
fn e<T>(r: std::result::Result<T, String>, what: &str) -> Result<T> {
    r.map_err(|m| EditError(format!("{what}: {m}")))
}

/// `param` written into a copy of the light's description.
fn edited_light(def: &LightDef, param: &LightParam) -> Result<LightDef> {
    let mut def = def.clone();
    let kind = def.kind.name();
    let not_for = |what: &str, kinds: &str| {
        refuse(format!(
            "{what} applies to {kinds} lights; this is a {kind} light"
        ))
    };
    let common = &mut def.common;
    match *param {
        LightParam::Colour(c) => common.colour = light_colour_of(c)?,
        LightParam::Intensity(v) => common.intensity = e(NonNegative::new(v), "intensity")?,
        LightParam::Shadows(on) => common.shadows = on,
        LightParam::Enabled(on) => common.enabled = on,
        LightParam::Attenuation(i, v) => {
            let Some(falloff) = def.kind.falloff_mut() else {
                return not_for("attenuation", "point, spot and Warn");
            };
            if i > 2 {
                return refuse(format!("attenuation a{i}: there are a0, a1 and a2"));
            }
            let a = falloff.attenuation.0;
            let mut a = [a.a0, a.a1, a.a2].map(f64::from);
            a[i] = v;
            falloff.attenuation = e(AttenuationDef::new(a[0], a[1], a[2]), "attenuation")?;
        }
        LightParam::Range(r) => {
            let Some(falloff) = def.kind.falloff_mut() else {
                return not_for("range", "point, spot and Warn");
            };
            falloff.range = r.map(|r| e(Positive32::new(r), "range")).transpose()?;
        }
        LightParam::ConeDegrees(c) => match &mut def.kind {
            LightKindDef::Spot { cone_degrees, .. } => {
                let Some(c) = c else {
                    return refuse("a spot light needs a cone (cone_degrees)");
                };
                *cone_degrees = e(ConeDegrees::new(c), "cone_degrees")?;
            }
            LightKindDef::Warn { cone_degrees, .. } => {
                *cone_degrees = c
                    .map(|c| e(ConeDegrees::new(c), "cone_degrees"))
                    .transpose()?;
            }
            _ => return not_for("cone_degrees", "spot and Warn"),
        },
        LightParam::Exponent(v) => match &mut def.kind {
            LightKindDef::Spot { exponent, .. } => {
                *exponent = Some(e(NonNegative::new(v), "exponent")?);
            }
            _ => return not_for("exponent", "spot"),
        },
        LightParam::Concentration(v) => match &mut def.kind {
            LightKindDef::Warn { concentration, .. } => {
                *concentration = e(NonNegative::new(v), "concentration")?;
            }
            _ => return not_for("concentration", "Warn"),
        },
        LightParam::Flap { axis, max, value } => match &mut def.kind {
            LightKindDef::Warn { flaps, .. } => {
                let bounds = match axis {
                    0 => &mut flaps.x,
                    1 => &mut flaps.y,
                    2 => &mut flaps.z,
                    _ => return refuse(format!("flap axis {axis}: the axes are x, y and z")),
                };
                let bound = if max { &mut bounds.1 } else { &mut bounds.0 };
                *bound = value.map(|v| e(Finite::new(v), "flap")).transpose()?;
            }
            _ => return not_for("flaps", "Warn"),
        },
    }
    Ok(def)
}

/// One value of the light that the file's entity `name` carries.
pub fn set_light_param(
    world: &mut World,
    scene: &mut SceneFile,
    name: &str,
    param: &LightParam,
) -> Result<()> {
    let scene_quality = scene
        .settings
        .shadows
        .over(ShadowQuality::default())
        .map_err(|e| EditError(format!("settings: {e}")))?;
    let def = file_entity(scene, name)?;
    let Some(old) = def.light.clone() else {
        return refuse(format!("entity \"{name}\" has no light"));
    };
    let new = edited_light(&old, param).map_err(|e| EditError(format!("light \"{name}\": {e}")))?;
    let entity = entity_named(world, name)
        .ok_or_else(|| EditError(format!("entity \"{name}\" is not in the World")))?;
    let insert = |world: &mut World, light: &LightDef| {
        insert_light(&mut world.entity_mut(entity), light, scene_quality)
    };
    if let Err(e) = insert(world, &new) {
        insert(world, &old).map_err(|e| EditError(format!("light \"{name}\": {e}")))?;
        return refuse(format!("light \"{name}\": {e}"));
    }
    if let Some(problem) = problems_of(world, entity) {
        insert(world, &old).map_err(|e| EditError(format!("light \"{name}\": {e}")))?;
        return refuse(format!("light \"{name}\": {problem}"));
    }
    def.light = Some(new);
    Ok(())
}

/// The material's values as `Phong(...)` fields: a preset's are those of the material it
/// builds (so the World does not change when a preset is first edited).
pub fn as_phong(def: &MaterialDef) -> PhongDef {
    let from = |m: Material| {
        let c = |v: Vec3| (Unit(v.x), Unit(v.y), Unit(v.z));
        PhongDef {
            ka: c(m.ka),
            kd: c(m.kd),
            ks: c(m.ks),
            shininess: NonNegative(m.shininess),
            opacity: Unit(m.opacity),
            specular: m.specular,
            two_sided: m.two_sided,
            texture: None,
            optics: OpticsDef::of(&m),
        }
    };
    match def {
        MaterialDef::Matte(c) => from(Material::matte(coefficients(*c))),
        MaterialDef::Glossy(c) => from(Material::glossy(coefficients(*c))),
        MaterialDef::MirrorLike(c) => from(Material::mirror_like(coefficients(*c))),
        MaterialDef::Transparent { colour, opacity } => {
            from(Material::transparent(coefficients(*colour), opacity.0))
        }
        MaterialDef::Phong(phong) => phong.clone(),
    }
}

/// The World entities that use the file's material `material`: the file's objects that name
/// it, and every object of a model that names it.
fn material_users(world: &mut World, scene: &SceneFile, material: &str) -> Vec<Entity> {
    let mut users = Vec::new();
    for def in &scene.entities {
        let Some(entity) = entity_named(world, &def.name) else {
            continue;
        };
        if def.mesh.is_some() && def.material.as_deref() == Some(material) {
            users.push(entity);
        }
        if def
            .model
            .as_ref()
            .is_some_and(|m| m.material.as_deref() == Some(material))
        {
            let mut stack = vec![entity];
            while let Some(e) = stack.pop() {
                if e != entity && world.get::<Material>(e).is_some() {
                    users.push(e);
                }
                if let Some(children) = world.get::<Children>(e) {
                    stack.extend(children.iter());
                }
            }
        }
    }
    users
}

/// The key of `materials` that `name` means: itself, or the material of the entity so named.
pub fn material_key(scene: &SceneFile, name: &str) -> Result<String> {
    if scene.materials.contains_key(name) {
        return Ok(name.to_string());
    }
    match scene.entities.iter().find(|e| e.name == name) {
        Some(def) => match (&def.material, &def.model) {
            (Some(m), _) => Ok(m.clone()),
            (None, Some(model)) => model.material.clone().ok_or_else(|| {
                EditError(format!(
                    "entity \"{name}\" is a glTF model with its own materials; give it `material` in the scene file to edit one here"
                ))
            }),
            (None, None) => refuse(format!(
                "entity \"{name}\" has no material in the scene file (it gets the default); name one in the file to edit it"
            )),
        },
        None => {
            let known = scene
                .materials
                .keys()
                .chain(scene.entities.iter().map(|e| &e.name));
            let hint = crate::assets::did_you_mean(name, known.map(String::as_str))
                .map_or(String::new(), |h| format!(" (did you mean \"{h}\"?)"));
            refuse(format!("no material or entity named \"{name}\"{hint}"))
        }
    }
}

/// One value of a material: the file's material `name`, or the material of entity `name`.
pub fn set_material_param(
    world: &mut World,
    scene: &mut SceneFile,
    name: &str,
    param: &MaterialParam,
) -> Result<()> {
    let key = material_key(scene, name)?;
    let at = |e: String| EditError(format!("material \"{key}\": {e}"));
    let mut phong = as_phong(&scene.materials[&key]);
    match *param {
        MaterialParam::Ka(c) => {
            phong.ka = coefficients_of(c).map_err(|e| at(format!("ka: {e}")))?
        }
        MaterialParam::Kd(c) => {
            phong.kd = coefficients_of(c).map_err(|e| at(format!("kd: {e}")))?
        }
        MaterialParam::Ks(c) => {
            phong.ks = coefficients_of(c).map_err(|e| at(format!("ks: {e}")))?
        }
        MaterialParam::Shininess(v) => {
            phong.shininess = NonNegative::new(v).map_err(|e| at(format!("shininess: {e}")))?;
        }
        MaterialParam::Opacity(v) => {
            let new = Unit::new(v).map_err(|e| at(format!("opacity: {e}")))?;
            // The loader gives an opaque textured material an opaque copy of its texture
            // (`opaque_texture`); crossing 1 would need that copy made or dropped.
            if phong.texture.is_some() && (new.0 < 1.0) != (phong.opacity.0 < 1.0) {
                return Err(at(
                    "the opacity of a textured material cannot cross 1 here (its texture is sampled differently); edit the file and reload".into(),
                ));
            }
            phong.opacity = new;
        }
        MaterialParam::Specular(model) => {
            if let Some(all) = scene.settings.specular {
                return Err(at(format!(
                    "settings.specular makes every material {all:?}; clear it in the file to choose per material"
                )));
            }
            phong.specular = model;
        }
        MaterialParam::TwoSided(on) => phong.two_sided = on,
        MaterialParam::Kr(v) => {
            phong.optics.kr = Unit::new(v).map_err(|e| at(format!("kr: {e}")))?
        }
        MaterialParam::Kt(v) => {
            phong.optics.kt = Unit::new(v).map_err(|e| at(format!("kt: {e}")))?
        }
        MaterialParam::Ior(v) => {
            phong.optics.ior = Positive32::new(v).map_err(|e| at(format!("ior: {e}")))?
        }
        MaterialParam::Fresnel(on) => phong.optics.fresnel = on,
    }
    if world
        .get_resource::<crate::scene::OpticsSettings>()
        .is_some_and(|o| o.energy_conservation)
    {
        let mut m = Material::BASE;
        phong.set_coefficients(&mut m);
        m.check_energy().map_err(at)?;
    }
    for entity in material_users(world, scene, &key) {
        if let Some(mut m) = world.get_mut::<Material>(entity) {
            phong.set_coefficients(&mut m);
            if let Some(all) = scene.settings.specular {
                m.specular = all;
            }
        }
    }
    scene.materials.insert(key, MaterialDef::Phong(phong));
    Ok(())
}

/// One value of the file's entity `name`: its transform or its shading path.
pub fn set_object_param(
    world: &mut World,
    scene: &mut SceneFile,
    name: &str,
    param: &ObjectParam,
) -> Result<()> {
    let def = file_entity(scene, name)?;
    let entity = entity_named(world, name)
        .ok_or_else(|| EditError(format!("entity \"{name}\" is not in the World")))?;
    let at = |e: EditError| EditError(format!("entity \"{name}\": {e}"));
    let mut transform = def.transform.clone();
    match *param {
        ObjectParam::Shading(shading) => {
            def.shading = shading;
            match shading {
                Some(mode) => world.entity_mut(entity).insert(ShadingOverride(mode)),
                None => world.entity_mut(entity).remove::<ShadingOverride>(),
            };
            return Ok(());
        }
        ObjectParam::Translation(v) => transform.translation = vector_of(v).map_err(at)?,
        ObjectParam::RotationDegrees(v) => {
            transform.rotation = vector_of(v).map_err(at)?;
            transform.look_at = None;
        }
        ObjectParam::Scale(v) => {
            let s = |v| ScaleFactor::new(v).map_err(|e| at(EditError(format!("scale: {e}"))));
            transform.scale = (s(v[0])?, s(v[1])?, s(v[2])?);
        }
        ObjectParam::Animation(ref animation) => {
            return set_animation(world, def, entity, animation).map_err(at);
        }
    }
    let old = *world
        .get::<Transform>(entity)
        .ok_or_else(|| EditError(format!("entity \"{name}\" has no transform")))?;
    world.entity_mut(entity).insert(transform.to_transform());
    if let Some(problem) = problems_of(world, entity) {
        world.entity_mut(entity).insert(old);
        return refuse(format!("entity \"{name}\": {problem}"));
    }
    def.transform = transform;
    Ok(())
}

/// A model's animation edited in the file (`model.animation`) and its player together.
fn set_animation(
    world: &mut World,
    def: &mut EntityDef,
    entity: Entity,
    param: &AnimationParam,
) -> Result<()> {
    use crate::scene::{AnimationClips, AnimationPlayer};
    let Some(model) = def.model.as_mut() else {
        return refuse("it places no model, so it has no clips");
    };
    let (Some(clips), Some(player)) = (
        world.get::<AnimationClips>(entity),
        world.get::<AnimationPlayer>(entity),
    ) else {
        return refuse("its model has no animation clips");
    };
    let mut player = *player;
    let current = clips
        .clips
        .get(player.clip)
        .map_or(String::new(), |c| c.name.clone());
    let animation = model.animation.get_or_insert(AnimationDef {
        clip: current,
        speed: None,
        mode: None,
        start: None,
        playing: None,
        blend: None,
    });
    match param {
        AnimationParam::Clip(name) => {
            let Some(index) = clips.find(name) else {
                let names: Vec<String> = clips
                    .clips
                    .iter()
                    .map(|c| format!("\"{}\"", c.name))
                    .collect();
                return refuse(format!(
                    "its model has no clip \"{name}\"; its clips are {}",
                    names.join(", ")
                ));
            };
            animation.clip = clips.clips[index].name.clone();
            player.clip = index;
            player.blend = None;
        }
        AnimationParam::Time(t) => {
            let t = Finite::new(*t).map_err(|e| EditError(format!("clip time: {e}")))?;
            animation.start = Some(t);
            animation.playing = Some(false);
            player.start = t.0;
            player.clock = 0.0;
            player.playing = false;
        }
        AnimationParam::Speed(speed) => {
            let speed = Finite::new(*speed).map_err(|e| EditError(format!("clip speed: {e}")))?;
            animation.speed = Some(speed);
            player.set_speed(speed.0);
        }
        AnimationParam::Playing(on) => {
            // From where the clip is now: the file and the player both start there.
            animation.playing = Some(*on);
            player.start = player.time();
            player.clock = 0.0;
            player.playing = *on;
            animation.start = Some(Finite(player.start));
        }
    }
    world.entity_mut(entity).insert(player);
    Ok(())
}

impl Edit {
    /// A script's words after `set`: `ambient R G B`, `light NAME PARAM VALUE…`,
    /// `material NAME PARAM VALUE…`, `object NAME PARAM VALUE…` (names already unquoted).
    pub fn parse(words: &[String]) -> std::result::Result<Edit, String> {
        let word = |i: usize, what: &str| {
            words
                .get(i)
                .map(String::as_str)
                .ok_or_else(|| format!("missing {what}"))
        };
        let number = |i: usize| -> std::result::Result<f64, String> {
            let w = word(i, "a number")?;
            w.parse::<f64>()
                .map_err(|_| format!("{w:?} is not a number"))
        };
        let three = |i: usize| -> std::result::Result<[f64; 3], String> {
            Ok([number(i)?, number(i + 1)?, number(i + 2)?])
        };
        let boolean = |i: usize| -> std::result::Result<bool, String> {
            match word(i, "on or off")? {
                "on" | "true" | "yes" => Ok(true),
                "off" | "false" | "no" => Ok(false),
                w => Err(format!("{w:?} is not on or off")),
            }
        };
        let optional = |i: usize| -> std::result::Result<Option<f64>, String> {
            match word(i, "a number or none")? {
                "none" | "None" => Ok(None),
                _ => number(i).map(Some),
            }
        };
        let what = word(0, "what to set (ambient, light, material, object)")?;
        if what == "ambient" {
            if words.len() != 4 {
                return Err(format!("ambient takes 3 values, not {}", words.len() - 1));
            }
            return Ok(Edit::Ambient(three(1)?));
        }
        let name = word(1, "a name")?.to_string();
        let param = word(2, "a parameter")?;
        let value_count = words.len().saturating_sub(3);
        let edit = match what {
            "light" => Edit::Light {
                name,
                param: match param {
                    "colour" | "color" => LightParam::Colour(three(3)?),
                    "intensity" => LightParam::Intensity(number(3)?),
                    "a0" => LightParam::Attenuation(0, number(3)?),
                    "a1" => LightParam::Attenuation(1, number(3)?),
                    "a2" => LightParam::Attenuation(2, number(3)?),
                    "range" => LightParam::Range(optional(3)?),
                    "cone_degrees" => LightParam::ConeDegrees(optional(3)?),
                    "exponent" => LightParam::Exponent(number(3)?),
                    "concentration" => LightParam::Concentration(number(3)?),
                    "enabled" => LightParam::Enabled(boolean(3)?),
                    "shadows" => LightParam::Shadows(boolean(3)?),
                    flap if flap.starts_with("flap_") => {
                        let (axis, max) = match &flap[5..] {
                            "x_min" => (0, false),
                            "x_max" => (0, true),
                            "y_min" => (1, false),
                            "y_max" => (1, true),
                            "z_min" => (2, false),
                            "z_max" => (2, true),
                            _ => {
                                return Err(format!(
                                    "unknown flap {flap:?} (flap_x_min … flap_z_max)"
                                ));
                            }
                        };
                        LightParam::Flap {
                            axis,
                            max,
                            value: optional(3)?,
                        }
                    }
                    other => {
                        return Err(format!(
                            "unknown light parameter {other:?} (colour, intensity, a0, a1, a2, range, cone_degrees, exponent, concentration, flap_x_min … flap_z_max, enabled, shadows)"
                        ));
                    }
                },
            },
            "material" => Edit::Material {
                name,
                param: match param {
                    "ka" => MaterialParam::Ka(three(3)?),
                    "kd" => MaterialParam::Kd(three(3)?),
                    "ks" => MaterialParam::Ks(three(3)?),
                    "shininess" => MaterialParam::Shininess(number(3)?),
                    "opacity" => MaterialParam::Opacity(number(3)?),
                    "specular" => MaterialParam::Specular(match word(3, "Phong or BlinnPhong")? {
                        "Phong" | "phong" => SpecularModel::Phong,
                        "BlinnPhong" | "blinn" | "blinn-phong" => SpecularModel::BlinnPhong,
                        w => return Err(format!("{w:?} is not Phong or BlinnPhong")),
                    }),
                    "two_sided" => MaterialParam::TwoSided(boolean(3)?),
                    "kr" => MaterialParam::Kr(number(3)?),
                    "kt" => MaterialParam::Kt(number(3)?),
                    "ior" => MaterialParam::Ior(number(3)?),
                    "fresnel" => MaterialParam::Fresnel(boolean(3)?),
                    other => {
                        return Err(format!(
                            "unknown material parameter {other:?} (ka, kd, ks, shininess, opacity, specular, two_sided, kr, kt, ior, fresnel)"
                        ));
                    }
                },
            },
            "object" => Edit::Object {
                name,
                param: match param {
                    "shading" => {
                        ObjectParam::Shading(match word(3, "a shading path")? {
                            "auto" | "none" | "camera" => None,
                            w => Some(w.parse::<ShadingMode>().map_err(|_| {
                                format!("{w:?} is not phong, gouraud, flat or auto")
                            })?),
                        })
                    }
                    "translation" => ObjectParam::Translation(three(3)?),
                    "rotation" => ObjectParam::RotationDegrees(three(3)?),
                    "scale" => ObjectParam::Scale(three(3)?),
                    "clip" => ObjectParam::Animation(AnimationParam::Clip(
                        word(3, "a clip's name or number")?.to_string(),
                    )),
                    "clip_time" => ObjectParam::Animation(AnimationParam::Time(number(3)?)),
                    "clip_speed" => ObjectParam::Animation(AnimationParam::Speed(number(3)?)),
                    "clip_playing" => ObjectParam::Animation(AnimationParam::Playing(boolean(3)?)),
                    other => {
                        return Err(format!(
                            "unknown object parameter {other:?} (shading, translation, rotation, scale, clip, clip_time, clip_speed, clip_playing)"
                        ));
                    }
                },
            },
            other => {
                return Err(format!(
                    "cannot set {other:?}: ambient, light, material or object"
                ));
            }
        };
        let wanted = match &edit {
            Edit::Light {
                param: LightParam::Colour(_),
                ..
            }
            | Edit::Material {
                param: MaterialParam::Ka(_) | MaterialParam::Kd(_) | MaterialParam::Ks(_),
                ..
            }
            | Edit::Object {
                param:
                    ObjectParam::Translation(_)
                    | ObjectParam::RotationDegrees(_)
                    | ObjectParam::Scale(_),
                ..
            } => 3,
            _ => 1,
        };
        if value_count != wanted {
            return Err(format!(
                "{param} takes {wanted} value{}, not {value_count}",
                if wanted == 1 { "" } else { "s" }
            ));
        }
        Ok(edit)
    }
}
