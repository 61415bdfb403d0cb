//! `game snapshot` as a CI job runs it: `--update` writes the goldens, a second run holds
//! them, a changed scene fails with its report and JUnit file, and the tolerance file beside
//! the goldens can let the same change pass.

#[path = "support/scratch.rs"]
mod scratch;

#[path = "support/png.rs"]
mod png;

use std::path::Path;
use std::process::{Command, Output};

fn game(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_game"))
        .args(args)
        .env("XDG_RUNTIME_DIR", std::env::temp_dir())
        .env_remove("UPDATE_GOLDENS")
        .output()
        .expect("run game")
}

fn text(output: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    )
}

/// The `<testcase …>…</testcase>` element named `name` in a JUnit file.
fn testcase<'a>(junit: &'a str, name: &str) -> &'a str {
    let start = junit
        .find(&format!("<testcase classname=\"snapshot\" name=\"{name}\""))
        .unwrap_or_else(|| panic!("no testcase {name} in\n{junit}"));
    let end = start
        + junit[start..]
            .find("</testcase>")
            .expect("a closed testcase");
    &junit[start..end]
}

/// The value of `attribute` on the first `element` of a JUnit file.
fn attribute(junit: &str, element: &str, attribute: &str) -> String {
    let start = junit.find(&format!("<{element} ")).expect("the element");
    let tag = &junit[start..start + junit[start..].find('>').unwrap()];
    let key = format!(" {attribute}=\"");
    let value = &tag[tag.find(&key).expect("the attribute") + key.len()..];
    value[..value.find('"').unwrap()].to_string()
}

/// `assets/scenes/spheres.ron` copied into `dir` as `balls.ron`: its path and text.
fn balls(dir: &Path) -> (std::path::PathBuf, String) {
    let scene = dir.join("balls.ron");
    let original = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/scenes/spheres.ron"),
    )
    .unwrap();
    std::fs::write(&scene, &original).unwrap();
    (scene, original)
}

#[test]
fn update_then_hold_then_a_changed_scene_fails_with_its_report() {
    let dir = scratch::test_dir();
    let (scene, original) = balls(&dir);
    let goldens = dir.join("goldens");
    let report = dir.join("report");
    let (scene, goldens_arg, report_arg) = (
        scene.to_str().unwrap(),
        goldens.to_str().unwrap(),
        report.to_str().unwrap(),
    );
    let base = [
        "snapshot",
        scene,
        "sphere-point",
        "--goldens",
        goldens_arg,
        "--size",
        "96x54",
    ];

    let updated = game(&[&base[..], &["--update"]].concat());
    assert!(updated.status.success(), "{}", text(&updated));
    assert!(goldens.join("balls.png").is_file() && goldens.join("sphere-point.png").is_file());

    let held = game(&base);
    assert!(held.status.success(), "{}", text(&held));

    // The balls change colour: that case fails, the other still holds.
    let changed = original.replace("Glossy((0.7, 0.3, 0.2))", "Glossy((0.2, 0.3, 0.7))");
    assert_ne!(
        changed, original,
        "the scene file has the material this test changes"
    );
    std::fs::write(scene, &changed).unwrap();
    let failed = game(&[&base[..], &["--report", report_arg]].concat());
    assert!(!failed.status.success(), "{}", text(&failed));
    assert!(!text(&failed).contains("panicked"), "{}", text(&failed));
    assert!(
        text(&failed).contains("1 of 2 snapshots failed"),
        "{}",
        text(&failed)
    );

    let junit = std::fs::read_to_string(report.join("junit.xml")).unwrap();
    assert_eq!(attribute(&junit, "testsuite", "tests"), "2");
    assert_eq!(attribute(&junit, "testsuite", "failures"), "1");
    assert!(testcase(&junit, "balls").contains("<failure "), "{junit}");
    assert!(
        !testcase(&junit, "sphere-point").contains("<failure"),
        "{junit}"
    );

    let html = std::fs::read_to_string(report.join("index.html")).unwrap();
    for kind in ["golden", "actual", "diff"] {
        for case in ["balls", "sphere-point"] {
            let file = format!("{case}.{kind}.png");
            assert!(
                html.contains(&format!("src=\"{file}\"")),
                "{file} not shown"
            );
            assert!(report.join(&file).is_file(), "{file} not written");
        }
    }
    assert!(html.contains("balls — FAILED"), "{html}");

    // A tolerance beside the goldens that allows the change for that case lets it pass.
    std::fs::write(
        goldens.join("tolerances.ron"),
        r#"{ "balls": (limits: (max_levels: 255, past_level: 0, max_share_past: 1.0)) }"#,
    )
    .unwrap();
    let allowed = game(&base);
    assert!(allowed.status.success(), "{}", text(&allowed));
}

#[test]
fn a_missing_golden_and_a_bad_tolerance_file_are_errors() {
    let dir = scratch::test_dir();
    let goldens = dir.join("goldens");
    std::fs::create_dir_all(&goldens).unwrap();
    let goldens_arg = goldens.to_str().unwrap();
    let missing = game(&[
        "snapshot",
        "sphere-point",
        "--goldens",
        goldens_arg,
        "--size",
        "32x18",
    ]);
    assert!(!missing.status.success());
    assert!(
        text(&missing).contains("sphere-point.png does not exist"),
        "{}",
        text(&missing)
    );
    // Under `game snapshot` the way to write it is named as this command takes it.
    assert!(
        text(&missing).contains("--update (or UPDATE_GOLDENS=1)"),
        "{}",
        text(&missing)
    );
    assert!(
        !goldens.join("sphere-point.png").exists(),
        "a missing golden was written"
    );

    std::fs::write(goldens.join("tolerances.ron"), "{ \"x\": (limits: ()) }").unwrap();
    let bad = game(&["snapshot", "sphere-point", "--goldens", goldens_arg]);
    assert!(!bad.status.success());
    assert!(text(&bad).contains("tolerances.ron:1:"), "{}", text(&bad));
    assert!(!text(&bad).contains("panicked"), "{}", text(&bad));
}

#[test]
fn a_demo_is_held_at_each_time_asked() {
    let dir = scratch::test_dir();
    let goldens = dir.join("goldens");
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/demos/light_kinds.ron");
    let (demo, goldens_arg) = (demo.to_str().unwrap(), goldens.to_str().unwrap());
    let base = [
        "snapshot",
        "--demo",
        demo,
        "--goldens",
        goldens_arg,
        "--size",
        "64x36",
    ];
    let updated = game(&[&base[..], &["--at", "0.5,6", "--update"]].concat());
    assert!(updated.status.success(), "{}", text(&updated));
    let early = std::fs::read(goldens.join("light_kinds-at-0.5s.png")).unwrap();
    let late = std::fs::read(goldens.join("light_kinds-at-6s.png")).unwrap();
    assert_ne!(early, late, "the demo's two moments gave one picture");

    let held = game(&[&base[..], &["--at", "0.5,6"]].concat());
    assert!(held.status.success(), "{}", text(&held));
    let outside = game(&[&base[..], &["--at", "999"]].concat());
    assert!(!outside.status.success());
    assert!(
        text(&outside).contains("outside the demo"),
        "{}",
        text(&outside)
    );
}

/// A review folder as a failing run leaves it, made by hand: one case `a` of 4×4 pictures,
/// its golden in `goldens/`. Returns the folder.
fn review_folder(name: &str) -> std::path::PathBuf {
    let dir = scratch::fresh(name);
    let goldens = dir.join("goldens");
    std::fs::create_dir_all(&goldens).unwrap();
    let picture = |v: u8| image::RgbaImage::from_pixel(4, 4, image::Rgba([v, v, v, 255]));
    picture(10).save(goldens.join("a.png")).unwrap();
    picture(10).save(dir.join("a.golden.png")).unwrap();
    picture(200).save(dir.join("a.actual.png")).unwrap();
    picture(255).save(dir.join("a.diff.png")).unwrap();
    write_manifest(&dir, "a.actual.png");
    dir
}

fn write_manifest(dir: &Path, actual: &str) {
    let manifest = serde_json::json!({
        "version": 1,
        "cases": [{
            "name": "a",
            "golden": dir.join("goldens/a.png"),
            "actual": actual,
            "expected": "a.golden.png",
            "diff": "a.diff.png",
            "breaches": ["pixels: max 190 levels at (0, 0), allowed 2"],
        }],
    });
    std::fs::write(dir.join("review.json"), manifest.to_string()).unwrap();
}

/// `game snapshot --review DIR` without a display (a folder it can read would open a window:
/// that is tests/viewer.rs's): its output.
fn review(dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_game"))
        .args(["snapshot", "--review"])
        .arg(dir)
        .env("XDG_RUNTIME_DIR", std::env::temp_dir())
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .expect("run game")
}

/// Every way a review folder can be broken is an error naming the file, never a panic, and
/// no golden is touched: no manifest, a manifest that is not one (garbage, too large, another
/// version, a name leading out of the folder), and pictures missing, not PNG, declaring a
/// huge size, of another size, or a FIFO (which would block a plain read).
#[test]
fn a_review_folder_with_missing_garbage_or_oversized_files_is_an_error_naming_the_file() {
    let refused = |dir: &Path, expected: &[&str]| {
        let output = review(dir);
        let text = text(&output);
        assert!(!output.status.success(), "{text}");
        assert!(!text.contains("panicked"), "{text}");
        for part in expected {
            assert!(text.contains(part), "{part:?} not in:\n{text}");
        }
        assert_eq!(
            image::open(dir.join("goldens/a.png"))
                .unwrap()
                .to_rgba8()
                .get_pixel(0, 0)
                .0,
            [10, 10, 10, 255],
            "the golden was touched"
        );
    };
    // The folder as the run left it gets as far as the window.
    let dir = review_folder("whole");
    refused(&dir, &["no display"]);

    let dir = review_folder("no-manifest");
    std::fs::remove_file(dir.join("review.json")).unwrap();
    refused(&dir, &["review.json does not exist", "--report"]);

    let dir = review_folder("garbage-manifest");
    std::fs::write(
        dir.join("review.json"),
        "{\"version\": 1, \"cases\": [{\"name\": 3",
    )
    .unwrap();
    refused(&dir, &["review.json is not a review manifest", "line 1"]);

    let dir = review_folder("huge-manifest");
    std::fs::write(dir.join("review.json"), vec![b' '; 5 << 20]).unwrap();
    refused(&dir, &["review.json holds 5242880 bytes; the limit"]);

    let dir = review_folder("other-version");
    let json = std::fs::read_to_string(dir.join("review.json")).unwrap();
    std::fs::write(
        dir.join("review.json"),
        json.replace("\"version\":1", "\"version\":7"),
    )
    .unwrap();
    refused(&dir, &["review.json is a review manifest of version 7"]);

    let dir = review_folder("leading-out");
    write_manifest(&dir, "../a.actual.png");
    refused(&dir, &["\"../a.actual.png\" is not a file name in"]);

    let dir = review_folder("missing-picture");
    std::fs::remove_file(dir.join("a.actual.png")).unwrap();
    refused(&dir, &["a.actual.png does not exist"]);

    let dir = review_folder("not-png");
    std::fs::write(dir.join("a.diff.png"), b"GIF89a not a png").unwrap();
    refused(&dir, &["a.diff.png is not a PNG file"]);

    let dir = review_folder("truncated");
    let bytes = std::fs::read(dir.join("a.actual.png")).unwrap();
    std::fs::write(dir.join("a.actual.png"), &bytes[..bytes.len() / 2]).unwrap();
    refused(&dir, &["a.actual.png: not a readable PNG"]);

    let dir = review_folder("huge-picture");
    std::fs::write(dir.join("a.actual.png"), png::png_header(100_000, 100_000)).unwrap();
    refused(&dir, &["a.actual.png: the image is 100000x100000"]);

    let dir = review_folder("sizes");
    image::RgbaImage::new(5, 4)
        .save(dir.join("a.diff.png"))
        .unwrap();
    refused(&dir, &["a.diff.png is 5x4, but", "a.actual.png is 4x4"]);

    let dir = review_folder("fifo");
    let fifo = dir.join("a.golden.png");
    std::fs::remove_file(&fifo).unwrap();
    let path = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    assert_eq!(unsafe { libc::mkfifo(path.as_ptr(), 0o644) }, 0);
    refused(
        &dir,
        &["a.golden.png is a FIFO (named pipe), not a regular file"],
    );

    // A script is for a review only.
    let script = game(&["snapshot", "default", "--goldens", "g", "--script", "s.txt"]);
    assert!(!script.status.success());
    assert!(
        text(&script).contains("--script s.txt drives a review"),
        "{}",
        text(&script)
    );

    // A manifest that lists nothing (a later run passed) is nothing to review, and no error.
    let dir = review_folder("empty");
    std::fs::write(dir.join("review.json"), "{\"version\": 1, \"cases\": []}").unwrap();
    let output = review(&dir);
    assert!(output.status.success(), "{}", text(&output));
    assert!(
        text(&output).contains("nothing to review"),
        "{}",
        text(&output)
    );
}

/// A failing run leaves the manifest the review reads: the failed case with its golden's
/// absolute path and its pictures beside it, not the passing one; a later run that passes
/// empties it.
#[test]
fn a_failing_run_leaves_a_review_manifest_and_a_passing_run_empties_it() {
    let dir = scratch::test_dir();
    let (scene, original) = balls(&dir);
    let goldens = dir.join("goldens");
    let report = dir.join("report");
    let base = [
        "snapshot",
        scene.to_str().unwrap(),
        "sphere-point",
        "--goldens",
        goldens.to_str().unwrap(),
        "--size",
        "48x27",
        "--report",
        report.to_str().unwrap(),
    ];
    let updated = game(&[&base[..], &["--update"]].concat());
    assert!(updated.status.success(), "{}", text(&updated));
    assert!(
        !report.join("review.json").exists(),
        "an update wrote a manifest"
    );
    std::fs::write(
        &scene,
        original.replace("Glossy((0.7, 0.3, 0.2))", "Glossy((0.2, 0.3, 0.7))"),
    )
    .unwrap();
    let failed = game(&base);
    assert!(!failed.status.success(), "{}", text(&failed));
    assert!(
        text(&failed).contains(&format!("game snapshot --review {}", report.display())),
        "{}",
        text(&failed)
    );
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(report.join("review.json")).unwrap()).unwrap();
    let cases = manifest["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 1, "{manifest}");
    assert_eq!(cases[0]["name"], "balls");
    let golden = Path::new(cases[0]["golden"].as_str().unwrap());
    assert!(
        golden.is_absolute() && golden.ends_with("goldens/balls.png"),
        "{manifest}"
    );
    for kind in ["actual", "expected", "diff"] {
        assert!(
            report.join(cases[0][kind].as_str().unwrap()).is_file(),
            "{manifest}"
        );
    }
    assert!(
        cases[0]["breaches"][0]
            .as_str()
            .unwrap()
            .contains("allowed")
    );

    std::fs::write(&scene, &original).unwrap();
    let passed = game(&base);
    assert!(passed.status.success(), "{}", text(&passed));
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(report.join("review.json")).unwrap()).unwrap();
    assert_eq!(manifest["cases"], serde_json::json!([]), "{manifest}");
}
