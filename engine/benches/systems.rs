//! The CPU stages per frame: transform propagation, world bounds, projection and culling, and
//! light gathering with 64 lights, then the draw list, for 1 000, 10 000 and 100 000 entities in a two-level
//! hierarchy (a parent per 10 children), all moving or all static.
//!
//! A second group runs Bevy's own transform propagation on the same hierarchy, the reference
//! the targets are set against; a third times each stage apart (all entities moving), for ns
//! per entity per stage.
//! Propagation writes the bounds of what it moves, so the bounds stage times mesh changes only.
//!
//! `cargo bench -p engine --bench systems` measures; `-- --test` runs each case once (CI's
//! smoke mode). `ENGINE_THREADS=1` runs the stages' loops on one thread.

use bevy_ecs::prelude::*;
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use engine::scene::{
    Camera, Material, Mesh, MeshStore, PointLight, RenderTargetSize, Transform, new_world,
};
use engine::systems::run_pipeline;
use glam::{DVec3, UVec2};

fn world_of(entities: usize) -> World {
    let mut world = new_world();
    world.insert_resource(RenderTargetSize(UVec2::new(1280, 720)));
    let cube = world.resource_mut::<MeshStore>().add(Mesh::cube(0.5));
    let side = (entities as f64).sqrt().ceil();
    let mut parent = None;
    for i in 0..entities {
        let (x, z) = (
            (i as f64 % side) - side / 2.0,
            (i as f64 / side).floor() - side / 2.0,
        );
        if i % 10 == 0 {
            parent = Some(
                world
                    .spawn((cube, Material::default(), Transform::from_xyz(x, 0.0, z)))
                    .id(),
            );
        } else {
            let p = parent.expect("the first entity is a parent");
            world.spawn((
                cube,
                Material::default(),
                Transform::from_xyz(0.1 * (i % 10) as f64, 0.5, 0.0),
                ChildOf(p),
            ));
        }
    }
    for k in 0..64 {
        let a = k as f64 / 64.0 * std::f64::consts::TAU;
        world.spawn((
            PointLight {
                range: Some(10.0),
                ..Default::default()
            },
            Transform::from_xyz(a.cos() * side / 2.0, 2.0, a.sin() * side / 2.0),
        ));
    }
    world.spawn((
        Camera::default(),
        Transform::from_xyz(0.0, side * 0.8, side * 1.2).looking_at(DVec3::ZERO, DVec3::Y),
    ));
    run_pipeline(&mut world);
    world
}

fn systems(c: &mut Criterion) {
    let mut group = c.benchmark_group("pipeline systems per frame");
    group.sample_size(20);
    for entities in [1_000, 10_000, 100_000] {
        group.throughput(Throughput::Elements(entities as u64));
        let mut world = world_of(entities);
        group.bench_with_input(BenchmarkId::new("static", entities), &entities, |b, _| {
            b.iter(|| run_pipeline(&mut world));
        });
        let roots = roots_of(&mut world);
        // 1% moving: every hundredth parent (and its children), at 100 000 entities only.
        let few: Vec<Entity> = roots.iter().copied().step_by(100).collect();
        let cases: &[(&str, &[Entity])] = if entities == 100_000 {
            &[("moving", &roots), ("1% moving", &few)]
        } else {
            &[("moving", &roots)]
        };
        for &(name, moving) in cases {
            let mut t = 0.0;
            group.bench_with_input(BenchmarkId::new(name, entities), &entities, |b, _| {
                // Only the systems are timed, not the moving (the game's part of the frame).
                b.iter_custom(|iterations| {
                    let mut total = std::time::Duration::ZERO;
                    for _ in 0..iterations {
                        t += 0.1;
                        bob(&mut world, moving, t);
                        let started = std::time::Instant::now();
                        run_pipeline(&mut world);
                        total += started.elapsed();
                    }
                    total
                });
            });
        }
    }
    group.finish();
}

/// Each stage apart, all entities moving (and at 100 000, 1% and none): the schedule's systems run one by one, each in its
/// own schedule (as in the pipeline, in order), and only the named stage's time is counted.
fn stages(c: &mut Criterion) {
    use engine::systems::*;
    let mut group = c.benchmark_group("moving entities, per stage");
    group.sample_size(10);
    for entities in [10_000, 100_000] {
        group.throughput(Throughput::Elements(entities as u64));
        let mut world = world_of(entities);
        // A schedule holding one system.
        macro_rules! alone {
            ($system:expr) => {{
                let mut schedule = Schedule::default();
                // As in the pipeline: the stage's own loops are what run in parallel.
                schedule.set_executor(bevy_ecs::schedule::SingleThreadedExecutor::new());
                schedule.add_systems($system);
                schedule
            }};
        }
        let mut stages = [
            ("propagate", alone!(propagate_transforms)),
            ("bounds", alone!(bounds_compute_world)),
            ("project", alone!(project_cameras)),
            ("cull", alone!(cull_frustum)),
            ("gather lights", alone!(gather_lights)),
            ("assign lights", alone!(lights_assign_to_objects)),
            ("draw list", alone!(draw_list_build)),
        ];
        let roots = roots_of(&mut world);
        // At 100 000 entities, also 1% moving (every hundredth parent) and none.
        let few: Vec<Entity> = roots.iter().copied().step_by(100).collect();
        let cases: &[(&str, &[Entity])] = if entities == 100_000 {
            &[("", &roots), (", 1% moving", &few), (", 0% moving", &[])]
        } else {
            &[("", &roots)]
        };
        for &(suffix, moving) in cases {
            for measured in 0..stages.len() {
                let name = format!("{}{suffix}", stages[measured].0);
                let mut t = 0.0;
                group.bench_with_input(BenchmarkId::new(name, entities), &entities, |b, _| {
                    b.iter_custom(|iterations| {
                        let mut total = std::time::Duration::ZERO;
                        for _ in 0..iterations {
                            t += 0.1;
                            bob(&mut world, moving, t);
                            for (k, (_, schedule)) in stages.iter_mut().enumerate() {
                                let started = std::time::Instant::now();
                                schedule.run(&mut world);
                                if k == measured {
                                    total += started.elapsed();
                                }
                            }
                        }
                        total
                    });
                });
            }
        }
    }
    group.finish();
}

/// The given parents bob up and down (staying in view), so their children's world matrices
/// change too.
fn bob(world: &mut World, roots: &[Entity], t: f64) {
    for &e in roots {
        world.get_mut::<Transform>(e).expect("a root").translation.y = 0.25 * f64::sin(t);
    }
}

fn roots_of(world: &mut World) -> Vec<Entity> {
    world
        .query_filtered::<Entity, (
            With<Transform>,
            Without<ChildOf>,
            Without<Camera>,
            Without<PointLight>,
        )>()
        .iter(world)
        .collect()
}

/// The reference the issue measures against: Bevy's own transform propagation (bevy_transform
/// 0.20, its three systems in the order its plugin runs them, on the same thread pool) over
/// the same hierarchy and the same motion, in f32. It does less than the pipeline above (no
/// bounds, no culling, no lights), so the pipeline taking less time is the comparison that
/// counts; both run in the same minutes, as this machine's speed drifts.
fn bevy_reference(c: &mut Criterion) {
    use bevy_transform::components::{GlobalTransform, Transform};
    use bevy_transform::systems::{
        StaticTransformOptimizations, mark_dirty_trees, propagate_parent_transforms,
        sync_simple_transforms,
    };
    let mut group = c.benchmark_group("bevy_transform 0.20 propagation, moving");
    group.sample_size(20);
    for entities in [10_000, 100_000] {
        group.throughput(Throughput::Elements(entities as u64));
        let mut world = World::new();
        world.init_resource::<StaticTransformOptimizations>();
        let side = (entities as f32).sqrt().ceil();
        let mut roots = Vec::new();
        for i in 0..entities {
            let (x, z) = (
                (i as f32 % side) - side / 2.0,
                (i as f32 / side).floor() - side / 2.0,
            );
            if i % 10 == 0 {
                let root =
                    world.spawn((Transform::from_xyz(x, 0.0, z), GlobalTransform::default()));
                roots.push(root.id());
            } else {
                let parent = *roots.last().expect("the first entity is a parent");
                world.spawn((
                    Transform::from_xyz(0.1 * (i % 10) as f32, 0.5, 0.0),
                    GlobalTransform::default(),
                    ChildOf(parent),
                ));
            }
        }
        // Bevy's parallel propagation runs on the ComputeTaskPool: the engine's, as above.
        engine::systems::run_pipeline(&mut engine::scene::new_world());
        let mut schedule = Schedule::default();
        schedule.set_executor(bevy_ecs::schedule::SingleThreadedExecutor::new());
        schedule.add_systems(
            (
                mark_dirty_trees,
                propagate_parent_transforms,
                sync_simple_transforms,
            )
                .chain(),
        );
        schedule.run(&mut world);
        let children = world
            .query::<&GlobalTransform>()
            .iter(&world)
            .filter(|g| g.translation().y == 0.5)
            .count();
        assert_eq!(
            children,
            entities - roots.len(),
            "Bevy propagated the children"
        );
        let mut t = 0.0f32;
        group.bench_with_input(
            BenchmarkId::new("propagation", entities),
            &entities,
            |b, _| {
                b.iter_custom(|iterations| {
                    let mut total = std::time::Duration::ZERO;
                    for _ in 0..iterations {
                        t += 0.1;
                        for &e in &roots {
                            world.get_mut::<Transform>(e).expect("a root").translation.y =
                                0.25 * t.sin();
                        }
                        let started = std::time::Instant::now();
                        schedule.run(&mut world);
                        total += started.elapsed();
                    }
                    total
                });
            },
        );
    }
    group.finish();
}

criterion_group!(benches, systems, bevy_reference, stages);
criterion_main!(benches);
