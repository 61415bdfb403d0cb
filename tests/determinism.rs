//! A frame depends on the World it draws and the settings it is drawn with, nothing else: not
//! on the frames or Worlds the renderer drew before, not on frames left in flight, not on which
//! caller turned which knob last, not on timing.
//!
//! Each frame here is held byte for byte to the same World drawn by a renderer of its own
//! (`support::fresh_renderer`), with the same settings. Byte for byte, not within a tolerance:
//! the same adapter running the same commands on the same data gives the same bits (measured:
//! every repeated frame on lavapipe and GL-llvmpipe was identical), so any difference is state
//! that crossed from one frame to the next.

mod support;

use bevy_ecs::prelude::*;
use engine::render::{RenderSettings, Renderer};
use engine::scene::{
    AddressMode, Camera, Material, Mesh, MeshStore, Msaa, SpotLight, Texture, TextureStore,
    Transform, new_world,
};
use glam::{DVec3, UVec2, Vec3};

const SIZE: UVec2 = UVec2::new(96, 64);

/// One of two stages built by the same spawns in the same order, so that their entities, mesh
/// handles, texture handles and light indices are the same numbers, while what those numbers
/// stand for differs: a sphere or a cube, a red or a blue checker, a warm spot light from the
/// left or a cold one from the right, each casting a shadow on the floor.
fn stage(variant: usize) -> World {
    let mut world = new_world();
    let object = {
        let mut meshes = world.resource_mut::<MeshStore>();
        let object = meshes.add(if variant == 0 {
            Mesh::uv_sphere(0.8, 24, 12)
        } else {
            Mesh::cube(1.2)
        });
        meshes.add(Mesh::plane(8.0, 1));
        object
    };
    let floor = engine::scene::MeshHandle(object.0 + 1);
    let colour = [[230, 40, 30, 255], [30, 60, 230, 255]][variant];
    let checker = (0..16)
        .map(|i| {
            if (i % 4 + i / 4) % 2 == 0 {
                colour
            } else {
                [250; 4]
            }
        })
        .collect();
    let texture = world
        .resource_mut::<TextureStore>()
        .add(Texture::from_rgba8("checker", 4, 4, checker, AddressMode::Repeat).expect("valid"));
    world.spawn((
        object,
        Material {
            texture: Some(texture),
            ..Material::glossy(Vec3::ONE)
        },
        Transform::from_xyz(0.0, 1.0, 0.0),
    ));
    world.spawn((
        floor,
        Material::matte(Vec3::splat(0.8)),
        Transform::IDENTITY,
    ));
    let (from, light) = [
        (DVec3::new(-3.0, 5.0, 1.0), Vec3::new(1.0, 0.8, 0.6)),
        (DVec3::new(3.5, 4.0, -1.0), Vec3::new(0.6, 0.8, 1.0)),
    ][variant];
    world.spawn((
        SpotLight {
            colour: light,
            intensity: 1.5,
            cone_half_angle: 50f32.to_radians(),
            exponent: 2.0,
            shadows: true,
            ..Default::default()
        },
        Transform::from_translation(from).looking_at(DVec3::ZERO, DVec3::Y),
    ));
    world.spawn((
        Camera::default(),
        Transform::from_xyz(0.5, 3.0, 6.0).looking_at(DVec3::new(0.0, 0.5, 0.0), DVec3::Y),
    ));
    world
}

/// `world` drawn by a new renderer with `settings`: what the shared renderer must give.
fn expected(world: &mut World, settings: RenderSettings) -> image::RgbaImage {
    let mut renderer = support::fresh_renderer();
    renderer.settings = settings;
    renderer.render(world, SIZE).expect("renders")
}

fn assert_identical(what: &str, actual: &image::RgbaImage, expected: &image::RgbaImage) {
    let differing = actual
        .pixels()
        .zip(expected.pixels())
        .filter(|(a, b)| a != b)
        .count();
    assert_eq!(
        differing, 0,
        "{what}: {differing} pixels differ from a new renderer's frame"
    );
}

fn msaa(samples: u32) -> RenderSettings {
    RenderSettings {
        msaa_override: Some(Msaa::new(samples).expect("a known count")),
        ..support::test_settings()
    }
}

/// The failure the README's test command met on a busy machine: one test turned a knob of the
/// shared renderer (MSAA, in `a_frame_drawn_into_a_given_texture_is_the_rendered_frame`) and
/// left it turned, and a test that took the renderer after it drew with 4× MSAA. Whether any
/// test came between depended on how the threads were scheduled. Here the order is fixed:
/// a caller leaves every knob turned and a frame in flight, and the next caller's frame must
/// be a new renderer's.
#[test]
fn a_test_gets_the_shared_renderer_as_new_whatever_the_one_before_left() {
    let mut world = stage(0);
    {
        let mut renderer = support::renderer();
        renderer.settings = RenderSettings {
            instancing: false,
            msaa_override: Some(Msaa::new(4).expect("a known count")),
            clusters: engine::render::ClusterMode::On,
            material_variants: false,
            ..support::test_settings()
        };
        renderer.render_submit(&mut world, SIZE).expect("renders");
    }
    let mut renderer = support::renderer();
    let settings = renderer.settings;
    let shared = renderer.render(&mut world, SIZE).expect("renders");
    drop(renderer);
    assert_identical(
        "after a caller left its knobs",
        &shared,
        &expected(&mut stage(0), support::test_settings()),
    );
    assert_eq!(settings, support::test_settings());
}

/// Two Worlds whose entities, meshes, textures and lights have the same ids, drawn in turn on
/// one renderer, with frames left in flight between them and MSAA changing from frame to
/// frame: every frame is the one a new renderer draws of that World with those settings.
#[test]
fn worlds_sharing_ids_drawn_in_turn_match_a_new_renderers_frames() {
    let settings = [support::test_settings(), msaa(4)];
    let expected: Vec<Vec<image::RgbaImage>> = (0..2)
        .map(|variant| {
            settings
                .iter()
                .map(|&s| expected(&mut stage(variant), s))
                .collect()
        })
        .collect();
    assert_ne!(
        expected[0][0], expected[1][0],
        "the two stages must look different for the test to mean anything"
    );
    let mut worlds = [stage(0), stage(1)];
    let mut renderer = Renderer::new_headless().expect("an adapter");
    let steps = [
        (0, 0),
        (1, 1),
        (0, 1),
        (1, 0),
        (1, 1),
        (0, 0),
        (0, 1),
        (1, 0),
    ];
    for (step, &(variant, samples)) in steps.iter().enumerate() {
        renderer.settings = settings[samples];
        // A frame left in flight (as the window leaves them), then the one read back.
        renderer
            .render_submit(&mut worlds[variant], SIZE)
            .expect("renders");
        let frame = renderer
            .render(&mut worlds[variant], SIZE)
            .expect("renders");
        assert_identical(
            &format!("step {step}: stage {variant}, MSAA setting {samples}"),
            &frame,
            &expected[variant][samples],
        );
    }
}

/// A shadow map kept from an earlier frame is the map a new renderer draws for this one. The
/// maps are kept while their light and casters stay (a camera that moves alone redraws none),
/// so what is drawn into them must not depend on the camera: here the camera comes from far
/// away to near, and the spot light's map, drawn once at the far position, is used near.
#[test]
fn a_shadow_map_kept_from_an_earlier_frame_is_the_one_a_new_renderer_draws() {
    let near = Transform::from_xyz(0.5, 3.0, 6.0).looking_at(DVec3::new(0.0, 0.5, 0.0), DVec3::Y);
    let set_camera = |world: &mut World, transform: Transform| {
        let mut cameras = world.query_filtered::<&mut Transform, With<Camera>>();
        *cameras.single_mut(world).expect("one camera") = transform;
    };
    let mut world = stage(0);
    let mut renderer = support::renderer();
    for far in [1e3, 1e5] {
        set_camera(
            &mut world,
            Transform::from_xyz(0.5, 3.0, far).looking_at(DVec3::new(0.0, 0.5, 0.0), DVec3::Y),
        );
        renderer.render(&mut world, SIZE).expect("renders");
        set_camera(&mut world, near);
        let kept = renderer.render(&mut world, SIZE).expect("renders");
        assert_eq!(
            renderer.stats.shadow_maps_drawn, 0,
            "the camera alone moved: the map is kept"
        );
        let mut fresh_world = stage(0);
        set_camera(&mut fresh_world, near);
        assert_identical(
            &format!("the map drawn with the camera {far} away"),
            &kept,
            &expected(&mut fresh_world, support::test_settings()),
        );
    }
}

/// Every built-in scene drawn many times on one shared renderer by several threads whose
/// calls interleave (each with its own World, settings changing between calls, frames left in
/// flight), while two more threads keep both cores busy: every frame of a scene is the same.
#[test]
fn every_built_in_scene_draws_the_same_frame_under_interleaved_calls_and_load() {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::{Arc, Mutex};
    const THREADS: usize = 3;
    const ROUNDS: usize = 2;
    let size = UVec2::new(64, 36);
    let names: Vec<&str> = engine::scenes::all_built_in().map(|(n, _)| n).collect();
    let busy = Arc::new(AtomicBool::new(true));
    let load: Vec<_> = (0..2)
        .map(|_| {
            let busy = busy.clone();
            std::thread::spawn(move || {
                let mut x = 0u64;
                while busy.load(Ordering::Relaxed) {
                    x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
                }
            })
        })
        .collect();
    let frames: Mutex<Vec<(String, Vec<u8>)>> = Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for thread in 0..THREADS {
            let (names, frames) = (&names, &frames);
            scope.spawn(move || {
                for round in 0..ROUNDS {
                    // Each thread walks the scenes from its own place, so different scenes
                    // meet on the renderer.
                    for i in 0..names.len() {
                        let name = names[(i + thread * 7 + round) % names.len()];
                        let mut world = engine::scenes::build(name).expect("built in");
                        let mut renderer = support::renderer();
                        renderer.settings.msaa_override = Some(Msaa::new(4).expect("known"));
                        renderer.render_submit(&mut world, size).expect("renders");
                        renderer.settings = support::test_settings();
                        let image = renderer.render(&mut world, size).expect("renders");
                        drop(renderer);
                        frames
                            .lock()
                            .expect("no panic while held")
                            .push((name.to_string(), image.into_raw()));
                    }
                }
            });
        }
    });
    busy.store(false, Ordering::Relaxed);
    for thread in load {
        thread.join().expect("the load thread ends");
    }
    let frames = frames.into_inner().expect("no panic while held");
    assert_eq!(frames.len(), THREADS * ROUNDS * names.len());
    for name in &names {
        let of_scene: Vec<&Vec<u8>> = frames
            .iter()
            .filter(|(n, _)| n == name)
            .map(|(_, f)| f)
            .collect();
        let differing = of_scene.iter().filter(|f| **f != of_scene[0]).count();
        assert_eq!(
            differing,
            0,
            "{name}: {differing} of {} frames differ from the first",
            of_scene.len()
        );
    }
}
