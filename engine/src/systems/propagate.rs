//! Transform propagation: local transforms down the hierarchy into world matrices.
//!
//! Only changed subtrees are recomputed: an entity whose `Transform` or parent changed (or
//! that is new) is recomputed with everything below it; the rest of the world is not touched,
//! so an unchanged frame costs a pass over the change ticks and nothing more.
//!
//! Most scenes are shallow (objects, perhaps under a parent), and a per-entity lookup costs
//! more than the matrix product, so the top two levels go by passes over the component
//! tables, in parallel and in memory order:
//!
//! 1. roots (no `ChildOf`) whose transform changed, or that just lost their parent;
//! 2. children of roots whose world matrix changed in pass 1;
//! 3. everything else that needs it, walking down from the topmost such entities, each
//!    subtree on one thread (see [`SubtreeStarts`] for why no entity is in two subtrees).
//!
//! Each pass writes the world bounds of the drawables it moves as it goes (see
//! [`super::bounds`] for why here).

use std::collections::HashSet;
use std::sync::Mutex;

use bevy_ecs::prelude::*;

use crate::scene::FrameChanges;
use crate::scene::{GlobalTransform, MeshHandle, MeshStore, Transform, WorldBounds};
use crate::systems::bounds::BoundsWriter;
use crate::systems::{PARALLEL_MIN_ITEMS, compute_pool, for_each_item};

/// Longest parent chain followed before giving up: a guard against a corrupt hierarchy.
const MAX_DEPTH: usize = 10_000;

/// At most this many moved roots, their children are visited one by one; above it, pass 2
/// goes over all children in memory order instead.
const FEW_ROOTS: usize = 64;

/// From this many subtrees on, pass 3 walks them in parallel (below, starting the threads
/// costs more than walking a few small subtrees, the usual case).
const PARALLEL_STARTS: usize = 16;

/// What a drawable adds to a node: its world bounds follow its world matrix.
type Drawable = Option<(&'static MeshHandle, &'static mut WorldBounds)>;

/// Roots: entities without a parent.
type Roots<'w, 's> = Query<
    'w,
    's,
    (
        Entity,
        Ref<'static, Transform>,
        &'static mut GlobalTransform,
        Drawable,
    ),
    Without<ChildOf>,
>;

/// Entities with a parent (children of roots or deeper), for pass 2.
type ChildNodes<'w, 's> = Query<
    'w,
    's,
    (
        Entity,
        &'static Transform,
        &'static mut GlobalTransform,
        &'static ChildOf,
        Drawable,
    ),
    With<ChildOf>,
>;

type RootItem<'a> = (
    Entity,
    Ref<'a, Transform>,
    Mut<'a, GlobalTransform>,
    Option<(&'a MeshHandle, Mut<'a, WorldBounds>)>,
);

type ChildItem<'a> = (
    Entity,
    &'a Transform,
    Mut<'a, GlobalTransform>,
    &'a ChildOf,
    Option<(&'a MeshHandle, Mut<'a, WorldBounds>)>,
);

/// What pass 2 reads of the roots.
type RootGlobals<'w, 's> =
    Query<'w, 's, (Ref<'static, GlobalTransform>, Option<&'static Children>), Without<ChildOf>>;

/// Children whose world matrix changed this frame and that have children of their own.
type MovedParents<'w, 's> =
    Query<'w, 's, &'static Children, (With<ChildOf>, Changed<GlobalTransform>)>;

/// Children whose own transform or parent changed.
type OwnChanged<'w, 's> =
    Query<'w, 's, Entity, (With<ChildOf>, Or<(Changed<Transform>, Changed<ChildOf>)>)>;

/// Any node, for the walks of pass 3.
type Nodes<'w, 's> = Query<
    'w,
    's,
    (
        &'static Transform,
        &'static mut GlobalTransform,
        Option<&'static Children>,
        Option<&'static ChildOf>,
        Drawable,
    ),
>;

#[allow(
    clippy::type_complexity,
    clippy::too_many_arguments,
    reason = "a system's parameters: the queries of its passes"
)]
pub fn propagate_transforms(
    mut queries: ParamSet<(Roots, (ChildNodes, RootGlobals), MovedParents, Nodes)>,
    own_changed: OwnChanged,
    changed_roots: Query<Entity, (Without<ChildOf>, Changed<Transform>)>,
    store: Option<Res<MeshStore>>,
    mut orphaned: RemovedComponents<ChildOf>,
    mut warned: Local<HashSet<Entity>>,
    mut warned_meshes: Local<HashSet<Entity>>,
    mut changes: Option<ResMut<FrameChanges>>,
) {
    let no_meshes;
    let store = match &store {
        Some(store) => &**store,
        None => {
            no_meshes = MeshStore::default();
            &no_meshes
        }
    };
    let bounds = BoundsWriter::new(store);
    // Entities found with a transform that is not finite (rare: a lock is fine).
    let invalid = Mutex::new(Vec::new());
    let note_invalid = |entity: Entity| invalid.lock().expect("no panics while held").push(entity);

    // Pass 1: roots that moved, or that lost their parent (dirty without a change tick).
    let orphans: HashSet<Entity> = orphaned.read().collect();
    let mut roots = queries.p0();
    let is_moved = |e: Entity, t: &Ref<Transform>| {
        t.is_changed() || (!orphans.is_empty() && orphans.contains(&e))
    };
    // Scans go by `for_each`, which bevy runs table by table; `next` is several times slower
    // per entity, and on an unchanged frame these scans are all the work there is.
    let mut moved_roots: Vec<Entity> = Vec::new();
    changed_roots.iter().for_each(|e| moved_roots.push(e));
    if !orphans.is_empty() {
        moved_roots.extend(orphans.iter().filter(|&&e| roots.contains(e)));
        moved_roots.sort();
        moved_roots.dedup();
    }
    let update_root = |(entity, transform, mut global, drawable): RootItem| {
        *global = compose(None, &transform);
        if !global.valid {
            note_invalid(entity);
        }
        if let Some((handle, mut world_bounds)) = drawable {
            bounds.write(entity, *handle, &global, &mut world_bounds);
        }
    };
    if moved_roots.len() >= PARALLEL_MIN_ITEMS {
        for_each_item(
            &mut roots,
            || (),
            |_, item| {
                if is_moved(item.0, &item.1) {
                    update_root(item);
                }
            },
        );
    } else {
        for &root in &moved_roots {
            if let Ok(item) = roots.get_mut(root) {
                update_root(item);
            }
        }
    }

    // Pass 2: the children of the roots that moved.
    if !moved_roots.is_empty() {
        let (mut children, root_globals) = queries.p1();
        let update_child = |(entity, transform, mut global, _, drawable): ChildItem,
                            parent: &GlobalTransform| {
            *global = compose(Some(parent), transform);
            if !global.valid && !transform.is_finite() {
                note_invalid(entity);
            }
            if let Some((handle, mut world_bounds)) = drawable {
                bounds.write(entity, *handle, &global, &mut world_bounds);
            }
        };
        if moved_roots.len() <= FEW_ROOTS {
            for &root in &moved_roots {
                let Ok((parent, Some(root_children))) = root_globals.get(root) else {
                    continue;
                };
                let parent = *parent;
                for child in root_children {
                    if let Ok(item) = children.get_mut(*child)
                        && item.3.parent() == root
                    {
                        update_child(item, &parent);
                    }
                }
            }
        } else {
            for_each_item(
                &mut children,
                || None,
                #[inline(always)]
                |last: &mut Option<(Entity, Option<GlobalTransform>)>, item| {
                    // Consecutive children mostly share a parent: look it up once.
                    let parent = item.3.parent();
                    if last.is_none_or(|(e, _)| e != parent) {
                        let moved = root_globals
                            .get(parent)
                            .ok()
                            .filter(|(g, _)| g.is_changed())
                            .map(|(g, _)| *g);
                        *last = Some((parent, moved));
                    }
                    // A parent that is not a root, or did not move, is pass 3's.
                    if let Some((_, Some(parent))) = last {
                        update_child(item, parent);
                    }
                },
            );
        }
    }

    // Pass 3: below the children that moved in pass 2, and below the children whose own
    // transform or parent changed (where that parent's matrix did not: pass 2 has those).
    let mut starts: Vec<Entity> = Vec::new();
    if !moved_roots.is_empty() {
        queries
            .p2()
            .iter()
            .for_each(|children| starts.extend(children));
    }
    let mut nodes = queries.p3();
    let mut changed_children = Vec::new();
    own_changed.iter().for_each(|e| changed_children.push(e));
    starts.extend(changed_children.into_iter().filter(|&e| {
        let parent = nodes
            .get(e)
            .ok()
            .and_then(|(_, _, _, c, _)| c)
            .map(|c| c.parent());
        !parent.is_some_and(|p| nodes.get_mut(p).is_ok_and(|(_, g, ..)| g.is_changed()))
    }));
    let starts = SubtreeStarts::new(starts, &nodes);

    let pool = compute_pool();
    let walked_invalid: Vec<Entity> = if pool.thread_num() > 1 && starts.0.len() >= PARALLEL_STARTS
    {
        let chunk = starts.0.len().div_ceil(pool.thread_num() * 4);
        let nodes = &nodes;
        let bounds = &bounds;
        pool.scope(|scope| {
            for part in starts.0.chunks(chunk) {
                scope.spawn(async move {
                    let mut walk = Walk::default();
                    for &(start, parent) in part {
                        // SAFETY: the subtrees of the starts are disjoint (SubtreeStarts), so
                        // no other task reaches an entity this one does.
                        unsafe { walk.propagate_subtree(nodes, start, parent, bounds) };
                    }
                    walk.invalid
                });
            }
        })
        .concat()
    } else {
        let mut walk = Walk::default();
        for &(start, parent) in &starts.0 {
            // SAFETY: one subtree at a time, on this thread only.
            unsafe { walk.propagate_subtree(&nodes, start, parent, &bounds) };
        }
        walk.invalid
    };

    let bounds_changed = bounds.finish(&mut warned_meshes);
    if let Some(changes) = changes.as_mut() {
        changes.bounds_changed = bounds_changed;
    }
    let mut invalid = invalid.into_inner().expect("no panics while held");
    invalid.extend(walked_invalid);
    invalid.sort();
    for entity in invalid {
        if warned.insert(entity) {
            let transform = nodes.get(entity).map(|(t, ..)| *t).ok();
            tracing::warn!(
                ?entity,
                ?transform,
                "transform is not finite: the entity and its descendants are not drawn"
            );
        }
    }
    // Forget the warnings of entities that are finite again, so a relapse warns anew.
    if !warned.is_empty() {
        warned.retain(|&e| nodes.get(e).is_ok_and(|(t, ..)| !t.is_finite()));
    }
}

/// `parent`'s world matrix (none for a root) times `local`; invalid when either is.
#[inline(always)]
fn compose(parent: Option<&GlobalTransform>, local: &Transform) -> GlobalTransform {
    if !local.is_finite() || parent.is_some_and(|p| !p.valid) {
        return GlobalTransform::invalid();
    }
    let affine = local.to_affine();
    GlobalTransform::from_affine(match parent {
        Some(parent) => parent.affine * affine,
        None => affine,
    })
}

/// Where pass 3 starts walking down: the candidates with no candidate above them, each with
/// its parent's world matrix (final by then). Their subtrees cover every candidate.
///
/// No entity lies in two of these subtrees. A walk goes from a node to a child only where the
/// child's `ChildOf` names that node, so an entity is reached from a start only along its own
/// chain of parents, within `MAX_DEPTH` steps. An entity reached from two starts would have
/// both on that chain, the nearer one at most `MAX_DEPTH` steps below the other; but a start
/// is kept only when none of the `MAX_DEPTH` ancestors above it is a candidate.
struct SubtreeStarts(Vec<(Entity, GlobalTransform)>);

impl SubtreeStarts {
    fn new(mut candidates: Vec<Entity>, nodes: &Nodes) -> Self {
        candidates.sort();
        candidates.dedup();
        if candidates.is_empty() {
            return Self(Vec::new());
        }
        let set: HashSet<Entity> = candidates.iter().copied().collect();
        let parent_of = |e: Entity| {
            nodes
                .get(e)
                .ok()
                .and_then(|(_, _, _, c, _)| c)
                .map(|c| c.parent())
        };
        let starts = candidates
            .into_iter()
            .filter(|&entity| {
                let mut current = entity;
                for _ in 0..MAX_DEPTH {
                    let Some(parent) = parent_of(current) else {
                        return true;
                    };
                    if set.contains(&parent) {
                        return false;
                    }
                    current = parent;
                }
                true
            })
            .map(|entity| {
                let parent = parent_of(entity)
                    .and_then(|p| nodes.get(p).ok())
                    .map_or_else(GlobalTransform::default, |(_, g, ..)| *g);
                (entity, parent)
            })
            .collect();
        Self(starts)
    }
}

/// One thread's walk down subtrees: its buffers, reused from subtree to subtree.
#[derive(Default)]
struct Walk {
    /// (entity, the parent it is reached from, index of the parent's matrix in `parents`,
    /// depth); the start's parent is not checked.
    stack: Vec<(Entity, Option<Entity>, usize, usize)>,
    parents: Vec<GlobalTransform>,
    /// The entities found with a transform that is not finite.
    invalid: Vec<Entity>,
}

impl Walk {
    /// Recomputes the world matrices of `start` and its descendants from `parent`.
    ///
    /// # Safety
    ///
    /// No other thread may access the `GlobalTransform` of any entity in `start`'s subtree
    /// (as walked here) during the call. Within the call each entity is written at most once:
    /// a child is entered only where its `ChildOf` names the node it is reached from, so each
    /// entity is reached by its own chain of parents only; a chain that comes back to the
    /// start (a cycle) is cut at `MAX_DEPTH`, shorter than any cycle through a start (see
    /// [`SubtreeStarts`]).
    unsafe fn propagate_subtree(
        &mut self,
        nodes: &Nodes,
        start: Entity,
        parent: GlobalTransform,
        bounds: &BoundsWriter,
    ) {
        self.stack.clear();
        self.parents.clear();
        self.stack.push((start, None, 0, 0));
        self.parents.push(parent);
        while let Some((entity, reached_from, parent_index, depth)) = self.stack.pop() {
            // SAFETY: the caller guarantees no other thread accesses this subtree, and this
            // loop holds no other item of the query while it holds this one.
            let Ok((transform, mut global, children, child_of, drawable)) =
                (unsafe { nodes.get_unchecked(entity) })
            else {
                continue;
            };
            if reached_from.is_some() && child_of.map(|c| c.parent()) != reached_from {
                continue; // `Children` disagrees with `ChildOf`: follow `ChildOf` only
            }
            *global = compose(Some(&self.parents[parent_index]), transform);
            if !global.valid && !transform.is_finite() {
                self.invalid.push(entity);
            }
            if let Some((handle, mut world_bounds)) = drawable {
                bounds.write(entity, *handle, &global, &mut world_bounds);
            }
            if depth < MAX_DEPTH
                && let Some(children) = children
                && !children.is_empty()
            {
                self.parents.push(*global);
                let index = self.parents.len() - 1;
                self.stack
                    .extend(children.iter().map(|c| (c, Some(entity), index, depth + 1)));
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

    /// Every world matrix computed from scratch, walking up each entity's parents.
    fn recomputed(world: &mut World) -> std::collections::HashMap<Entity, GlobalTransform> {
        let mut query = world.query::<(Entity, &Transform, Option<&ChildOf>)>();
        let nodes: std::collections::HashMap<Entity, (Transform, Option<Entity>)> = query
            .iter(world)
            .map(|(e, t, c)| (e, (*t, c.map(|c| c.parent()))))
            .collect();
        fn of(
            e: Entity,
            nodes: &std::collections::HashMap<Entity, (Transform, Option<Entity>)>,
            done: &mut std::collections::HashMap<Entity, GlobalTransform>,
        ) -> GlobalTransform {
            if let Some(g) = done.get(&e) {
                return *g;
            }
            let (local, parent) = nodes[&e];
            let parent = parent.map(|p| of(p, nodes, done));
            let g = compose(parent.as_ref(), &local);
            done.insert(e, g);
            g
        }
        let mut done = std::collections::HashMap::new();
        for &e in nodes.keys() {
            of(e, &nodes, &mut done);
        }
        done
    }

    /// Propagation (and the bounds it writes) against a recomputation from scratch, exactly:
    /// the same products in the same order give the same bits, so any difference is an entity
    /// missed or computed from a stale parent. Enough roots to take the parallel passes, deep
    /// enough for the walks, and edits of every kind: roots moved (many, then few), inner
    /// nodes moved, subtrees moved to another parent, subtrees cut loose.
    #[test]
    fn propagation_matches_a_recomputation_from_scratch_under_random_edits() {
        use crate::random::SplitMix64;
        use crate::scene::{Mesh, MeshStore, WorldBounds};
        let mut world = crate::scene::new_world();
        let cube = world.resource_mut::<MeshStore>().add(Mesh::cube(1.0));
        let mut random = SplitMix64(11);
        let transform = |random: &mut SplitMix64| {
            Transform::from_xyz(
                random.range(-5.0, 5.0),
                random.range(-5.0, 5.0),
                random.range(-5.0, 5.0),
            )
            .with_rotation(DQuat::from_axis_angle(
                random.unit_vector(),
                random.range(0.0, 6.0),
            ))
            .with_scale(DVec3::splat(random.range(0.5, 2.0)))
        };
        let (mut roots, mut inner) = (Vec::new(), Vec::new());
        for _ in 0..6000 {
            let t = transform(&mut random);
            let root = world.spawn((t, cube)).id();
            roots.push(root);
            // Up to four levels below some roots.
            let mut parent = root;
            for depth in 0..(random.next_u64() % 5) {
                let t = transform(&mut random);
                let child = if depth % 2 == 0 {
                    world.spawn((t, cube, ChildOf(parent))).id()
                } else {
                    world.spawn((t, ChildOf(parent))).id()
                };
                inner.push(child);
                parent = child;
            }
        }
        let check = |world: &mut World, round: &str| {
            run(world);
            let expected = recomputed(world);
            let store = world.resource::<MeshStore>().get(cube).unwrap().bounds;
            let mut query = world.query::<(Entity, &GlobalTransform, Option<&WorldBounds>)>();
            for (e, g, bounds) in query.iter(world) {
                assert_eq!(*g, expected[&e], "{round}: world matrix of {e:?}");
                if let Some(bounds) = bounds {
                    assert_eq!(
                        *bounds,
                        WorldBounds::new(&store.transformed(&g.affine)),
                        "{round}: bounds of {e:?}"
                    );
                }
            }
        };
        check(&mut world, "spawned");
        // New parents come from these only: they never get a parent, so no edit makes a cycle.
        let first_roots = roots.clone();
        for (round, moved_roots) in [("many roots", 3000), ("few roots", 10)] {
            world.clear_trackers();
            for _ in 0..moved_roots {
                let e = roots[(random.next_u64() % roots.len() as u64) as usize];
                world.get_mut::<Transform>(e).unwrap().translation.x += 1.0;
            }
            for _ in 0..100 {
                let e = inner[(random.next_u64() % inner.len() as u64) as usize];
                world.get_mut::<Transform>(e).unwrap().rotation = DQuat::from_rotation_y(0.3);
            }
            // A subtree moves under another root (no cycle: roots have no parent).
            for _ in 0..5 {
                let e = inner[(random.next_u64() % inner.len() as u64) as usize];
                let to = first_roots[(random.next_u64() % first_roots.len() as u64) as usize];
                world.entity_mut(e).insert(ChildOf(to));
            }
            // And a subtree is cut loose.
            let e = inner[(random.next_u64() % inner.len() as u64) as usize];
            world.entity_mut(e).remove::<ChildOf>();
            roots.push(e);
            check(&mut world, round);
        }
        world.clear_trackers();
        run(&mut world);
        let mut query = world.query::<Ref<GlobalTransform>>();
        assert!(
            query.iter(&world).all(|g| !g.is_changed()),
            "an unchanged frame wrote a world matrix"
        );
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
