//! The engine's examples cannot rot: the README's library snippet is `examples/sphere.rs`'s
//! `main`, line for line, and the snapshot example's check runs here on the test's backend.

mod support;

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
