//! The `game` binary as a user runs it: good input renders, bad input is a clear error with a
//! non-zero exit and never a panic.

use std::path::PathBuf;
use std::process::{Command, Output};

fn game(args: &[&str], envs: &[(&str, &str)]) -> Output {
    let mut command = Command::new(env!("CARGO_BIN_EXE_game"));
    command
        .args(args)
        .env("XDG_RUNTIME_DIR", std::env::temp_dir());
    for (k, v) in envs {
        command.env(k, v);
    }
    command.output().expect("run game")
}

fn out_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Fails unless the command failed with a message containing `needle` and no panic.
fn assert_clear_error(output: &Output, needle: &str) {
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        !output.status.success(),
        "expected failure, got success; stderr:\n{stderr}"
    );
    assert!(!stderr.contains("panicked"), "panicked:\n{stderr}");
    assert!(
        stderr.contains(needle),
        "stderr lacks {needle:?}:\n{stderr}"
    );
}

#[test]
fn render_writes_a_png_of_the_requested_size_in_each_mode() {
    for mode in ["phong", "gouraud", "flat"] {
        let path = out_dir().join(format!("default_{mode}.png"));
        let _ = std::fs::remove_file(&path);
        let output = game(
            &[
                "render",
                "--mode",
                mode,
                "--size",
                "96x54",
                "--out",
                path.to_str().unwrap(),
            ],
            &[],
        );
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(
            stderr.contains("using GPU adapter"),
            "the adapter is not logged:\n{stderr}"
        );
        let image = image::open(&path).expect("a readable PNG");
        assert_eq!((image.width(), image.height()), (96, 54));
    }
}

#[test]
fn unknown_mode_is_an_error() {
    assert_clear_error(
        &game(&["render", "--mode", "smooth"], &[]),
        "unknown shading mode",
    );
}

#[test]
fn zero_and_malformed_sizes_are_errors() {
    assert_clear_error(&game(&["render", "--size", "0x0"], &[]), "at least 1");
    assert_clear_error(&game(&["render", "--size", "big"], &[]), "WIDTHxHEIGHT");
}

#[test]
fn size_beyond_the_adapter_limit_is_an_error() {
    let out = out_dir().join("huge.png");
    assert_clear_error(
        &game(
            &[
                "render",
                "--size",
                "100000x8",
                "--out",
                out.to_str().unwrap(),
            ],
            &[],
        ),
        "is not allowed",
    );
}

#[test]
fn unwritable_output_path_is_an_error() {
    assert_clear_error(
        &game(
            &[
                "render",
                "--size",
                "8x8",
                "--out",
                "/nonexistent-dir/scene.png",
            ],
            &[],
        ),
        "cannot write /nonexistent-dir/scene.png",
    );
}

#[test]
fn unknown_scene_is_an_error_listing_the_built_in_ones() {
    assert_clear_error(
        &game(&["render", "no-such-scene"], &[]),
        "or a built-in scene (default, highlight",
    );
}

#[test]
fn no_adapter_says_what_to_install() {
    // Metal does not exist on Linux, so this backend choice finds no adapter at all.
    assert_clear_error(
        &game(&["render", "--size", "8x8"], &[("WGPU_BACKEND", "metal")]),
        "mesa-vulkan-drivers",
    );
}
