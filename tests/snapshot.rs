//! `game snapshot` as a CI job runs it: `--update` writes the goldens, a second run holds
//! them, a changed scene fails with its report and JUnit file, and the tolerance file beside
//! the goldens can let the same change pass.

#[path = "support/scratch.rs"]
mod scratch;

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

#[test]
fn update_then_hold_then_a_changed_scene_fails_with_its_report() {
    let dir = scratch::test_dir();
    let scene = dir.join("balls.ron");
    let original = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/scenes/spheres.ron"),
    )
    .unwrap();
    std::fs::write(&scene, &original).unwrap();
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
