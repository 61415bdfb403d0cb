//! The two animation stages: sampling the players' clips into transforms and morph weights
//! (before propagation), and posing deformed meshes from their joints' world transforms and
//! their weights (after it).
//!
//! Sampling runs only for players that changed (a paused or unchanged player touches
//! nothing, so an unchanged frame stays one). Each animated target starts from its rest
//! pose and takes the clip's values, so a frame depends on the players' times alone.
//!
//! Posing computes each joint's matrix in f64 relative to the mesh entity's own world
//! transform, `inverse(mesh world) · joint world · inverse bind`: the posed vertices are in
//! the entity's local space (numbers of the model's size wherever the model stands), and the
//! entity's world matrix carries them to the camera as it carries every other mesh. A model
//! 10⁹ units from the origin is posed with the same numbers as at the origin, up to the f64
//! rounding of the two world transforms (about 10⁻⁷ units there).

use bevy_ecs::prelude::*;
use glam::DAffine3;

use crate::scene::{
    AnimationClips, AnimationPlayer, Deform, GlobalTransform, MeshHandle, MeshStore, MorphWeights,
    PoseKey, Property, Transform, pose_vertices,
};

/// One target's sampled values (those a clip does not animate stay at rest).
#[derive(Clone)]
struct TargetPose {
    transform: Transform,
    weights: Option<Vec<f64>>,
}

/// Samples `clip` of `clips` at a player time into `poses`, which start at rest.
fn sample_clip(
    clips: &AnimationClips,
    clip: usize,
    time: f64,
    mode: crate::scene::LoopMode,
) -> Vec<TargetPose> {
    let mut poses: Vec<TargetPose> = clips
        .rest
        .iter()
        .zip(&clips.rest_weights)
        .map(|(t, w)| TargetPose {
            transform: *t,
            weights: w.as_ref().map(|w| w.iter().map(|&v| v as f64).collect()),
        })
        .collect();
    let Some(clip) = clips.clips.get(clip) else {
        return poses;
    };
    let t = mode.clip_time(time, clip.duration);
    for channel in &clip.channels {
        let Some(pose) = poses.get_mut(channel.target) else {
            continue;
        };
        let v = channel
            .sampler
            .sample(t, channel.property == Property::Rotation);
        match channel.property {
            Property::Translation => {
                pose.transform.translation = glam::DVec3::new(v[0], v[1], v[2])
            }
            Property::Scale => pose.transform.scale = glam::DVec3::new(v[0], v[1], v[2]),
            Property::Rotation => {
                pose.transform.rotation = glam::DQuat::from_xyzw(v[0], v[1], v[2], v[3])
            }
            Property::Weights => pose.weights = Some(v),
        }
    }
    poses
}

/// `a` moved toward `b` by `w`: translations and scales and weights linearly, rotations
/// along the sphere.
fn mix(a: &TargetPose, b: &TargetPose, w: f64) -> TargetPose {
    let (ta, tb) = (a.transform, b.transform);
    TargetPose {
        transform: Transform {
            translation: ta.translation.lerp(tb.translation, w),
            rotation: ta.rotation.slerp(tb.rotation, w).normalize(),
            scale: ta.scale.lerp(tb.scale, w),
        },
        weights: match (&a.weights, &b.weights) {
            (Some(x), Some(y)) if x.len() == y.len() => {
                Some(x.iter().zip(y).map(|(x, y)| x + (y - x) * w).collect())
            }
            (x, _) => x.clone(),
        },
    }
}

/// The players whose clock, clip or settings changed (or whose clips did).
type ChangedPlayers<'w, 's> = Query<
    'w,
    's,
    (&'static AnimationClips, &'static AnimationPlayer),
    Or<(Changed<AnimationPlayer>, Changed<AnimationClips>)>,
>;

/// Writes each changed player's pose into its targets' [`Transform`]s and [`MorphWeights`]
/// (only where the value differs, so change detection sees real changes only).
pub fn animate_players(
    players: ChangedPlayers,
    mut transforms: Query<&mut Transform>,
    mut weights: Query<&mut MorphWeights>,
) {
    for (clips, player) in &players {
        let mut poses = sample_clip(clips, player.clip, player.time(), player.mode);
        if let Some((clip, time, weight)) = player.blend_now() {
            let other = sample_clip(clips, clip, time, player.mode);
            poses = poses
                .iter()
                .zip(&other)
                .map(|(a, b)| mix(a, b, weight))
                .collect();
        }
        for (&target, pose) in clips.targets.iter().zip(&poses) {
            if let Ok(mut t) = transforms.get_mut(target) {
                t.set_if_neq(pose.transform);
            }
            if let (Some(w), Ok(mut morph)) = (&pose.weights, weights.get_mut(target)) {
                let w: Vec<f32> = w.iter().map(|&v| v as f32).collect();
                if morph.0 != w {
                    morph.0 = w;
                }
            }
        }
    }
}

/// Poses every [`Deform`] whose inputs changed: its joints' matrices relative to itself and
/// its morph weights; rewrites its own mesh in the store and marks its [`MeshHandle`]
/// changed, so bounds, culling, shadows and the GPU copy follow.
pub fn pose_meshes(
    mut store: ResMut<MeshStore>,
    mut deformed: Query<(Entity, &mut Deform, &GlobalTransform, &mut MeshHandle)>,
    globals: Query<&GlobalTransform>,
    weights: Query<&MorphWeights>,
) {
    // The poses that changed, found on this thread (a few matrices each)...
    let mut work: Vec<(Entity, PoseKey)> = Vec::new();
    for (entity, deform, global, _) in &deformed {
        if !global.valid || global.affine.matrix3.determinant() == 0.0 {
            continue;
        }
        let local_from_world = global.affine.inverse();
        let joint_matrices: Vec<DAffine3> = match &deform.skin {
            Some(skin) => skin
                .joints
                .iter()
                .zip(skin.inverse_bind.iter())
                .map(|(&joint, ibm)| {
                    let joint_world = globals.get(joint).map_or(DAffine3::IDENTITY, |g| g.affine);
                    local_from_world * joint_world * *ibm
                })
                .collect(),
            None => Vec::new(),
        };
        let morph = deform
            .weights_from
            .and_then(|e| weights.get(e).ok())
            .map_or_else(|| deform.data.default_weights.clone(), |w| w.0.clone());
        let key = PoseKey {
            joint_matrices,
            weights: morph,
        };
        if deform.posed_from.as_ref() != Some(&key) {
            work.push((entity, key));
        }
    }
    if work.is_empty() {
        return;
    }
    // ...their vertices computed in parallel (the loop that costs: tens of nanoseconds a
    // vertex), each task a run of whole meshes...
    let posed: Vec<Option<(Vec<glam::Vec3>, Vec<glam::Vec3>)>> = {
        let (store, deformed) = (&*store, &deformed);
        let pose = |(entity, key): &(Entity, PoseKey)| {
            let (_, deform, _, _) = deformed.get(*entity).ok()?;
            let bind = store.get(deform.bind)?;
            Some(pose_vertices(
                &bind.positions,
                &bind.normals,
                &deform.data,
                key,
            ))
        };
        let vertices: usize = work
            .iter()
            .filter_map(|(e, _)| deformed.get(*e).ok())
            .filter_map(|(_, d, _, _)| store.get(d.bind))
            .map(|m| m.positions.len())
            .sum();
        let pool = super::compute_pool();
        if vertices < super::PARALLEL_MIN_ITEMS || pool.thread_num() < 2 || work.len() < 2 {
            work.iter().map(pose).collect()
        } else {
            let chunk = work.len().div_ceil(pool.thread_num() * 2).max(1);
            pool.scope(|scope| {
                for part in work.chunks(chunk) {
                    let pose = &pose;
                    scope.spawn(async move { part.iter().map(pose).collect::<Vec<_>>() });
                }
            })
            .into_iter()
            .flatten()
            .collect()
        }
    };
    // ...and written on this thread, in the order found.
    for ((entity, key), result) in work.into_iter().zip(posed) {
        let Some((positions, normals)) = result else {
            continue;
        };
        let Ok((_, mut deform, _, mut handle)) = deformed.get_mut(entity) else {
            continue;
        };
        match store.set_vertices(*handle, positions, normals) {
            Ok(()) => {
                handle.set_changed();
                deform.posed_from = Some(key);
            }
            Err(e) => tracing::warn!(?entity, "the posed mesh was not written: {e}"),
        }
    }
}
