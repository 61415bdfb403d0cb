//! The CPU side of animation per frame, for 10, 100 and 1 000 animated instances of the
//! project's skinned and morphed model (`assets/models/animated_arm.gltf`: 3 joints, 112
//! skinned vertices with up to 3 influences, a 49-vertex flag with a morph target), each
//! playing "Bend" from its own start time: the whole pipeline with every clock moved on
//! (sampling, propagation of the joints, posing in f64, the bounds, culling, the draw list)
//! against the same instances with their clocks left alone (nothing to sample or pose).
//!
//! With `../shared/gltf-samples` beside the project, 100 Foxes (24 joints, 1 728 vertices
//! each) too. `cargo bench -p engine --bench animation` measures; `-- --test` runs each case
//! once.

use bevy_ecs::prelude::*;
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use engine::scene::{
    AnimationPlayer, Camera, DirectionalLight, RenderTargetSize, Transform, new_world,
};
use engine::systems::run_pipeline;
use glam::{DVec3, UVec2};

fn world_of(instances: usize, model: &std::path::Path) -> World {
    let mut world = new_world();
    world.insert_resource(RenderTargetSize(UVec2::new(1280, 720)));
    let side = (instances as f64).sqrt().ceil();
    for i in 0..instances {
        let (x, z) = ((i as f64 % side) * 3.0, (i as f64 / side).floor() * 3.0);
        let root = world.spawn(Transform::from_xyz(x, 0.0, z)).id();
        engine::assets::gltf::import_into(&mut world, model, Some(root), None)
            .expect("the model imports");
        // Each at its own place in the clip.
        let mut players = world.query::<&mut AnimationPlayer>();
        for mut p in players.iter_mut(&mut world) {
            if p.start == 0.0 {
                p.start = 0.137 * i as f64 + 1e-3;
            }
        }
    }
    world.spawn((
        DirectionalLight::default(),
        Transform::IDENTITY.looking_at(DVec3::new(-0.5, -1.0, -0.7), DVec3::Y),
    ));
    world.spawn((
        Camera::default(),
        Transform::from_xyz(side * 1.5, side * 2.0, side * 4.0)
            .looking_at(DVec3::new(side * 1.5, 0.0, side * 1.5), DVec3::Y),
    ));
    run_pipeline(&mut world);
    world
}

fn animation(c: &mut Criterion) {
    let here = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let arm = here.join("../assets/models/animated_arm.gltf");
    // The Khronos Fox (24 joints, 1 728 vertices), where the samples are beside the project.
    let fox = here.join("../../shared/gltf-samples/bevy/Fox.glb");
    let mut cases = vec![
        ("arm", 10, arm.clone()),
        ("arm", 100, arm.clone()),
        ("arm", 1000, arm),
    ];
    if fox.is_file() {
        cases.push(("fox", 100, fox));
    }
    let mut group = c.benchmark_group("animated instances");
    for (name, instances, model) in cases {
        group.throughput(Throughput::Elements(instances as u64));
        let mut world = world_of(instances, &model);
        let mut clock = 0.0;
        group.bench_function(
            BenchmarkId::new(format!("{name} playing"), instances),
            |b| {
                b.iter(|| {
                    clock += 1.0 / 60.0;
                    engine::scene::set_animation_clock(&mut world, clock);
                    run_pipeline(&mut world);
                })
            },
        );
        group.bench_function(BenchmarkId::new(format!("{name} still"), instances), |b| {
            b.iter(|| run_pipeline(&mut world))
        });
    }
    group.finish();
}

criterion_group!(benches, animation);
criterion_main!(benches);
