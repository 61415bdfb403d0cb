//! Transform propagation: local transforms down the hierarchy into world matrices.
//!
//! Only changed subtrees are recomputed: an entity whose `Transform` or parent changed (or
//! that is new) is recomputed with everything below it; the rest of the world is not touched,
//! so an unchanged frame costs one pass over the change ticks and nothing more. Bevy's own
//! propagation instead walks every root each frame; we found the changed-set walk simpler.

use std::collections::HashSet;

use bevy_ecs::prelude::*;

use crate::scene::{GlobalTransform, Transform};
use crate::systems::FrameChanges;

/// Longest parent chain followed before giving up: a guard against a corrupt hierarchy.
const MAX_DEPTH: usize = 10_000;

/// The nodes propagation reads and writes.
type Nodes<'w, 's> = Query<
    'w,
    's,
    (
        &'static Transform,
        &'static mut GlobalTransform,
        Option<&'static Children>,
    ),
>;

/// Entities whose world matrix is out of date by their own doing. A new entity counts: its
/// `Transform` is new, which is a change (and `Transform` brings its `GlobalTransform`).
type Dirty<'w, 's> = Query<'w, 's, Entity, Or<(Changed<Transform>, Changed<ChildOf>)>>;

pub fn propagate_transforms(
    mut params: ParamSet<(Dirty, Nodes)>,
    mut orphaned: RemovedComponents<ChildOf>,
    parents: Query<&ChildOf>,
    mut warned: Local<HashSet<Entity>>,
    mut changes: Option<ResMut<FrameChanges>>,
) {
    let mut dirty: HashSet<Entity> = params.p0().iter().collect();
    let mut nodes = params.p1();
    dirty.extend(orphaned.read().filter(|e| nodes.contains(*e)));
    if let Some(changes) = changes.as_mut() {
        changes.propagated = !dirty.is_empty();
    }
    if dirty.is_empty() {
        return;
    }
    // Start from the dirty entities with no dirty ancestor: they cover every dirty subtree.
    let mut roots: Vec<Entity> = dirty
        .iter()
        .copied()
        .filter(|&e| {
            let mut current = e;
            for _ in 0..MAX_DEPTH {
                match parents.get(current) {
                    Ok(child_of) => {
                        current = child_of.parent();
                        if dirty.contains(&current) {
                            return false;
                        }
                    }
                    Err(_) => return true,
                }
            }
            true
        })
        .collect();
    // Deterministic order, so warnings come out the same each run.
    roots.sort();

    let mut stack = Vec::new();
    for root in roots {
        // The parent's world matrix, and whether it is valid.
        let parent_global = parents
            .get(root)
            .ok()
            .and_then(|c| {
                nodes
                    .get(c.parent())
                    .ok()
                    .map(|(_, g, _)| (g.affine, g.valid))
            })
            .unwrap_or((glam::DAffine3::IDENTITY, true));
        stack.push((root, parent_global, 0usize));
        while let Some((entity, (parent_affine, parent_valid), depth)) = stack.pop() {
            let Ok((transform, mut global, children)) = nodes.get_mut(entity) else {
                continue;
            };
            let new = if !transform.is_finite() {
                if warned.insert(entity) {
                    tracing::warn!(
                        ?entity,
                        ?transform,
                        "transform is not finite: the entity and its descendants are not drawn"
                    );
                }
                GlobalTransform::invalid()
            } else if !parent_valid {
                GlobalTransform::invalid()
            } else {
                if !warned.is_empty() {
                    warned.remove(&entity);
                }
                GlobalTransform::from_affine(parent_affine * transform.to_affine())
            };
            let passed_down = (new.affine, new.valid);
            *global = new;
            if depth < MAX_DEPTH
                && let Some(children) = children
            {
                stack.extend(children.iter().map(|c| (c, passed_down, depth + 1)));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bevy_ecs::change_detection::DetectChanges;
    use glam::{DQuat, DVec3};

    /// Runs propagation with one schedule kept per world, so change detection sees only
    /// what changed since its previous run (as in a real frame loop).
    fn run(world: &mut World) {
        #[derive(Resource)]
        struct TestSchedule(Schedule);
        if !world.contains_resource::<TestSchedule>() {
            let mut schedule = Schedule::default();
            schedule.add_systems(propagate_transforms);
            world.insert_resource(TestSchedule(schedule));
        }
        world.resource_scope(|world, mut schedule: Mut<TestSchedule>| schedule.0.run(world));
    }

    fn global(world: &World, e: Entity) -> DVec3 {
        world.get::<GlobalTransform>(e).unwrap().translation()
    }

    fn assert_near(a: DVec3, b: DVec3) {
        assert!((a - b).abs().max_element() < 1e-12, "{a} != {b}");
    }

    #[test]
    fn propagation_composes_three_levels() {
        let mut world = World::new();
        let root = world
            .spawn(Transform::from_xyz(1.0, 0.0, 0.0).with_scale(DVec3::splat(2.0)))
            .id();
        let mid = world
            .spawn((
                Transform::from_xyz(0.0, 1.0, 0.0)
                    .with_rotation(DQuat::from_rotation_z(std::f64::consts::FRAC_PI_2)),
                ChildOf(root),
            ))
            .id();
        let leaf = world
            .spawn((Transform::from_xyz(1.0, 0.0, 0.0), ChildOf(mid)))
            .id();
        run(&mut world);
        assert_near(global(&world, root), DVec3::new(1.0, 0.0, 0.0));
        assert_near(global(&world, mid), DVec3::new(1.0, 2.0, 0.0));
        // The leaf's +X becomes +Y after the 90° turn, then doubles with the root's scale.
        assert_near(global(&world, leaf), DVec3::new(1.0, 4.0, 0.0));
    }

    #[test]
    fn propagation_follows_reparenting_and_unparenting() {
        let mut world = World::new();
        let a = world.spawn(Transform::from_xyz(10.0, 0.0, 0.0)).id();
        let b = world.spawn(Transform::from_xyz(0.0, 20.0, 0.0)).id();
        let child = world
            .spawn((Transform::from_xyz(0.0, 0.0, 1.0), ChildOf(a)))
            .id();
        let grandchild = world
            .spawn((Transform::from_xyz(0.0, 0.0, 1.0), ChildOf(child)))
            .id();
        run(&mut world);
        assert_near(global(&world, grandchild), DVec3::new(10.0, 0.0, 2.0));

        world.entity_mut(child).insert(ChildOf(b));
        run(&mut world);
        assert_near(global(&world, child), DVec3::new(0.0, 20.0, 1.0));
        assert_near(global(&world, grandchild), DVec3::new(0.0, 20.0, 2.0));

        world.entity_mut(child).remove::<ChildOf>();
        run(&mut world);
        assert_near(global(&world, grandchild), DVec3::new(0.0, 0.0, 2.0));
    }

    #[test]
    fn propagation_leaves_unchanged_subtrees_alone() {
        let mut world = World::new();
        let root = world.spawn(Transform::IDENTITY).id();
        let moving = world.spawn((Transform::IDENTITY, ChildOf(root))).id();
        let moving_child = world.spawn((Transform::IDENTITY, ChildOf(moving))).id();
        let still = world.spawn((Transform::IDENTITY, ChildOf(root))).id();
        let still_child = world.spawn((Transform::IDENTITY, ChildOf(still))).id();
        run(&mut world);
        world.clear_trackers();

        world.get_mut::<Transform>(moving).unwrap().translation.x = 3.0;
        run(&mut world);
        let changed = |world: &World, e: Entity| {
            world
                .entity(e)
                .get_ref::<GlobalTransform>()
                .unwrap()
                .is_changed()
        };
        assert!(changed(&world, moving) && changed(&world, moving_child));
        assert!(!changed(&world, root) && !changed(&world, still) && !changed(&world, still_child));
        assert_near(global(&world, moving_child), DVec3::new(3.0, 0.0, 0.0));

        world.clear_trackers();
        run(&mut world);
        assert!(
            !changed(&world, moving),
            "an unchanged frame recomputed something"
        );
    }

    #[test]
    fn non_finite_transform_invalidates_its_subtree_until_fixed() {
        let mut world = World::new();
        let parent = world.spawn(Transform::from_xyz(f64::NAN, 0.0, 0.0)).id();
        let child = world.spawn((Transform::IDENTITY, ChildOf(parent))).id();
        run(&mut world);
        assert!(!world.get::<GlobalTransform>(parent).unwrap().valid);
        assert!(!world.get::<GlobalTransform>(child).unwrap().valid);
        world.get_mut::<Transform>(parent).unwrap().translation.x = 1.0;
        run(&mut world);
        assert!(world.get::<GlobalTransform>(child).unwrap().valid);
        assert_near(global(&world, child), DVec3::X);
    }

    #[test]
    fn normal_matrix_keeps_normals_perpendicular_under_non_uniform_scale() {
        let mut world = World::new();
        let e = world
            .spawn(
                Transform::IDENTITY
                    .with_scale(DVec3::new(5.0, 0.2, 1.0))
                    .with_rotation(DQuat::from_rotation_y(0.7)),
            )
            .id();
        run(&mut world);
        let g = *world.get::<GlobalTransform>(e).unwrap();
        // A surface spanned by two tangents, and its normal.
        let (t1, t2) = (DVec3::new(1.0, 1.0, 0.0), DVec3::new(0.0, 1.0, 1.0));
        let n = t1.cross(t2);
        let (wt1, wt2) = (
            g.affine.transform_vector3(t1),
            g.affine.transform_vector3(t2),
        );
        let wn = g.normal_matrix() * n;
        assert!(wn.dot(wt1).abs() < 1e-12 && wn.dot(wt2).abs() < 1e-12);
        // The naive choice (the model matrix itself) would tilt the normal off the surface.
        let naive = g.affine.transform_vector3(n);
        assert!(naive.normalize().dot(wt1.normalize()).abs() > 0.1);
    }
}
