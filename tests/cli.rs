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
    for mode in ["phong", "gouraud", "flat", "auto"] {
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
        if mode == "auto" {
            assert!(
                stderr.contains("auto shading chose"),
                "auto's choice is not logged:\n{stderr}"
            );
        }
    }
}

#[test]
fn bench_quick_writes_tables_figures_and_plots() {
    let dir = out_dir().join("bench");
    let _ = std::fs::remove_dir_all(&dir);
    let output = game(&["bench", "--quick", "--out", dir.to_str().unwrap()], &[]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    let markdown = std::fs::read_to_string(dir.join("report.md")).expect("report.md");
    for heading in [
        "## The spheres scene",
        "## Tessellation sweep",
        "## Instanced drawing",
    ] {
        assert!(markdown.contains(heading), "report.md lacks {heading:?}");
    }
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap())
            .expect("report.json parses");
    assert!(report["adapter"].as_str().is_some_and(|a| !a.is_empty()));
    let cells = report["cells"].as_array().expect("cells");
    // Quick: 2 spheres scenes and 4 sweep scenes, 5 modes each; 2 instancing, 2 light cells.
    assert_eq!(cells.len(), 6 * 5 + 2 + 2);
    for cell in cells
        .iter()
        .filter(|c| c["mode"] != "floor" && c["group"] != "instancing" && c["group"] != "lights")
    {
        let error = &cell["error"];
        assert!(
            error["interior_max"].as_f64().is_some(),
            "no error figures: {cell}"
        );
        assert!(
            cell["floor_ratio"].as_f64().is_some_and(|r| r > 0.0),
            "no floor ratio: {cell}"
        );
    }
    // Phong is the reference's own model: its error is f32 rounding, far below one level.
    for cell in cells
        .iter()
        .filter(|c| c["mode"] == "phong" && c["error"].is_object())
    {
        let max = cell["error"]["interior_max"].as_f64().unwrap();
        assert!(max < 1e-3, "Phong strays {max} from the reference: {cell}");
    }
    let instanced: Vec<u64> = cells
        .iter()
        .filter(|c| c["group"] == "instancing")
        .map(|c| c["draws"].as_u64().unwrap())
        .collect();
    assert_eq!(
        instanced,
        vec![2, 101],
        "draw calls with and without instancing"
    );
    for plot in [
        "speed_vs_error_spheres.svg",
        "speed_vs_error_tessellation.svg",
    ] {
        let svg = std::fs::read_to_string(dir.join(plot)).expect("a plot");
        assert!(
            svg.starts_with("<svg") && svg.contains("phong"),
            "{plot} is not a plot"
        );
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
