//! Mirrors and glass (Whitted's kr·I_r + kt·I_t) in the f64 reference, against hand-computed
//! answers: a ray through a glass slab comes out parallel and shifted by d·sin(θ − θt)/cos θt;
//! a glass sphere bends a ray by 2(θ − θt); two facing mirrors show as many images as the
//! scene's depth; the critical angle; and materials with kr = kt = 0 render as before.
//!
//! Tolerances: the paths are f64 arithmetic over a handful of surfaces; 1e-9 on positions
//! and directions leaves ~10⁶ times the rounding of coordinates of size 10 and is far below
//! anything a wrong formula gives (the shifts measured are of order 0.1).

mod support;

use bevy_ecs::prelude::*;
use engine::reference::analytic::AnalyticShape;
use engine::reference::trace::probe_rays;
use engine::reference::{OpticalKind, render_reference};
use engine::scene::{
    AmbientLight, ClearColour, Material, Mesh, MeshStore, OpticsSettings, Transform, new_world,
};
use engine::scenes::camera_looking;
use glam::{DQuat, DVec3, UVec2, Vec3};

/// A material that shows only what it transmits: no local terms, no Fresnel.
fn clear_glass(ior: f32) -> Material {
    Material {
        ka: Vec3::ZERO,
        kd: Vec3::ZERO,
        ks: Vec3::ZERO,
        kt: 1.0,
        ior,
        ..Material::BASE
    }
}

/// A perfect mirror of coefficient `kr` with no colour of its own.
fn bare_mirror(kr: f32) -> Material {
    Material {
        ka: Vec3::ZERO,
        kd: Vec3::ZERO,
        ks: Vec3::ZERO,
        kr,
        two_sided: true,
        ..Material::BASE
    }
}

/// An empty stage: a camera far off (it only scales the rays' step off each surface), a
/// clear colour of 1 in green.
fn stage() -> World {
    let mut world = new_world();
    world.insert_resource(AmbientLight(Vec3::ZERO));
    world.insert_resource(ClearColour(Vec3::new(0.0, 1.0, 0.0)));
    world.spawn(camera_looking(
        DVec3::new(0.0, 0.0, 50.0),
        DVec3::ZERO,
        40.0,
    ));
    world
}

fn spawn(world: &mut World, mesh: Mesh, material: Material, transform: Transform) {
    let handle = world.resource_mut::<MeshStore>().add(mesh);
    world.spawn((handle, material, transform));
}

#[test]
fn a_ray_through_a_glass_slab_leaves_parallel_shifted_by_the_known_amount() {
    let (n, thickness) = (1.5f64, 1.0f64);
    let mut world = stage();
    // A 20 × 1 × 20 slab, its top at y = 0.5.
    spawn(
        &mut world,
        Mesh::cube(1.0),
        clear_glass(n as f32),
        Transform::IDENTITY.with_scale(DVec3::new(20.0, thickness, 20.0)),
    );
    for degrees in [5.0f64, 30.0, 60.0, 85.0] {
        let theta = degrees.to_radians();
        let direction = DVec3::new(theta.sin(), -theta.cos(), 0.0);
        let origin = DVec3::new(0.0, 0.5, 0.0) - direction * 3.0;
        let probe = &probe_rays(&mut world, &[(origin, direction)], &[]).expect("probes")[0];
        assert_eq!(
            probe.path.len(),
            2,
            "{degrees}°: in and out, {:?}",
            probe.path
        );
        let out = probe.escapes.expect("the ray leaves below the slab");
        assert!(
            (out - direction).length() < 1e-9,
            "{degrees}°: {out} vs {direction}"
        );
        // The shift: the distance between the exit ray and the straight line.
        let theta_t = (theta.sin() / n).asin();
        let expected = thickness * (theta - theta_t).sin() / theta_t.cos();
        let exit = probe.path[1].point;
        assert!(
            (exit.y + 0.5).abs() < 1e-9,
            "exits through the bottom: {exit}"
        );
        let off_line = (exit - origin) - direction * (exit - origin).dot(direction);
        assert!(
            (off_line.length() - expected).abs() < 1e-9,
            "{degrees}°: shifted {} instead of {expected}",
            off_line.length()
        );
        // What it brings back is what lies past the slab: the clear colour, all of it.
        assert!(
            (probe.radiance - DVec3::Y).length() < 1e-12,
            "{}",
            probe.radiance
        );
    }
}

#[test]
fn inside_glass_past_the_critical_angle_the_light_is_totally_reflected() {
    let n = 1.5f64;
    let critical = (1.0 / n).asin();
    let mut world = stage();
    spawn(
        &mut world,
        Mesh::cube(1.0),
        clear_glass(n as f32),
        Transform::IDENTITY.with_scale(DVec3::new(20.0, 1.0, 20.0)),
    );
    for (theta, total) in [(critical - 1e-6, false), (critical + 1e-6, true)] {
        // From inside the slab's middle, up to its top face at θ from the normal.
        let direction = DVec3::new(theta.sin(), theta.cos(), 0.0);
        let probe = &probe_rays(&mut world, &[(DVec3::ZERO, direction)], &[]).expect("probes")[0];
        let first = probe.path[0];
        assert!((first.point.y - 0.5).abs() < 1e-9);
        assert_eq!(first.reflected, total, "θ − θc = {:e}", theta - critical);
        if total {
            assert_eq!(first.weights, [1.0, 0.0]);
            assert!((first.direction - DVec3::new(theta.sin(), -theta.cos(), 0.0)).length() < 1e-9);
        } else {
            // Just under it the ray leaves grazing the surface.
            assert!(first.direction.y > 0.0 && first.direction.y < 0.01);
        }
    }
}

#[test]
fn a_glass_sphere_bends_a_ray_twice_by_the_known_angle() {
    let (n, radius) = (1.5f64, 1.0f64);
    let mut world = stage();
    let sphere = AnalyticShape::Sphere {
        center: DVec3::ZERO,
        radius,
    };
    for b in [0.1f64, 0.5, 0.9] {
        // A ray along −z at height b: incidence θ with sin θ = b / R.
        let origin = DVec3::new(0.0, b, 5.0);
        let probe = &probe_rays(
            &mut world,
            &[(origin, DVec3::NEG_Z)],
            &[(sphere, clear_glass(n as f32))],
        )
        .expect("probes")[0];
        assert_eq!(probe.path.len(), 2, "b = {b}: {:?}", probe.path);
        for step in &probe.path {
            assert!((step.point.length() - radius).abs() < 1e-9);
            assert!(!step.reflected);
        }
        let theta = (b / radius).asin();
        let theta_t = (theta.sin() / n).asin();
        let deviation = 2.0 * (theta - theta_t);
        let out = probe.escapes.expect("leaves the sphere");
        // Bent towards the axis (downwards, for a ray above it).
        let expected = DVec3::new(0.0, -deviation.sin(), -deviation.cos());
        assert!(
            (out - expected).length() < 1e-9,
            "b = {b}: {out} vs {expected}"
        );
    }
}

#[test]
fn two_facing_mirrors_show_as_many_images_as_the_depth() {
    let kr = 0.5f32;
    let mut world = stage();
    // Mirrors at x = ±1, 2 × 2 (z in [−1, 1]); a plane faces +Y, turned to face ∓X.
    for side in [-1.0, 1.0] {
        spawn(
            &mut world,
            Mesh::plane(2.0, 1),
            bare_mirror(kr),
            Transform::from_xyz(side, 0.0, 0.0)
                .with_rotation(DQuat::from_rotation_z(side * std::f64::consts::FRAC_PI_2)),
        );
    }
    // Along +x, drifting 0.1 in z per unit of x: mirrors met at z = 0.1, 0.3, 0.5, 0.7, 0.9,
    // then the ray passes the mirrors' edge and meets the clear colour.
    let ray = (DVec3::ZERO, DVec3::new(1.0, 0.0, 0.1));
    for depth in [3u32, 4, 5, 6, 16] {
        world.insert_resource(OpticsSettings {
            depth,
            ..Default::default()
        });
        let probe = &probe_rays(&mut world, &[ray], &[]).expect("probes")[0];
        let expected = if depth >= 5 { (kr as f64).powi(5) } else { 0.0 };
        assert!(
            (probe.radiance.y - expected).abs() < 1e-12 && probe.radiance.x == 0.0,
            "depth {depth}: {} instead of {expected} in green",
            probe.radiance
        );
        assert_eq!(probe.path.len(), 5.min(depth as usize + 1), "depth {depth}");
        let last = probe.path.last().expect("a mirror is met");
        let expected_z = 0.1 + 0.2 * (probe.path.len() - 1) as f64;
        assert!((last.point.z - expected_z).abs() < 1e-9, "{}", last.point);
    }
}

#[test]
fn materials_without_mirror_or_glass_terms_render_as_before_whatever_their_index() {
    // The default scene with every material's index and Fresnel switch changed but kr = kt =
    // 0: the reference and the GPU give the same bytes as the scene itself.
    let size = UVec2::new(160, 120);
    let mut plain = engine::scenes::build("default").expect("built-in");
    let mut changed = engine::scenes::build("default").expect("built-in");
    for mut m in changed.query::<&mut Material>().iter_mut(&mut changed) {
        m.ior = 2.4;
        m.fresnel = true;
    }
    let a = render_reference(&mut plain, size).expect("renders");
    let b = render_reference(&mut changed, size).expect("renders");
    assert!(a.optics.is_empty() && b.optics.is_empty());
    assert_eq!(a.to_srgb8(), b.to_srgb8());
    assert_eq!(a.unclamped, b.unclamped);
    let gpu_a = support::render(&mut plain, size.x, size.y);
    let gpu_b = support::render(&mut changed, size.x, size.y);
    assert_eq!(gpu_a, gpu_b);
}

#[test]
fn the_reference_shows_mirror_pixels_and_depth_zero_leaves_only_the_local_terms() {
    let size = UVec2::new(96, 72);
    let mut world = engine::scenes::build("mirror-plane").expect("built-in");
    let image = render_reference(&mut world, size).expect("renders");
    let mirror: Vec<usize> = (0..image.optics.len())
        .filter(|&i| image.optics[i].kind == OpticalKind::Mirror)
        .collect();
    assert!(
        mirror.len() > image.optics.len() / 5,
        "{} mirror pixels",
        mirror.len()
    );
    // The floor shows the red sphere: some mirror pixels reflect far more red than green.
    let red = mirror
        .iter()
        .filter(|&&i| image.optics[i].reflected.x > 2.0 * image.optics[i].reflected.y + 0.05)
        .count();
    assert!(red > 30, "{red} mirror pixels show the red sphere");
    // At depth 0 the mirror shows nothing: its colour is its local terms alone, as with kr = 0.
    world.insert_resource(OpticsSettings {
        depth: 0,
        ..Default::default()
    });
    let flat = render_reference(&mut world, size).expect("renders");
    for mut m in world.query::<&mut Material>().iter_mut(&mut world) {
        m.kr = 0.0;
    }
    let without = render_reference(&mut world, size).expect("renders");
    assert_eq!(flat.unclamped, without.unclamped);
    assert_ne!(image.unclamped, without.unclamped);
}

#[test]
fn a_half_mirror_half_glass_slab_returns_the_light_the_depth_allows() {
    // kr = kt = 0.5 and index 1: at each face half the light turns back and half goes on,
    // nothing bends. Seen head-on against a background of 1 in green, with depth 5: half
    // comes back off the top; of the half inside, each face lets half out, so the rays still
    // inside when the depth runs out are what is missing:
    // 0.5 + 0.5·(0.5 + 0.25 + 0.125 + 0.0625) = 0.96875.
    let mut world = stage();
    spawn(
        &mut world,
        Mesh::cube(1.0),
        Material {
            kr: 0.5,
            kt: 0.5,
            ..clear_glass(1.0)
        },
        Transform::IDENTITY.with_scale(DVec3::new(20.0, 1.0, 20.0)),
    );
    let probe = &probe_rays(
        &mut world,
        &[(DVec3::new(0.1, 3.0, 0.2), DVec3::NEG_Y)],
        &[],
    )
    .expect("probes")[0];
    assert!(
        (probe.radiance - DVec3::new(0.0, 0.96875, 0.0)).length() < 1e-12,
        "{}",
        probe.radiance
    );
}

/// The exact pictures of the five built-in mirror and glass scenes, held to goldens made by
/// the reference itself (`tests/goldens/reference_SCENE.png`): the tracer's regression test.
/// The reference is f64 and deterministic; [`support::LIT`]'s two levels leave room for a
/// libm that rounds `powf` otherwise, and a wrong direction, weight or depth moves thousands
/// of pixels by tens of levels. The GPU's goldens come with its reflection passes.
#[test]
fn the_mirror_and_glass_scenes_match_their_reference_goldens() {
    for (name, _) in engine::scenes::optics::OPTICS_SCENES {
        let mut world = engine::scenes::build(name).expect("built-in");
        let image = render_reference(&mut world, UVec2::new(160, 120)).expect("renders");
        assert!(!image.optics.is_empty(), "{name} shows its surroundings");
        support::assert_golden(
            &format!("reference_{name}"),
            &image.to_srgb8(),
            support::LIT,
        );
    }
}

/// The GPU picture's error on the reference's interior mirror pixels, printed under `label`.
fn mirror_error(
    image: &image::RgbaImage,
    reference: &engine::reference::ReferenceImage,
    label: &str,
) -> engine::metrics::ErrorStats {
    let figures = engine::metrics::optics_figures(image, reference);
    let mirror = figures
        .iter()
        .find(|f| f.kind == OpticalKind::Mirror)
        .expect("mirror pixels")
        .stats;
    eprintln!(
        "{label}: {} mirror px, mean {:.3}, p99 {:.2}, max {:.1} levels, {:.3}% past 2",
        mirror.pixels,
        mirror.mean_srgb_levels,
        mirror.p99_srgb_levels,
        mirror.max_srgb_levels,
        mirror.fraction_over_2_levels * 100.0
    );
    mirror
}

/// The planar mirror on the GPU against the exact rays (`mirror-plane`, a floor mirror of kr
/// 0.8 under a sphere and a cube), without and with MSAA 4: the reflection pass is exact up
/// to rasterisation and its 8-bit picture, so its interior pixels are held to the direct
/// lighting's figures: mean at most 1 level, p99 at most 2, at most 0.5% of them past 2. The
/// figures measured, and those of no reflection at all, are in docs/ACCURACY.md ("Planar
/// mirrors on the GPU").
#[test]
fn a_planar_mirror_on_the_gpu_shows_what_the_exact_rays_show() {
    let size = UVec2::new(240, 180);
    let mut world = engine::scenes::build("mirror-plane").expect("built-in");
    let reference = render_reference(&mut world, size).expect("renders");
    for msaa in [1, 4] {
        let image = {
            let mut renderer = support::renderer();
            renderer.settings.msaa_override = Some(engine::scene::Msaa::new(msaa).expect("1 or 4"));
            renderer.render(&mut world, size).expect("renders")
        };
        let mirror = mirror_error(&image, &reference, &format!("MSAA {msaa}"));
        assert!(mirror.pixels > 10_000, "{}", mirror.pixels);
        assert!(mirror.mean_srgb_levels <= 1.0, "MSAA {msaa}: {mirror:?}");
        assert!(mirror.p99_srgb_levels <= 2.0, "MSAA {msaa}: {mirror:?}");
        assert!(
            mirror.fraction_over_2_levels <= 0.005,
            "MSAA {msaa}: {mirror:?}"
        );
        if msaa == 1 {
            support::assert_golden("mirror_plane", &image, support::LIT);
        }
    }
}

/// The planar mirror with every light casting shadows (the sun's cascades, the lamp's cube
/// map): what the mirror shows is shadowed where the exact rays are (the reflection pass
/// looks each point up in the maps at its own position, in the camera's cascades; the unit
/// test in render/mirror.rs holds the view's forward to the camera's). Held looser than
/// unshadowed: the maps' shadow edges differ from the rays' by a pixel or so on either side,
/// in the mirror as on the floor (docs/ACCURACY.md, "Shadows" and "Planar mirrors on the
/// GPU", with the figures measured).
#[test]
fn a_planar_mirror_shows_shadows_where_the_exact_rays_do() {
    let size = UVec2::new(240, 180);
    let mut world = engine::scenes::build("mirror-plane").expect("built-in");
    world.resource_mut::<engine::scene::ShadowSettings>().force = Some(true);
    let reference = render_reference(&mut world, size).expect("renders");
    let image = support::render(&mut world, size.x, size.y);
    let mirror = mirror_error(&image, &reference, "shadowed");
    assert!(mirror.mean_srgb_levels <= 2.0, "{mirror:?}");
    assert!(mirror.fraction_over_2_levels <= 0.02, "{mirror:?}");
}

/// Every object of `world` shaded by `mode` (the camera's setting).
fn shade_all(world: &mut World, mode: engine::lighting::ShadingMode) {
    let mut cameras = world.query::<&mut engine::scene::Camera>();
    for mut camera in cameras.iter_mut(world) {
        camera.shading = engine::scene::Shading::Fixed(mode);
    }
}

/// A curved mirror's environment probe on the GPU against the exact rays, in each shading
/// path (`chrome-room`: a chrome sphere in a closed room whose box the scene gives; the wall
/// behind the camera is culled from the camera's list and shows only in the sphere).
///
/// Parallax-corrected, everything the sphere sees lies on the box, so the probe is exact but
/// for its texels: 256² a face, about 0.35° each, against pixels of about 0.25° and far
/// smaller ones where the sphere's edge squeezes the room — the checker's edges are blurred
/// and aliased over a few pixels there, which the p99 shows, and flat's face normals bend
/// each facet's reflection as a whole (the figures, on both backends, in docs/ACCURACY.md,
/// "Curved mirrors and glass on the GPU"). Held to: mean at most 2 levels for Phong and
/// Gouraud and at most 10% of their pixels past 2, flat's mean at most 12. Read as if at
/// infinity (no room) the same probe is off by the parallax between each point and the
/// sphere's centre: its mean must be more than twice the corrected one's.
#[test]
fn a_curved_mirror_shows_its_room_through_a_parallax_corrected_probe() {
    use engine::lighting::ShadingMode;
    let size = UVec2::new(240, 180);
    let mut world = engine::scenes::build("chrome-room").expect("built-in");
    let reference = render_reference(&mut world, size).expect("renders");
    let mut corrected = Vec::new();
    for mode in [ShadingMode::Phong, ShadingMode::Gouraud, ShadingMode::Flat] {
        shade_all(&mut world, mode);
        let image = support::render(&mut world, size.x, size.y);
        let mirror = mirror_error(&image, &reference, &format!("{mode:?}, room"));
        corrected.push(mirror);
        if mode == ShadingMode::Phong {
            support::assert_golden("chrome_room", &image, support::LIT);
        }
    }
    let (phong, gouraud, flat) = (corrected[0], corrected[1], corrected[2]);
    assert!(phong.pixels > 5_000, "{phong:?}");
    for (path, m) in [("Phong", phong), ("Gouraud", gouraud)] {
        assert!(m.mean_srgb_levels <= 2.0, "{path}: {m:?}");
        assert!(m.fraction_over_2_levels <= 0.10, "{path}: {m:?}");
    }
    assert!(flat.mean_srgb_levels <= 12.0, "flat: {flat:?}");
    shade_all(&mut world, ShadingMode::Phong);
    world.resource_mut::<OpticsSettings>().room = None;
    let image = support::render(&mut world, size.x, size.y);
    let infinite = mirror_error(&image, &reference, "Phong, no room");
    assert!(
        infinite.mean_srgb_levels > 2.0 * phong.mean_srgb_levels,
        "{infinite:?} against {phong:?}"
    );
}

/// The probes of `chrome-sphere` (objects close around it, no room: the parallax case) and
/// `glass-sphere` (refracted twice, through the sphere, and read parallax-corrected against
/// the box of its wall and floor) against the exact rays, with what breaks each stated in
/// docs/ACCURACY.md. Held to being far better than showing nothing (the local terms alone,
/// what the GPU drew before): a mean error under half of that for the chrome sphere, under
/// a tenth for the glass one (what is left is the checker's edges at the probe's texels and
/// the light reflected inside the glass, which the probe does not follow). Without the room
/// the glass one is off by the parallax of its 1 m radius against a wall 4 m away, up to two
/// squares: a mean past twice the corrected one's. The figures are in docs/ACCURACY.md.
#[test]
fn probes_are_far_closer_to_the_exact_rays_than_no_probe() {
    let size = UVec2::new(240, 180);
    for (name, kind, bound) in [
        ("chrome-sphere", OpticalKind::Mirror, 0.5),
        ("glass-sphere", OpticalKind::Glass, 0.1),
    ] {
        let mut world = engine::scenes::build(name).expect("built-in");
        let reference = render_reference(&mut world, size).expect("renders");
        let image = support::render(&mut world, size.x, size.y);
        let room = world.resource::<OpticsSettings>().room;
        world.resource_mut::<OpticsSettings>().room = None;
        let no_room = support::render(&mut world, size.x, size.y);
        world.resource_mut::<OpticsSettings>().depth = 0;
        let local_only = render_reference(&mut world, size)
            .expect("renders")
            .to_srgb8();
        let error = |image: &image::RgbaImage| {
            let figures = engine::metrics::optics_figures(image, &reference);
            figures
                .iter()
                .find(|f| f.kind == kind)
                .expect("pixels")
                .stats
        };
        let (probe, none) = (error(&image), error(&local_only));
        eprintln!(
            "{name}: probe mean {:.2} p99 {:.1}; no room mean {:.2}; no probe mean {:.2} p99 {:.1}",
            probe.mean_srgb_levels,
            probe.p99_srgb_levels,
            error(&no_room).mean_srgb_levels,
            none.mean_srgb_levels,
            none.p99_srgb_levels
        );
        assert!(
            probe.mean_srgb_levels < bound * none.mean_srgb_levels,
            "{name}: {probe:?} against {none:?}"
        );
        if room.is_some() {
            let parallax = error(&no_room);
            assert!(
                parallax.mean_srgb_levels > 2.0 * probe.mean_srgb_levels,
                "{name}: {parallax:?} against {probe:?}"
            );
        }
    }
}

/// The probes are drawn once and kept while nothing they show changes: a camera that moves
/// keeps them (and the picture is the one a new renderer draws from there); an object that
/// moves, one that goes, the ambient light and a light that changes each have them drawn
/// again.
#[test]
fn probes_are_kept_while_the_scene_stands_and_drawn_again_when_it_moves() {
    let size = UVec2::new(160, 120);
    let mut world = engine::scenes::build("chrome-sphere").expect("built-in");
    // Held through the test: another test's frame in between would have them drawn again.
    let mut renderer = support::renderer();
    let mut faces = |world: &mut World| {
        renderer.render(world, size).expect("renders");
        (renderer.stats.probes, renderer.stats.probe_faces_drawn)
    };
    assert_eq!(
        faces(&mut world),
        (1, 6),
        "first frame: one probe, six faces"
    );
    assert_eq!(faces(&mut world), (1, 0), "a still frame keeps them");
    let mut cameras = world.query_filtered::<&mut Transform, With<engine::scene::Camera>>();
    for mut t in cameras.iter_mut(&mut world) {
        t.translation.x += 0.4;
    }
    assert_eq!(faces(&mut world), (1, 0), "a moving camera keeps them");
    let kept = renderer.render(&mut world, size).expect("renders");
    assert_eq!(renderer.stats.probe_faces_drawn, 0);
    let fresh = support::fresh_renderer()
        .render(&mut world, size)
        .expect("renders");
    let (differing, most) = support::differing_pixels(&kept, &fresh);
    assert!(
        most <= 1,
        "kept probe against a fresh one: {differing} px, {most} levels"
    );
    let mut faces = |world: &mut World| {
        renderer.render(world, size).expect("renders");
        (renderer.stats.probes, renderer.stats.probe_faces_drawn)
    };
    // The red sphere (the only glossy material) moves, then goes.
    let red = world
        .query::<(Entity, &Material)>()
        .iter(&world)
        .find(|(_, m)| m.kr == 0.0 && m.shininess > 10.0 && m.kd.x > 0.5)
        .map(|(e, _)| e)
        .expect("the red sphere");
    world
        .get_mut::<Transform>(red)
        .expect("placed")
        .translation
        .z += 0.3;
    assert_eq!(
        faces(&mut world),
        (1, 6),
        "an object that moved: drawn again"
    );
    world.despawn(red);
    assert_eq!(
        faces(&mut world),
        (1, 6),
        "an object that went: drawn again"
    );
    assert_eq!(faces(&mut world), (1, 0));
    world.insert_resource(AmbientLight(Vec3::splat(0.3)));
    assert_eq!(
        faces(&mut world),
        (1, 6),
        "the ambient light changed: drawn again"
    );
    let mut lights = world.query::<&mut engine::scene::PointLight>();
    for mut light in lights.iter_mut(&mut world) {
        light.intensity *= 0.5;
    }
    assert_eq!(faces(&mut world), (1, 6), "a light changed: drawn again");
    assert_eq!(faces(&mut world), (1, 0));
}

/// Probes that see one another (the mirror floor demo's stage: a glass sphere and a chrome
/// sphere over a floor mirror): the floor gets a probe of its own for the others to read
/// (the camera still sees it through its reflection pass), and the probes are drawn twice,
/// the second drawing reading the first, so that the glass shows the floor's reflection of
/// the sky rather than the floor's own dark terms. Against the exact rays (the figures in
/// docs/ACCURACY.md) held to mean ≤ 2 (mirror) and ≤ 8 (glass); with the second drawing
/// left out, the glass's mean error is more than twice
/// as large (what a mirror seen in a probe shows is then black).
#[test]
fn probes_that_see_one_another_are_drawn_twice_and_show_each_other() {
    let size = UVec2::new(320, 240);
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../assets/demos/mirror_floor.scene.ron");
    let mut world = engine::assets::scene_file::load(&path).expect("the demo's scene loads");
    let reference = render_reference(&mut world, size).expect("renders");
    let mut renderer = support::renderer();
    let image = renderer.render(&mut world, size).expect("renders");
    assert_eq!(
        renderer.stats.probes, 3,
        "the glass, the chrome and the floor"
    );
    assert_eq!(renderer.stats.probe_faces_drawn, 2 * 3 * 6, "two drawings");
    drop(renderer);
    let figures = engine::metrics::optics_figures(&image, &reference);
    let of = |kind| {
        figures
            .iter()
            .find(|f| f.kind == kind)
            .expect("pixels")
            .stats
    };
    let (mirror, glass) = (of(OpticalKind::Mirror), of(OpticalKind::Glass));
    eprintln!(
        "mirror mean {:.2} p99 {:.1}; glass mean {:.2} p99 {:.1}",
        mirror.mean_srgb_levels,
        mirror.p99_srgb_levels,
        glass.mean_srgb_levels,
        glass.p99_srgb_levels
    );
    assert!(mirror.mean_srgb_levels <= 2.0, "{mirror:?}");
    assert!(glass.mean_srgb_levels <= 8.0, "{glass:?}");
    // The camera circling the three probes keeps them: listed by entity, not by depth.
    let mut renderer = support::renderer();
    renderer.render(&mut world, size).expect("renders");
    let pivot = world
        .query::<(Entity, &engine::scene::Name)>()
        .iter(&world)
        .find(|(_, n)| n.0 == "pivot")
        .map(|(e, _)| e)
        .expect("the camera's pivot");
    for step in 1..=6 {
        world.get_mut::<Transform>(pivot).expect("placed").rotation =
            DQuat::from_rotation_y(step as f64 * 1.0);
        renderer.render(&mut world, size).expect("renders");
        assert_eq!(
            renderer.stats.probe_faces_drawn, 0,
            "step {step}: a circling camera keeps the probes"
        );
    }
    drop(renderer);
    // One drawing only: the floor in the glass's probe shows its own terms.
    world.resource_mut::<OpticsSettings>().probe_bounces = 1;
    let image = support::render(&mut world, size.x, size.y);
    let figures = engine::metrics::optics_figures(&image, &reference);
    let glass_once = figures
        .iter()
        .find(|f| f.kind == OpticalKind::Glass)
        .expect("pixels")
        .stats;
    assert!(
        glass_once.mean_srgb_levels > 2.0 * glass.mean_srgb_levels,
        "{glass_once:?} against {glass:?}"
    );
}

/// The pixels that show the wrong object, by each approximation's own lookup emulated in f64
/// (`engine::reference::PixelOptics::seen`): none for the planar reflection of what the
/// camera's list holds (`mirror-plane`); few for a probe corrected against the room it
/// stands in (`chrome-room`), where everything it sees lies on the box, and many more for the
/// same probe read as if at infinity; and for the glass sphere corrected against its wall and
/// floor, few (the figures in docs/ACCURACY.md). Held to: 0 planar, corrected at most 5%,
/// at infinity more than three times the corrected count.
#[test]
fn the_wrong_object_counts_the_pixels_where_an_approximation_looks_elsewhere() {
    let size = UVec2::new(160, 120);
    let wrong = |world: &mut World, kind: OpticalKind| {
        let reference = render_reference(world, size).expect("renders");
        let picture = reference.to_srgb8();
        let figures = engine::metrics::optics_figures(&picture, &reference);
        let f = figures.iter().find(|f| f.kind == kind).expect("pixels");
        (f.wrong_object, f.stats.pixels)
    };
    let mut plane = engine::scenes::build("mirror-plane").expect("built-in");
    let (planar, pixels) = wrong(&mut plane, OpticalKind::Mirror);
    eprintln!("mirror-plane: {planar} of {pixels}");
    assert!(pixels > 1000);
    assert_eq!(
        planar, 0,
        "the planar reflection reads the exact ray's object"
    );
    let mut room = engine::scenes::build("chrome-room").expect("built-in");
    let (corrected, pixels) = wrong(&mut room, OpticalKind::Mirror);
    room.resource_mut::<OpticsSettings>().room = None;
    let (infinite, _) = wrong(&mut room, OpticalKind::Mirror);
    eprintln!("chrome-room: {corrected} corrected, {infinite} at infinity, of {pixels}");
    assert!(corrected * 20 <= pixels, "{corrected} of {pixels}");
    assert!(
        infinite > 3 * corrected.max(1),
        "{infinite} against {corrected}"
    );
    for (name, kind) in [
        ("chrome-sphere", OpticalKind::Mirror),
        ("glass-sphere", OpticalKind::Glass),
        ("glass-slab", OpticalKind::Glass),
    ] {
        let mut world = engine::scenes::build(name).expect("built-in");
        let (n, pixels) = wrong(&mut world, kind);
        eprintln!("{name}: {n} of {pixels}");
    }
}
