//! What the integration tests share: one renderer per test binary, and golden images.
//!
//! Golden policy (after vello's), as the engine's `snapshot` module implements it for every
//! user: goldens are small PNGs in `tests/goldens/`, rendered on llvmpipe where CI runs. They
//! are rewritten only when `UPDATE_GOLDENS=1` is set; a missing golden fails. On a mismatch
//! the actual, golden and diff images are written under `target/golden-failures/` and their
//! paths printed.

#![allow(
    dead_code,
    reason = "each test binary uses a different part of the support module"
)]

use std::path::PathBuf;
use std::sync::{Mutex, MutexGuard, OnceLock};

use engine::render::{RenderSettings, Renderer};
use engine::snapshot::Snapshot;
use glam::{DVec3, UVec2};
use image::RgbaImage;

/// The settings every test starts from: a new renderer's, with one sample a pixel unless a
/// test asks for MSAA, so that the goldens and tolerances are the same on a GPU (whose
/// default is 4×) as on llvmpipe.
pub fn test_settings() -> RenderSettings {
    engine::snapshot::golden_settings()
}

/// The one renderer of this test binary, handed to one test at a time. Each call gives it
/// with [`test_settings`] and no frame in flight, whatever the test that held it before
/// changed (or left half-changed when it panicked): the tests of a binary run on parallel
/// threads in an order that depends on timing, so a knob left turned by one would change the
/// picture of whichever test came next. No adapter is a failure, never a silent pass.
///
/// Shared rather than one per test because opening a device and compiling its pipelines
/// costs seconds on llvmpipe; what else the renderer keeps between frames (uploaded meshes
/// and textures, shadow maps, targets) is keyed by what it holds, and
/// `tests/determinism.rs` holds its frames to a new renderer's byte for byte.
pub fn renderer() -> MutexGuard<'static, Renderer> {
    static RENDERER: OnceLock<Mutex<Renderer>> = OnceLock::new();
    let mut renderer = RENDERER
        .get_or_init(|| {
            let renderer = Renderer::new_headless()
                .unwrap_or_else(|e| panic!("GPU tests need an adapter and none opened: {e}"));
            eprintln!("tests render on {}", renderer.gpu.describe());
            Mutex::new(renderer)
        })
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    renderer.settings = test_settings();
    renderer
        .finish_frames()
        .expect("the frames an earlier test left in flight finish");
    renderer
}

/// A renderer of its own, with [`test_settings`]: what a frame of the shared one is held to.
pub fn fresh_renderer() -> Renderer {
    let mut renderer = Renderer::new_headless()
        .unwrap_or_else(|e| panic!("GPU tests need an adapter and none opened: {e}"));
    renderer.settings = test_settings();
    renderer
}

pub fn render(world: &mut bevy_ecs::world::World, width: u32, height: u32) -> RgbaImage {
    renderer()
        .render(world, UVec2::new(width, height))
        .expect("render succeeds")
}

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// How far an image may stray from its golden: the engine's snapshot tolerance.
pub use engine::snapshot::Tolerance;

/// The tolerance for lit scenes (its reasons are at [`Tolerance::LIT`]).
pub const LIT: Tolerance = Tolerance::LIT;

/// Compares `actual` with `tests/goldens/NAME.png` through the engine's snapshot API (see the
/// module docs for the policy); a failure panics with the figures and the pictures' paths.
pub fn assert_golden(name: &str, actual: &RgbaImage, tolerance: Tolerance) {
    let snapshot = Snapshot::new(
        workspace()
            .join("tests/goldens")
            .join(format!("{name}.png")),
    )
    .tolerance(tolerance)
    .failures(workspace().join("target/golden-failures"));
    match snapshot.assert_image(actual, None) {
        Ok(outcome) => eprintln!("{outcome}"),
        Err(error) => panic!("{error}"),
    }
}

/// `world` with every top-level entity (camera and lights too) put under one root entity at
/// `offset`: the whole scene moved, as a user would move it.
pub fn moved_as_a_whole(
    mut world: bevy_ecs::world::World,
    offset: DVec3,
) -> bevy_ecs::world::World {
    use bevy_ecs::hierarchy::ChildOf;
    use bevy_ecs::prelude::{Entity, With, Without};
    use engine::scene::Transform;
    let tops: Vec<Entity> = world
        .query_filtered::<Entity, (With<Transform>, Without<ChildOf>)>()
        .iter(&world)
        .collect();
    let root = world.spawn(Transform::from_translation(offset)).id();
    for entity in tops {
        world.entity_mut(entity).insert(ChildOf(root));
    }
    world
}

/// Pixels of `a` and `b` that differ, and the largest difference in levels.
pub fn differing_pixels(a: &RgbaImage, b: &RgbaImage) -> (usize, u8) {
    a.pixels().zip(b.pixels()).fold((0, 0), |(n, max), (p, q)| {
        let worst = (0..3).map(|c| p[c].abs_diff(q[c])).max().unwrap_or(0);
        (n + (worst > 0) as usize, max.max(worst))
    })
}

/// Linear value of an 8-bit sRGB level.
pub fn srgb_to_linear(level: u8) -> f64 {
    let c = level as f64 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}
