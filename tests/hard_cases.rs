//! The numerical hard cases: each asserts a bound against the f64 reference (or an exact
//! value), and that no pixel is NaN, infinite or outside [0, 1]. CI runs them on lavapipe and
//! on GL-llvmpipe, which differ in how NaN compares and how small floats behave.
//!
//! The GPU side is read from the linear measurement target (f32 bits, no 8-bit rounding), so
//! the bounds are in linear units. Unless a case says otherwise the bound is
//! `BOUND = 1e-3` on interior pixels: the f32 shading paths measure ≤ 5e-5 on the ordinary
//! test scenes, and a bound twenty times that still catches any wrong term (a lost light,
//! a flipped normal, a NaN) by orders of magnitude.

mod support;

use bevy_ecs::prelude::*;
use engine::lighting::ShadingMode;
use engine::metrics::{Comparison, Masks, compare_linear};
use engine::reference::{ReferenceImage, render_reference};
use engine::scene::{
    AmbientLight, Attenuation, Camera, ClearColour, DirectionalLight, Material, Mesh, MeshHandle,
    MeshStore, PointLight, Projection, SpotLight, Transform, new_world, validate_scene,
};
use glam::{DQuat, DVec3, UVec2, Vec3, Vec4};

const BOUND: f64 = 1e-3;
const SIZE: UVec2 = UVec2::new(160, 120);

fn world_with_ambient(ambient: f32) -> World {
    let mut world = new_world();
    world.insert_resource(AmbientLight(Vec3::splat(ambient)));
    world.insert_resource(ClearColour(Vec3::ZERO));
    world
}

fn add_mesh(world: &mut World, mesh: Mesh) -> MeshHandle {
    world.resource_mut::<MeshStore>().add(mesh)
}

fn look(world: &mut World, from: DVec3, at: DVec3, projection: Projection, mode: ShadingMode) {
    world.spawn((
        Camera {
            projection,
            shading: mode.into(),
            ..Default::default()
        },
        Transform::from_translation(from).looking_at(at, DVec3::Y),
    ));
}

fn perspective(near: f64, far: Option<f64>) -> Projection {
    Projection::Perspective {
        fov_y: 50f64.to_radians(),
        near,
        far,
    }
}

fn plain(kd: f32, ks: f32, shininess: f32) -> Material {
    Material {
        ka: Vec3::splat(0.5),
        kd: Vec3::splat(kd),
        ks: Vec3::splat(ks),
        shininess,
        opacity: 1.0,
        ..Material::BASE
    }
}

/// Every pixel finite and in [0, 1] (the output stage clamps), alpha exactly the opacity 1.
fn assert_clean(case: &str, pixels: &[Vec4]) {
    for (i, p) in pixels.iter().enumerate() {
        assert!(
            p.is_finite()
                && p.min_element() >= 0.0
                && p.truncate().max_element() <= 1.0
                && p.w == 1.0,
            "{case}: pixel {i} is {p}"
        );
    }
}

/// Renders on the GPU (linear) and the reference; checks cleanliness and returns both.
fn render_both(case: &str, world: &mut World) -> (Vec<Vec4>, ReferenceImage, Comparison) {
    let gpu = support::renderer()
        .render_linear(world, SIZE)
        .expect("GPU render");
    assert_clean(case, &gpu);
    let reference = render_reference(world, SIZE).expect("reference render");
    assert!(
        reference.colour.iter().all(|c| c.is_finite()),
        "{case}: reference has a non-finite pixel"
    );
    let comparison = compare_linear(&gpu, &reference, &Masks::from_reference(&reference));
    eprintln!("{case}: {comparison}");
    let w = comparison.interior.worst_index;
    eprintln!(
        "  worst pixel ({}, {}): gpu {} reference {}",
        w as u32 % SIZE.x,
        w as u32 / SIZE.x,
        gpu[w],
        reference.colour[w]
    );
    (gpu, reference, comparison)
}

fn assert_matches_reference(case: &str, world: &mut World, bound: f64) -> Comparison {
    let (_, _, c) = render_both(case, world);
    assert!(c.interior.pixels > 0, "{case}: nothing was drawn");
    assert!(
        c.interior.max_linear <= bound,
        "{case}: max {:.3e} > {bound:.0e}",
        c.interior.max_linear
    );
    c
}

fn plane_world(mode: ShadingMode, material: Material) -> World {
    let mut world = world_with_ambient(0.1);
    let plane = add_mesh(&mut world, Mesh::plane(4.0, 8));
    world.spawn((plane, material, Transform::IDENTITY));
    look(
        &mut world,
        DVec3::new(0.0, 3.0, 3.0),
        DVec3::ZERO,
        perspective(0.1, None),
        mode,
    );
    world
}

#[test]
fn grazing_light_just_above_and_just_below_the_surface() {
    for mode in ShadingMode::ALL {
        for elevation in [1e-4f64, -1e-4, 0.0] {
            let mut world = plane_world(mode, plain(0.6, 0.6, 8.0));
            // Travelling almost horizontally: N·L = sin(elevation).
            let direction = DVec3::new(-elevation.cos(), -elevation.sin(), 0.0);
            world.spawn((
                DirectionalLight {
                    colour: Vec3::ONE,
                    intensity: 1.0,
                    ..Default::default()
                },
                Transform::IDENTITY.looking_at(direction, DVec3::Y),
            ));
            let (gpu, _, c) = render_both(&format!("grazing {elevation:+e} {mode}"), &mut world);
            assert!(c.interior.max_linear <= BOUND);
            // Above: at most ambient plus kd·1e-4 plus a grazing highlight; below: ambient only.
            let centre = gpu[(SIZE.y / 2 * SIZE.x + SIZE.x / 2) as usize];
            let ambient = 0.1 * 0.5;
            if elevation <= 0.0 {
                assert!(
                    (centre.x as f64 - ambient).abs() < 1e-6,
                    "{mode} {elevation}: lit from behind: {centre}"
                );
            }
        }
    }
}

#[test]
fn light_on_the_surface_and_inside_a_closed_object() {
    for mode in ShadingMode::ALL {
        // A point light exactly on the plane (d = 0 at the point under it, N·L = 0 around it).
        let mut world = plane_world(mode, plain(0.6, 0.4, 16.0));
        world.spawn((
            PointLight {
                attenuation: Attenuation {
                    a0: 0.0,
                    a1: 1.0,
                    a2: 0.0,
                },
                ..Default::default()
            },
            Transform::IDENTITY,
        ));
        let (gpu, _, c) = render_both(&format!("light on surface {mode}"), &mut world);
        // Every direction to the light is tangent to the plane, so N·L = 0 everywhere: exactly
        // the model's discontinuity (the specular term switches on for N·L > 0, with
        // f_att = 1/d large near the light). Gouraud and flat light the vertices and centroids,
        // which lie exactly in the plane: ambient only. Phong interpolates positions in f32,
        // whose last bit puts some fragments a hair above or below the plane; measured: max
        // 2.3e-3 (1.4 sRGB levels) on a few dozen pixels next to the light, rmse 6e-5.
        if mode == ShadingMode::Phong {
            assert!(
                c.interior.max_linear <= 5e-3 && c.interior.rmse_linear <= 2e-4,
                "{c}"
            );
        } else {
            assert!(c.interior.max_linear <= BOUND);
            assert!(
                gpu.iter()
                    .filter(|p| p.x > 0.0)
                    .all(|p| (p.x - 0.05).abs() < 1e-6),
                "{mode}: light on the surface lit it"
            );
        }

        // A light inside a closed sphere lights only the inside: from outside, ambient only.
        let mut world = world_with_ambient(0.1);
        let sphere = add_mesh(&mut world, Mesh::uv_sphere(1.0, 32, 16));
        world.spawn((sphere, plain(0.6, 0.4, 16.0), Transform::IDENTITY));
        world.spawn((
            PointLight {
                intensity: 5.0,
                ..Default::default()
            },
            Transform::from_xyz(0.2, 0.1, 0.0),
        ));
        look(
            &mut world,
            DVec3::new(0.0, 0.0, 4.0),
            DVec3::ZERO,
            perspective(0.1, None),
            mode,
        );
        let (gpu, _, c) = render_both(&format!("light inside {mode}"), &mut world);
        assert!(c.interior.max_linear <= BOUND);
        assert!(
            gpu.iter()
                .filter(|p| p.x > 0.0)
                .all(|p| (p.x - 0.05).abs() < 1e-6),
            "{mode}: light leaked out"
        );
    }
}

#[test]
fn shininess_0_1_and_10000_and_zero_kd_or_ks() {
    for mode in ShadingMode::ALL {
        for (kd, ks, n) in [
            (0.5, 0.5, 0.0),
            (0.5, 0.5, 1.0),
            (0.5, 0.5, 10_000.0),
            (0.5, 0.0, 32.0),
            (0.0, 0.5, 32.0),
        ] {
            let mut world = world_with_ambient(0.05);
            let sphere = add_mesh(&mut world, Mesh::uv_sphere(1.0, 48, 24));
            world.spawn((sphere, plain(kd, ks, n), Transform::IDENTITY));
            world.spawn((
                PointLight {
                    intensity: 0.6,
                    ..Default::default()
                },
                Transform::from_xyz(-2.0, 2.0, 3.0),
            ));
            look(
                &mut world,
                DVec3::new(0.0, 0.0, 4.0),
                DVec3::ZERO,
                perspective(0.1, None),
                mode,
            );
            // Shininess 0 makes the specular term ks wherever N·L > 0: a sharp step at the
            // terminator, which Gouraud smears over one triangle; the bound holds all the same.
            assert_matches_reference(&format!("kd {kd} ks {ks} n {n} {mode}"), &mut world, BOUND);
        }
    }
}

#[test]
fn zero_and_degenerate_normals_and_zero_area_triangles() {
    for mode in ShadingMode::ALL {
        let mut world = world_with_ambient(0.1);
        let mut mesh = Mesh::plane(4.0, 4);
        mesh.normals[3] = Vec3::ZERO;
        mesh.normals[7] = Vec3::splat(1e-30);
        mesh.normals[12] = Vec3::new(0.0, 1e-20, 0.0);
        // A zero-area triangle (three copies of one vertex) and a collinear sliver.
        mesh.indices.extend_from_slice(&[5, 5, 5, 0, 1, 2]);
        let mesh =
            Mesh::new(mesh.positions, mesh.normals, mesh.uvs, mesh.indices).expect("valid indices");
        let handle = add_mesh(&mut world, mesh);
        world.spawn((handle, plain(0.6, 0.4, 16.0), Transform::IDENTITY));
        world.spawn((PointLight::default(), Transform::from_xyz(0.5, 1.5, 0.5)));
        look(
            &mut world,
            DVec3::new(0.0, 3.0, 3.0),
            DVec3::ZERO,
            perspective(0.1, None),
            mode,
        );
        assert_matches_reference(&format!("degenerate normals {mode}"), &mut world, BOUND);
    }
}

#[test]
fn non_uniform_scale_of_1000_to_1_and_a_nearly_singular_scale() {
    for mode in ShadingMode::ALL {
        for scale in [DVec3::new(1000.0, 1.0, 1.0), DVec3::new(1.0, 1e-6, 1.0)] {
            let mut world = world_with_ambient(0.05);
            // Coarse, so that flat facets stay several pixels wide when flattened.
            let sphere = add_mesh(&mut world, dome(16, 8));
            let rotation = DQuat::from_rotation_z(0.3);
            world.spawn((
                sphere,
                plain(0.5, 0.4, 32.0),
                Transform::IDENTITY
                    .with_scale(scale)
                    .with_rotation(rotation),
            ));
            world.spawn((
                DirectionalLight::default(),
                Transform::IDENTITY.looking_at(DVec3::new(-1.0, -2.0, -1.5), DVec3::Y),
            ));
            // Close enough that the stretched (or flattened) sphere fills much of the view.
            look(
                &mut world,
                DVec3::new(0.3, 1.5, 3.0),
                DVec3::ZERO,
                perspective(0.1, None),
                mode,
            );
            assert_matches_reference(&format!("scale {scale} {mode}"), &mut world, BOUND);
        }
    }
}

/// The upper half of a UV sphere: an open surface, so that flattening it does not lay two
/// surfaces on top of each other (which would be z-fighting, not a normal-matrix problem).
fn dome(sectors: u32, stacks: u32) -> Mesh {
    let sphere = Mesh::uv_sphere(1.0, sectors, stacks);
    let indices = sphere
        .indices
        .chunks_exact(3)
        .filter(|t| t.iter().all(|&i| sphere.positions[i as usize].y >= -1e-6))
        .flatten()
        .copied()
        .collect();
    Mesh::new(sphere.positions, sphere.normals, sphere.uvs, indices)
        .expect("a subset of valid indices")
}

/// A lit sphere seen from 10 units, at `offset` from the origin.
fn sphere_at(offset: DVec3, mode: ShadingMode) -> World {
    let mut world = world_with_ambient(0.05);
    let sphere = add_mesh(&mut world, Mesh::uv_sphere(1.0, 48, 24));
    world.spawn((
        sphere,
        plain(0.5, 0.5, 64.0),
        Transform::from_translation(offset),
    ));
    world.spawn((
        PointLight::default(),
        Transform::from_translation(offset + DVec3::new(-3.0, 3.0, 4.0)),
    ));
    look(
        &mut world,
        offset + DVec3::new(0.0, 1.0, 10.0),
        offset,
        perspective(0.1, None),
        mode,
    );
    world
}

#[test]
fn an_object_a_million_units_away_looks_the_same_as_at_the_origin() {
    for mode in ShadingMode::ALL {
        let near = support::renderer()
            .render_linear(&mut sphere_at(DVec3::ZERO, mode), SIZE)
            .unwrap();
        let far = support::renderer()
            .render_linear(&mut sphere_at(DVec3::new(1e6, -1e6, 1e6), mode), SIZE)
            .unwrap();
        assert_clean("far", &far);
        let worst = near
            .iter()
            .zip(&far)
            .map(|(a, b)| (*a - *b).abs().max_element())
            .fold(0.0, f32::max);
        eprintln!("10^6 from the origin, {mode}: largest pixel difference {worst:.3e}");
        // Camera-relative rendering leaves only f64 → f32 rounding of offsets near 10: 1e-5.
        assert!(
            worst <= 1e-4,
            "{mode}: the picture changed by {worst} 10^6 units out"
        );
    }
}

/// Two camera-facing quads filling the view, red at distance `red_at` and green at
/// `green_at`: the share of pixels that show red.
fn red_share(red_at: f64, green_at: f64, far: Option<f64>) -> f64 {
    let mut world = world_with_ambient(1.0);
    let quad = add_mesh(&mut world, Mesh::plane(400.0, 1)); // wider than the view at 100
    let facing = DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2); // +Y → +Z: faces the camera
    let red = Material {
        ka: Vec3::X,
        kd: Vec3::ZERO,
        ks: Vec3::ZERO,
        shininess: 1.0,
        opacity: 1.0,
        ..Material::BASE
    };
    let green = Material { ka: Vec3::Y, ..red };
    world.spawn((
        quad,
        red,
        Transform::from_xyz(0.0, 0.0, -red_at).with_rotation(facing),
    ));
    world.spawn((
        quad,
        green,
        Transform::from_xyz(0.0, 0.0, -green_at).with_rotation(facing),
    ));
    look(
        &mut world,
        DVec3::ZERO,
        DVec3::NEG_Z,
        perspective(1e-3, far),
        ShadingMode::Phong,
    );
    let gpu = support::renderer().render_linear(&mut world, SIZE).unwrap();
    assert_clean("reverse-z", &gpu);
    assert!(
        gpu.iter().all(|p| p.x == 1.0 || p.y == 1.0),
        "a quad does not cover the view"
    );
    gpu.iter().filter(|p| p.x == 1.0).count() as f64 / gpu.len() as f64
}

#[test]
fn reverse_z_separates_surfaces_a_thousandth_apart_at_distance_100() {
    for far in [Some(1e5), None] {
        // At equal depth the first drawn wins (`Greater` rejects ties); find which that is,
        // then put that one behind, so that only real depth resolution can bring the other
        // to the front.
        let tie = red_share(100.0, 100.0, far);
        assert!(
            tie == 0.0 || tie == 1.0,
            "equal depths must resolve one way, got {tie}"
        );
        let (red_at, green_at) = if tie == 1.0 {
            (100.001, 100.0)
        } else {
            (100.0, 100.001)
        };
        let share = red_share(red_at, green_at, far);
        let expected = if tie == 1.0 { 0.0 } else { 1.0 };
        assert_eq!(
            share, expected,
            "far {far:?}: z-fighting between surfaces 1e-3 apart at 100"
        );
    }
}

#[test]
fn triangles_crossing_the_camera_plane_huge_triangles_and_an_edge_on_triangle() {
    for mode in ShadingMode::ALL {
        let mut world = world_with_ambient(0.1);
        // A ground of two triangles 10^5 across, the camera standing on it: they cross the
        // camera plane (w ≤ 0) and the near plane.
        let ground = add_mesh(&mut world, Mesh::plane(1e5, 1));
        world.spawn((ground, plain(0.6, 0.3, 16.0), Transform::IDENTITY));
        // A triangle seen exactly edge-on: a plane whose normal is perpendicular to the view.
        let card = add_mesh(&mut world, Mesh::plane(1.0, 1));
        world.spawn((
            card,
            plain(0.6, 0.3, 16.0),
            Transform::from_xyz(0.0, 1.0, -3.0)
                .with_rotation(DQuat::from_rotation_z(std::f64::consts::FRAC_PI_2)),
        ));
        world.spawn((
            PointLight {
                attenuation: Attenuation {
                    a0: 1.0,
                    a1: 0.0,
                    a2: 0.1,
                },
                ..Default::default()
            },
            Transform::from_xyz(0.0, 2.0, -4.0),
        ));
        look(
            &mut world,
            DVec3::new(0.0, 1.0, 0.0),
            DVec3::new(0.0, 1.0, -5.0),
            perspective(0.05, None),
            mode,
        );
        // Interpolating across a triangle 10^5 wide costs f32 precision in the GPU's
        // varyings: measured 3e-5 here; the common bound applies.
        assert_matches_reference(&format!("huge and crossing {mode}"), &mut world, BOUND);
    }
}

#[test]
fn spot_cone_edge_exactly_on_a_vertex() {
    // A vertex at (1, 0, 0) under a spot at (0, 1, 0) pointing down with a 45° cone: −L·D equals
    // cos θc there, to the last bit in f32 and not necessarily in f64. The model is
    // discontinuous at the edge, so under Gouraud the one vertex decides several triangles.
    // Accepted: the GPU matches the reference with the cone a hair (1e-6 rad) narrower or
    // wider — the backward-error check of the lighting test.
    for mode in ShadingMode::ALL {
        let scene = |half_angle: f32| {
            let mut world = world_with_ambient(0.1);
            let plane = add_mesh(&mut world, Mesh::plane(4.0, 4)); // vertices every 1.0
            world.spawn((plane, plain(0.6, 0.3, 16.0), Transform::IDENTITY));
            world.spawn((
                SpotLight {
                    cone_half_angle: half_angle,
                    exponent: 2.0,
                    ..Default::default()
                },
                Transform::from_xyz(0.0, 1.0, 0.0).looking_at(DVec3::ZERO, DVec3::Z),
            ));
            look(
                &mut world,
                DVec3::new(0.0, 3.5, 2.5),
                DVec3::ZERO,
                perspective(0.1, None),
                mode,
            );
            world
        };
        let exact = std::f32::consts::FRAC_PI_4;
        let gpu = support::renderer()
            .render_linear(&mut scene(exact), SIZE)
            .unwrap();
        assert_clean("cone edge", &gpu);
        let best = [exact, exact - 1e-6, exact + 1e-6]
            .map(|angle| {
                let reference = render_reference(&mut scene(angle), SIZE).unwrap();
                compare_linear(&gpu, &reference, &Masks::from_reference(&reference))
                    .interior
                    .max_linear
            })
            .into_iter()
            .fold(f64::INFINITY, f64::min);
        eprintln!("cone edge on a vertex {mode}: max {best:.3e} against the nearest cone");
        assert!(best <= BOUND, "{mode}: cone edge differs by {best}");
    }
}

#[test]
fn attenuation_all_zero_is_a_scene_error_and_tiny_values_stay_finite() {
    let mut world = plane_world(ShadingMode::Phong, plain(0.6, 0.4, 16.0));
    world.spawn((
        PointLight {
            attenuation: Attenuation {
                a0: 0.0,
                a1: 0.0,
                a2: 0.0,
            },
            ..Default::default()
        },
        Transform::from_xyz(0.0, 1.0, 0.0),
    ));
    let error = validate_scene(&mut world).unwrap_err().to_string();
    assert!(error.contains("attenuation a0 = a1 = a2 = 0"), "{error}");

    for mode in ShadingMode::ALL {
        let mut world = plane_world(mode, plain(0.6, 0.4, 16.0));
        world.spawn((
            PointLight {
                attenuation: Attenuation {
                    a0: 1e-30,
                    a1: 1e-30,
                    a2: 1e-20,
                },
                intensity: 1e-6,
                ..Default::default()
            },
            Transform::from_xyz(0.3, 0.5, 0.2),
        ));
        validate_scene(&mut world).expect("tiny positive attenuation is valid");
        // f_att reaches its cap of 10^6 near the light; the output saturates and clamps.
        assert_matches_reference(&format!("tiny attenuation {mode}"), &mut world, BOUND);
    }
}

#[test]
fn lit_colour_beyond_one_clamps_and_an_ambient_only_scene_is_exact() {
    for mode in ShadingMode::ALL {
        let mut world = plane_world(mode, plain(0.9, 0.9, 4.0));
        world.spawn((
            PointLight {
                intensity: 50.0,
                ..Default::default()
            },
            Transform::from_xyz(0.0, 1.0, 0.0),
        ));
        let (gpu, reference, c) = render_both(&format!("overexposed {mode}"), &mut world);
        assert!(c.interior.max_linear <= BOUND);
        let saturated = gpu.iter().filter(|p| p.x == 1.0).count();
        let unclamped_over = reference
            .unclamped
            .iter()
            .filter(|c| c.x > 1.0 + 1e-3)
            .count();
        assert!(
            saturated > 1000 && unclamped_over > 1000,
            "{mode}: the scene is not overexposed ({saturated})"
        );

        let mut world = world_with_ambient(0.25);
        let sphere = add_mesh(&mut world, Mesh::uv_sphere(1.0, 24, 12));
        let material = Material {
            ka: Vec3::new(0.8, 0.4, 0.2),
            ..plain(0.5, 0.5, 8.0)
        };
        world.spawn((sphere, material, Transform::IDENTITY));
        look(
            &mut world,
            DVec3::new(0.0, 0.0, 4.0),
            DVec3::ZERO,
            perspective(0.1, None),
            mode,
        );
        let gpu = support::renderer().render_linear(&mut world, SIZE).unwrap();
        assert_clean("ambient only", &gpu);
        let expected = Vec3::new(0.2, 0.1, 0.05);
        let covered: Vec<_> = gpu.iter().filter(|p| p.x > 0.0).collect();
        assert!(covered.len() > 1000);
        // 1e-6: Gouraud interpolates three equal vertex colours, which f32 reproduces only to
        // the last bit or two.
        assert!(
            covered
                .iter()
                .all(|p| (p.truncate() - expected).abs().max_element() < 1e-6),
            "{mode}: ambient is not Ia·ka"
        );
    }
}
