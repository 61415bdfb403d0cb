//! Animation end to end, on the project's own model `assets/models/animated_arm.gltf` (a
//! column skinned to three joints with both influence sets, a flag with a morph target, two
//! clips using every channel path and interpolation) in `assets/scenes/animated.ron`:
//! what the import holds, sampled values and posed vertices against hand-computed ones, the
//! GPU's posed frames against the f64 reference in each shading path and with shadows,
//! bounds that follow the pose, a model far from the origin, and the same time giving the
//! same bytes.
//!
//! Tolerances: the GPU against the reference are today's per-path interior tolerances
//! (tests/accuracy.rs: mean ≤ 0.5, max ≤ 2 levels, FLIP ≤ 0.02) and shadow figures
//! (tests/shadows.rs: ≤ 0.5% mismatched, none past 2 pixels from the exact edge): a posed mesh
//! is drawn by every consumer as any mesh is, so nothing looser is due. Posed positions are
//! held to 1e-5 units of the hand values: they are computed in f64 and stored as f32 in the
//! model's local space (a few units across, so f32 rounding is ~2e-7).

mod support;

use bevy_ecs::prelude::*;
use engine::lighting::ShadingMode;
use engine::metrics::{compare, shadow_comparison};
use engine::reference::render_reference;
use engine::scene::{
    AnimationClips, AnimationPlayer, Camera, Deform, DrawList, GlobalTransform, MeshHandle,
    MeshStore, MorphWeights, Name, Projection, ShadowSettings, Transform, pose_players_at,
};
use glam::{DQuat, DVec3, UVec2};

const SIZE: UVec2 = UVec2::new(200, 150);

fn repo(path: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(path)
}

fn scene() -> World {
    engine::assets::scene_file::load(&repo("assets/scenes/animated.ron")).expect("scene loads")
}

fn posed(clip: &str, time: f64) -> World {
    let mut world = scene();
    pose_players_at(&mut world, Some(clip), time).expect("the clip exists");
    world
}

fn entity_named(world: &mut World, name: &str) -> Entity {
    let mut q = world.query::<(Entity, &Name)>();
    q.iter(world)
        .find(|(_, n)| n.0 == name)
        .map(|(e, _)| e)
        .unwrap_or_else(|| panic!("no entity named {name}"))
}

/// The skinned column's entity (the one whose deform has a skin).
fn arm(world: &mut World) -> Entity {
    let mut q = world.query::<(Entity, &Deform)>();
    q.iter(world)
        .find(|(_, d)| d.skin.is_some())
        .map(|(e, _)| e)
        .expect("a skinned mesh")
}

/// World positions of the arm's posed vertices, with the bind positions they came from.
fn arm_world_vertices(world: &mut World) -> Vec<(glam::Vec3, DVec3)> {
    let arm = arm(world);
    let (handle, bind, global) = {
        let e = world.entity(arm);
        (
            *e.get::<MeshHandle>().unwrap(),
            e.get::<Deform>().unwrap().bind,
            *e.get::<GlobalTransform>().unwrap(),
        )
    };
    let store = world.resource::<MeshStore>();
    let (posed, bind) = (store.get(handle).unwrap(), store.get(bind).unwrap());
    bind.positions
        .iter()
        .zip(&posed.positions)
        .map(|(&b, &p)| (b, global.affine.transform_point3(p.as_dvec3())))
        .collect()
}

#[test]
fn the_import_holds_the_clips_skin_and_morph_target_the_file_writes() {
    let mut world = scene();
    let mut players = world.query::<(&AnimationClips, &AnimationPlayer)>();
    let (clips, player) = players.single(&world).expect("one animated model");
    let summary: Vec<(String, f64, usize)> = clips
        .clips
        .iter()
        .map(|c| (c.name.clone(), c.duration, c.channels.len()))
        .collect();
    assert_eq!(
        summary,
        vec![("Bend".into(), 2.0, 4), ("Wave".into(), 1.5, 3)],
        "clip names, durations (the longest channel) and channel counts"
    );
    assert_eq!(
        (player.clip, player.mode),
        (0, engine::scene::LoopMode::PingPong),
        "the scene file's animation settings"
    );
    let arm = arm(&mut world);
    let deform = world.get::<Deform>(arm).unwrap();
    assert_eq!(deform.skin.as_ref().unwrap().joints.len(), 3);
    // JOINTS_1/WEIGHTS_1 (unsigned shorts, normalised bytes) reach the fifth influence.
    let second_set = deform.data.weights.iter().filter(|w| w[4] > 0.0).count();
    assert!(second_set > 0, "no vertex takes the second influence set");
    for w in &deform.data.weights {
        let sum: f64 = w.iter().map(|&w| w as f64).sum();
        assert!((sum - 1.0).abs() < 1e-6, "weights sum to {sum}");
    }
    let flag = entity_named(&mut world, "flag");
    assert_eq!(
        world.get::<MorphWeights>(flag).unwrap().0,
        vec![0.25],
        "the node's weights win over the mesh's"
    );
}

#[test]
fn sampled_values_match_hand_computed_ones_between_keys() {
    let mut world = posed("Bend", 0.5);
    engine::systems::run_pipeline(&mut world);
    let mid = entity_named(&mut world, "mid");
    let rotation = world.get::<Transform>(mid).unwrap().rotation;
    // LINEAR rotation, 0° → 50° about Z over a second: slerp halfway at 25°.
    let expected = DQuat::from_rotation_z(25f64.to_radians());
    assert!(rotation.angle_between(expected) < 1e-6, "{rotation}");
    // CUBICSPLINE rotation 0° → −70° over 2 s with zero tangents: at u = 0.25 the Hermite
    // basis gives q = 0.84375·q0 + 0.15625·q1, normalised.
    let tip = entity_named(&mut world, "tip");
    let q1 = DQuat::from_rotation_z(-70f64.to_radians());
    let q = (DQuat::IDENTITY * 0.84375 + q1 * 0.15625).normalize();
    let got = world.get::<Transform>(tip).unwrap().rotation;
    assert!(got.angle_between(q) < 1e-6, "{got} against {q}");
    // STEP translation: the first key's value until the second key.
    let base = entity_named(&mut world, "base");
    assert_eq!(
        world.get::<Transform>(base).unwrap().translation,
        DVec3::ZERO
    );
    let flag = entity_named(&mut world, "flag");
    assert_eq!(world.get::<MorphWeights>(flag).unwrap().0, vec![0.5]);

    let mut world = posed("Bend", 1.0);
    engine::systems::run_pipeline(&mut world);
    let base = entity_named(&mut world, "base");
    assert_eq!(
        world.get::<Transform>(base).unwrap().translation,
        DVec3::new(0.3f32 as f64, 0.0, 0.0),
        "STEP takes the key's value (an f32 in the file) at the key"
    );
}

#[test]
fn posed_vertices_are_where_their_joints_carry_them() {
    // "Wave" at 0: the mid joint turned −30° about Z (STEP), the tip at rest. The top
    // vertices weigh on mid and tip alone, whose skin matrices are then equal: they turn
    // −30° about the mid joint's bind place (0, 1.5, 0); the lowest ones weigh on the base
    // alone and stay. The model stands at x = −0.4 in the scene.
    let mut world = posed("Wave", 0.0);
    engine::systems::run_pipeline(&mut world);
    let turn = glam::DMat3::from_rotation_z(-30f64.to_radians());
    let model = DVec3::new(-0.4, 0.0, 0.0);
    let mut checked = (0, 0);
    for (bind, world_position) in arm_world_vertices(&mut world) {
        let bind = bind.as_dvec3();
        let expected = if bind.y == 3.0 {
            checked.0 += 1;
            model + DVec3::new(0.0, 1.5, 0.0) + turn * (bind - DVec3::new(0.0, 1.5, 0.0))
        } else if bind.y < 0.75 {
            checked.1 += 1;
            model + bind
        } else {
            continue;
        };
        assert!(
            (world_position - expected).length() < 1e-5,
            "{bind} posed at {world_position}, expected {expected}"
        );
    }
    assert!(checked.0 >= 8 && checked.1 >= 8, "{checked:?}");
}

#[test]
fn posed_frames_match_the_reference_in_every_path() {
    for (clip, time) in [("Bend", 0.5), ("Bend", 1.7), ("Wave", 1.2)] {
        for mode in ShadingMode::ALL {
            let mut world = posed(clip, time);
            for mut camera in world.query::<&mut Camera>().iter_mut(&mut world) {
                camera.shading = mode.into();
            }
            world.resource_mut::<ShadowSettings>().force = Some(false);
            let gpu = support::render(&mut world, SIZE.x, SIZE.y);
            let reference = render_reference(&mut world, SIZE).expect("reference renders");
            let c = compare(&gpu, &reference);
            eprintln!("{clip} {time} {mode:8} {c}");
            let i = &c.interior;
            assert!(
                i.pixels > 1000,
                "{clip} {time} {mode}: {} interior",
                i.pixels
            );
            assert!(
                i.mean_srgb_levels <= 0.5,
                "{clip} {time} {mode}: mean {}",
                i.mean_srgb_levels
            );
            assert!(
                i.max_srgb_levels <= 2.0,
                "{clip} {time} {mode}: max {}",
                i.max_srgb_levels
            );
            assert!(
                c.flip_interior <= 0.02,
                "{clip} {time} {mode}: FLIP {}",
                c.flip_interior
            );
        }
    }
}

#[test]
fn a_skinned_casters_shadow_follows_its_pose() {
    let size = UVec2::new(320, 240);
    let mut shadowed = Vec::new();
    // One world and one renderer for both poses: the caster did not move, only its pose
    // changed, and its map must be redrawn, not kept.
    let mut world = scene();
    for time in [0.0, 1.0] {
        pose_players_at(&mut world, Some("Bend"), time).expect("the clip exists");
        let shown = support::renderer()
            .render_visibility(&mut world, size)
            .expect("visibility renders");
        let reference = render_reference(&mut world, size).expect("reference renders");
        let figures = shadow_comparison(&shown, &reference).expect("figures compute");
        for f in &figures {
            eprintln!("Bend {time}: {}", engine::metrics::format_shadow_figures(f));
            assert!(
                f.mismatched <= 0.005,
                "Bend {time}: {:.3}% mismatched",
                f.mismatched * 100.0
            );
            assert!(
                f.max_edge_distance <= 2.0,
                "Bend {time}: a mismatch {} pixels from the edge",
                f.max_edge_distance
            );
        }
        let in_shadow = reference
            .visibility
            .iter()
            .zip(&reference.visibility_compared)
            .filter(|(v, c)| *c & 1 != 0 && v[0] < 0.5)
            .count();
        shadowed.push(in_shadow);
    }
    assert!(
        shadowed[0].abs_diff(shadowed[1]) > 200,
        "the exact shadow should move with the pose: {shadowed:?} pixels in shadow"
    );
}

#[test]
fn culling_follows_the_posed_bounds() {
    // An orthographic window left of the upright column, at the height its upper half
    // reaches when "Bend" at 1 s turns the mid joint 50° toward −x.
    let window = |world: &mut World| {
        let mut cameras = world.query::<(&mut Camera, &mut Transform)>();
        for (mut camera, mut transform) in cameras.iter_mut(world) {
            camera.projection = Projection::Orthographic {
                height: 0.6,
                near: 0.1,
                far: 100.0,
            };
            *transform = Transform::from_xyz(-1.3, 2.2, 10.0);
        }
    };
    for (time, drawn) in [(1.0, true), (0.0, false)] {
        let mut world = posed("Bend", time);
        window(&mut world);
        engine::systems::run_pipeline(&mut world);
        let arm = arm(&mut world);
        let listed = world
            .resource::<DrawList>()
            .items
            .iter()
            .any(|i| i.entity == arm);
        assert_eq!(listed, drawn, "Bend at {time}: the arm drawn = {listed}");
        let image = support::render(&mut world, 60, 60);
        let clear = image.get_pixel(0, 0).0;
        let covered = image.pixels().filter(|p| p.0 != clear).count();
        assert_eq!(
            covered > 100,
            drawn,
            "Bend at {time}: {covered} pixels covered"
        );
    }
}

#[test]
fn a_posed_model_far_from_the_origin_renders_as_at_the_origin() {
    let at_origin = support::render(&mut posed("Bend", 1.0), SIZE.x, SIZE.y);
    for offset in [1e6, 1e9] {
        let mut far = support::moved_as_a_whole(posed("Bend", 1.0), DVec3::splat(offset));
        let image = support::render(&mut far, SIZE.x, SIZE.y);
        let (pixels, worst) = support::differing_pixels(&at_origin, &image);
        eprintln!("moved by {offset:e}: {pixels} pixels differ, by up to {worst} levels");
        assert!(
            pixels <= 5 && worst <= 2,
            "moved by {offset:e}: {pixels} pixels differ by up to {worst} levels"
        );
    }
}

#[test]
fn the_same_time_gives_the_same_bytes_however_it_was_reached() {
    let first = support::render(&mut posed("Wave", 0.7), SIZE.x, SIZE.y);
    // Another pose in between, on the same renderer (its kept meshes and maps).
    let _ = support::render(&mut posed("Wave", 1.3), SIZE.x, SIZE.y);
    assert_eq!(
        first,
        support::render(&mut posed("Wave", 0.7), SIZE.x, SIZE.y)
    );

    // A playing clock advanced in steps, and the same clock set at once (a demo's time).
    let mut stepped = scene();
    let mut set = scene();
    for mut player in stepped
        .query::<&mut AnimationPlayer>()
        .iter_mut(&mut stepped)
    {
        player.advance(0.25);
        player.advance(0.25);
        player.advance(0.5);
    }
    engine::scene::set_animation_clock(&mut set, 1.0);
    let (a, b) = (
        support::render(&mut stepped, SIZE.x, SIZE.y),
        support::render(&mut set, SIZE.x, SIZE.y),
    );
    assert_eq!(a, b, "a clock stepped to 1 s and one set to 1 s");
    assert_ne!(a, first, "a different pose gives a different picture");
}

#[test]
fn clips_that_do_not_exist_are_named_errors() {
    let mut world = scene();
    let err = pose_players_at(&mut world, Some("Run"), 0.0).unwrap_err();
    assert!(
        err.contains("\"Run\"") && err.contains("\"Bend\", \"Wave\""),
        "{err}"
    );
    assert!(
        pose_players_at(&mut world, Some("1"), 0.0).is_ok(),
        "clips by number"
    );
    assert!(
        pose_players_at(&mut world, None, f64::NAN)
            .unwrap_err()
            .contains("finite")
    );
    let mut plain = engine::scenes::default_scene();
    let err = pose_players_at(&mut plain, Some("Bend"), 0.0).unwrap_err();
    assert!(err.contains("no animation clips"), "{err}");
}

/// The glTF samples other tools wrote (`../shared/gltf-samples`, beside the project and not
/// in it): each animated one posed at several times of each clip, the GPU against the
/// reference in every path. Ignored by a plain `cargo test` (the project's tests do not need
/// the folder); `.ci/run` runs it with `--ignored` where the folder exists.
///
/// Tolerance: mean ≤ 0.5 sRGB levels and linear max ≤ 1e-2 over interior pixels; the
/// untextured samples also max ≤ 2 levels as above. The Fox is textured, and llvmpipe filters
/// a magnified texture with 8-bit bilinear weights: its dark texels (the legs) turn a linear
/// error of at most 6.5e-3 into up to 5 sRGB levels at 1280×960, the same in the bind pose as
/// in any other (GPU and reference draw the same posed vertices), so the levels' max does not
/// measure the pose there.
#[test]
#[ignore = "needs ../shared/gltf-samples; .ci/run runs it where the folder exists"]
fn the_animated_samples_match_the_reference_at_several_times() {
    let samples = repo("../shared/gltf-samples");
    assert!(samples.is_dir(), "no {}", samples.display());
    let files = [
        "bevy/Fox.glb",
        "khronos-animated/SimpleSkin/SimpleSkin.gltf",
        "khronos-animated/RiggedSimple/RiggedSimple.gltf",
        "khronos-animated/BoxAnimated/BoxAnimated.gltf",
        "khronos-animated/AnimatedTriangle/AnimatedTriangle.gltf",
        "khronos-animated/SimpleMorph/SimpleMorph.gltf",
    ];
    for file in files {
        let path = samples.join(file);
        let clips: Vec<(String, f64)> = {
            let mut world = engine::assets::gltf::load_world(&path).expect("the sample loads");
            let mut q = world.query::<&AnimationClips>();
            let clips = q.single(&world).expect("one animated model");
            clips
                .clips
                .iter()
                .map(|c| (c.name.clone(), c.duration))
                .collect()
        };
        for (clip, duration) in clips {
            for share in [0.2, 0.55, 0.9] {
                let time = duration * share;
                for mode in ShadingMode::ALL {
                    let mut world = engine::assets::gltf::load_world(&path).unwrap();
                    pose_players_at(&mut world, Some(&clip), time).unwrap();
                    for mut camera in world.query::<&mut Camera>().iter_mut(&mut world) {
                        camera.shading = mode.into();
                    }
                    let gpu = support::render(&mut world, SIZE.x, SIZE.y);
                    let reference = render_reference(&mut world, SIZE).unwrap();
                    let c = compare(&gpu, &reference);
                    let i = &c.interior;
                    eprintln!("{file} {clip} @{time:.2} {mode}: {c}");
                    let textured = file.ends_with("Fox.glb");
                    // Flat shading makes every face its own surface: a finely cut model
                    // (RiggedSimple's 188 triangles) has few pixels inside one.
                    let least = if mode == ShadingMode::Flat { 1 } else { 100 };
                    assert!(
                        i.pixels >= least,
                        "{file} {clip} @{time}: {} interior",
                        i.pixels
                    );
                    assert!(
                        i.mean_srgb_levels <= 0.5
                            && i.max_linear <= 1e-2
                            && (textured || i.max_srgb_levels <= 2.0),
                        "{file} {clip} @{time} {mode}: mean {} max {} levels, {} linear",
                        i.mean_srgb_levels,
                        i.max_srgb_levels,
                        i.max_linear
                    );
                }
            }
        }
    }
}

#[test]
fn a_demo_plays_stops_scrubs_and_cross_fades_clips_on_its_own_time() {
    let (mut world, timeline) =
        engine::assets::timeline::load(&repo("assets/demos/animated.ron")).expect("demo loads");
    let arm_model = world
        .resource::<engine::assets::scene_file::FileEntities>()
        .0["arm"];
    let player = |world: &mut World, t: f64| {
        timeline.apply(world, t);
        *world.get::<AnimationPlayer>(arm_model).unwrap()
    };
    // "Bend" from 0 s, playing: its time is the demo's.
    let p = player(&mut world, 1.25);
    assert_eq!(
        (p.clip, p.playing, p.time(), p.blend_now()),
        (0, true, 1.25, None)
    );
    // 3.25 s: "Wave" a quarter second in, "Bend" fading out, half way.
    let p = player(&mut world, 3.25);
    assert_eq!((p.clip, p.time()), (1, 0.25));
    let (from, from_time, weight) = p.blend_now().expect("fading");
    assert_eq!(from, 0);
    assert!((from_time - 3.25).abs() < 1e-12 && (weight - 0.5).abs() < 1e-12);
    // Stopped at 5 s where "Wave" was (2 s in), held after.
    let p = player(&mut world, 5.3);
    assert_eq!((p.clip, p.playing, p.time()), (1, false, 2.0));
    // Scrubbed: "Bend" from 0 to 2 s of its time between 5.5 and 7.5.
    let p = player(&mut world, 6.5);
    assert_eq!((p.clip, p.playing, p.time()), (0, false, 1.0));
    // The same time, reached from anywhere, is the same picture.
    timeline.apply(&mut world, 6.5);
    let first = support::render(&mut world, 96, 54);
    timeline.apply(&mut world, 3.25);
    let _ = support::render(&mut world, 96, 54);
    timeline.apply(&mut world, 6.5);
    assert_eq!(first, support::render(&mut world, 96, 54));
}
