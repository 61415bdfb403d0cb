//! The `game` binary as a user runs it: good input renders, bad input is a clear error with a
//! non-zero exit and never a panic.

#[path = "support/scratch.rs"]
mod scratch;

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

/// The calling test's own folder (see tests/support/scratch.rs).
fn out_dir() -> PathBuf {
    scratch::test_dir()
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
        "## Shadows",
        "## MSAA",
        "## A planar mirror",
        "## A curved mirror's environment probe",
    ] {
        assert!(markdown.contains(heading), "report.md lacks {heading:?}");
    }
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap())
            .expect("report.json parses");
    assert!(report["adapter"].as_str().is_some_and(|a| !a.is_empty()));
    let cells = report["cells"].as_array().expect("cells");
    // Quick: 2 spheres scenes and 4 sweep scenes, 5 modes each and Phong twice more (light
    // clusters off and on); 2 instancing, 2 light cells; 2 shadow scenes of 3 rows (off,
    // defaults, nothing moved); one MSAA scene, a row per sample count the adapter has (1
    // and 4 at least); the mirror's 3 paths with and without its reflection; the probe's 3
    // paths, 4 Phong variants and 3 paths with the mirror off.
    let msaa: Vec<&serde_json::Value> = cells.iter().filter(|c| c["group"] == "msaa").collect();
    assert!(msaa.len() >= 2, "MSAA rows: {}", msaa.len());
    assert_eq!(
        cells.len(),
        6 * 7 + 2 + 2 + 2 * 3 + msaa.len() + 2 * 3 + 3 + 4 + 3
    );
    // The probe's rows: corrected against the room, its mirror pixels far closer to the
    // exact rays than with the mirror off or read as if at infinity.
    let probe_mean = |variant: &str| {
        let rows: Vec<f64> = (cells.iter())
            .filter(|c| c["group"] == "probes" && c["variant"] == variant)
            .map(|c| c["error"]["interior_mean_levels"].as_f64().unwrap())
            .collect();
        assert!(!rows.is_empty(), "no probe row {variant:?}");
        rows.into_iter().fold(0.0, f64::max)
    };
    let corrected = probe_mean("probe 256, room");
    assert!(corrected > 0.0, "the probe's rows measure no error");
    assert!(corrected * 10.0 < probe_mean("mirror off"), "{corrected}");
    assert!(
        corrected * 2.0 < probe_mean("probe 256, no room"),
        "{corrected}"
    );
    // The reflection's rows: the mirror pixels' error far below the mirror-off rows'.
    let mirror_max = |variant: &str| {
        (cells.iter())
            .filter(|c| c["group"] == "mirrors" && c["variant"] == variant)
            .map(|c| c["error"]["interior_rmse"].as_f64().unwrap())
            .fold(0.0, f64::max)
    };
    assert!(
        mirror_max("planar reflection") * 10.0 < mirror_max("mirror off"),
        "{} vs {}",
        mirror_max("planar reflection"),
        mirror_max("mirror off")
    );
    let edge = |c: &serde_json::Value| c["msaa"]["edge_mean_levels"].as_f64().unwrap();
    assert_eq!(msaa[0]["msaa"]["samples"], 1);
    for c in &msaa[1..] {
        assert!(
            edge(c) < edge(msaa[0]),
            "MSAA did not lower the edge error: {c} against {}",
            msaa[0]
        );
    }
    let shadows: Vec<&serde_json::Value> =
        cells.iter().filter(|c| c["group"] == "shadows").collect();
    for row in shadows.chunks(3) {
        let drawn = |c: &serde_json::Value| c["shadow"]["maps_drawn"].as_u64().unwrap();
        assert_eq!(drawn(row[0]), 0, "shadows off drew maps: {}", row[0]);
        assert!(drawn(row[1]) > 0, "the defaults drew no map: {}", row[1]);
        assert_eq!(
            drawn(row[2]),
            0,
            "a frame where nothing moved drew maps: {}",
            row[2]
        );
        for c in &row[1..] {
            let wrong = c["shadow"]["figures"]["mismatched"].as_f64().unwrap();
            assert!(wrong < 0.01, "{wrong} of the shadow pixels wrong: {c}");
        }
    }
    for cell in cells.iter().filter(|c| {
        c["mode"] != "floor"
            && c["group"] != "instancing"
            && c["group"] != "lights"
            && c["group"] != "shadows"
            && c["group"] != "msaa"
            && c["group"] != "mirrors"
            && c["group"] != "probes"
    }) {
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
    // Phong is the reference's own model: its error is f32 rounding, far below one level
    // (the mirror's rows measure the reflection's rasterisation, asserted above).
    for cell in cells.iter().filter(|c| {
        c["mode"] == "phong"
            && c["error"].is_object()
            && c["group"] != "shadows"
            && c["group"] != "msaa"
            && c["group"] != "mirrors"
            && c["group"] != "probes"
    }) {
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
    let svg = std::fs::read_to_string(dir.join("speed_vs_error_msaa.svg")).expect("a plot");
    assert!(
        svg.starts_with("<svg") && svg.contains("MSAA"),
        "not an MSAA plot"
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

/// `game bench --only SCENE --modes … --frames N` with `args`; its report.json.
fn aimed_bench(name: &str, args: &[&str]) -> (Output, Option<serde_json::Value>) {
    let dir = out_dir().join(name);
    let _ = std::fs::remove_dir_all(&dir);
    let mut all = vec!["bench", "--out", dir.to_str().unwrap()];
    all.extend(args);
    let output = game(&all, &[]);
    let report = std::fs::read_to_string(dir.join("report.json"))
        .ok()
        .map(|text| serde_json::from_str(&text).expect("report.json parses"));
    (output, report)
}

#[test]
fn bench_only_one_scene_measures_the_floor_and_the_modes_asked_for() {
    let (output, report) = aimed_bench(
        "bench_only",
        &["--only", "spheres:2:1", "--modes", "phong", "--frames", "2"],
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    let report = report.expect("report.json");
    let rows: Vec<(String, String, String, u64)> = report["cells"]
        .as_array()
        .expect("cells")
        .iter()
        .map(|c| {
            (
                c["scene"].as_str().unwrap().to_string(),
                c["mode"].as_str().unwrap().to_string(),
                c["variant"].as_str().unwrap().to_string(),
                c["frames"].as_u64().unwrap(),
            )
        })
        .collect();
    let scene = "spheres N=2 K=1".to_string();
    let row = |mode: &str, variant: &str| (scene.clone(), mode.into(), variant.into(), 2);
    assert_eq!(
        rows,
        vec![
            row("floor", ""),
            row("phong", ""),
            row("phong", "clusters off"),
            row("phong", "clusters on")
        ]
    );
    let profile = if cfg!(debug_assertions) {
        "debug"
    } else {
        "release"
    };
    assert_eq!(report["profile"], profile, "the build profile");
    for field in ["adapter", "backend"] {
        assert!(
            report[field].as_str().is_some_and(|v| !v.is_empty()),
            "report.json lacks {field}: {report}"
        );
    }
    // wgpu's AdapterInfo as it is: GL-llvmpipe leaves `driver` empty and says it all in
    // `driver_info` ("4.5 (Core Profile) Mesa 22.3.6"); lavapipe fills both.
    let (driver, info) = (report["driver"].as_str(), report["driver_info"].as_str());
    assert!(
        driver
            .zip(info)
            .is_some_and(|(d, i)| !(d.is_empty() && i.is_empty())),
        "report.json lacks the driver: {report}"
    );
    let markdown = std::fs::read_to_string(out_dir().join("bench_only/report.md")).unwrap();
    assert!(
        markdown.contains(&format!("Build: {profile}.")),
        "{markdown}"
    );
    assert!(
        markdown.contains("Reproduce: `game bench --only spheres:2:1 --modes phong --frames 2`"),
        "{markdown}"
    );
    assert!(
        !markdown.contains("## Tessellation sweep"),
        "an empty table"
    );
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        stdout.contains("spheres N=2 K=1")
            && stdout.contains("phong")
            && stdout.contains("× floor"),
        "the cells are not printed:\n{stdout}"
    );
}

#[test]
fn bench_only_a_built_in_scene_gets_its_own_table() {
    let (output, report) = aimed_bench(
        "bench_built_in",
        &[
            "--quick",
            "--only",
            "sphere-spot",
            "--modes",
            "flat,gouraud",
            "--frames",
            "1",
        ],
    );
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let report = report.expect("report.json");
    let modes: Vec<&str> = report["cells"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["mode"].as_str().unwrap())
        .collect();
    assert_eq!(modes, ["floor", "flat", "gouraud"]);
    let markdown = std::fs::read_to_string(out_dir().join("bench_built_in/report.md")).unwrap();
    assert!(
        markdown.contains("## Built-in scenes") && markdown.contains("| sphere-spot | gouraud |"),
        "{markdown}"
    );
}

#[test]
fn bad_bench_aims_are_clear_errors() {
    for (args, needle) in [
        (&["--only", "spheres:20"][..], "give spheres:N:K"),
        (&["--only", "spheres:0:8"][..], "N 0 must be 1 to 200"),
        (
            &["--only", "cubes"][..],
            "is not a bench scene: give spheres:N:K",
        ),
        (
            &["--only", "tessellation:64:-3"][..],
            "SHININESS -3 must be above 0",
        ),
        (&["--modes", "phong,smooth"][..], "unknown mode \"smooth\""),
        (&["--frames", "0"][..], "--frames"),
        (
            &["--replot", "--only", "default"][..],
            "cannot be used with",
        ),
    ] {
        let (output, report) = aimed_bench("bench_bad", args);
        assert_clear_error(&output, needle);
        assert!(report.is_none(), "{args:?} wrote a report");
    }
}

/// `--msaa` takes a count MSAA has (3 is refused, naming the counts; a count the adapter
/// lacks is tested in tests/msaa.rs); `--compare` prints the edge figures; `--samples` is
/// 1 to 8 and needs a reference.
#[test]
fn render_takes_msaa_and_compare_reports_edges() {
    let path = out_dir().join("msaa.png");
    let output = game(
        &[
            "render",
            "edge-cube",
            "--msaa",
            "4",
            "--compare",
            "--size",
            "160x120",
            "--out",
            path.to_str().unwrap(),
        ],
        &[],
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    assert!(
        stderr.contains("msaa=4") && stderr.contains("edge") && stderr.contains("4×4 samples"),
        "{stderr}"
    );
    let output = game(
        &["render", "--msaa", "3", "--out", path.to_str().unwrap()],
        &[],
    );
    assert_clear_error(&output, "1, 2, 4 or 8");
    let output = game(
        &[
            "render",
            "--reference",
            "--samples",
            "9",
            "--out",
            path.to_str().unwrap(),
        ],
        &[],
    );
    assert_clear_error(&output, "--samples");
    let output = game(
        &["render", "--samples", "4", "--out", path.to_str().unwrap()],
        &[],
    );
    assert_clear_error(&output, "needs --reference or --compare");
    // A demo's headless frames take --msaa too: the same frame, its edges anti-aliased.
    let frame = |msaa: &str| {
        let dir = out_dir().join(format!("demo_msaa_{msaa}"));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let output = game(
            &[
                "demo",
                "../assets/demos/light_kinds.ron",
                "--headless",
                "--out",
                dir.to_str().unwrap(),
                "--frames",
                "0..1",
                "--size",
                "160x90",
                "--msaa",
                msaa,
            ],
            &[],
        );
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        image::open(dir.join("frame_00000.png"))
            .expect("a frame")
            .to_rgba8()
    };
    let (one, four) = (frame("1"), frame("4"));
    let changed = one
        .pixels()
        .zip(four.pixels())
        .filter(|(a, b)| a != b)
        .count();
    assert!(
        changed > 20 && changed < one.pixels().len() / 4,
        "{changed} pixels changed: MSAA should change the edges, and only them"
    );
}
