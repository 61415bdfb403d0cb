//! MSAA against the supersampled reference: the edge pixels' error at 1 and 4 samples per
//! pixel on the built-in edge scenes, the interior left as it was, the resolves (hardware
//! sRGB, and by hand for the linear target) against each other, the supersampled reference's
//! convergence, and the hard cases: the top-left rule and depth ties under MSAA.
//!
//! Tolerances (measured on lavapipe and GL at 320×240, docs/ACCURACY.md "Anti-aliasing"):
//! - 4× MSAA's mean edge error at most half of 1×'s, against the 4×4 supersampled reference
//!   (the bound; measured 0.30–0.47 of it);
//! - the interior figures (against the one-sample reference) move by at most
//!   [`INTERIOR_MEAN_SHIFT`] levels in mean and [`INTERIOR_P99_SHIFT`] in p99: MSAA shades once
//!   per pixel at its centre as before, so only pixels two triangles of one surface share
//!   change (each triangle's centre value, extrapolated, weighted by its samples), by a
//!   fraction of a level.

mod support;

use bevy_ecs::prelude::*;
use engine::metrics::{Comparison, Masks, compare_antialiased};
use engine::reference::{ReferenceImage, render_reference, render_reference_supersampled};
use engine::render::OutputFormat;
use engine::scene::{AmbientLight, ClearColour, Material, Mesh, MeshStore, Msaa, Transform};
use glam::{DVec3, UVec2, Vec3};

const SIZE: UVec2 = UVec2::new(320, 240);
const INTERIOR_MEAN_SHIFT: f64 = 0.05;
const INTERIOR_P99_SHIFT: f64 = 0.25;

fn scene(name: &str, samples: u32) -> World {
    let mut world = engine::scenes::build(name).expect("built-in scene");
    world.insert_resource(Msaa::new(samples).expect("a known count"));
    world
}

/// The GPU's picture at `samples` against both references.
fn figures(name: &str, samples: u32, references: &(ReferenceImage, ReferenceImage)) -> Comparison {
    let mut world = scene(name, samples);
    let shown = support::renderer()
        .render(&mut world, SIZE)
        .expect("renders");
    compare_antialiased(&shown, &references.0, &references.1)
}

fn references(name: &str) -> (ReferenceImage, ReferenceImage) {
    let mut world = scene(name, 1);
    let one = render_reference(&mut world, SIZE).expect("reference renders");
    let supersampled = render_reference_supersampled(&mut world, SIZE, 4).expect("renders");
    (one, supersampled)
}

#[test]
fn four_samples_halve_the_edge_error_and_leave_the_interior() {
    assert!(
        support::renderer()
            .msaa_counts(OutputFormat::Srgb8)
            .contains(&4),
        "WebGPU guarantees 4× MSAA for the sRGB target"
    );
    for &(name, _) in engine::scenes::edges::EDGE_SCENES {
        let refs = references(name);
        let one = figures(name, 1, &refs);
        let four = figures(name, 4, &refs);
        eprintln!("{name} 1×: {one}\n{name} 4×: {four}");
        assert!(one.edge.pixels > 100, "{name}: too few edge pixels");
        assert!(
            four.edge.mean_srgb_levels <= 0.5 * one.edge.mean_srgb_levels,
            "{name}: 4× edge error {:.2} levels is more than half of 1×'s {:.2}",
            four.edge.mean_srgb_levels,
            one.edge.mean_srgb_levels
        );
        assert!(
            four.edge.p99_srgb_levels < one.edge.p99_srgb_levels,
            "{name}: p99"
        );
        assert!(four.flip_edge < one.flip_edge, "{name}: FLIP");
        let (a, b) = (&one.interior, &four.interior);
        assert!(
            (a.mean_srgb_levels - b.mean_srgb_levels).abs() <= INTERIOR_MEAN_SHIFT
                && (a.p99_srgb_levels - b.p99_srgb_levels).abs() <= INTERIOR_P99_SHIFT,
            "{name}: MSAA moved the interior: {a:?} → {b:?}"
        );
    }
}

#[test]
fn a_count_the_adapter_lacks_is_an_error_naming_those_it_has() {
    let mut renderer = support::renderer();
    let counts = renderer.msaa_counts(OutputFormat::Srgb8);
    for n in engine::scene::MSAA_COUNTS {
        let mut world = scene("edge-sphere", n);
        let result = renderer.render(&mut world, UVec2::new(32, 24));
        if counts.contains(&n) {
            result.expect("a count the adapter has renders");
        } else {
            let error = result.expect_err("a count the adapter lacks").to_string();
            assert!(
                error.contains(&format!("{counts:?}")) && error.contains(&format!("{n}×")),
                "{error}"
            );
        }
    }
    // The supersampled reference takes 1 to 8 samples per side.
    let mut world = scene("edge-sphere", 1);
    for grid in [0, 9] {
        assert!(render_reference_supersampled(&mut world, UVec2::new(8, 8), grid).is_err());
    }
}

/// Where the linear target can be multisampled (not on wgpu's GL backend), its hand resolve
/// and the hardware's resolve of the sRGB target agree within a level at every pixel: both
/// average in linear colour. On GL the linear target refuses MSAA, saying so.
#[test]
fn the_hand_resolve_and_the_hardware_resolve_agree() {
    let mut renderer = support::renderer();
    let counts = renderer.msaa_counts(OutputFormat::Linear32);
    let mut world = scene("edge-cube", 4);
    if !counts.contains(&4) {
        let error = renderer
            .render_linear(&mut world, SIZE)
            .expect_err("the linear target refuses 4×");
        assert!(error.to_string().contains("[1]"), "{error}");
        return;
    }
    let linear = renderer.render_linear(&mut world, SIZE).expect("renders");
    let srgb = renderer.render(&mut world, SIZE).expect("renders");
    let linear: Vec<DVec3> = linear.iter().map(|c| c.truncate().as_dvec3()).collect();
    let encoded = engine::colour::encode_srgb8(&linear, SIZE.x, SIZE.y);
    let worst = encoded
        .pixels()
        .zip(srgb.pixels())
        .map(|(a, b)| (0..3).map(|c| a[c].abs_diff(b[c])).max().unwrap_or(0))
        .max()
        .unwrap_or(0);
    // One level for rounding; averaging sRGB-encoded values instead would be tens of levels
    // off at a half-covered edge pixel between 0.01 and 0.7 linear.
    assert!(worst <= 1, "the resolves differ by {worst} levels");
}

#[test]
fn the_supersampled_reference_converges() {
    let mut world = scene("edge-sphere", 1);
    let one = render_reference(&mut world, SIZE).unwrap();
    let same = render_reference_supersampled(&mut world, SIZE, 1).unwrap();
    assert!(
        one.colour == same.colour
            && one.unclamped == same.unclamped
            && one.depth == same.depth
            && one.object == same.object,
        "one sample per pixel is the reference itself"
    );
    let truth = render_reference_supersampled(&mut world, SIZE, 8).unwrap();
    let masks = Masks::from_reference(&one);
    let edge_error = |image: &ReferenceImage| {
        let (sum, n) = image
            .colour
            .iter()
            .zip(&truth.colour)
            .zip(&masks.edge)
            .filter(|(_, e)| **e)
            .fold((0.0, 0), |(s, n), ((a, b), _)| {
                (s + (*a - *b).abs().max_element(), n + 1)
            });
        sum / n as f64
    };
    let errors: Vec<f64> = [1, 2, 4]
        .into_iter()
        .map(|grid| edge_error(&render_reference_supersampled(&mut world, SIZE, grid).unwrap()))
        .collect();
    eprintln!(
        "edge error against 8×8: 1×1 {:.4}, 2×2 {:.4}, 4×4 {:.4}",
        errors[0], errors[1], errors[2]
    );
    assert!(errors[0] > errors[1] && errors[1] > errors[2], "{errors:?}");
    // Stratified samples: the error falls faster than 1/N (N² samples).
    assert!(errors[2] < errors[0] / 4.0, "{errors:?}");
}

/// The hard cases' stage: white ambient light only, a black background, 4× MSAA (which
/// WebGPU guarantees).
fn unlit_stage() -> World {
    let mut world = engine::scene::new_world();
    world.insert_resource(AmbientLight(Vec3::ONE));
    world.insert_resource(ClearColour(Vec3::ZERO));
    world.insert_resource(Msaa::new(4).unwrap());
    world
}

/// A material that shows `ka` under white ambient light, whatever lights there are.
fn ambient_only(ka: Vec3) -> Material {
    Material {
        ka,
        kd: Vec3::ZERO,
        ks: Vec3::ZERO,
        ..Material::BASE
    }
}

/// A flat quad of two triangles, half transparent over a black background, seen square on:
/// under MSAA each sample on the shared diagonal belongs to exactly one of the two (the
/// top-left rule per sample), so the diagonal blends once, like the rest of the quad — a
/// sample covered twice would blend twice (brighter), one covered by neither would show the
/// background (darker). On the GPU and in the supersampled reference.
#[test]
fn the_top_left_rule_holds_per_sample() {
    let mut world = unlit_stage();
    let quad = world.resource_mut::<MeshStore>().add(Mesh::plane(2.0, 1));
    world.spawn((
        quad,
        Material {
            opacity: 0.5,
            ..ambient_only(Vec3::splat(0.8))
        },
        Transform::IDENTITY,
    ));
    world.spawn(engine::scenes::camera_looking(
        DVec3::new(0.0, 2.0, 0.0001),
        DVec3::ZERO,
        45.0,
    ));
    let size = UVec2::new(64, 64);
    let shown = support::renderer()
        .render(&mut world, size)
        .expect("renders");
    let reference = render_reference_supersampled(&mut world, size, 4).unwrap();
    let reference = reference.to_srgb8();
    // The quad covers the middle of the image; its diagonal runs corner to corner.
    for image in [&shown, &reference] {
        let centre = image.get_pixel(32, 32)[0];
        for k in 24..40 {
            for (x, y) in [(k, k), (k, 63 - k)] {
                let v = image.get_pixel(x, y)[0];
                assert!(v.abs_diff(centre) <= 1, "({x}, {y}): {v} against {centre}");
            }
        }
    }
}

/// Two coplanar quads made of the same vertices, the second drawn later: under MSAA every
/// sample's depth ties, and reverse-Z's `Greater` keeps the first drawn, everywhere — no
/// sample of the second shows through (no z-fighting pattern).
#[test]
fn coplanar_surfaces_tie_the_same_way_at_every_sample() {
    let mut world = unlit_stage();
    let quad = world.resource_mut::<MeshStore>().add(Mesh::plane(4.0, 4));
    let red = ambient_only(Vec3::new(1.0, 0.0, 0.0));
    world.spawn((quad, red, Transform::IDENTITY));
    world.spawn((quad, ambient_only(Vec3::Z), Transform::IDENTITY));
    world.spawn(engine::scenes::camera_looking(
        DVec3::new(0.3, 1.5, 1.0),
        DVec3::ZERO,
        60.0,
    ));
    let size = UVec2::new(96, 72);
    let shown = support::renderer()
        .render(&mut world, size)
        .expect("renders");
    let reference = render_reference_supersampled(&mut world, size, 4)
        .unwrap()
        .to_srgb8();
    let counts = |image: &image::RgbaImage| {
        let red = image.pixels().filter(|p| p[0] > 128).count();
        let blue = image.pixels().filter(|p| p[2] > 128).count();
        (red, blue)
    };
    let (gpu, exact) = (counts(&shown), counts(&reference));
    eprintln!("red, blue pixels: gpu {gpu:?}, reference {exact:?}");
    // One colour only: the quad drawn first (the draw list's order), the same on both.
    assert!(
        gpu.0.max(gpu.1) > 5000 && gpu.0.min(gpu.1) == 0,
        "gpu: {gpu:?}"
    );
    assert_eq!(gpu.0 == 0, exact.0 == 0, "gpu {gpu:?}, reference {exact:?}");
    assert_eq!(exact.0.min(exact.1), 0, "reference: {exact:?}");
}

/// A quad's vertical edges exactly on a column of sample positions: orthographic, one world
/// unit a pixel, the left edge at x = 32.375 px and the right at 52.375 px (exact in f32 and
/// in the GPU's 1/256-pixel snapping). The top-left rule gives a sample on the left edge to
/// the quad and one on the right edge to what is beyond, so with the standard 4× pattern
/// (sample x offsets 0.375, 0.875, 0.125, 0.625) the left column is 3/4 covered and the right
/// 1/4, where the area covered is 0.625 and 0.375. The reference's jittered samples see the
/// area.
#[test]
fn an_edge_through_sample_positions_follows_the_top_left_rule() {
    use engine::scene::{Camera, Projection, Shading};
    let mut world = unlit_stage();
    let quad = world.resource_mut::<MeshStore>().add(Mesh::plane(20.0, 1));
    world.spawn((
        quad,
        Material {
            two_sided: true,
            ..ambient_only(Vec3::splat(0.8))
        },
        Transform {
            translation: DVec3::new(10.375, 0.0, 0.0),
            rotation: glam::DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2),
            ..Transform::IDENTITY
        },
    ));
    world.spawn((
        Camera {
            projection: Projection::Orthographic {
                height: 64.0,
                near: 0.1,
                far: 100.0,
            },
            shading: Shading::Fixed(engine::lighting::ShadingMode::Phong),
            active: true,
            order: 0,
        },
        Transform::from_xyz(0.0, 0.0, 10.0).looking_at(DVec3::ZERO, DVec3::Y),
    ));
    let size = UVec2::new(64, 64);
    let shown = support::renderer()
        .render(&mut world, size)
        .expect("renders");
    let reference = render_reference_supersampled(&mut world, size, 4).unwrap();
    let linear = |v: u8| engine::colour::srgb_to_linear(v as f64 / 255.0);
    let (left, right) = (
        linear(shown.get_pixel(32, 32)[0]),
        linear(shown.get_pixel(52, 32)[0]),
    );
    let inside = linear(shown.get_pixel(40, 32)[0]);
    eprintln!(
        "gpu: left {left:.4} right {right:.4} inside {inside:.4}; reference: left {:.4} right {:.4}",
        reference.colour[32 * 64 + 32].x,
        reference.colour[32 * 64 + 52].x
    );
    // An 8-bit level near 0.2–0.6 linear is about 0.004.
    assert!((inside - 0.8).abs() < 0.005, "inside {inside}");
    assert!(
        (left - 0.75 * 0.8).abs() < 0.005,
        "left column {left}: not 3 of 4 samples"
    );
    assert!(
        (right - 0.25 * 0.8).abs() < 0.005,
        "right column {right}: not 1 of 4 samples"
    );
    // The reference's 16 jittered samples, 4 in each column of its grid: the edge at 0.375 of
    // the pixel cuts the second column, so 8 to 12 of 16 samples are covered on the left
    // (area 0.625) and 4 to 8 on the right (area 0.375).
    let exact_left = reference.colour[32 * 64 + 32].x / 0.8;
    let exact_right = reference.colour[32 * 64 + 52].x / 0.8;
    assert!(
        (0.5..=0.75).contains(&exact_left),
        "reference left {exact_left}"
    );
    assert!(
        (0.25..=0.5).contains(&exact_right),
        "reference right {exact_right}"
    );
}

/// MSAA's targets are checked against the frame budget before they are allocated: 8× (or the
/// largest count the adapter has) at the adapter's largest square is refused with the sizes,
/// not an out-of-memory.
#[test]
fn huge_multisampled_targets_are_refused_before_allocating() {
    let mut renderer = support::renderer();
    let counts = renderer.msaa_counts(OutputFormat::Srgb8);
    let samples = *counts.last().expect("1 at least");
    if samples == 1 {
        return;
    }
    let side = renderer
        .gpu
        .device
        .limits()
        .max_texture_dimension_2d
        .min(16_384);
    // sRGB: 4 bytes of colour and 4 of depth a sample.
    if (side as u64).pow(2) * samples as u64 * 8 < engine::limits::MAX_FRAME_BYTES {
        return; // the adapter's largest target fits the budget
    }
    let mut world = scene("edge-sphere", samples);
    let error = renderer
        .render(&mut world, UVec2::new(side, side))
        .expect_err("too much memory")
        .to_string();
    assert!(error.contains("MiB of multisampled targets"), "{error}");
}
