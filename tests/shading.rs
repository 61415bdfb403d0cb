//! Behaviour of the shading paths and of the renderer on bad input, through the GPU.

mod support;

use engine::EngineError;
use engine::lighting::ShadingMode;
use engine::scene::{Camera, Material, Mesh, MeshStore, Projection, Transform, new_world};
use glam::{DVec3, UVec2, Vec3};

fn with_mode(mut world: bevy_ecs::world::World, mode: ShadingMode) -> bevy_ecs::world::World {
    for mut camera in world.query::<&mut Camera>().iter_mut(&mut world) {
        camera.shading = mode.into();
    }
    world
}

/// The mean linear value of the centre pixel; odd sizes put its centre on the optical axis.
fn centre_luminance(image: &image::RgbaImage) -> f64 {
    let p = image.get_pixel(image.width() / 2, image.height() / 2);
    (0..3).map(|c| support::srgb_to_linear(p[c])).sum::<f64>() / 3.0
}

#[test]
fn phong_shows_the_highlight_that_gouraud_misses() {
    let phong = support::render(
        &mut with_mode(engine::scenes::highlight_scene(), ShadingMode::Phong),
        129,
        129,
    );
    let gouraud = support::render(
        &mut with_mode(engine::scenes::highlight_scene(), ShadingMode::Gouraud),
        129,
        129,
    );
    let (p, g) = (centre_luminance(&phong), centre_luminance(&gouraud));
    // Phong at the centre: N = L = V, so ks·(R·V)^n = 0.9 and kd·(N·L) = 0.15, saturating.
    assert!(
        p > 0.9,
        "phong centre is {p}, expected the highlight (> 0.9 linear)"
    );
    // Gouraud: the corners, 7 units away at a grazing angle, are nearly unlit.
    assert!(
        g < 0.05,
        "gouraud centre is {g}, expected no highlight (< 0.05 linear)"
    );
}

/// One unit cube in front of an orthographic camera, unlit apart from ambient light, so its
/// pixels have an exact expected value.
fn ortho_cube_world() -> (bevy_ecs::world::World, bevy_ecs::entity::Entity) {
    let mut world = new_world();
    world.insert_resource(engine::scene::AmbientLight(Vec3::ONE));
    world.insert_resource(engine::scene::ClearColour(Vec3::ZERO));
    let cube = world.resource_mut::<MeshStore>().add(Mesh::cube(1.0));
    let material = Material {
        ka: Vec3::new(1.0, 0.0, 0.0),
        kd: Vec3::ZERO,
        ks: Vec3::ZERO,
        shininess: 1.0,
        opacity: 1.0,
        ..Material::BASE
    };
    let entity = world.spawn((cube, material, Transform::IDENTITY)).id();
    world.spawn((
        Camera {
            projection: Projection::Orthographic {
                height: 2.0,
                near: 0.1,
                far: 10.0,
            },
            ..Default::default()
        },
        Transform::from_xyz(0.0, 0.0, 5.0),
    ));
    (world, entity)
}

#[test]
fn orthographic_cube_covers_exactly_its_projected_square() {
    let (mut world, _) = ortho_cube_world();
    let image = support::render(&mut world, 64, 64);
    // Height 2 over 64 pixels: the unit cube spans pixels 16..48 in both directions.
    for (x, y, p) in image.enumerate_pixels() {
        let inside = (16..48).contains(&x) && (16..48).contains(&y);
        let expected = if inside { [255, 0, 0] } else { [0, 0, 0] };
        assert_eq!([p[0], p[1], p[2]], expected, "pixel ({x}, {y})");
    }
}

#[test]
fn nan_transform_skips_the_entity_and_renders_the_rest() {
    let (mut world, cube) = ortho_cube_world();
    let cube_mesh = *world.get::<engine::scene::MeshHandle>(cube).unwrap();
    let bad = world
        .spawn((
            cube_mesh,
            Material::default(),
            Transform::from_xyz(f64::NAN, 0.0, 0.0),
        ))
        .id();
    let image = support::render(&mut world, 64, 64);
    assert_eq!(
        image.get_pixel(32, 32).0,
        [255, 0, 0, 255],
        "the valid cube is still drawn"
    );
    let mut renderer = support::renderer();
    renderer.render(&mut world, UVec2::new(64, 64)).unwrap();
    assert_eq!(
        renderer.stats.draws, 1,
        "the NaN entity {bad} must not be drawn"
    );
}

#[test]
fn objects_outside_the_view_are_culled_and_counted() {
    let (mut world, cube) = ortho_cube_world();
    let mesh = *world.get::<engine::scene::MeshHandle>(cube).unwrap();
    world.spawn((
        mesh,
        Material::default(),
        Transform::from_xyz(50.0, 0.0, 0.0),
    ));
    world.spawn((
        mesh,
        Material::default(),
        Transform::from_xyz(0.0, 0.0, 20.0),
    )); // behind
    let mut renderer = support::renderer();
    renderer.render(&mut world, UVec2::new(32, 32)).unwrap();
    assert_eq!((renderer.stats.draws, renderer.stats.culled), (1, 2));
}

#[test]
fn object_override_beats_the_camera_mode() {
    let render_with = |override_mode: Option<ShadingMode>| {
        let mut world = with_mode(engine::scenes::highlight_scene(), ShadingMode::Phong);
        if let Some(mode) = override_mode {
            let quad = world
                .query_filtered::<bevy_ecs::entity::Entity, bevy_ecs::query::With<engine::scene::MeshHandle>>()
                .single(&world)
                .unwrap();
            world
                .entity_mut(quad)
                .insert(engine::scene::ShadingOverride(mode));
        }
        centre_luminance(&support::render(&mut world, 65, 65))
    };
    assert!(render_with(None) > 0.9);
    assert!(render_with(Some(ShadingMode::Gouraud)) < 0.05);
}

#[test]
fn bad_sizes_and_a_scene_without_camera_are_errors_not_panics() {
    let mut renderer = support::renderer();
    let mut world = engine::scenes::default_scene();
    for size in [
        UVec2::new(0, 0),
        UVec2::new(64, 0),
        UVec2::new(1_000_000, 16),
    ] {
        let err = renderer.render(&mut world, size).unwrap_err();
        assert!(
            matches!(err, EngineError::InvalidSize { .. }),
            "{size}: {err}"
        );
    }
    let mut empty = new_world();
    let err = renderer.render(&mut empty, UVec2::new(16, 16)).unwrap_err();
    assert!(matches!(err, EngineError::NoCamera), "{err}");
}

#[test]
fn a_camera_far_from_the_origin_sees_the_same_picture() {
    // Camera-relative rendering: the same cube and camera moved by 10^6 units must give the
    // same picture (f32 world coordinates there are spaced 0.0625 apart).
    let shifted = |offset: DVec3| {
        let (mut world, cube) = ortho_cube_world();
        world.get_mut::<Transform>(cube).unwrap().translation +=
            offset + DVec3::new(0.01, 0.02, 0.0);
        let mut cameras = world.query_filtered::<&mut Transform, bevy_ecs::query::With<Camera>>();
        for mut t in cameras.iter_mut(&mut world) {
            t.translation += offset;
        }
        support::render(&mut world, 64, 64)
    };
    let near = shifted(DVec3::ZERO);
    let far = shifted(DVec3::splat(1e6));
    assert!(
        near.as_raw() == far.as_raw(),
        "the picture changed 10^6 units from the origin"
    );
}

#[test]
fn instanced_drawing_merges_shared_meshes_and_draws_the_same_picture() {
    use engine::scene::{MeshHandle, ShadingOverride};
    let size = UVec2::new(192, 108);
    let mut world = engine::scenes::spheres_scene(10, 8);
    // Every third sphere Gouraud-shaded: two batches of spheres instead of one.
    let spheres: Vec<_> = world
        .query::<(bevy_ecs::entity::Entity, &MeshHandle)>()
        .iter(&world)
        .filter(|(_, mesh)| mesh.0 == 1)
        .map(|(entity, _)| entity)
        .collect();
    for entity in spheres.iter().step_by(3) {
        world
            .entity_mut(*entity)
            .insert(ShadingOverride(ShadingMode::Gouraud));
    }
    let mut renderer = support::renderer();
    renderer.settings.instancing = false;
    let separate = renderer.render(&mut world, size).expect("renders");
    let separate_stats = renderer.stats;
    renderer.settings.instancing = true;
    let instanced = renderer.render(&mut world, size).expect("renders");
    let stats = renderer.stats;
    drop(renderer);

    assert_eq!(
        separate_stats.objects, 101,
        "ground and 100 spheres, all in view"
    );
    assert_eq!(separate_stats.draws, separate_stats.objects);
    assert_eq!(stats.objects, separate_stats.objects);
    assert_eq!(
        stats.draws, 3,
        "ground, Phong spheres, Gouraud spheres: {stats:?}"
    );
    let differing = separate
        .pixels()
        .zip(instanced.pixels())
        .filter(|(a, b)| a != b)
        .count();
    assert_eq!(differing, 0, "instancing changed {differing} pixels");
}

#[test]
fn only_what_changed_is_uploaded() {
    use engine::render::gpu_types::ObjectRaw;
    let size = UVec2::new(64, 36);
    let mut world = engine::scenes::spheres_scene(4, 2);
    let mut renderer = support::renderer();
    renderer.render(&mut world, size).expect("renders");
    assert!(renderer.stats.uploaded_bytes > 0);
    renderer.render(&mut world, size).expect("renders");
    assert_eq!(
        renderer.stats.uploaded_bytes, 0,
        "an unchanged frame uploads nothing"
    );
    let sphere = world
        .query::<(bevy_ecs::entity::Entity, &engine::scene::MeshHandle)>()
        .iter(&world)
        .find(|(_, mesh)| mesh.0 == 1)
        .map(|(entity, _)| entity)
        .expect("a sphere");
    // Sideways, across the view axis: its view depth, and so its place in the front-to-back
    // order, stay the same (a move in depth past other objects reorders them, and the objects
    // between its old and new places upload too).
    world
        .get_mut::<Transform>(sphere)
        .expect("has one")
        .translation
        .x += 0.01;
    renderer.render(&mut world, size).expect("renders");
    assert_eq!(
        renderer.stats.uploaded_bytes,
        std::mem::size_of::<ObjectRaw>(),
        "one moved object uploads its own data only"
    );
}

/// Frames left in flight (`render_submit`, as the window's) read back as the frames they
/// were: after three submitted frames of alternating modes, a readback of the colour target
/// (submitted after them on the same queue) is the last frame's picture, byte for byte the
/// picture `render` waits for; and bad input is still an error.
#[test]
fn a_frame_left_in_flight_reads_back_finished() {
    let size = UVec2::new(129, 129);
    let mut renderer = support::renderer();
    let mut phong = with_mode(engine::scenes::highlight_scene(), ShadingMode::Phong);
    let mut gouraud = with_mode(engine::scenes::highlight_scene(), ShadingMode::Gouraud);
    let expected = renderer.render(&mut gouraud, size).unwrap();
    renderer.render_submit(&mut gouraud, size).unwrap();
    renderer.render_submit(&mut phong, size).unwrap();
    renderer.render_submit(&mut gouraud, size).unwrap();
    let gpu = &renderer.gpu;
    let encoder = gpu.device.create_command_encoder(&Default::default());
    let target = renderer.colour_texture().expect("rendered");
    let pixels =
        engine::render::passes::readback::read_texture(&gpu.device, &gpu.queue, encoder, target, 4)
            .unwrap();
    assert!(
        pixels == expected.as_raw()[..],
        "the readback is not the last submitted frame"
    );
    let bad = renderer.render_submit(&mut phong, UVec2::new(0, 4));
    assert!(
        matches!(bad, Err(EngineError::InvalidSize { .. })),
        "{bad:?}"
    );
    renderer.finish_frames().unwrap();
}

/// A frame drawn straight into a texture the caller gives (`render_submit_into`, as the
/// window's on GL) is byte for byte the frame `render` reads back, with MSAA off and on (the
/// resolve then writes the given texture); the renderer's own target is then not offered as
/// the frame; a texture of another size or format is refused with an error naming both.
#[test]
fn a_frame_drawn_into_a_given_texture_is_the_rendered_frame() {
    let size = UVec2::new(129, 129);
    let mut renderer = support::renderer();
    let texture = |size: UVec2, format| {
        renderer
            .gpu
            .device
            .create_texture(&wgpu::TextureDescriptor {
                label: Some("given"),
                size: wgpu::Extent3d {
                    width: size.x,
                    height: size.y,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
                view_formats: &[],
            })
    };
    let given = texture(size, wgpu::TextureFormat::Rgba8UnormSrgb);
    let wrong_size = texture(UVec2::new(128, 129), wgpu::TextureFormat::Rgba8UnormSrgb);
    let wrong_format = texture(size, wgpu::TextureFormat::Rgba8Unorm);
    let mut world = with_mode(engine::scenes::highlight_scene(), ShadingMode::Phong);
    for samples in [1, 4] {
        renderer.settings.msaa_override = Some(engine::scene::Msaa::new(samples).unwrap());
        let expected = renderer.render(&mut world, size).unwrap();
        renderer
            .render_submit_into(&mut world, size, &given)
            .unwrap();
        assert!(
            renderer.colour_texture().is_none(),
            "the renderer's own target does not hold this frame"
        );
        let gpu = &renderer.gpu;
        let encoder = gpu.device.create_command_encoder(&Default::default());
        let pixels = engine::render::passes::readback::read_texture(
            &gpu.device,
            &gpu.queue,
            encoder,
            &given,
            4,
        )
        .unwrap();
        assert!(
            pixels == expected.as_raw()[..],
            "{samples} samples: the given texture does not hold the rendered frame"
        );
    }
    for (wrong, named) in [
        (&wrong_size, "Rgba8UnormSrgb texture of 128×129"),
        (&wrong_format, "Rgba8Unorm texture of 129×129"),
    ] {
        let refused = renderer.render_submit_into(&mut world, size, wrong);
        let Err(EngineError::Unsupported(message)) = &refused else {
            panic!("{refused:?}");
        };
        assert!(
            message.contains("a frame of 129×129") && message.contains(named),
            "{message}"
        );
    }
    renderer.render_submit(&mut world, size).unwrap();
    assert!(renderer.colour_texture().is_some());
    renderer.finish_frames().unwrap();
}

/// Pipelines per material variant (no discard without an alpha test, no texture sample when
/// untextured, no back-face colours when one-sided) change no pixel: every built-in scene, in
/// each shading path, is the same picture byte for byte as with every draw on the variant
/// with everything in. The scenes hold textured, alpha-tested, two-sided and transparent
/// materials, so a variant that left out something a draw uses would show.
#[test]
fn material_variants_change_no_pixel() {
    let size = UVec2::new(160, 90);
    let mut renderer = support::renderer();
    let mut compared = 0;
    let mut scenes: Vec<(String, bevy_ecs::world::World)> = engine::scenes::all_built_in()
        .map(|(name, _)| {
            (
                name.to_string(),
                engine::scenes::build(name).expect("built in"),
            )
        })
        .collect();
    scenes.push((
        "a two-sided plane seen from below".into(),
        two_sided_plane_from_below(),
    ));
    for (name, mut world) in scenes {
        for mode in [ShadingMode::Phong, ShadingMode::Gouraud, ShadingMode::Flat] {
            world = with_mode(world, mode);
            renderer.settings.material_variants = false;
            let all = renderer.render(&mut world, size);
            renderer.settings.material_variants = true;
            let lean = renderer.render(&mut world, size);
            let (all, lean) = (all.expect("renders"), lean.expect("renders"));
            let differing = all
                .pixels()
                .zip(lean.pixels())
                .filter(|(a, b)| a != b)
                .count();
            assert_eq!(differing, 0, "{name}, {mode:?}: {differing} pixels differ");
            compared += 1;
        }
    }
    assert!(compared >= 60, "{compared} pictures compared");
}

/// A two-sided plane lit from above by a point light, seen from below: its back faces show,
/// lit as the back side (dark but for the ambient term), not as the front.
fn two_sided_plane_from_below() -> bevy_ecs::world::World {
    let mut world = new_world();
    let plane = world.resource_mut::<MeshStore>().add(Mesh::plane(4.0, 4));
    let material = Material {
        two_sided: true,
        ..Material::glossy(Vec3::new(0.8, 0.5, 0.2))
    };
    world.spawn((plane, material, Transform::IDENTITY));
    world.spawn((
        engine::scene::PointLight::default(),
        Transform::from_xyz(0.0, 1.0, 0.0),
    ));
    world.spawn((
        Camera::default(),
        Transform::from_xyz(0.5, -3.0, 1.0).looking_at(DVec3::ZERO, DVec3::Y),
    ));
    world
}

/// A grid of `side × side` cubes under one point light, the camera above and behind looking
/// along −Z (so a move along X leaves every view depth, and the draw order, as it was).
fn cube_grid(side: usize) -> (bevy_ecs::world::World, Vec<bevy_ecs::entity::Entity>) {
    let mut world = new_world();
    let cube = world.resource_mut::<MeshStore>().add(Mesh::cube(0.4));
    let half = side as f64 / 2.0;
    let cubes = (0..side * side)
        .map(|i| {
            let (x, z) = ((i % side) as f64 - half, (i / side) as f64 - half);
            let material = Material::matte(Vec3::new(0.2 + 0.6 * (i % 7) as f32 / 7.0, 0.5, 0.4));
            world
                .spawn((cube, material, Transform::from_xyz(x, 0.0, z)))
                .id()
        })
        .collect();
    world.spawn((
        engine::scene::PointLight::default(),
        Transform::from_xyz(0.0, 4.0, 0.0),
    ));
    world.spawn((
        Camera::default(),
        Transform::from_xyz(0.0, side as f64 * 0.7, side as f64 * 1.1)
            .looking_at(DVec3::ZERO, DVec3::Y),
    ));
    (world, cubes)
}

/// The objects' bytes uploaded follow what moved, not the scene: none on an unchanged frame,
/// those of the moved objects when 1% move (sideways: the draw order stands), all of them
/// when everything moves; and the picture drawn from the data kept between frames is the one
/// a world drawn once, with no data kept, gives.
#[test]
fn the_object_bytes_uploaded_follow_what_moved() {
    use engine::render::gpu_types::ObjectRaw;
    let size = UVec2::new(96, 54);
    let (mut world, cubes) = cube_grid(40);
    let mut renderer = support::renderer();
    renderer.render(&mut world, size).expect("renders");
    let first = renderer.stats.uploaded_object_bytes;
    assert_eq!(first, cubes.len() * std::mem::size_of::<ObjectRaw>());
    renderer.render(&mut world, size).expect("renders");
    assert_eq!(renderer.stats.uploaded_object_bytes, 0, "nothing moved");
    let shift = |world: &mut bevy_ecs::world::World, which: &[bevy_ecs::entity::Entity]| {
        for &cube in which {
            world.get_mut::<Transform>(cube).unwrap().translation.x += 0.05;
        }
    };
    let few: Vec<_> = cubes.iter().copied().step_by(100).collect();
    shift(&mut world, &few);
    renderer.render(&mut world, size).expect("renders");
    let one_percent = renderer.stats.uploaded_object_bytes;
    assert_eq!(one_percent, few.len() * std::mem::size_of::<ObjectRaw>());
    shift(&mut world, &cubes);
    renderer.render(&mut world, size).expect("renders");
    let all = renderer.stats.uploaded_object_bytes;
    assert_eq!(all, first, "everything moved");
    assert!(
        one_percent * 50 < all,
        "{one_percent} bytes for 1%, {all} for all"
    );
    shift(&mut world, &few);
    let kept = renderer.render(&mut world, size).expect("renders");
    // The same scene built where it now stands, drawn once.
    let (mut twin, twin_cubes) = cube_grid(40);
    for (&a, &b) in cubes.iter().zip(&twin_cubes) {
        let t = *world.get::<Transform>(a).unwrap();
        *twin.get_mut::<Transform>(b).unwrap() = t;
    }
    let fresh = renderer.render(&mut twin, size).expect("renders");
    assert!(kept == fresh, "the kept objects drew another picture");
}

/// Not a test: the figures of docs/PERFORMANCE.md ("Uploads"), 100 000 cubes static, 1%
/// moving and all moving: bytes uploaded and the CPU time of a frame (systems, extraction,
/// upload, recording). `cargo test --release --test shading -- --ignored --nocapture uploads`
#[test]
#[ignore = "a measurement, run by hand"]
fn uploads_at_100_000_objects() {
    let size = UVec2::new(320, 180);
    let (mut world, cubes) = cube_grid(317);
    let mut renderer = support::renderer();
    renderer.render_timed(&mut world, size).expect("renders");
    let few: Vec<_> = cubes.iter().copied().step_by(100).collect();
    for (name, moving) in [
        ("static", &[][..]),
        ("1% moving", &few[..]),
        ("all moving", &cubes[..]),
    ] {
        let mut rows = Vec::new();
        for frame in 0..8 {
            for &cube in moving {
                world.get_mut::<Transform>(cube).unwrap().translation.y =
                    0.25 * (frame as f64 * 0.1).sin();
            }
            let timing = renderer.render_timed(&mut world, size).expect("renders");
            rows.push((
                renderer.stats.uploaded_bytes,
                renderer.stats.uploaded_object_bytes,
                timing.systems.as_secs_f64() * 1e3,
                timing.cpu.as_secs_f64() * 1e3,
            ));
        }
        let mut cpu: Vec<f64> = rows[2..].iter().map(|r| r.3).collect();
        cpu.sort_by(f64::total_cmp);
        let mut systems: Vec<f64> = rows[2..].iter().map(|r| r.2).collect();
        systems.sort_by(f64::total_cmp);
        let last = rows.last().unwrap();
        println!(
            "{name}: {} bytes uploaded ({} of objects), CPU {:.2} ms median (systems {:.2} ms)",
            last.0,
            last.1,
            cpu[cpu.len() / 2],
            systems[systems.len() / 2]
        );
    }
}
