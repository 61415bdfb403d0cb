//! The engine's examples cannot rot: the README's library snippet is `examples/sphere.rs`'s
//! `main`, line for line, and the quick examples' work runs here on the test's backend (their
//! `main`s only add file names and printing; CI builds every example).

mod support;

#[path = "support/scratch.rs"]
mod scratch;

#[path = "../engine/examples/animate.rs"]
#[expect(
    dead_code,
    reason = "the example's main is for `cargo run`; the test calls its run"
)]
mod animate_example;
#[path = "../engine/examples/reference.rs"]
#[expect(
    dead_code,
    reason = "the example's main is for `cargo run`; the test calls its run"
)]
mod reference_example;
#[path = "../engine/examples/snapshot.rs"]
#[expect(
    dead_code,
    reason = "the example's main is for `cargo run`; the test calls its check"
)]
mod snapshot_example;

use std::path::Path;

fn read(path: &str) -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path))
        .unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// The lines of the ```rust block under `heading`, trimmed.
fn snippet(markdown: &str, heading: &str) -> Vec<String> {
    let section = &markdown[markdown.find(heading).expect("the heading")..];
    let start = section.find("```rust\n").expect("a rust block") + "```rust\n".len();
    let end = start + section[start..].find("```").expect("a closed block");
    section[start..end]
        .lines()
        .map(|l| l.trim().to_string())
        .collect()
}

#[test]
fn the_readme_snippet_is_the_sphere_example() {
    let readme = snippet(&read("README.md"), "## Using the engine");
    let example = read("engine/examples/sphere.rs");
    let body = &example[example.find("fn main()").expect("a main")..];
    let body: Vec<String> = body
        .lines()
        .skip(1)
        .map(|l| l.trim().to_string())
        .take_while(|l| l != "Ok(())")
        .collect();
    assert_eq!(
        readme, body,
        "README.md's snippet and examples/sphere.rs differ"
    );
}

#[test]
fn the_snapshot_example_holds_its_golden() {
    let outcome =
        snapshot_example::check(&mut support::renderer()).unwrap_or_else(|e| panic!("{e}"));
    assert!(outcome.figures.is_some(), "{outcome}");
}

#[test]
fn the_animate_example_writes_frames_that_turn() {
    let dir = scratch::test_dir();
    let written = animate_example::run(&mut support::renderer(), &dir, 6, glam::UVec2::new(64, 36))
        .unwrap_or_else(|e| panic!("{e}"));
    // Six frames: 60° apart (a cube turned by 90° looks as it did).
    assert_eq!(written.len(), 6);
    let frame = |i: usize| image::open(&written[i]).unwrap().to_rgba8();
    assert!(
        support::differing_pixels(&frame(0), &frame(1)).0 > 0,
        "the cube did not turn"
    );
}

#[test]
fn the_reference_example_measures_the_gpu_close_to_the_reference() {
    let (gpu, reference, comparison) =
        reference_example::run(&mut support::renderer(), glam::UVec2::new(160, 90))
            .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(gpu.dimensions(), reference.dimensions());
    // The GPU against the f64 reference of the same shading path: most of the interior within
    // a level (a changed material between the two fails this).
    assert!(comparison.interior.pixels > 1_000, "{comparison}");
    assert!(comparison.interior.p99_srgb_levels < 2.0, "{comparison}");
    assert!((comparison.peak_ratio - 1.0).abs() < 0.02, "{comparison}");
}
