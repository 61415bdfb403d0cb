//! Accuracy of the GPU paths: against the f64 reference renderer (same mode, same mesh), and
//! against the analytic sphere (exact surface and normal), which measures tessellation.
//!
//! Tolerances, over interior pixels (see `engine::metrics`):
//! - GPU vs reference, same mode: mean ≤ 0.5 and max ≤ 2 levels per 8-bit sRGB channel. The
//!   GPU writes 8 bits, so rounding alone gives a mean of 0.25 and a max of 0.5 level; f32
//!   lighting adds a little (measured: max 0.66 level on every scene here).
//! - Phong at 128 segments vs the analytic sphere: linear RMSE ≤ 1e-3, max ≤ 4 levels, and the
//!   highlight's peak within 3% of the exact one, for shininess 8 to 10⁴.

mod support;

use engine::lighting::ShadingMode;
use engine::metrics::{Comparison, Masks, compare, compare_linear};
use engine::reference::analytic::{AnalyticShape, render_analytic};
use engine::reference::render_reference;
use engine::scene::Camera;
use engine::scenes::{self, LightKind};
use glam::{DVec3, UVec2};

/// The scene in `mode`, without shadows: these tests hold the lighting function and the
/// pipeline to the reference, where a map's filtered shadow edge against the exact hard one
/// would be the largest difference; tests/shadows.rs measures shadows on their own.
fn with_mode(mut world: bevy_ecs::world::World, mode: ShadingMode) -> bevy_ecs::world::World {
    for mut camera in world.query::<&mut Camera>().iter_mut(&mut world) {
        camera.shading = mode.into();
    }
    world.resource_mut::<engine::scene::ShadowSettings>().force = Some(false);
    world
}

fn gpu_vs_reference(name: &str, mode: ShadingMode, size: UVec2) -> Comparison {
    let mut world = with_mode(scenes::build(name).expect("built-in scene"), mode);
    let gpu = support::render(&mut world, size.x, size.y);
    let reference = render_reference(&mut world, size).expect("reference renders");
    compare(&gpu, &reference)
}

#[test]
fn gpu_matches_the_reference_in_the_same_mode_on_every_test_scene() {
    for name in [
        "default",
        "sphere-point",
        "sphere-directional",
        "sphere-spot",
        "plane-spot",
    ] {
        for mode in ShadingMode::ALL {
            let c = gpu_vs_reference(name, mode, UVec2::new(200, 150));
            eprintln!("{name:18} {mode:8} {c}");
            let i = &c.interior;
            assert!(
                i.pixels > 300,
                "{name} {mode}: too few interior pixels ({})",
                i.pixels
            );
            assert!(
                i.mean_srgb_levels <= 0.5,
                "{name} {mode}: mean {:.3} levels",
                i.mean_srgb_levels
            );
            assert!(
                i.max_srgb_levels <= 2.0,
                "{name} {mode}: max {:.3} levels",
                i.max_srgb_levels
            );
            assert!(
                c.flip_interior <= 0.02,
                "{name} {mode}: FLIP {:.4}",
                c.flip_interior
            );
        }
    }
}

#[test]
fn the_reference_is_the_same_on_any_number_of_threads() {
    let size = UVec2::new(97, 61); // bands of unequal height
    let mut world = scenes::default_scene();
    let one = engine::reference::render_reference_on(&mut world, size, 1).unwrap();
    for threads in [2, 3, 7, 61, 200] {
        let many = engine::reference::render_reference_on(&mut world, size, threads).unwrap();
        assert!(
            one.colour == many.colour && one.depth == many.depth,
            "{threads} threads differ"
        );
    }
}

#[test]
fn gpu_f32_lighting_matches_the_f64_reference_before_quantisation() {
    // From a float target the only difference left is f32 against f64 arithmetic (and the
    // GPU's interpolation of varyings in f32).
    for name in ["default", "sphere-point", "sphere-spot", "plane-spot"] {
        for mode in ShadingMode::ALL {
            let size = UVec2::new(200, 150);
            let mut world = with_mode(scenes::build(name).expect("built-in scene"), mode);
            let gpu = support::renderer()
                .render_linear(&mut world, size)
                .expect("render");
            let reference = render_reference(&mut world, size).expect("reference renders");
            let c = compare_linear(&gpu, &reference, &Masks::from_reference(&reference));
            eprintln!(
                "{name:14} {mode:8} linear max {:.2e} rmse {:.2e}",
                c.interior.max_linear, c.interior.rmse_linear
            );
            assert!(
                c.interior.max_linear <= 2e-4,
                "{name} {mode}: max {:.2e}",
                c.interior.max_linear
            );
        }
    }
}

/// The GPU's sphere of `segments` in `mode` against the exact sphere, on the pixels both
/// cover, from a float target: the shading path's own error, without 8-bit rounding.
fn against_analytic(
    mode: ShadingMode,
    kind: LightKind,
    segments: u32,
    shininess: f32,
) -> Comparison {
    let size = UVec2::new(480, 360);
    let mut world = with_mode(scenes::sphere_scene(kind, segments, shininess), mode);
    let gpu = support::renderer()
        .render_linear(&mut world, size)
        .expect("render");
    let mesh_reference = render_reference(&mut world, size).expect("reference renders");
    let shape = AnalyticShape::Sphere {
        center: DVec3::ZERO,
        radius: 1.0,
    };
    let exact = render_analytic(&mut world, size, shape, &scenes::sphere_material(shininess))
        .expect("analytic");
    let masks = Masks::from_reference(&mesh_reference).intersect(&Masks::from_reference(&exact));
    compare_linear(&gpu, &exact, &masks)
}

#[test]
fn phong_at_128_segments_matches_the_exact_sphere_for_shininess_8_to_10000() {
    for shininess in [10_000.0, 8.0, 64.0, 512.0, 4096.0] {
        for kind in [LightKind::Point, LightKind::Directional] {
            let c = against_analytic(ShadingMode::Phong, kind, 128, shininess);
            eprintln!("phong 128 n={shininess:<6} {kind:?}: {c}");
            let i = &c.interior;
            assert!(
                i.rmse_linear <= 1e-3,
                "n={shininess} {kind:?}: rmse {:.2e}",
                i.rmse_linear
            );
            assert!(
                i.max_srgb_levels <= 4.0,
                "n={shininess} {kind:?}: max {:.2} levels",
                i.max_srgb_levels
            );
            assert!(
                (0.97..=1.03).contains(&c.peak_ratio),
                "n={shininess} {kind:?}: peak {:.4}",
                c.peak_ratio
            );
        }
    }
}

#[test]
fn phong_converges_to_the_exact_sphere_as_tessellation_rises() {
    let errors: Vec<f64> = [16, 32, 64, 128]
        .map(|s| {
            against_analytic(ShadingMode::Phong, LightKind::Point, s, 512.0)
                .interior
                .rmse_linear
        })
        .to_vec();
    eprintln!("phong rmse by segments 16/32/64/128: {errors:?}");
    assert!(
        errors.windows(2).all(|w| w[1] < w[0]),
        "not converging: {errors:?}"
    );
}

#[test]
fn gouraud_error_falls_with_tessellation_and_it_loses_highlights_when_coarse() {
    let runs: Vec<Comparison> = [8, 16, 32, 64, 128]
        .map(|s| against_analytic(ShadingMode::Gouraud, LightKind::Point, s, 64.0))
        .to_vec();
    for (s, c) in [8, 16, 32, 64, 128].iter().zip(&runs) {
        eprintln!("gouraud {s:3} segments n=64: {c}");
    }
    let rmse: Vec<f64> = runs.iter().map(|c| c.interior.rmse_linear).collect();
    assert!(
        rmse.windows(2).all(|w| w[1] < w[0]),
        "gouraud error does not fall: {rmse:?}"
    );
    // Known behaviour, asserted so a change is noticed: a sharp highlight between the
    // vertices of a coarse mesh is lost (peak far under 1); Phong on the same mesh keeps it.
    let coarse_gouraud = against_analytic(ShadingMode::Gouraud, LightKind::Point, 16, 512.0);
    let coarse_phong = against_analytic(ShadingMode::Phong, LightKind::Point, 16, 512.0);
    eprintln!(
        "16 segments n=512: gouraud peak {:.3}, phong peak {:.3}",
        coarse_gouraud.peak_ratio, coarse_phong.peak_ratio
    );
    assert!(
        coarse_gouraud.peak_ratio < 0.8,
        "gouraud kept the highlight: {:.3}",
        coarse_gouraud.peak_ratio
    );
    assert!(
        coarse_phong.peak_ratio > 0.9,
        "phong lost the highlight: {:.3}",
        coarse_phong.peak_ratio
    );
}
