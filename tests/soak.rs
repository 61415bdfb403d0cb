//! Hours without growth, the headless half: a demo rendered 20 times in one process, each
//! time loaded anew (as a render service would take job after job) on one renderer, keeps the
//! process's resident set and the device's buffers and textures flat after the first passes.
//! Alone in its test binary: the resident set is the whole process's, and another test's
//! thread would move it. The viewer's half is `tests/viewer.rs`
//! `a_demo_played_for_long_with_the_panels_toggled_keeps_memory_flat`.
//!
//! Short form (this test, in CI): frames 0..24 of `light_kinds` at 160×90, 20 passes. Long
//! form: `SOAK_LONG=1 cargo test -p game --test soak -- --nocapture` renders every
//! frame (240) at 640×360, 20 passes (docs/RELIABILITY.md has its figures).

use std::path::Path;

use engine::memory::MemoryFigures;
use engine::render::Renderer;
use glam::UVec2;

/// Passes before the figures must hold still: the first makes the pipelines and the caches'
/// entries (shadow maps, meshes, targets), the second shows the caches reused rather than
/// grown (a cache keyed by something a new World renumbers would grow here).
const WARM_UP_PASSES: usize = 2;

/// The resident set may grow this much after the warm-up: allocator slack (blocks freed and
/// reused, not always returned to the system). A leak of one 160×90 frame's pixels (56 KiB)
/// a frame would be 26 MiB over the short form's 18 × 24 frames, of a World's meshes a pass
/// several MiB.
const RESIDENT_SLACK: i64 = 8 << 20;

#[test]
fn a_demo_rendered_twenty_times_in_one_process_keeps_memory_flat() {
    let long = std::env::var_os("SOAK_LONG").is_some();
    let (frames, size) = match long {
        true => (None, UVec2::new(640, 360)),
        false => (Some(24), UVec2::new(160, 90)),
    };
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/demos/light_kinds.ron");
    let mut renderer = Renderer::new_headless().expect("an adapter (llvmpipe will do)");
    let mut samples: Vec<MemoryFigures> = Vec::new();
    for _ in 0..20 {
        let (mut world, timeline) = engine::assets::timeline::load(&demo).unwrap();
        let count = frames.unwrap_or(timeline.frame_count());
        for frame in 0..count {
            timeline.apply(&mut world, frame as f64 / timeline.fps as f64);
            renderer.render(&mut world, size).unwrap();
        }
        drop(world);
        samples.push(MemoryFigures::settled(&renderer.gpu.device));
    }
    let lines: Vec<String> = samples
        .iter()
        .enumerate()
        .map(|(pass, m)| {
            format!(
                "pass {pass}: resident {:.1} MiB, GPU {} buffers {} textures {} bind groups, {:.2} MiB; allocator {:?} of {:?} bytes",
                m.resident_bytes.unwrap_or(0) as f64 / 1048576.0,
                m.gpu_buffers,
                m.gpu_textures,
                m.gpu_bind_groups,
                m.gpu_bytes() as f64 / 1048576.0,
                m.allocator_allocated_bytes,
                m.allocator_reserved_bytes,
            )
        })
        .collect();
    let figures = lines.join("\n");
    println!("{figures}");
    let warm = samples[WARM_UP_PASSES - 1];
    for (pass, m) in samples.iter().enumerate().skip(WARM_UP_PASSES) {
        let gpu = |m: &MemoryFigures| {
            (
                m.gpu_buffers,
                m.gpu_textures,
                m.gpu_bind_groups,
                m.gpu_buffer_bytes,
                m.gpu_texture_bytes,
                m.allocator_allocated_bytes,
                m.allocator_reserved_bytes,
            )
        };
        assert_eq!(
            gpu(m),
            gpu(&warm),
            "the device's figures moved at pass {pass}:\n{figures}"
        );
        let (Some(now), Some(then)) = (m.resident_bytes, warm.resident_bytes) else {
            continue; // no /proc: the GPU figures are what is checked
        };
        let growth = now as i64 - then as i64;
        assert!(
            growth <= RESIDENT_SLACK,
            "the resident set grew {:.1} MiB by pass {pass}:\n{figures}",
            growth as f64 / 1048576.0
        );
    }
}
