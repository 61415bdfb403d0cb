//! Light clusters change no value: the clustered Phong picture equals the unclustered one to
//! the last bit on the linear target, for every built-in scene, the spheres scene with few and
//! many lights, and the light_kinds demo (spot and Warn lights) at a moment of each light,
//! frame after frame while the camera moves (the clusters rebuilt each time).
//!
//! Bit-equality holds by construction: a fragment evaluates its cluster's lights that are on
//! its object's list, or the list itself; the lights it skips are out of range, cone or flaps
//! there (their term is exactly zero), and the rest are added in the same ascending order.

mod support;

use bevy_ecs::prelude::*;
use engine::lighting::ShadingMode;
use engine::render::ClusterMode;
use engine::scene::{Camera, Material, Shading, Transform};
use glam::{DVec3, UVec2};

const SIZE: UVec2 = UVec2::new(320, 180);

fn phong(world: &mut World) {
    for mut camera in world.query::<&mut Camera>().iter_mut(world) {
        camera.shading = Shading::Fixed(ShadingMode::Phong);
    }
}

/// Renders `world` with clusters on and off and compares the linear pictures bit for bit;
/// returns the clusters' largest list (0 if they were not used).
fn assert_same(name: &str, world: &mut World) -> u32 {
    let mut renderer = support::renderer();
    renderer.settings.clusters = ClusterMode::Off;
    let off = renderer.render_linear(world, SIZE).expect("renders");
    renderer.settings.clusters = ClusterMode::On;
    let on = renderer.render_linear(world, SIZE).expect("renders");
    let max = renderer.stats.cluster_lights_max;
    let differing = off
        .iter()
        .zip(&on)
        .filter(|(a, b)| bytemuck::bytes_of(*a) != bytemuck::bytes_of(*b))
        .count();
    let first = off
        .iter()
        .zip(&on)
        .enumerate()
        .find(|(_, (a, b))| bytemuck::bytes_of(*a) != bytemuck::bytes_of(*b));
    assert_eq!(
        differing, 0,
        "{name}: {differing} pixels differ with clusters on (first: {first:?})"
    );
    max
}

fn has_transparent(world: &mut World) -> bool {
    world
        .query::<&Material>()
        .iter(world)
        .any(|m| m.opacity < 1.0)
}

#[test]
fn clustered_phong_equals_unclustered_phong_to_the_bit() {
    let mut scenes: Vec<(String, World)> = engine::scenes::all_built_in()
        .map(|(name, _)| {
            (
                name.to_string(),
                engine::scenes::build(name).expect("built in"),
            )
        })
        .collect();
    scenes.push((
        "spheres 10×10, K = 8".into(),
        engine::scenes::spheres_scene(10, 8),
    ));
    scenes.push((
        "spheres 6×6, K = 64".into(),
        engine::scenes::spheres_scene(6, 64),
    ));
    let demo =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/demos/light_kinds.ron");
    for t in [1.0, 3.0, 5.0, 7.0] {
        let (mut world, timeline) = engine::assets::timeline::load(&demo).expect("demo loads");
        timeline.apply(&mut world, t);
        scenes.push((format!("light_kinds at {t} s"), world));
    }
    let mut used = 0;
    for (name, mut world) in scenes {
        phong(&mut world);
        // The linear target cannot blend: scenes with transparent objects are left out.
        if has_transparent(&mut world) {
            continue;
        }
        for step in 0..3 {
            if step > 0 {
                // Move the camera: the clusters are cut again.
                for mut transform in world
                    .query_filtered::<&mut Transform, With<Camera>>()
                    .iter_mut(&mut world)
                {
                    transform.translation += DVec3::new(0.7, 0.3, -0.5);
                }
            }
            if assert_same(&format!("{name}, frame {step}"), &mut world) > 0 {
                used += 1;
            }
        }
    }
    assert!(used > 20, "clusters were used in only {used} frames");
}

/// The clusters cull: under 256 small lights, a cluster lists a few of them on average.
#[test]
fn clusters_list_few_of_many_small_lights() {
    let mut world = engine::scenes::many_lights_scene(16);
    phong(&mut world);
    let mut renderer = support::renderer();
    renderer.settings.clusters = ClusterMode::On;
    renderer.render_linear(&mut world, SIZE).expect("renders");
    let stats = renderer.stats;
    assert_eq!(stats.lights, 256);
    assert!(
        stats.clusters_rebuilt,
        "the first frame builds its clusters"
    );
    assert!(
        stats.cluster_lights_mean < 32.0,
        "mean {} lights per cluster",
        stats.cluster_lights_mean
    );
    renderer.render_linear(&mut world, SIZE).expect("renders");
    assert!(
        !renderer.stats.clusters_rebuilt,
        "nothing moved: the clusters are kept"
    );
}

/// The world-space structures of light culling moved 10⁹ units from the origin with the scene
/// (the light-assignment grid, which is placed over the lights' reach, the lists' regions, the
/// clusters, which are cut in camera space and tested against world-space lights): 256 short
/// lights over 256 spheres, with clusters on and off, in each shading path. Every object keeps
/// its light list and the clusters their lists; Phong draws the same picture byte for byte.
/// Gouraud and flat light each vertex or face where f64's own spacing at 10⁹ (1.2e-7) has
/// already moved its camera-relative position by an f32 step, which may tip a level: measured
/// 2 pixels by 1 level on lavapipe, 4 on GL (Gouraud), allowed 1 level on 0.02% of the pixels.
#[test]
fn many_lights_far_from_the_origin_draw_the_same_picture() {
    let render = |offset: DVec3, mode: ShadingMode, clusters: ClusterMode| {
        let mut world = support::moved_as_a_whole(engine::scenes::many_lights_scene(16), offset);
        for mut camera in world.query::<&mut Camera>().iter_mut(&mut world) {
            camera.shading = Shading::Fixed(mode);
        }
        let mut renderer = support::renderer();
        renderer.settings.clusters = clusters;
        let image = renderer.render(&mut world, SIZE).expect("renders");
        (image, renderer.stats)
    };
    for mode in [ShadingMode::Phong, ShadingMode::Gouraud, ShadingMode::Flat] {
        for clusters in [ClusterMode::Off, ClusterMode::On] {
            let (near, near_stats) = render(DVec3::ZERO, mode, clusters);
            let (far, far_stats) = render(DVec3::splat(1e9), mode, clusters);
            let (n, max) = support::differing_pixels(&near, &far);
            eprintln!(
                "{mode:?}, clusters {clusters:?}: {n} pixels differ at 10^9 (up to {max} levels)"
            );
            assert_eq!(
                (
                    near_stats.lights_evaluated,
                    near_stats.cluster_lights_mean,
                    near_stats.cluster_lights_max
                ),
                (
                    far_stats.lights_evaluated,
                    far_stats.cluster_lights_mean,
                    far_stats.cluster_lights_max
                ),
                "{mode:?}, clusters {clusters:?}: the objects' or the clusters' light lists changed"
            );
            let allowed = if mode == ShadingMode::Phong {
                0
            } else {
                (SIZE.x * SIZE.y) as usize / 5000
            };
            assert!(
                n <= allowed && max <= 1,
                "{mode:?}, clusters {clusters:?}: {n} pixels differ at 10^9 (up to {max} levels)"
            );
        }
    }
}
