//! What the integration tests share: one renderer per test binary, and golden images.
//!
//! Golden policy (after vello's): goldens are small PNGs in `tests/goldens/`, rendered on
//! llvmpipe where CI runs. They are rewritten only when `UPDATE_GOLDENS=1` is set; a missing
//! golden fails. On a mismatch the actual, expected and diff images are written under
//! `target/golden-failures/` and their paths printed.

#![allow(
    dead_code,
    reason = "each test binary uses a different part of the support module"
)]

use std::path::PathBuf;
use std::sync::{Mutex, MutexGuard, OnceLock};

use engine::render::{RenderSettings, Renderer};
use glam::{DVec3, UVec2};
use image::RgbaImage;

/// The settings every test starts from: a new renderer's, with one sample a pixel unless a
/// test asks for MSAA, so that the goldens and tolerances are the same on a GPU (whose
/// default is 4×) as on llvmpipe.
pub fn test_settings() -> RenderSettings {
    RenderSettings {
        default_msaa: Some(engine::scene::Msaa::OFF),
        ..RenderSettings::default()
    }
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

/// How far an image may stray from its golden, per 8-bit sRGB channel.
#[derive(Clone, Copy, Debug)]
pub struct Tolerance {
    /// No channel may differ by more than this.
    pub max: u8,
    /// Channels differing by more than 1 level, as a share of all channels.
    pub over_one_fraction: f64,
}

/// The tolerance for lit scenes. Lavapipe and GL-llvmpipe compile the same WGSL through
/// different front ends and may round the last bit differently: measured on the default scene
/// at 320×180 (goldens from lavapipe, compared on GL), the largest difference was 1 level and
/// no channel differed by more than 1. We allow 2 levels, and over-1 differences on at most
/// 0.05% of channels (about 90 of 172 800), to absorb a driver update; a wrong light, material
/// or mode changes thousands of channels by tens of levels.
pub const LIT: Tolerance = Tolerance {
    max: 2,
    over_one_fraction: 0.0005,
};

/// Compares `actual` with `tests/goldens/NAME.png`; see the module docs for the policy.
pub fn assert_golden(name: &str, actual: &RgbaImage, tolerance: Tolerance) {
    let path = workspace()
        .join("tests/goldens")
        .join(format!("{name}.png"));
    if std::env::var_os("UPDATE_GOLDENS").is_some_and(|v| v == "1") {
        actual.save(&path).expect("write golden");
        eprintln!("updated golden {}", path.display());
        return;
    }
    let expected = match image::open(&path) {
        Ok(img) => img.to_rgba8(),
        Err(e) => panic!(
            "golden {} is missing or unreadable ({e}); render it on llvmpipe with \
             `UPDATE_GOLDENS=1 cargo test`, look at it, and commit it",
            path.display()
        ),
    };
    assert_eq!(
        actual.dimensions(),
        expected.dimensions(),
        "golden {name}: size differs"
    );
    let mut diff = RgbaImage::new(actual.width(), actual.height());
    let (mut max, mut over_one, mut sum) = (0u8, 0usize, 0u64);
    for ((a, e), d) in actual
        .pixels()
        .zip(expected.pixels())
        .zip(diff.pixels_mut())
    {
        let mut worst = 0u8;
        for c in 0..3 {
            let delta = a[c].abs_diff(e[c]);
            worst = worst.max(delta);
            over_one += (delta > 1) as usize;
            sum += delta as u64;
        }
        max = max.max(worst);
        let v = worst.saturating_mul(32);
        *d = image::Rgba([v, if worst > tolerance.max { 0 } else { v }, 0, 255]);
    }
    let channels = (actual.width() * actual.height() * 3) as usize;
    let fraction = over_one as f64 / channels as f64;
    let mean = sum as f64 / channels as f64;
    if max > tolerance.max || fraction > tolerance.over_one_fraction {
        let dir = workspace().join("target/golden-failures");
        std::fs::create_dir_all(&dir).expect("create target/golden-failures");
        let file = |kind: &str| dir.join(format!("{name}.{kind}.png"));
        actual.save(file("actual")).expect("write actual");
        expected.save(file("expected")).expect("write expected");
        diff.save(file("diff")).expect("write diff");
        panic!(
            "golden {name} differs: max {max} levels (allowed {}), {:.4}% of channels over 1 level \
             (allowed {:.4}%), mean {mean:.4} levels\n  actual:   {}\n  expected: {}\n  diff:     {}",
            tolerance.max,
            fraction * 100.0,
            tolerance.over_one_fraction * 100.0,
            file("actual").display(),
            file("expected").display(),
            file("diff").display(),
        );
    }
    eprintln!(
        "golden {name}: max {max} levels, {:.4}% over 1, mean {mean:.4}",
        fraction * 100.0
    );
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
