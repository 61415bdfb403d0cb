//! What moves by itself: animation clips (keyframed channels on entities' transforms and
//! morph weights), the player that says which clip plays where, and meshes that deform with a
//! skeleton (skinning) or with morph targets.
//!
//! A clip is data shared by every instance of a model ([`AnimationClip`], behind an `Arc`);
//! an instance's [`AnimationClips`] maps the clip's target slots to its own entities. The
//! [`AnimationPlayer`] holds a clip's time; nothing in the schedule advances it (the viewer,
//! a demo timeline or the caller does, with [`AnimationPlayer::advance`]), so a frame is a
//! function of the players' times: the same time twice gives the same pose, bit for bit.
//!
//! A deformed mesh ([`Deform`]) keeps its bind-pose mesh and its skin and morph data; the
//! entity's own [`MeshHandle`] names a mesh of its own in the store that the posing stage
//! rewrites (`systems::animate`), in f64, in the entity's local space: every consumer of the
//! draw list (the three shading paths, the shadow maps, the reference, the bounds) then draws
//! the posed mesh as it draws any other.

use std::sync::Arc;

use bevy_ecs::prelude::*;
use glam::{DAffine3, DQuat, DVec3, Vec3};

use crate::scene::{MeshHandle, Transform};

/// How a clip's time runs past its end.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum LoopMode {
    /// From the start again.
    #[default]
    Loop,
    /// Held at the last pose.
    Once,
    /// Back and forth.
    PingPong,
}

impl LoopMode {
    pub const ALL: [LoopMode; 3] = [LoopMode::Loop, LoopMode::Once, LoopMode::PingPong];

    pub fn name(self) -> &'static str {
        match self {
            LoopMode::Loop => "loop",
            LoopMode::Once => "once",
            LoopMode::PingPong => "ping-pong",
        }
    }

    /// Where a player's `time` lands in a clip of `duration` seconds.
    pub fn clip_time(self, time: f64, duration: f64) -> f64 {
        if duration.is_nan() || duration <= 0.0 || !time.is_finite() {
            return 0.0;
        }
        match self {
            LoopMode::Loop => time.rem_euclid(duration),
            LoopMode::Once => time.clamp(0.0, duration),
            LoopMode::PingPong => {
                let phase = time.rem_euclid(2.0 * duration);
                if phase <= duration {
                    phase
                } else {
                    2.0 * duration - phase
                }
            }
        }
    }
}

/// How values between two keyframes are found (glTF's three).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    /// The earlier key's value until the next key.
    Step,
    /// Straight between the keys; rotations along the sphere (slerp).
    Linear,
    /// Cubic Hermite between the keys with their in and out tangents (three values per key:
    /// in-tangent, value, out-tangent); rotations normalised after.
    CubicSpline,
}

/// What a channel animates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Property {
    Translation,
    Rotation,
    Scale,
    /// The morph target weights of the target's mesh.
    Weights,
}

impl Property {
    pub fn name(self) -> &'static str {
        match self {
            Property::Translation => "translation",
            Property::Rotation => "rotation",
            Property::Scale => "scale",
            Property::Weights => "weights",
        }
    }
}

/// Keyframes: strictly increasing finite times and finite values, `width` numbers per value
/// (3 for a translation or scale, 4 for a rotation as x, y, z, w, the target count for
/// weights), three values per key for a cubic spline. Checked when made ([`Sampler::new`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Sampler {
    interpolation: Interpolation,
    times: Vec<f32>,
    values: Vec<f32>,
    width: usize,
}

impl Sampler {
    /// A sampler, or why not: the times empty, not finite or not strictly increasing, a value
    /// not finite, or a value count that is not what the keys need.
    pub fn new(
        interpolation: Interpolation,
        times: Vec<f32>,
        values: Vec<f32>,
        width: usize,
    ) -> Result<Self, String> {
        if times.is_empty() {
            return Err("has no keyframes".into());
        }
        if let Some((i, t)) = times.iter().enumerate().find(|(_, t)| !t.is_finite()) {
            return Err(format!("keyframe time {i} is {t}: times must be finite"));
        }
        if let Some(i) = (1..times.len()).find(|&i| times[i] <= times[i - 1]) {
            return Err(format!(
                "keyframe time {i} ({}) is not after time {} ({}): times must increase",
                times[i],
                i - 1,
                times[i - 1]
            ));
        }
        Self::check_counts(interpolation, times.len(), values.len(), width)?;
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(format!(
                "output number {i} is {}: outputs must be finite",
                values[i]
            ));
        }
        Ok(Self {
            interpolation,
            times,
            values,
            width,
        })
    }

    /// Whether `numbers` output numbers are what `keys` keyframes of `width` numbers per value
    /// need (three values a key for a cubic spline): checked before the numbers are read.
    pub fn check_counts(
        interpolation: Interpolation,
        keys: usize,
        numbers: usize,
        width: usize,
    ) -> Result<(), String> {
        let per_key = if interpolation == Interpolation::CubicSpline {
            3
        } else {
            1
        };
        let expected = keys.saturating_mul(per_key).saturating_mul(width);
        if width == 0 || numbers != expected {
            return Err(format!(
                "has {keys} keyframes but {numbers} output numbers; {interpolation:?} with \
                 {width} numbers per value needs {expected}"
            ));
        }
        Ok(())
    }

    pub fn interpolation(&self) -> Interpolation {
        self.interpolation
    }

    pub fn keyframes(&self) -> usize {
        self.times.len()
    }

    /// The time of the last key.
    pub fn end(&self) -> f64 {
        *self.times.last().expect("a sampler has keys") as f64
    }

    /// The `j`-th part (0 in-tangent, 1 value, 2 out-tangent; 0 alone without tangents) of
    /// key `k`.
    fn part(&self, k: usize, j: usize) -> impl Iterator<Item = f64> + '_ {
        let per_key = if self.interpolation == Interpolation::CubicSpline {
            3
        } else {
            1
        };
        let start = (k * per_key + j) * self.width;
        self.values[start..start + self.width]
            .iter()
            .map(|&v| v as f64)
    }

    fn value(&self, k: usize) -> Vec<f64> {
        let j = usize::from(self.interpolation == Interpolation::CubicSpline);
        self.part(k, j).collect()
    }

    /// The value at `time` (seconds): the first key's before it, the last key's after it.
    /// Rotations (`rotation` true) are slerped between linear keys and normalised.
    pub fn sample(&self, time: f64, rotation: bool) -> Vec<f64> {
        let n = self.times.len();
        let first = self.times[0] as f64;
        let out = if n == 1 || time <= first {
            self.value(0)
        } else if time >= self.end() {
            self.value(n - 1)
        } else {
            // The key at or before `time`: times[k] <= time < times[k + 1].
            let k = self.times.partition_point(|&t| t as f64 <= time) - 1;
            let (t0, t1) = (self.times[k] as f64, self.times[k + 1] as f64);
            let dt = t1 - t0;
            let u = (time - t0) / dt;
            match self.interpolation {
                Interpolation::Step => self.value(k),
                Interpolation::Linear if rotation => {
                    let [a, b] = [k, k + 1].map(|k| quat(&self.value(k)));
                    let q = a.slerp(b, u);
                    vec![q.x, q.y, q.z, q.w]
                }
                Interpolation::Linear => self
                    .value(k)
                    .iter()
                    .zip(self.value(k + 1))
                    .map(|(a, b)| a + (b - a) * u)
                    .collect(),
                Interpolation::CubicSpline => {
                    let (u2, u3) = (u * u, u * u * u);
                    let h00 = 2.0 * u3 - 3.0 * u2 + 1.0;
                    let h10 = u3 - 2.0 * u2 + u;
                    let h01 = -2.0 * u3 + 3.0 * u2;
                    let h11 = u3 - u2;
                    let p0 = self.part(k, 1);
                    let m0 = self.part(k, 2);
                    let p1 = self.part(k + 1, 1);
                    let m1 = self.part(k + 1, 0);
                    p0.zip(m0)
                        .zip(p1.zip(m1))
                        .map(|((p0, m0), (p1, m1))| {
                            h00 * p0 + h10 * dt * m0 + h01 * p1 + h11 * dt * m1
                        })
                        .collect()
                }
            }
        };
        if rotation {
            let q = quat(&out).normalize();
            if q.is_finite() {
                vec![q.x, q.y, q.z, q.w]
            } else {
                vec![0.0, 0.0, 0.0, 1.0]
            }
        } else {
            out
        }
    }
}

fn quat(v: &[f64]) -> DQuat {
    DQuat::from_xyzw(v[0], v[1], v[2], v[3])
}

/// One animated property of one target.
#[derive(Clone, Debug, PartialEq)]
pub struct Channel {
    /// The target's slot in the instance's [`AnimationClips::targets`].
    pub target: usize,
    pub property: Property,
    pub sampler: Sampler,
}

/// A named clip: channels that play together over `duration` seconds (the last key of any
/// channel; a shorter channel holds its last value until the clip ends).
#[derive(Clone, Debug, PartialEq)]
pub struct AnimationClip {
    pub name: String,
    pub duration: f64,
    pub channels: Vec<Channel>,
}

impl AnimationClip {
    pub fn new(name: String, channels: Vec<Channel>) -> Self {
        let duration = channels.iter().map(|c| c.sampler.end()).fold(0.0, f64::max);
        Self {
            name,
            duration,
            channels,
        }
    }
}

/// A model instance's clips, on the entity its [`AnimationPlayer`] is on.
#[derive(Component, Clone, Debug)]
pub struct AnimationClips {
    pub clips: Arc<[AnimationClip]>,
    /// The entities the clips' target slots name, in this instance.
    pub targets: Vec<Entity>,
    /// Each target's transform when nothing plays (its rest pose): a frame starts each
    /// animated target from it, so a pose depends on the players' times alone.
    pub rest: Vec<Transform>,
    /// Each target's morph weights at rest (its mesh's defaults), where it has morph targets.
    pub rest_weights: Vec<Option<Vec<f32>>>,
}

impl AnimationClips {
    /// The index of the clip called `name`, or of the clip numbered `name`.
    pub fn find(&self, name: &str) -> Option<usize> {
        self.clips
            .iter()
            .position(|c| c.name == name)
            .or_else(|| name.parse().ok().filter(|&i: &usize| i < self.clips.len()))
    }
}

/// A second clip mixed into the player's own: the pose is the player's clip's, moved toward
/// this one's by its weight (0: the player's clip alone, 1: this one alone).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Blend {
    pub clip: usize,
    /// This clip's time when the player's clock reads 0 (it runs at the player's speed).
    pub start: f64,
    pub weight: f64,
    /// A fade of the weight to 0 (a cross-fade from this clip to the player's), or `None`
    /// for a fixed mix.
    pub fade: Option<Fade>,
}

/// A weight falling linearly to 0 over `seconds` of the player's clock from `from_clock`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fade {
    pub seconds: f64,
    pub from_clock: f64,
}

impl Blend {
    /// The blended clip's share at the player's `clock`.
    pub fn weight_at(&self, clock: f64) -> f64 {
        let faded = match self.fade {
            Some(f) => 1.0 - (clock - f.from_clock) / f.seconds.max(1e-9),
            None => 1.0,
        };
        (self.weight * faded.clamp(0.0, 1.0)).clamp(0.0, 1.0)
    }
}

/// Which clip of the entity's [`AnimationClips`] plays, where in it, and how.
///
/// The pose is a function of the player's `clock` (seconds it has played): the clip's time
/// is `start + clock · speed`, so a demo that sets the clock from its own time renders the
/// same frame at the same time however it got there, and a sharded render equals a whole one.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct AnimationPlayer {
    pub clip: usize,
    /// The clip's time (seconds, before the loop mode folds it) when the clock reads 0.
    pub start: f64,
    /// Clip seconds per clock second (negative runs it backward).
    pub speed: f64,
    pub mode: LoopMode,
    /// Whether the clock runs ([`AnimationPlayer::advance`], [`set_animation_clock`]).
    pub playing: bool,
    /// Seconds the player has played.
    pub clock: f64,
    pub blend: Option<Blend>,
}

impl Default for AnimationPlayer {
    fn default() -> Self {
        Self {
            clip: 0,
            start: 0.0,
            speed: 1.0,
            mode: LoopMode::Loop,
            playing: true,
            clock: 0.0,
            blend: None,
        }
    }
}

impl AnimationPlayer {
    /// The clip's time now (before the loop mode folds it).
    pub fn time(&self) -> f64 {
        self.start + self.clock * self.speed
    }

    /// The blended clip's time and share now, while it has one.
    pub fn blend_now(&self) -> Option<(usize, f64, f64)> {
        let blend = self.blend?;
        let weight = blend.weight_at(self.clock);
        (weight > 0.0).then_some((blend.clip, blend.start + self.clock * self.speed, weight))
    }

    /// Plays at `speed` from the clip's time now (the time goes on from where it is).
    pub fn set_speed(&mut self, speed: f64) {
        let time = self.time();
        self.speed = speed;
        self.start = time - self.clock * self.speed;
    }

    /// Moves the clock on by `seconds` while playing; a finished fade is dropped.
    pub fn advance(&mut self, seconds: f64) {
        if self.playing && seconds.is_finite() {
            self.clock += seconds;
            if self.blend_now().is_none() && self.blend.is_some_and(|b| b.fade.is_some()) {
                self.blend = None;
            }
        }
    }

    /// Starts `clip` from its beginning, fading out of the clip playing now over `seconds`
    /// (three.js's `crossFadeTo`); at once when `seconds` is 0.
    pub fn cross_fade_to(&mut self, clip: usize, seconds: f64) {
        self.blend = (seconds > 0.0).then_some(Blend {
            clip: self.clip,
            start: self.start,
            weight: 1.0,
            fade: Some(Fade {
                seconds,
                from_clock: self.clock,
            }),
        });
        self.clip = clip;
        self.start = -self.clock * self.speed;
    }
}

/// Sets the clock of every playing player of `world` to `seconds` (a demo's time): the pose
/// then depends on that time alone.
pub fn set_animation_clock(world: &mut World, seconds: f64) {
    let mut players = world.query::<&mut AnimationPlayer>();
    for mut player in players.iter_mut(world) {
        if player.playing && player.clock != seconds {
            player.clock = seconds;
        }
    }
}

/// Sets every player of `world` to `time` seconds into `clip` (a name or an index; the
/// player's own clip when `None`), paused there: one posed frame. `Err` when the time is not
/// finite, or no model has a clip of that name (the message lists the clips there are).
pub fn pose_players_at(world: &mut World, clip: Option<&str>, time: f64) -> Result<usize, String> {
    if !time.is_finite() {
        return Err(format!("the time {time} is not a finite number of seconds"));
    }
    let mut players = world.query::<(&AnimationClips, &mut AnimationPlayer)>();
    let mut posed = 0;
    let mut names = Vec::new();
    for (clips, mut player) in players.iter_mut(world) {
        let index = match clip {
            Some(name) => match clips.find(name) {
                Some(i) => i,
                None => {
                    names.extend(clips.clips.iter().map(|c| format!("{:?}", c.name)));
                    continue;
                }
            },
            None => player.clip,
        };
        *player = AnimationPlayer {
            clip: index,
            start: time,
            clock: 0.0,
            playing: false,
            blend: None,
            ..*player
        };
        posed += 1;
    }
    match (clip, posed) {
        (Some(name), 0) if names.is_empty() => Err(format!(
            "there is no clip {name:?}: the scene has no animation clips"
        )),
        (Some(name), 0) => Err(format!(
            "there is no clip {name:?}; the clips are {} (or their numbers from 0)",
            names.join(", ")
        )),
        _ => Ok(posed),
    }
}

/// Applies `edit` to every player of `world`, with the clips it plays from.
pub fn edit_players(
    world: &mut World,
    mut edit: impl FnMut(&mut AnimationPlayer, &AnimationClips),
) {
    let mut players = world.query::<(&AnimationClips, &mut AnimationPlayer)>();
    for (clips, mut player) in players.iter_mut(world) {
        let before = *player;
        let mut edited = before;
        edit(&mut edited, clips);
        if edited != before {
            *player = edited;
        }
    }
}

/// The first player's state in words, as the viewer's overlay shows it: "clip \"Bend\"
/// 0.53 / 2.00 s, x1, ping-pong" (and "paused", and how many models play), or `None`
/// without a player.
pub fn animation_status(world: &mut World) -> Option<String> {
    let mut players = world.query::<(&AnimationClips, &AnimationPlayer)>();
    let count = players.iter(world).count();
    let (clips, player) = players.iter(world).next()?;
    let clip = clips.clips.get(player.clip)?;
    let time = player.mode.clip_time(player.time(), clip.duration);
    let mut line = format!(
        "clip \"{}\" {time:.2} / {:.2} s, x{}, {}",
        clip.name,
        clip.duration,
        crate::scene::written(player.speed),
        player.mode.name()
    );
    if let Some((other, _, weight)) = player.blend_now() {
        let name = clips.clips.get(other).map_or("?", |c| c.name.as_str());
        line += &format!(", {:.0}% \"{name}\"", weight * 100.0);
    }
    if !player.playing {
        line += ", paused";
    }
    if count > 1 {
        line += &format!(" ({count} models)");
    }
    Some(line)
}

/// Moves every playing player of `world` on by `seconds` (the viewer calls it each frame).
pub fn advance_players(world: &mut World, seconds: f64) {
    let mut players = world.query::<&mut AnimationPlayer>();
    for mut player in players.iter_mut(world) {
        if player.playing && seconds != 0.0 {
            player.advance(seconds);
        }
    }
}

/// The morph target weights of an entity's mesh (on the node a glTF weights channel targets;
/// its primitives' [`Deform`]s read them).
#[derive(Component, Clone, Debug, PartialEq)]
pub struct MorphWeights(pub Vec<f32>);

/// The most joints that move one vertex (glTF's JOINTS_0 and JOINTS_1).
pub const MAX_INFLUENCES: usize = 8;

/// Per-vertex skin and morph data of a bind-pose mesh, shared by its instances.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DeformData {
    /// Per vertex, up to [`MAX_INFLUENCES`] joints (indices into the skin's joints) and
    /// their weights (non-negative, summing to 1; unused ones 0). Empty without a skin.
    pub joints: Vec<[u16; MAX_INFLUENCES]>,
    pub weights: Vec<[f32; MAX_INFLUENCES]>,
    /// Per morph target, per vertex, the position and normal deltas (normals empty where the
    /// target has none).
    pub morph_positions: Vec<Vec<Vec3>>,
    pub morph_normals: Vec<Vec<Vec3>>,
    /// The weights when nothing sets them (the glTF mesh's `weights`, else 0).
    pub default_weights: Vec<f32>,
}

/// A skin: the joints' entities and, per joint, the inverse bind matrix (from the model's
/// space to the joint's space in the bind pose).
#[derive(Clone, Debug, PartialEq)]
pub struct SkinBinding {
    pub joints: Vec<Entity>,
    pub inverse_bind: Arc<[DAffine3]>,
}

/// A mesh that deforms: its bind pose, its skin and morph data, and where its weights come
/// from. The entity's [`MeshHandle`] is its own posed copy, rewritten when the pose changes.
#[derive(Component, Clone, Debug)]
pub struct Deform {
    pub bind: MeshHandle,
    pub data: Arc<DeformData>,
    pub skin: Option<SkinBinding>,
    /// The entity whose [`MorphWeights`] this mesh uses (the glTF node), if any.
    pub weights_from: Option<Entity>,
    /// What the posed mesh was last computed from, so an unchanged pose is not recomputed.
    pub posed_from: Option<PoseKey>,
}

/// The inputs of a pose: the skin's matrices (in the mesh's local space) and the morph
/// weights.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseKey {
    pub joint_matrices: Vec<DAffine3>,
    pub weights: Vec<f32>,
}

/// The positions and normals of `bind` posed by `key`: morph deltas added first, then each
/// vertex moved by its joints' matrices (normals by their inverse transposes), all in f64.
/// Normals are renormalised; a vertex whose weights are all on missing joints keeps its
/// morphed place.
pub fn pose_vertices(
    bind_positions: &[Vec3],
    bind_normals: &[Vec3],
    data: &DeformData,
    key: &PoseKey,
) -> (Vec<Vec3>, Vec<Vec3>) {
    let normal_matrices: Vec<glam::DMat3> = key
        .joint_matrices
        .iter()
        .map(|m| m.matrix3.inverse().transpose())
        .collect();
    let mut positions = Vec::with_capacity(bind_positions.len());
    let mut normals = Vec::with_capacity(bind_positions.len());
    for (v, (&p, &n)) in bind_positions.iter().zip(bind_normals).enumerate() {
        let mut p = p.as_dvec3();
        let mut n = n.as_dvec3();
        for (t, &w) in key.weights.iter().enumerate() {
            if w != 0.0 {
                if let Some(d) = data.morph_positions.get(t) {
                    p += d[v].as_dvec3() * w as f64;
                }
                if let Some(d) = data.morph_normals.get(t).filter(|d| !d.is_empty()) {
                    n += d[v].as_dvec3() * w as f64;
                }
            }
        }
        if let (Some(joints), Some(weights)) = (data.joints.get(v), data.weights.get(v)) {
            let (mut sp, mut sn) = (DVec3::ZERO, DVec3::ZERO);
            for (&j, &w) in joints.iter().zip(weights) {
                if w == 0.0 {
                    continue;
                }
                let (Some(m), Some(nm)) = (
                    key.joint_matrices.get(j as usize),
                    normal_matrices.get(j as usize),
                ) else {
                    continue;
                };
                sp += m.transform_point3(p) * w as f64;
                sn += *nm * n * w as f64;
            }
            p = sp;
            n = sn;
        }
        positions.push(p.as_vec3());
        normals.push(crate::lighting::f64::safe_normalize(n).as_vec3());
    }
    (positions, normals)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sampler(
        interpolation: Interpolation,
        times: &[f32],
        values: &[f32],
        width: usize,
    ) -> Sampler {
        Sampler::new(interpolation, times.to_vec(), values.to_vec(), width).unwrap()
    }

    #[test]
    fn step_linear_and_cubic_sampling_match_hand_values() {
        let step = sampler(Interpolation::Step, &[0.0, 1.0, 2.0], &[0.0, 10.0, 20.0], 1);
        assert_eq!(step.sample(0.99, false), vec![0.0]);
        assert_eq!(step.sample(1.0, false), vec![10.0]);
        let linear = sampler(Interpolation::Linear, &[1.0, 3.0], &[2.0, 6.0], 1);
        assert_eq!(
            linear.sample(0.0, false),
            vec![2.0],
            "held before the first key"
        );
        assert_eq!(linear.sample(2.0, false), vec![4.0]);
        assert_eq!(
            linear.sample(9.0, false),
            vec![6.0],
            "held after the last key"
        );
        // Hermite with zero tangents: smoothstep between the values.
        let cubic = sampler(
            Interpolation::CubicSpline,
            &[0.0, 1.0],
            &[0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
            1,
        );
        let got = cubic.sample(0.25, false)[0];
        assert!(
            (got - (3.0 * 0.0625 - 2.0 * 0.015625)).abs() < 1e-12,
            "{got}"
        );
        // Tangents scale with the key interval: out-tangent 1 over 2 s rises with slope 1.
        let sloped = sampler(
            Interpolation::CubicSpline,
            &[0.0, 2.0],
            &[0.0, 0.0, 1.0, 1.0, 2.0, 0.0],
            1,
        );
        let near = sloped.sample(1e-6, false)[0];
        assert!((near / 1e-6 - 1.0).abs() < 1e-3, "{near}");
    }

    #[test]
    fn rotations_slerp_and_come_out_normalised() {
        let h = std::f32::consts::FRAC_1_SQRT_2;
        // Identity to 90° about Y.
        let s = sampler(
            Interpolation::Linear,
            &[0.0, 1.0],
            &[0.0, 0.0, 0.0, 1.0, 0.0, h, 0.0, h],
            4,
        );
        let q = s.sample(0.5, true);
        let angle = 2.0 * q[1].atan2(q[3]);
        assert!((angle - std::f64::consts::FRAC_PI_4).abs() < 1e-6, "{q:?}");
        let cubic = sampler(
            Interpolation::CubicSpline,
            &[0.0, 1.0],
            &[
                0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, //
                0.0, 0.0, 0.0, 0.0, 0.0, h, 0.0, h, 0.0, 0.0, 0.0, 0.0,
            ],
            4,
        );
        let q = cubic.sample(0.5, true);
        let length: f64 = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!((length - 1.0).abs() < 1e-12, "{q:?}");
    }

    #[test]
    fn bad_keyframes_are_refused_with_the_reason() {
        let err = |t: &[f32], v: &[f32], i| Sampler::new(i, t.to_vec(), v.to_vec(), 1).unwrap_err();
        assert!(err(&[0.0, 0.0], &[1.0, 2.0], Interpolation::Linear).contains("increase"));
        assert!(err(&[0.0, f32::NAN], &[1.0, 2.0], Interpolation::Linear).contains("finite"));
        assert!(err(&[0.0, 1.0], &[1.0, f32::INFINITY], Interpolation::Linear).contains("finite"));
        assert!(err(&[0.0, 1.0], &[1.0, 2.0], Interpolation::CubicSpline).contains("needs 6"));
        assert!(err(&[], &[], Interpolation::Step).contains("no keyframes"));
    }

    #[test]
    fn loop_modes_fold_time_into_the_clip() {
        assert_eq!(LoopMode::Loop.clip_time(2.5, 2.0), 0.5);
        assert_eq!(LoopMode::Loop.clip_time(-0.5, 2.0), 1.5);
        assert_eq!(LoopMode::Once.clip_time(7.0, 2.0), 2.0);
        assert_eq!(LoopMode::PingPong.clip_time(2.5, 2.0), 1.5);
        assert_eq!(LoopMode::PingPong.clip_time(4.5, 2.0), 0.5);
        assert_eq!(LoopMode::Loop.clip_time(f64::NAN, 2.0), 0.0);
    }

    #[test]
    fn a_cross_fade_hands_over_and_ends() {
        let mut player = AnimationPlayer::default();
        player.advance(1.0);
        player.cross_fade_to(2, 0.5);
        assert_eq!((player.clip, player.time()), (2, 0.0));
        player.advance(0.25);
        let (clip, time, weight) = player.blend_now().unwrap();
        assert_eq!(clip, 0);
        assert!((weight - 0.5).abs() < 1e-12, "{weight}");
        assert!((time - 1.25).abs() < 1e-12, "{time}");
        assert!((player.time() - 0.25).abs() < 1e-12);
        player.advance(0.3);
        assert_eq!(player.blend, None, "the fade is over");
        player.playing = false;
        player.advance(1.0);
        assert!(
            (player.time() - 0.55).abs() < 1e-12,
            "paused players keep their time"
        );
    }

    #[test]
    fn skinning_moves_vertices_by_their_joints_and_morphs_add_deltas() {
        let data = DeformData {
            joints: vec![[0, 1, 0, 0, 0, 0, 0, 0]; 1],
            weights: vec![[0.5, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]; 1],
            morph_positions: vec![vec![Vec3::new(0.0, 1.0, 0.0)]],
            morph_normals: vec![vec![]],
            default_weights: vec![0.0],
        };
        let key = PoseKey {
            joint_matrices: vec![
                DAffine3::IDENTITY,
                DAffine3::from_translation(DVec3::new(2.0, 0.0, 0.0)),
            ],
            weights: vec![0.5],
        };
        let (p, n) = pose_vertices(&[Vec3::ZERO], &[Vec3::Z], &data, &key);
        assert_eq!(p[0], Vec3::new(1.0, 0.5, 0.0));
        assert_eq!(n[0], Vec3::Z);
    }
}
