//! The demos: each plays headless to the same pictures as its goldens at a few frames; the
//! command line renders ranges, GIFs and identical files twice; bad timelines are errors at
//! their line and column.

#[path = "support/scratch.rs"]
mod scratch;
mod support;

use std::path::{Path, PathBuf};
use std::process::Command;

use engine::assets::timeline;
use glam::UVec2;

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
}

/// A fresh folder in the calling test's own (see tests/support/scratch.rs).
fn scratch(name: &str) -> PathBuf {
    scratch::fresh(name)
}

const DEMOS: [&str; 11] = [
    "light_kinds",
    "attenuation",
    "spot_cone",
    "warn_flaps",
    "shininess",
    "tessellation",
    "transparency",
    "harmony",
    "shadows",
    "animated",
    "mirror_floor",
];

#[test]
fn every_demo_matches_its_goldens_at_three_moments() {
    for name in DEMOS {
        let (mut world, timeline) = timeline::load(&repo(&format!("assets/demos/{name}.ron")))
            .unwrap_or_else(|e| panic!("{e}"));
        for (k, fraction) in [0.1, 0.5, 0.9].into_iter().enumerate() {
            timeline.apply(&mut world, timeline.duration * fraction);
            let image = support::renderer()
                .render(&mut world, UVec2::new(160, 90))
                .unwrap();
            support::assert_golden(&format!("demo_{name}_{k}"), &image, support::LIT);
        }
    }
}

#[test]
fn a_demo_changes_over_time() {
    for name in DEMOS {
        let (mut world, timeline) =
            timeline::load(&repo(&format!("assets/demos/{name}.ron"))).unwrap();
        timeline.apply(&mut world, 0.1 * timeline.duration);
        let early = support::renderer()
            .render(&mut world, UVec2::new(96, 54))
            .unwrap();
        timeline.apply(&mut world, 0.9 * timeline.duration);
        let late = support::renderer()
            .render(&mut world, UVec2::new(96, 54))
            .unwrap();
        let changed = early
            .pixels()
            .zip(late.pixels())
            .filter(|(a, b)| a.0 != b.0)
            .count();
        assert!(
            changed > 200,
            "{name}: nothing moves ({changed} pixels changed)"
        );
    }
}

fn game(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_game"))
        .args(args)
        .env("XDG_RUNTIME_DIR", std::env::temp_dir())
        .output()
        .unwrap()
}

#[test]
fn headless_frames_are_the_same_files_twice_and_ranges_split_the_work() {
    let demo = repo("assets/demos/spot_cone.ron");
    let (a, b) = (scratch("twice_a"), scratch("twice_b"));
    for dir in [&a, &b] {
        let out = game(&[
            "demo",
            demo.to_str().unwrap(),
            "--headless",
            "--out",
            dir.to_str().unwrap(),
            "--frames",
            "10..14",
            "--size",
            "64x36",
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    for frame in 10..14 {
        let name = format!("frame_{frame:05}.png");
        let (x, y) = (
            std::fs::read(a.join(&name)).unwrap(),
            std::fs::read(b.join(&name)).unwrap(),
        );
        assert!(x == y, "{name} differs between two runs");
    }
    assert!(
        !a.join("frame_00009.png").exists() && !a.join("frame_00014.png").exists(),
        "frames outside the range were written"
    );
    let gif = scratch("gif").join("demo.gif");
    let out = game(&[
        "demo",
        demo.to_str().unwrap(),
        "--gif",
        gif.to_str().unwrap(),
        "--frames",
        "0..5",
        "--size",
        "48x27",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let decoder = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(
        std::fs::File::open(&gif).unwrap(),
    ))
    .unwrap();
    let frames = image::AnimationDecoder::into_frames(decoder)
        .collect_frames()
        .unwrap();
    assert_eq!(frames.len(), 5);
    let past_the_end = game(&[
        "demo",
        demo.to_str().unwrap(),
        "--headless",
        "--out",
        a.to_str().unwrap(),
        "--frames",
        "170..190",
    ]);
    let stderr = String::from_utf8_lossy(&past_the_end.stderr);
    assert!(
        !past_the_end.status.success() && stderr.contains("the demo has 180"),
        "{stderr}"
    );
}

/// The animated demo split into two shards (each a fresh process starting mid-demo, its
/// clips cross-fading and scrubbing on the demo's own time) writes the same files as one run
/// over all the frames: a pose is a function of the demo's time, not of the frames before it.
#[test]
fn an_animated_demo_sharded_equals_one_run() {
    let demo = repo("assets/demos/animated.ron");
    let render = |dir: &PathBuf, frames: &str| {
        let out = game(&[
            "demo",
            demo.to_str().unwrap(),
            "--headless",
            "--out",
            dir.to_str().unwrap(),
            "--frames",
            frames,
            "--size",
            "64x36",
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    // 88..98 spans the cross-fade into "Wave" at 3 s; 160..170 the scrub after 5.5 s.
    let (whole, parts) = (scratch("animated_whole"), scratch("animated_parts"));
    render(&whole, "88..98");
    render(&whole, "160..170");
    for range in ["93..98", "88..93", "165..170", "160..165"] {
        render(&parts, range);
    }
    let mut differing = 0;
    for frame in (88..98).chain(160..170) {
        let name = format!("frame_{frame:05}.png");
        let (x, y) = (
            std::fs::read(whole.join(&name)).unwrap(),
            std::fs::read(parts.join(&name)).unwrap(),
        );
        assert!(
            x == y,
            "{name}: a shard starting elsewhere drew it differently"
        );
        differing += (x != std::fs::read(whole.join("frame_00088.png")).unwrap()) as usize;
    }
    assert!(
        differing >= 15,
        "the demo should move: {differing} of 20 frames differ from the first"
    );
}

/// Writes a demo beside a copy of the stage scene and returns the load error.
fn demo_error(name: &str, body: &str) -> String {
    let dir = scratch(name);
    std::fs::copy(
        repo("assets/demos/stage.scene.ron"),
        dir.join("stage.scene.ron"),
    )
    .unwrap();
    let path = dir.join(format!("{name}.ron"));
    std::fs::write(&path, body).unwrap();
    match timeline::load(&path) {
        Ok(_) => panic!("{name}: loaded"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_timelines_are_errors_at_their_line_and_column() {
    let out_of_order = "(\n  scene: \"stage.scene.ron\",\n  duration: 4,\n  tracks: [\n    (entity: \"point\", property: Intensity, keys: [(0, 1), (2, 0), (1, 3)]),\n  ],\n)";
    let e = demo_error("out_of_order", out_of_order);
    assert!(
        e.contains("out_of_order.ron:5:") && e.contains("keyframes out of order"),
        "{e}"
    );
    let unknown = "(\n  scene: \"stage.scene.ron\",\n  duration: 4,\n  tracks: [\n    (entity: \"pont\", property: Intensity, keys: [(0, 1)]),\n  ],\n)";
    let e = demo_error("unknown_entity", unknown);
    assert!(
        e.contains("unknown_entity.ron:5:") && e.contains("did you mean \"point\""),
        "{e}"
    );
    let lacking = "(\n  scene: \"stage.scene.ron\",\n  duration: 4,\n  tracks: [\n    (entity: \"point\", property: Exponent, keys: [(0, 1)]),\n  ],\n)";
    let e = demo_error("lacking", lacking);
    assert!(
        e.contains("lacking.ron:5:") && e.contains("needs a spot light"),
        "{e}"
    );
    let typo = "(\n  scene: \"stage.scene.ron\",\n  duraton: 4,\n)";
    let e = demo_error("typo", typo);
    assert!(
        e.contains("typo.ron:3:") && e.contains("did you mean `duration`"),
        "{e}"
    );
}

/// Frames are written on a thread of their own; a write that fails there still stops the run
/// with the file's path, and the frames before it are on disk.
#[test]
fn a_frame_that_cannot_be_written_stops_the_run_and_names_the_file() {
    let out = scratch("blocked");
    // A folder where frame 2 would go: renaming the finished file onto it fails.
    std::fs::create_dir_all(out.join("frame_00002.png").join("inside")).unwrap();
    let output = Command::new(env!("CARGO_BIN_EXE_game"))
        .args(["demo"])
        .arg(repo("assets/demos/light_kinds.ron"))
        .args(["--headless", "--size", "64x36", "--frames", "0..8", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "the run went on:\n{stderr}");
    assert!(
        stderr.contains("cannot write") && stderr.contains("frame_00002.png"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    for frame in [0, 1] {
        assert!(out.join(format!("frame_{frame:05}.png")).is_file());
    }
}

/// A disk that fills mid-render, simulated with a file size limit (`prlimit --fsize`, which
/// a batch scheduler's quota also sets): the frame that does not fit stops the run with an
/// error naming it, exit non-zero, and the frames before it are whole PNGs, byte for byte the
/// unlimited render's. A real full disk gives ENOSPC at the same write (or at its `fsync`);
/// the limit is the one way to make a write fail part way without mounting a filesystem.
#[test]
fn a_disk_that_fills_mid_render_names_the_frame_and_leaves_whole_frames() {
    let render = |out: &Path, limit: Option<u64>| {
        let mut command = match limit {
            Some(bytes) => {
                let mut c = Command::new("prlimit");
                c.arg(format!("--fsize={bytes}"))
                    .arg(env!("CARGO_BIN_EXE_game"));
                c
            }
            None => Command::new(env!("CARGO_BIN_EXE_game")),
        };
        command
            .arg("demo")
            .arg(repo("assets/demos/light_kinds.ron"))
            .args([
                "--headless",
                "--size",
                "64x36",
                "--frames",
                "0..12",
                "--out",
            ])
            .arg(out)
            .output()
            .expect("prlimit runs (util-linux)")
    };
    let whole = scratch("whole");
    let output = render(&whole, None);
    assert!(output.status.success(), "{output:?}");
    let frame = |dir: &Path, n: usize| dir.join(format!("frame_{n:05}.png"));
    let sizes: Vec<u64> = (0..12)
        .map(|n| std::fs::metadata(frame(&whole, n)).unwrap().len())
        .collect();
    // The limit: the largest of the first frames, so that they fit and the first frame
    // larger than all of them (here the frames grow as the lights come up) does not.
    let full_at = (2..12)
        .find(|&k| sizes[k] > *sizes[..k].iter().max().unwrap())
        .unwrap_or_else(|| panic!("no frame outgrows those before it: {sizes:?}"));
    let limit = *sizes[..full_at].iter().max().unwrap();

    let out = scratch("filled");
    let output = render(&out, Some(limit));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "the run went on:\n{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let named = frame(&out, full_at).display().to_string();
    assert!(
        stderr.contains(&format!("stopped at frame {full_at}"))
            && stderr.contains(&named)
            && stderr.contains("file size limit"),
        "the error does not name frame {full_at} and its reason:\n{stderr}"
    );
    for n in 0..full_at {
        assert_eq!(
            std::fs::read(frame(&out, n)).unwrap(),
            std::fs::read(frame(&whole, n)).unwrap(),
            "frame {n} is not the unlimited render's"
        );
        image::open(frame(&out, n)).unwrap_or_else(|e| panic!("frame {n} does not decode: {e}"));
    }
    let left: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n != ".render")
        .collect();
    assert_eq!(
        left.len(),
        full_at,
        "a partial or later frame was left: {left:?}"
    );
}

/// A headless render whose GPU device is lost (destroyed before frame 3 by the hidden
/// `--lose-device-at`, as a driver reset would lose it) exits non-zero saying so and how far
/// it got, without a panic; the frames before it are whole, and the same command run again
/// renders the rest.
#[test]
fn a_lost_device_stops_a_headless_render_with_a_clear_message() {
    let out = scratch("lost");
    let render = |extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_game"))
            .arg("demo")
            .arg(repo("assets/demos/light_kinds.ron"))
            .args(["--headless", "--size", "64x36", "--frames", "0..8", "--out"])
            .arg(&out)
            .args(extra)
            .output()
            .unwrap()
    };
    let output = render(&["--lose-device-at", "3"]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "the run went on:\n{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(
        stderr.contains("the GPU device was lost at frame 3") && stderr.contains("3 of 8 frames"),
        "{stderr}"
    );
    for frame in 0..3 {
        image::open(out.join(format!("frame_{frame:05}.png"))).unwrap();
    }
    assert!(!out.join("frame_00003.png").exists());
    let output = render(&[]);
    assert!(output.status.success(), "{output:?}");
    assert!(out.join("frame_00007.png").is_file());
}
