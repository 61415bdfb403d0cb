//! The viewer as a person uses it: a real window under Xvfb, driven by an input script, its
//! screenshots checked. Needs `xvfb-run` (Debian's xvfb), so it is ignored by a plain
//! `cargo test` and run by CI with `--ignored` (see .ci/run). What the viewer did is read from
//! its event record (`--events`), not from its log, whose wording is for people.

#[path = "support/scratch.rs"]
mod scratch;

use std::path::{Path, PathBuf};
use std::process::Command;

/// The calling test's own folder (see tests/support/scratch.rs).
fn dir() -> PathBuf {
    scratch::test_dir()
}

/// The viewer's event record: one JSON object a line, `event` naming its kind.
struct Events(Vec<serde_json::Value>);

impl Events {
    /// Reads the record the viewer wrote to `path`.
    fn read(path: &Path) -> Self {
        let text = std::fs::read_to_string(path)
            .unwrap_or_else(|e| panic!("the event record {}: {e}", path.display()));
        Self(
            text.lines()
                .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{l:?}: {e}")))
                .collect(),
        )
    }

    /// The events of one kind, in order.
    fn of(&self, kind: &str) -> Vec<&serde_json::Value> {
        self.0.iter().filter(|e| e["event"] == kind).collect()
    }

    /// The one event of this kind.
    fn one(&self, kind: &str) -> &serde_json::Value {
        match self.of(kind)[..] {
            [event] => event,
            _ => panic!("not one {kind} event in {self:?}"),
        }
    }

    /// The values a setting took, in order.
    fn values_of(&self, setting: &str) -> Vec<&str> {
        self.of("setting")
            .into_iter()
            .filter(|e| e["setting"] == setting)
            .map(|e| e["value"].as_str().unwrap())
            .collect()
    }

    /// The text of a field of an event.
    fn text<'a>(event: &'a serde_json::Value, field: &str) -> &'a str {
        event[field]
            .as_str()
            .unwrap_or_else(|| panic!("{event} has no text {field}"))
    }
}

impl std::fmt::Debug for Events {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for e in &self.0 {
            writeln!(f, "{e}")?;
        }
        Ok(())
    }
}

/// `--events FILE` for a record in the calling test's folder, and that file.
fn events_arg(name: &str) -> ([String; 2], PathBuf) {
    let path = dir().join(name);
    let _ = std::fs::remove_file(&path);
    (["--events".into(), path.display().to_string()], path)
}

/// Runs `game view ARGS` under Xvfb with `script`; what it recorded.
fn view(script: &str, args: &[&str]) -> Events {
    view_under(&[], script, args).0
}

/// [`view`] with the viewer started by `wrapper` (`prlimit …`, `setpriv …`); also its log.
fn view_under(wrapper: &[&str], script: &str, args: &[&str]) -> (Events, String) {
    let script_path = dir().join("script.txt");
    std::fs::write(&script_path, script).unwrap();
    let (events, events_path) = events_arg("events.jsonl");
    let output = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x720x24"])
        .args(wrapper)
        .args([env!("CARGO_BIN_EXE_game"), "view", "--script"])
        .arg(&script_path)
        .args(events)
        .args(args)
        .env("XDG_RUNTIME_DIR", std::env::temp_dir())
        .output()
        .expect("xvfb-run runs (install Debian's xvfb)");
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert!(output.status.success(), "the viewer failed:\n{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let events = Events::read(&events_path);
    assert!(events.of("error").is_empty(), "{events:?}");
    (events, stderr)
}

fn shot(name: &str) -> image::RgbaImage {
    image::open(dir().join(name))
        .unwrap_or_else(|e| panic!("screenshot {name}: {e}"))
        .to_rgba8()
}

/// Pixels that are neither black nor the default scene's clear colour.
fn scene_pixels(image: &image::RgbaImage) -> usize {
    image
        .pixels()
        .filter(|p| p[0].max(p[1]).max(p[2]) > 60)
        .count()
}

/// The brightest pixel (sum of channels) inside a box.
fn brightest(image: &image::RgbaImage, x0: u32, y0: u32, x1: u32, y1: u32) -> u32 {
    (y0..y1)
        .flat_map(|y| (x0..x1).map(move |x| (x, y)))
        .map(|(x, y)| {
            let p = image.get_pixel(x, y);
            p[0] as u32 + p[1] as u32 + p[2] as u32
        })
        .max()
        .unwrap()
}

#[test]
#[ignore = "opens a window: needs xvfb-run (Debian xvfb); CI runs it with --ignored"]
fn shadows_switch_off_and_show_their_debug_view_in_a_real_window() {
    let d = dir();
    let p = |n: &str| d.join(n).display().to_string();
    // H: the scene's shadows → from every light → none → the scene's again; M: the debug
    // view.
    let script = format!(
        "0 screenshot {}\n1 key H press\n2 key H press\n3 screenshot {}\n4 key H press\n5 key M press\n6 screenshot {}\n7 quit\n",
        p("shadows.png"),
        p("off.png"),
        p("debug.png")
    );
    let events = view(&script, &[]);
    assert_eq!(
        events.values_of("shadows"),
        ["from every light", "off", "as the scene has them"]
    );
    assert_eq!(events.values_of("shadow_debug"), ["true"]);
    let (shadows, off, debug) = (shot("shadows.png"), shot("off.png"), shot("debug.png"));
    let sum = |p: &image::Rgba<u8>| p[0] as i32 + p[1] as i32 + p[2] as i32;
    // Switched off, the floor under the spheres lights up where their shadows were.
    let lit_up = shadows
        .pixels()
        .zip(off.pixels())
        .filter(|(a, b)| sum(b) > sum(a) + 30)
        .count();
    assert!(lit_up > 2_000, "shadows off lit up only {lit_up} pixels");
    // The debug view: the sun's nearest cascade tints the floor red (it is the default
    // scene's first shadow-casting light).
    let red = debug
        .pixels()
        .filter(|p| p[0] as i32 > p[1] as i32 + 25 && p[0] as i32 > p[2] as i32 + 25)
        .count();
    assert!(red > 50_000, "the debug view shows {red} red-tinted pixels");
}

#[test]
#[ignore = "opens a window: needs xvfb-run (Debian xvfb); CI runs it with --ignored"]
fn walking_switching_modes_and_inspecting_in_a_real_window() {
    let d = dir();
    let p = |n: &str| d.join(n).display().to_string();
    let script = format!(
        "0 screenshot {}\n1 key W down\n40 key W up\n41 screenshot {}\n42 key 2 press\n43 screenshot {}\n44 key 1 press\n45 click 640 400\n46 screenshot {}\n47 quit\n",
        p("start.png"),
        p("walked.png"),
        p("gouraud.png"),
        p("inspect.png")
    );
    let events = view(&script, &[]);
    let (start, walked, gouraud, inspect) = (
        shot("start.png"),
        shot("walked.png"),
        shot("gouraud.png"),
        shot("inspect.png"),
    );
    assert_eq!(start.dimensions(), (1280, 720));
    // The scene shows: not black, not only the clear colour.
    assert!(
        scene_pixels(&start) > 100_000,
        "the first frame shows little ({} px)",
        scene_pixels(&start)
    );
    // Walking forward brings the spheres closer: the centre of the view changes and the
    // objects cover more of it.
    let changed = start
        .pixels()
        .zip(walked.pixels())
        .filter(|(a, b)| a.0 != b.0)
        .count();
    assert!(
        changed > 200_000,
        "walking forward changed only {changed} pixels"
    );
    // The glossy sphere's highlight sits near the centre: Phong keeps it, Gouraud dulls it.
    let (phong_peak, gouraud_peak) = (
        brightest(&walked, 540, 250, 740, 450),
        brightest(&gouraud, 540, 250, 740, 450),
    );
    assert!(
        phong_peak > gouraud_peak + 30,
        "switching to Gouraud did not change the highlight ({phong_peak} vs {gouraud_peak})"
    );
    // The inspector's panel and vectors appear.
    let different = walked
        .pixels()
        .zip(inspect.pixels())
        .filter(|(a, b)| a.0 != b.0)
        .count();
    assert!(
        different > 2_000,
        "clicking showed no inspector ({different} px changed)"
    );
    let saved: Vec<&str> = events
        .of("screenshot_saved")
        .into_iter()
        .map(|e| Events::text(e, "path"))
        .collect();
    assert_eq!(
        saved,
        ["start.png", "walked.png", "gouraud.png", "inspect.png"].map(p),
        "{events:?}"
    );
    assert_eq!(events.values_of("shading"), ["gouraud", "phong"]);
}

#[test]
#[ignore = "opens a window: needs xvfb-run (Debian xvfb); CI runs it with --ignored"]
fn a_scene_broken_while_viewing_is_reported_and_the_last_good_scene_kept() {
    let scene = dir().join("reload.ron");
    let good_text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/scenes/default.ron"),
    )
    .unwrap();
    std::fs::write(&scene, &good_text).unwrap();
    let (good, after) = (dir().join("good.png"), dir().join("after.png"));
    let _ = std::fs::remove_file(&good);
    let _ = std::fs::remove_file(&after);
    let script = format!(
        "0 screenshot {}\n600 screenshot {}\n601 quit\n",
        good.display(),
        after.display()
    );
    let script_path = dir().join("reload_script.txt");
    std::fs::write(&script_path, &script).unwrap();
    let (events, events_path) = events_arg("reload_events.jsonl");
    let child = Command::new("xvfb-run")
        .args([
            "-a",
            env!("CARGO_BIN_EXE_game"),
            "view",
            scene.to_str().unwrap(),
            "--size",
            "320x240",
            "--script",
        ])
        .arg(&script_path)
        .args(events)
        .env("XDG_RUNTIME_DIR", std::env::temp_dir())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Once the first frame is on disk, break the file under the running viewer.
    let started = std::time::Instant::now();
    while !good.exists() && started.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    assert!(good.exists(), "the viewer never drew its first frame");
    std::thread::sleep(std::time::Duration::from_millis(1100)); // a new modification time
    std::fs::write(&scene, good_text.replace("entities: [", "entities: [ oops")).unwrap();
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    let events = Events::read(&events_path);
    // The error names the file and the place in it.
    let failed = events.one("reload_failed");
    assert!(
        Events::text(failed, "error").contains("reload.ron:"),
        "{events:?}"
    );
    assert!(events.of("reloaded").is_empty(), "{events:?}");
    let after = image::open(&after)
        .expect("the viewer went on after the bad reload")
        .to_rgba8();
    assert!(
        scene_pixels(&after) > 10_000,
        "the last good scene is not shown"
    );
}

#[test]
#[ignore = "opens a window: needs xvfb-run (Debian xvfb); CI runs it with --ignored"]
fn a_scene_that_does_not_load_is_a_clear_error() {
    let scene = dir().join("broken.ron");
    std::fs::write(&scene, "(entities: [ oops ])").unwrap();
    let (events, events_path) = events_arg("events.jsonl");
    let output = Command::new("xvfb-run")
        .args([
            "-a",
            env!("CARGO_BIN_EXE_game"),
            "view",
            scene.to_str().unwrap(),
        ])
        .args(events)
        .env("XDG_RUNTIME_DIR", std::env::temp_dir())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        !output.status.success() && !stderr.contains("panicked"),
        "{stderr}"
    );
    // The error names the file and its line; no window opened.
    let events = Events::read(&events_path);
    let error = Events::text(events.one("error"), "message");
    assert!(error.contains("broken.ron:1:"), "{events:?}");
    assert!(events.of("opened").is_empty(), "{events:?}");
}

#[test]
fn without_a_display_the_viewer_points_to_game_render() {
    let (events, events_path) = events_arg("events.jsonl");
    let output = Command::new(env!("CARGO_BIN_EXE_game"))
        .arg("view")
        .args(events)
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "{stderr}");
    let events = Events::read(&events_path);
    let error = Events::text(events.one("error"), "message");
    assert!(error.contains("game render"), "{events:?}");
}

#[test]
#[ignore = "opens a window: needs xvfb-run (Debian xvfb); CI runs it with --ignored"]
fn a_demo_plays_in_the_window_and_space_pauses_it() {
    let d = dir();
    let p = |n: &str| d.join(n).display().to_string();
    let script = format!(
        "0 screenshot {}\n40 screenshot {}\n41 key Space press\n42 screenshot {}\n60 screenshot {}\n61 quit\n",
        p("demo_a.png"),
        p("demo_b.png"),
        p("demo_paused_1.png"),
        p("demo_paused_2.png")
    );
    let script_path = d.join("demo_script.txt");
    std::fs::write(&script_path, &script).unwrap();
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/demos/spot_cone.ron");
    let output = Command::new("xvfb-run")
        .args([
            "-a",
            env!("CARGO_BIN_EXE_game"),
            "demo",
            demo.to_str().unwrap(),
            "--size",
            "640x360",
            "--script",
        ])
        .arg(&script_path)
        .env("XDG_RUNTIME_DIR", std::env::temp_dir())
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    // Compare below the overlay's statistics panel (its frame-time digits change every frame).
    let changed = |a: &str, b: &str| {
        let (a, b) = (shot(a), shot(b));
        a.enumerate_pixels()
            .filter(|(x, y, p)| *y >= 140 && p.0 != b.get_pixel(*x, *y).0)
            .count()
    };
    assert!(
        changed("demo_a.png", "demo_b.png") > 500,
        "the demo did not move"
    );
    // Paused: the scene stands still.
    let moved = changed("demo_paused_1.png", "demo_paused_2.png");
    assert!(moved == 0, "the paused demo moved ({moved} pixels changed)");
}

#[test]
#[ignore = "opens a window: needs xvfb-run (Debian xvfb); CI runs it with --ignored"]
fn an_animated_model_plays_and_k_pauses_it_and_period_steps_it() {
    let d = dir();
    let p = |n: &str| d.join(n).display().to_string();
    let script = format!(
        "0 screenshot {}\n30 screenshot {}\n31 key K press\n33 screenshot {}\n50 screenshot {}\n\
         51 key Period press\n53 screenshot {}\n54 quit\n",
        p("anim_a.png"),
        p("anim_b.png"),
        p("anim_paused_1.png"),
        p("anim_paused_2.png"),
        p("anim_stepped.png"),
    );
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/scenes/animated.ron");
    view(&script, &[scene.to_str().unwrap(), "--size", "640x360"]);
    // Below the overlay's panel (its frame time and the clip's time change every frame).
    let changed = |a: &str, b: &str| {
        let (a, b) = (shot(a), shot(b));
        a.enumerate_pixels()
            .filter(|(x, y, p)| *y >= 170 && p.0 != b.get_pixel(*x, *y).0)
            .count()
    };
    let played = changed("anim_a.png", "anim_b.png");
    assert!(
        played > 300,
        "the clip did not play ({played} pixels changed)"
    );
    let paused = changed("anim_paused_1.png", "anim_paused_2.png");
    assert_eq!(paused, 0, "the paused clip moved");
    let stepped = changed("anim_paused_2.png", "anim_stepped.png");
    assert!(stepped > 0, "a step did not move the paused clip");
}

/// X switches MSAA on (the next count the adapter has after 1×): the cube's silhouette and
/// creases change, its faces and the background do not, and the overlay says it.
#[test]
#[ignore = "opens a window: needs xvfb-run (Debian xvfb); CI runs it with --ignored"]
fn x_switches_msaa_and_only_edges_change() {
    let d = dir();
    let p = |n: &str| d.join(n).display().to_string();
    let script = format!(
        "5 screenshot {}\n6 key X press\n12 screenshot {}\n13 quit\n",
        p("msaa_off.png"),
        p("msaa_on.png")
    );
    let events = view(&script, &["edge-cube", "--size", "640x360"]);
    let samples: Vec<u32> = events
        .values_of("msaa")
        .iter()
        .map(|v| v.parse().unwrap())
        .collect();
    assert!(matches!(samples[..], [n] if n > 1), "{events:?}");
    let (off, on) = (shot("msaa_off.png"), shot("msaa_on.png"));
    // Below the overlay's statistics (their digits change every frame).
    let changed = off
        .enumerate_pixels()
        .filter(|(x, y, p)| *y >= 140 && p.0 != on.get_pixel(*x, *y).0)
        .count();
    let area = (off.width() * (off.height() - 140)) as usize;
    assert!(
        changed > 150 && changed < area / 20,
        "{changed} of {area} pixels changed: MSAA should change the edges, and only them"
    );
}

/// Every view key pressed round its cycle changes only the view: the picture comes back to the
/// first one (below the overlay's statistics, which name the settings), and a save after the
/// keys writes what a save before them wrote. The scene has a light switched off in its file,
/// which showing the lights alone (L) must leave off.
#[test]
#[ignore = "opens a window: needs xvfb-run (Debian xvfb); CI runs it with --ignored"]
fn every_view_key_round_its_cycle_leaves_the_picture_and_the_saved_file_as_they_were() {
    let d = dir();
    let p = |n: &str| d.join(n).display().to_string();
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/scenes/default.ron"),
    )
    .unwrap();
    let lamp_off = text.replace(
        "attenuation: (1, 0.2, 0.25))",
        "attenuation: (1, 0.2, 0.25), enabled: false)",
    );
    assert_ne!(lamp_off, text);
    let scene = d.join("lamp_off.ron");
    std::fs::write(&scene, &lamp_off).unwrap();
    // Each key as often as its cycle is long: L over the two lights on and back to all, B
    // twice, H three times, the shading keys ending on the scene's Phong, X twelve times (a
    // whole number of rounds for 1 to 4 sample counts), M, C and F1 round.
    let mut presses: Vec<&str> = vec!["L"; 3];
    presses.extend(["B"; 2]);
    presses.extend(["H"; 3]);
    presses.extend(["2", "3", "4", "1"]);
    presses.extend(["X"; 12]);
    presses.extend(["M"; 2]);
    presses.extend(["C"; 3]);
    presses.extend(["F1"; 2]);
    let mut script = format!(
        "3 screenshot {}\n4 save {}\n",
        p("start.png"),
        p("before.ron")
    );
    for (i, key) in presses.iter().enumerate() {
        script += &format!("{} key {key} press\n", 5 + i);
    }
    let end = 5 + presses.len() + 5;
    script += &format!(
        "{end} screenshot {}\n{} save {}\n{} quit\n",
        p("end.png"),
        end + 1,
        p("after.ron"),
        end + 2
    );
    let events = view(&script, &[scene.to_str().unwrap(), "--size", "640x360"]);
    let keys: Vec<&str> = events
        .of("key")
        .into_iter()
        .map(|e| Events::text(e, "key"))
        .collect();
    assert_eq!(keys, presses, "{events:?}");
    // Each light the file has on alone (in the viewer's order), then all again.
    let mut solo = events.values_of("solo_light");
    assert_eq!(solo.pop(), Some("all"), "{events:?}");
    solo.sort();
    assert_eq!(solo, ["only \"sky\"", "only \"spot\""], "{events:?}");
    assert_eq!(events.values_of("blinn_everywhere"), ["true", "false"]);
    assert_eq!(
        events.values_of("shading"),
        ["gouraud", "flat", "auto", "phong"]
    );
    assert_eq!(events.values_of("msaa").len(), 12);
    assert_eq!(events.of("saved").len(), 2, "{events:?}");
    let (start, end) = (shot("start.png"), shot("end.png"));
    let differing = start
        .enumerate_pixels()
        .filter(|(x, y, px)| *y >= 140 && px.0 != end.get_pixel(*x, *y).0)
        .count();
    assert_eq!(differing, 0, "the view keys left the picture changed");
    let (before, after) = (
        std::fs::read_to_string(d.join("before.ron")).unwrap(),
        std::fs::read_to_string(d.join("after.ron")).unwrap(),
    );
    assert_eq!(after, before, "the view keys changed what Save writes");
    assert!(before.contains("enabled: false"), "{before}");
}

/// Pixels of `a` and `b` whose largest channel difference passes `levels`, in the columns
/// `x0..x1` of the rows `y0..y1`.
fn changed(
    a: &image::RgbaImage,
    b: &image::RgbaImage,
    (x0, x1): (u32, u32),
    (y0, y1): (u32, u32),
    levels: u8,
) -> usize {
    (y0..y1)
        .flat_map(|y| (x0..x1).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            let (p, q) = (a.get_pixel(x, y), b.get_pixel(x, y));
            (0..3).any(|c| p[c].abs_diff(q[c]) > levels)
        })
        .count()
}

#[test]
#[ignore = "opens a window: needs xvfb-run (Debian xvfb); CI runs it with --ignored"]
fn the_lab_panel_edits_a_light_live_and_saves_it_in_a_real_window() {
    let d = dir();
    let p = |n: &str| d.join(n).display().to_string();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/scenes/default.ron");
    // The default scene's spot light (cone 22°, aimed at the floor left of the spheres)
    // widened to 25°; its pool grows, nothing right of the spheres changes.
    let script = format!(
        "0 screenshot {}\n1 key P press\n2 set light \"spot\" cone_degrees 25\n2 set material \"blue plastic\" shininess 200\n4 screenshot {}\n4 screenshot {} with-panel\n5 save {}\n6 quit\n",
        p("before.png"),
        p("after.png"),
        p("panel.png"),
        p("out.ron"),
    );
    let events = view(&script, &[scene.to_str().unwrap()]);
    assert_eq!(events.of("edited").len(), 2, "{events:?}");
    assert_eq!(
        Events::text(events.one("saved"), "path"),
        p("out.ron"),
        "{events:?}"
    );
    let (before, after, panel) = (shot("before.png"), shot("after.png"), shot("panel.png"));
    let (w, h) = before.dimensions();
    // Below the overlay's statistics (whose frame time changes every frame).
    let below_stats = (150, h);
    // The spot's pool, on the floor left of the blue sphere: its rim is lit now.
    let lit = changed(&before, &after, (0, 540), below_stats, 12);
    assert!(lit > 2000, "the wider cone lit only {lit} more pixels");
    // The blue sphere's highlight (shininess 64 → 200), above the spot's pool: smaller.
    let highlight = changed(&before, &after, (620, 700), (300, 370), 12);
    assert!(
        highlight > 50,
        "the shininess edit changed only {highlight} pixels"
    );
    // The right third is the sky light and the lamp only.
    let elsewhere = changed(&before, &after, (2 * w / 3, w), (0, h), 12);
    assert!(
        elsewhere < 50,
        "{elsewhere} pixels changed away from the spot"
    );
    // The panel is in the picture only when asked: on the right, over the scene.
    let strip = changed(&after, &panel, (w - 250, w), (0, h), 30);
    assert!(
        strip > 20_000,
        "the panel covers only {strip} pixels of the right strip"
    );
    assert_eq!(
        changed(&after, &panel, (0, w / 2), (0, h), 0),
        0,
        "with-panel changed the picture's left half"
    );
    // The saved file loads with the edited values.
    let (mut world, file) = engine::assets::scene_file::load_document(&d.join("out.ron"))
        .unwrap_or_else(|e| panic!("the saved scene does not load: {e}"));
    let spot = engine::assets::scene_file::edit::entity_named(&mut world, "spot").unwrap();
    let light = world.get::<engine::scene::SpotLight>(spot).unwrap();
    assert_eq!(light.cone_half_angle, 25f32.to_radians());
    let text = std::fs::read_to_string(d.join("out.ron")).unwrap();
    assert!(text.contains("shininess: 200.0"), "{text}");
    assert!(file.materials.contains_key("blue plastic"));
}

#[test]
#[ignore = "opens a window: needs xvfb-run (Debian xvfb); CI runs it with --ignored"]
fn a_set_the_scene_file_would_refuse_stops_the_script_at_its_line() {
    let script_path = dir().join("script.txt");
    std::fs::write(
        &script_path,
        "0 key P press\n1 set light \"spot\" cone_degrees 95\n5 quit\n",
    )
    .unwrap();
    let (events, events_path) = events_arg("events.jsonl");
    let output = Command::new("xvfb-run")
        .args([
            "-a",
            "-s",
            "-screen 0 640x360x24",
            env!("CARGO_BIN_EXE_game"),
            "view",
            "--script",
        ])
        .arg(&script_path)
        .args(events)
        .env("XDG_RUNTIME_DIR", std::env::temp_dir())
        .output()
        .expect("xvfb-run runs (install Debian's xvfb)");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        !output.status.success(),
        "the viewer accepted a 95° cone:\n{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    // Refused at its line, which ended the viewer, and nothing edited.
    let events = Events::read(&events_path);
    let refused = events.one("refused");
    assert_eq!(refused["command"], "set", "{events:?}");
    assert!(
        Events::text(refused, "at").ends_with("script.txt:2"),
        "{events:?}"
    );
    assert!(
        Events::text(refused, "error").contains("not a cone half-angle"),
        "{events:?}"
    );
    assert!(
        Events::text(events.one("error"), "message").contains("script.txt:2"),
        "{events:?}"
    );
    assert!(events.of("edited").is_empty(), "{events:?}");
}

#[test]
#[ignore = "opens a window: needs xvfb-run (Debian xvfb); CI runs it with --ignored"]
fn saving_over_the_scene_file_does_not_reload_it() {
    let d = dir();
    let scene = d.join("scene.ron");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/scenes/default.ron"),
        &scene,
    )
    .unwrap();
    // The viewer looks at the files' stamps every 15 frames and reloads a change at the look
    // after the one that saw it: the looks at frames 15 to 60 come after the save. An outside change to the file is reloaded (the second run shows the check sees it).
    let script = format!(
        "0 key P press\n1 set light \"spot\" cone_degrees 30\n2 save {}\n65 quit\n",
        scene.display()
    );
    let events = view(&script, &[scene.to_str().unwrap(), "--size", "320x180"]);
    assert_eq!(events.of("saved").len(), 1, "{events:?}");
    assert!(
        events.of("reloaded").is_empty(),
        "the viewer reloaded its own save:\n{events:?}"
    );
    let saved = std::fs::read_to_string(&scene).unwrap();
    assert!(saved.contains("cone_degrees: 30.0"), "{saved}");
    // The same, with the file written by someone else at frame 2: reloaded.
    let touch = d.join("touch.txt");
    let script = format!("0 key P press\n2 save {}\n65 quit\n", touch.display());
    let (tx, rx) = std::sync::mpsc::channel();
    let writer = {
        let scene = scene.clone();
        let touch = touch.clone();
        std::thread::spawn(move || {
            // Writes the scene once the viewer has saved (so it has loaded the file).
            for _ in 0..600 {
                if touch.exists() {
                    std::thread::sleep(std::time::Duration::from_millis(50));
                    let text = std::fs::read_to_string(&scene).unwrap();
                    std::fs::write(
                        &scene,
                        text.replace("cone_degrees: 30.0", "cone_degrees: 31.0"),
                    )
                    .unwrap();
                    tx.send(()).unwrap();
                    return;
                }
                std::thread::sleep(std::time::Duration::from_millis(50));
            }
        })
    };
    let events = view(&script, &[scene.to_str().unwrap(), "--size", "320x180"]);
    writer.join().unwrap();
    assert!(
        rx.try_recv().is_ok(),
        "the viewer never saved {}",
        touch.display()
    );
    assert_eq!(
        events.of("reloaded").len(),
        1,
        "an outside change was not reloaded:\n{events:?}"
    );
}

/// The overlay is drawn and uploaded again only when what it shows changes: a still scene
/// for 90 frames redraws it a handful of times (the frame-rate line is refreshed every 15
/// scripted frames), and F1 shows the help on the very frame it is pressed.
#[test]
#[ignore = "opens a window: needs xvfb-run (Debian xvfb); CI runs it with --ignored"]
fn the_overlay_is_uploaded_only_when_its_text_changes() {
    let d = dir();
    let p = |n: &str| d.join(n).display().to_string();
    let script = format!(
        "40 screenshot {}\n41 key F1 press\n41 screenshot {}\n90 quit\n",
        p("before_help.png"),
        p("help.png")
    );
    let events = view(&script, &[]);
    let finished = events.one("finished");
    let number = |field: &str| finished[field].as_u64().unwrap();
    let (drawn, uploaded, frames) = (
        number("overlay_draws"),
        number("overlay_uploads"),
        number("frames"),
    );
    assert!(frames >= 90, "{finished}");
    assert_eq!(drawn, uploaded, "{finished}");
    // 90 frames: the frame-rate line 7 times, the shadow line once after the first frame, the
    // help once: about 9; every frame would be 90.
    assert!((2..=15).contains(&uploaded), "{finished}");
    // The help appears at the bottom on the frame F1 was pressed.
    let (before, help) = (shot("before_help.png"), shot("help.png"));
    let changed_below = before
        .enumerate_pixels()
        .filter(|(x, y, px)| *y >= 360 && px.0 != help.get_pixel(*x, *y).0)
        .count();
    assert!(
        changed_below > 5_000,
        "the help did not show ({changed_below} pixels changed)"
    );
}

/// With a frame in flight, a screenshot still shows the frame it was asked on: a mode switched
/// on the screenshot's own frame shows in it, and switching back gives the first picture again
/// (below the statistics, whose mode line differs).
#[test]
#[ignore = "opens a window: needs xvfb-run (Debian xvfb); CI runs it with --ignored"]
fn a_screenshot_shows_the_frame_it_was_asked_on() {
    let d = dir();
    let p = |n: &str| d.join(n).display().to_string();
    let script = format!(
        "3 screenshot {}\n4 key 2 press\n4 screenshot {}\n5 key 1 press\n5 screenshot {}\n6 quit\n",
        p("phong.png"),
        p("gouraud.png"),
        p("phong_again.png")
    );
    let events = view(&script, &[]);
    assert_eq!(events.of("screenshot_saved").len(), 3, "{events:?}");
    let (phong, gouraud, again) = (
        shot("phong.png"),
        shot("gouraud.png"),
        shot("phong_again.png"),
    );
    let differ = |a: &image::RgbaImage, b: &image::RgbaImage| {
        a.enumerate_pixels()
            .filter(|(x, y, px)| *y >= 200 && px.0 != b.get_pixel(*x, *y).0)
            .count()
    };
    assert!(
        differ(&phong, &gouraud) > 5_000,
        "the Gouraud screenshot shows the Phong frame before it"
    );
    assert_eq!(
        differ(&phong, &again),
        0,
        "the second Phong screenshot is not the first Phong frame"
    );
}

/// The window shows the frame byte for byte: below the overlay, the pixels the X server
/// holds (read back with `xwd`, Debian's x11-apps) equal `game render` of the same scene in
/// the same mode. Catches a present pass that decodes or encodes sRGB once too often, swaps
/// channels or shifts the frame (on lavapipe the frame is copied through plain views; on GL it
/// is drawn through the sRGB ones).
#[test]
#[ignore = "opens a window: needs xvfb-run (Debian xvfb) and xwd (x11-apps); CI runs it with --ignored"]
fn the_window_shows_the_headless_frame_byte_for_byte() {
    let d = dir();
    let game = env!("CARGO_BIN_EXE_game");
    let headless = d.join("headless.png");
    let status = Command::new(game)
        .args(["render", "--mode", "gouraud", "--size", "1280x720", "--out"])
        .arg(&headless)
        .env("XDG_RUNTIME_DIR", std::env::temp_dir())
        .status()
        .expect("game render runs");
    assert!(status.success());
    // Gouraud from the second frame on, the camera still; the window captured every half
    // second while the viewer runs, the last capture taken while it was still running kept.
    let script = d.join("script.txt");
    std::fs::write(&script, "1 key 2 press\n120 quit\n").unwrap();
    let capture = d.join("window.xwd");
    let (_, events_path) = events_arg("events.jsonl");
    let output = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x720x24", "sh", "-c"])
        .arg(
            r#""$0" view --script "$1" --events "$3" & pid=$!
            while kill -0 $pid 2>/dev/null; do
                sleep 0.5
                xwd -root -silent > "$2.part" && kill -0 $pid 2>/dev/null && mv "$2.part" "$2"
            done
            wait $pid"#,
        )
        .arg(game)
        .arg(&script)
        .arg(&capture)
        .arg(&events_path)
        .env("XDG_RUNTIME_DIR", std::env::temp_dir())
        .output()
        .expect("xvfb-run runs (install Debian's xvfb)");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "the viewer failed:\n{stderr}");
    let window = read_xwd(&std::fs::read(&capture).expect("xwd captured the window (x11-apps)"));
    let headless = image::open(&headless).unwrap().to_rgb8();
    assert_eq!(window.dimensions(), headless.dimensions());
    // Below the overlay (its box ends above y = 150 at this size).
    let differing = (150..720)
        .flat_map(|y| (0..1280).map(move |x| (x, y)))
        .filter(|&(x, y)| window.get_pixel(x, y) != headless.get_pixel(x, y))
        .count();
    assert_eq!(
        differing, 0,
        "{differing} window pixels differ from the headless frame"
    );
    // Where the window's texture can take the frame's own format (GL here), every frame was
    // drawn straight into it, so the pixels above are the renderer's own passes' there; where
    // it cannot (lavapipe's window is BGRA), none was, and they were copied in.
    let events = Events::read(&events_path);
    let finished = events.one("finished");
    let (direct, frames) = (
        finished["frames_direct"].as_u64().unwrap(),
        finished["frames"].as_u64().unwrap(),
    );
    if events.one("opened")["direct"] == true {
        assert!(
            direct > 0 && direct == frames,
            "{direct} of {frames} frames drawn directly"
        );
    } else {
        assert_eq!(direct, 0, "no frame can be drawn directly here");
    }
}

/// An X window dump (xwd's format: a big-endian header, a colour map, then the pixels), for a
/// 24-bit TrueColor screen: 32 bits a pixel, blue first when the byte order is LSB-first.
fn read_xwd(data: &[u8]) -> image::RgbImage {
    let word = |i: usize| u32::from_be_bytes(data[4 * i..4 * i + 4].try_into().unwrap());
    let (header_size, width, height) = (word(0) as usize, word(4), word(5));
    let (byte_order, bits_per_pixel, bytes_per_line) = (word(7), word(11), word(12) as usize);
    let colours = word(19) as usize;
    assert_eq!(bits_per_pixel, 32, "a 24-bit screen stores 32 bits a pixel");
    let pixels = &data[header_size + 12 * colours..];
    image::RgbImage::from_fn(width, height, |x, y| {
        let p = &pixels[y as usize * bytes_per_line + 4 * x as usize..][..4];
        if byte_order == 0 {
            image::Rgb([p[2], p[1], p[0]])
        } else {
            image::Rgb([p[1], p[2], p[3]])
        }
    })
}

/// `game snapshot` as a CI job runs it, from this test's folder.
fn snapshot(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_game"))
        .arg("snapshot")
        .args(args)
        .env("XDG_RUNTIME_DIR", std::env::temp_dir())
        .env_remove("UPDATE_GOLDENS")
        .output()
        .expect("run game snapshot")
}

fn png(path: &Path) -> image::RgbaImage {
    image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgba8()
}

/// The review under Xvfb, driven by a script: three cases fail (goldens made of one scene,
/// checked with its material changed); the script looks at the first in each mode, zooms,
/// accepts it, rejects the second and accepts the third, whose golden was changed after the
/// run. The accepted golden is then the actual picture's bytes, the rejected and the changed
/// ones are as they were, the summary says so and the exit status fails; each mode's
/// screenshot shows its picture, cell for cell, and the flicker alternates.
#[test]
#[ignore = "opens a window: needs xvfb-run (Debian xvfb); CI runs it with --ignored"]
fn a_scripted_review_accepts_one_case_rejects_another_and_shows_each_mode() {
    let d = dir();
    let original = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/scenes/spheres.ron"),
    )
    .unwrap();
    let changed = original.replace("Glossy((0.7, 0.3, 0.2))", "Glossy((0.2, 0.3, 0.7))");
    assert_ne!(
        changed, original,
        "spheres.ron has the material this test changes"
    );
    let scenes: Vec<PathBuf> = ["a", "b", "c"]
        .iter()
        .map(|n| d.join(format!("{n}.ron")))
        .collect();
    for scene in &scenes {
        std::fs::write(scene, &original).unwrap();
    }
    let (goldens, report) = (d.join("goldens"), d.join("report"));
    let mut args: Vec<&str> = scenes.iter().map(|s| s.to_str().unwrap()).collect();
    args.extend(["--goldens", goldens.to_str().unwrap(), "--size", "96x54"]);
    let made = snapshot(&[&args[..], &["--update"]].concat());
    assert!(made.status.success(), "{made:?}");
    for scene in &scenes {
        std::fs::write(scene, &changed).unwrap();
    }
    let failed = snapshot(&[&args[..], &["--report", report.to_str().unwrap()]].concat());
    assert!(!failed.status.success(), "{failed:?}");
    let golden = |n: &str| std::fs::read(goldens.join(format!("{n}.png"))).unwrap();
    let (b_before, a_golden) = (golden("b"), png(&goldens.join("a.png")));
    // c's golden changes after the run: accepting it must refuse to write over it.
    let c_changed = image::RgbaImage::from_pixel(96, 54, image::Rgba([9, 9, 9, 255]));
    c_changed.save(goldens.join("c.png")).unwrap();
    let c_before = golden("c");

    let p = |n: &str| d.join(n).display().to_string();
    // Frames are 1/60 s: the flicker shows the golden for frames 0–29 of each second, the
    // actual picture for 30–59. The click picks the pixel (20, 30): a 96×54 picture is shown
    // at 10× (asserted below), so its cell's centre is at (205, 305).
    let script = format!(
        "0 screenshot {}\n1 key 1 press\n2 screenshot {}\n3 key 2 press\n4 screenshot {}\n\
         5 key 4 press\n6 screenshot {}\n36 screenshot {}\n66 screenshot {}\n\
         67 click 205 305\n68 key Z press\n69 screenshot {}\n70 key A press\n71 key R press\n\
         72 key A press\n73 quit\n",
        p("heat.png"),
        p("golden.png"),
        p("actual.png"),
        p("flicker0.png"),
        p("flicker1.png"),
        p("flicker2.png"),
        p("zoom.png"),
    );
    let script_path = d.join("review.txt");
    std::fs::write(&script_path, script).unwrap();
    let output = Command::new("xvfb-run")
        .args([
            "-a",
            "-s",
            "-screen 0 1280x720x24",
            env!("CARGO_BIN_EXE_game"),
        ])
        .args(["snapshot", "--review"])
        .arg(&report)
        .arg("--script")
        .arg(&script_path)
        .env("XDG_RUNTIME_DIR", std::env::temp_dir())
        .output()
        .expect("xvfb-run runs (install Debian's xvfb)");
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(
        !output.status.success(),
        "a rejected case must fail the review:\n{stdout}{stderr}"
    );
    assert!(
        stdout.contains("accepted 1, rejected 1, left 1 of 3"),
        "{stdout}{stderr}"
    );
    assert!(
        stderr.contains("c.png: not written: the golden changed since the run"),
        "{stderr}"
    );

    // The accepted golden is the actual picture, byte for byte; the others as they were.
    let accepted = golden("a") == std::fs::read(report.join("a.actual.png")).unwrap();
    assert!(
        accepted,
        "the accepted golden is not the actual picture's bytes"
    );
    assert!(golden("b") == b_before, "the rejected golden changed");
    assert!(
        golden("c") == c_before,
        "a golden changed since the run was overwritten"
    );
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(report.join("review.json")).unwrap()).unwrap();
    let left: Vec<&str> = manifest["cases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        left,
        ["b", "c"],
        "the manifest keeps the cases not accepted"
    );

    // Each screenshot is the window: the picture at a whole scale at the top left, each of
    // its pixels a cell whose centre holds the picture's pixel (the picked pixel's outline is
    // on its cell's rim), the status bar under it.
    let (actual, diff) = (
        png(&report.join("a.actual.png")),
        png(&report.join("a.diff.png")),
    );
    let cells = |shot: &image::RgbaImage| {
        let scale = shot.width() / 96;
        assert!(
            scale >= 2 && 54 * scale < shot.height(),
            "{}x{}",
            shot.width(),
            shot.height()
        );
        image::RgbaImage::from_fn(96, 54, |x, y| {
            *shot.get_pixel(x * scale + scale / 2, y * scale + scale / 2)
        })
    };
    let differing = |a: &image::RgbaImage, b: &image::RgbaImage| {
        a.pixels()
            .zip(b.pixels())
            .filter(|(p, q)| p.0[..3] != q.0[..3])
            .count()
    };
    let shown: Vec<(&str, &image::RgbaImage)> = vec![
        ("heat.png", &diff),
        ("golden.png", &a_golden),
        ("actual.png", &actual),
        ("flicker0.png", &a_golden),
        ("flicker1.png", &actual),
        ("flicker2.png", &a_golden),
    ];
    for (name, expected) in &shown {
        let cells = cells(&shot(name));
        assert_eq!(
            differing(&cells, expected),
            0,
            "{name} does not show its picture"
        );
    }
    assert!(
        differing(&a_golden, &actual) > 100,
        "the change shows in few pixels"
    );
    assert!(
        differing(&cells(&shot("heat.png")), &a_golden) > 100,
        "the heat map is the golden"
    );
    assert_ne!(
        shot("flicker0.png"),
        shot("flicker1.png"),
        "the flicker does not alternate"
    );
    // Zoomed (on the flicker's golden turn), the middle of the picture's area is the
    // clicked pixel, at 4× the scale.
    let zoom = shot("zoom.png");
    let scale = zoom.width() / 96;
    assert_eq!(scale, 10, "the script's click assumes 10×");
    let middle = zoom.get_pixel(zoom.width() / 2, 54 * scale / 2);
    assert_eq!(middle.0, a_golden.get_pixel(20, 30).0, "zoom centre");
    let same_as_middle = (0..4 * scale)
        .filter(|i| zoom.get_pixel(zoom.width() / 2 - 2 * scale + i, 54 * scale / 2) == middle)
        .count();
    assert!(
        same_as_middle >= 3 * scale as usize,
        "the picked pixel is not 4× the scale wide"
    );
}

/// A storm of window sizes, as a person's drags and a window manager give them: 1×1, a side
/// of 0 (what a minimised window reports on Windows), a width past the GPU's largest texture
/// (clamped, with a note in the event record), and minimise/restore cycles. The viewer neither
/// panics nor stops drawing, and afterwards, at the size it started at, its screenshot equals
/// the one from before the storm below the overlay's panel (whose frame-time line changes).
///
/// Under Xvfb there is no window manager, so `Window::set_minimized` changes nothing: the
/// script's `minimize` also hands the viewer a 0×0 size, the path a minimised window takes
/// (frames skipped, the surface left configured as it was), and `restore` the window's size
/// again. X11 cannot make a zero-sized window, so `resize 0 0` goes to the viewer the same way
/// (see `game/src/viewer/script.rs`).
#[test]
#[ignore = "opens a window: needs xvfb-run (Debian xvfb); CI runs it with --ignored"]
fn a_storm_of_resizes_and_minimises_leaves_the_picture_as_it_was() {
    let d = dir();
    let p = |n: &str| d.join(n).display().to_string();
    let mut script = format!("5 screenshot {}\n", p("before.png"));
    let mut frame = 10;
    let mut line = |text: &str| {
        script.push_str(&format!("{frame} {text}\n"));
        frame += 2;
    };
    for round in 0..3 {
        for size in [
            "1 1", "0 0", "800 600", "20000 40", "1 1", "333 77", "0 240", "64 1",
        ] {
            line(&format!("resize {size}"));
        }
        line("minimize");
        line("restore");
        line("minimize");
        if round == 1 {
            line("resize 640 480"); // a size given while minimised
        }
        line("restore");
    }
    line("resize 480 320");
    frame += 20;
    script.push_str(&format!(
        "{frame} screenshot {}\n{} quit\n",
        p("after.png"),
        frame + 1
    ));
    let events = view(&script, &["--size", "480x320"]);
    let resized: Vec<(u64, u64)> = events
        .of("resized")
        .iter()
        .map(|e| (e["width"].as_u64().unwrap(), e["height"].as_u64().unwrap()))
        .collect();
    assert!(resized.contains(&(1, 1)), "{events:?}");
    assert!(resized.contains(&(333, 77)), "{events:?}");
    assert_eq!(resized.last(), Some(&(480, 320)), "{events:?}");
    // Past the GPU's largest texture: clamped to it, and the record says what was asked.
    let clamped: Vec<&serde_json::Value> = events
        .of("resized")
        .into_iter()
        .filter(|e| !e["asked"].is_null())
        .collect();
    assert!(!clamped.is_empty(), "no clamped size:\n{events:?}");
    for e in &clamped {
        assert_eq!(e["asked"], serde_json::json!([20000, 40]), "{e}");
        let width = e["width"].as_u64().unwrap();
        assert!((4096..20000).contains(&width) && e["height"] == 40, "{e}");
    }
    // Every minimise and every side of 0 hid the surface; the frames went on regardless.
    assert!(events.of("hidden").len() >= 3 * 4, "{events:?}");
    let finished = events.one("finished");
    let (drawn, skipped) = (
        finished["frames"].as_u64().unwrap(),
        finished["frames_skipped"].as_u64().unwrap(),
    );
    assert!(skipped > 0, "no frame was skipped while hidden: {finished}");
    assert!(drawn + skipped > frame, "{finished}");
    assert!(drawn > frame / 2, "the viewer stopped drawing: {finished}");
    let (before, after) = (shot("before.png"), shot("after.png"));
    assert_eq!(before.dimensions(), (480, 320));
    assert_eq!(after.dimensions(), (480, 320));
    assert!(scene_pixels(&before) > 20_000, "the scene does not show");
    // The overlay's panel (six lines of 20 pixels from the top) is left out.
    use image::GenericImageView;
    let below_panel = |image: &image::RgbaImage| image.view(0, 160, 480, 160).to_image();
    let differ = below_panel(&before)
        .pixels()
        .zip(below_panel(&after).pixels())
        .filter(|(a, b)| a != b)
        .count();
    assert_eq!(
        differ, 0,
        "after the storm {differ} pixels differ from before it"
    );
}

/// How many events of `kind` the viewer's record at `path` holds now (it is written as the
/// viewer runs).
fn count_events(path: &Path, kind: &str) -> usize {
    std::fs::read_to_string(path)
        .unwrap_or_default()
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter(|e| e["event"] == kind)
        .count()
}

/// A scene file written while the viewer reads it, as editors and copies write files: in
/// parts after a truncation, byte by byte, into a temporary file renamed over it, and finally
/// half of it, left so. The viewer reloads a change only once a poll finds the file settled
/// (and drops a reload whose file moved while read), so: every reload applied parsed a whole
/// file (the event record gives the bytes each parsed), no reload failed while a writer was
/// still writing, the broken file left behind fails once with the error shown, and every
/// screenshot (one every 5 frames) shows the first scene or the second, nothing else, below
/// the overlay's panel (which shows the frame time and the error). Each writer waits for the
/// viewer's next screenshot between its parts, so that every write spans several of the
/// viewer's polls (every 15 frames) whatever the machine's frame rate: without the wait for a
/// settled file, a poll finds it half-written and the record shows a failed reload of part of
/// it.
#[test]
#[ignore = "opens a window: needs xvfb-run (Debian xvfb); CI runs it with --ignored"]
fn a_scene_file_written_while_the_viewer_reads_it_is_applied_only_whole() {
    use image::GenericImageView;
    use std::io::Write;
    use std::time::{Duration, Instant};
    let d = dir();
    let scene = d.join("scene.ron");
    let a = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/scenes/default.ron"),
    )
    .unwrap();
    // The second scene: the floor red, which shows below the overlay's panel.
    let b = a.replace(
        "\"floor\": Matte((0.42, 0.42, 0.4))",
        "\"floor\": Matte((0.7, 0.2, 0.2))",
    );
    assert_ne!(a, b);
    std::fs::write(&scene, &a).unwrap();
    for entry in std::fs::read_dir(&d).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "png") {
            std::fs::remove_file(path).unwrap();
        }
    }
    let last = 420;
    let mut script = String::new();
    for frame in (0..last).step_by(5) {
        let shot = d.join(format!("shot-{frame:05}.png"));
        script.push_str(&format!("{frame} screenshot {}\n", shot.display()));
    }
    script.push_str(&format!("{last} quit\n"));
    let script_path = d.join("reload_script.txt");
    std::fs::write(&script_path, &script).unwrap();
    let (events, events_path) = events_arg("events.jsonl");
    let child = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x720x24"])
        .args([env!("CARGO_BIN_EXE_game"), "view"])
        .arg(&scene)
        .args(["--size", "480x320", "--script"])
        .arg(&script_path)
        .args(events)
        .env("XDG_RUNTIME_DIR", std::env::temp_dir())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let wait_for = |kind: &str, n: usize, phase: &str| {
        let started = Instant::now();
        while count_events(&events_path, kind) < n {
            assert!(
                started.elapsed() < Duration::from_secs(60),
                "{phase}: no {kind} event {n} within 60 s:\n{:?}",
                Events::read(&events_path)
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    };
    wait_for("screenshot_saved", 1, "start");
    // Writes `text` into `file` (truncated first) in 12 parts, the viewer's next screenshot
    // (5 frames) between two; a part in one write, or byte by byte.
    let write_slowly = |file: &Path, text: &str, byte_by_byte: bool| {
        let mut f = std::fs::File::create(file).unwrap();
        for part in text.as_bytes().chunks(text.len() / 12 + 1) {
            let seen = count_events(&events_path, "screenshot_saved");
            if byte_by_byte {
                for byte in part.chunks(1) {
                    f.write_all(byte).unwrap();
                }
            } else {
                f.write_all(part).unwrap();
            }
            wait_for("screenshot_saved", seen + 1, "writing");
        }
    };
    // 1. Truncated and rewritten in parts.
    write_slowly(&scene, &b, false);
    wait_for("reloaded", 1, "truncated and rewritten in parts");
    // 2. Byte by byte.
    write_slowly(&scene, &a, true);
    wait_for("reloaded", 2, "written byte by byte");
    // 3. Written slowly beside it, then renamed over it.
    let temporary = d.join("scene.ron.part");
    write_slowly(&temporary, &b, false);
    std::fs::rename(&temporary, &scene).unwrap();
    wait_for("reloaded", 3, "replaced by rename");
    // 4. Half of the first scene, left so: the last good scene (the second) stays.
    let broken = &a[..a.len() / 2];
    write_slowly(&scene, broken, false);
    wait_for("reload_failed", 1, "left half-written");
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        output.status.success() && !stderr.contains("panicked"),
        "{stderr}"
    );
    let events = Events::read(&events_path);
    assert!(events.of("error").is_empty(), "{events:?}");
    let bytes = |kind: &str| -> Vec<u64> {
        events
            .of(kind)
            .iter()
            .map(|e| e["bytes"].as_u64().unwrap())
            .collect()
    };
    let (a_len, b_len) = (a.len() as u64, b.len() as u64);
    assert_eq!(bytes("reloaded"), [b_len, a_len, b_len], "{events:?}");
    assert_eq!(bytes("reload_failed"), [broken.len() as u64], "{events:?}");
    let failed = events.one("reload_failed");
    assert!(
        Events::text(failed, "error").contains("scene.ron:"),
        "{events:?}"
    );
    // Every picture is one of the two scenes below the panel, the one the record says was
    // applied at its frame (a reload applies before the frame it is filed under is drawn).
    let below_panel = |image: &image::RgbaImage| image.view(0, 160, 480, 160).to_image();
    let mut shots: Vec<(u64, image::RgbaImage)> = events
        .of("screenshot_saved")
        .iter()
        .map(|e| {
            let image = image::open(Events::text(e, "path")).unwrap().to_rgba8();
            (e["frame"].as_u64().unwrap(), below_panel(&image))
        })
        .collect();
    shots.sort_by_key(|(f, _)| *f);
    let reload_frames: Vec<u64> = events
        .of("reloaded")
        .iter()
        .map(|e| e["frame"].as_u64().unwrap())
        .collect();
    let first = shots[0].1.clone();
    // The second scene as shown before the broken file's error lengthened the panel.
    let second = shots
        .iter()
        .find(|(f, _)| *f >= reload_frames[0])
        .expect("a screenshot after the first reload")
        .1
        .clone();
    let differ = |p: &image::RgbaImage, q: &image::RgbaImage, top: u32| {
        p.view(0, top, 480, 160 - top)
            .pixels()
            .zip(q.view(0, top, 480, 160 - top).pixels())
            .filter(|((_, _, p), (_, _, q))| p != q)
            .count()
    };
    assert!(
        differ(&first, &second, 0) > 10_000,
        "the two scenes do not differ below the panel"
    );
    // Once the broken file failed, the panel holds the error too: a line for its heading and
    // one for each 70 characters.
    let failed_at = failed["frame"].as_u64().unwrap();
    let error_rows = 20 * (1 + Events::text(failed, "error").len().div_ceil(70)) as u32;
    assert!(
        error_rows < 140,
        "the error panel leaves too little to compare"
    );
    for (frame, shot) in &shots {
        let applied = reload_frames.iter().filter(|f| *f <= frame).count();
        let expected = if applied % 2 == 0 { &first } else { &second };
        let top = if *frame >= failed_at { error_rows } else { 0 };
        let differ = differ(shot, expected, top);
        assert_eq!(
            differ, 0,
            "frame {frame}, after {applied} reloads, differs from that scene in {differ} pixels"
        );
    }
}

/// No edit lost: an edit left unsaved reaches the recovery file beside the
/// scene within seconds, the original untouched; the next viewer of the scene says a newer
/// recovery file is there, `recover` takes its edits up (the same picture as the edited one),
/// and a Save over the scene removes the recovery file.
#[test]
#[ignore = "opens a window: needs xvfb-run (Debian xvfb); CI runs it with --ignored"]
fn unsaved_edits_reach_the_recovery_file_and_come_back_with_recover() {
    let d = dir();
    let p = |n: &str| d.join(n).display().to_string();
    let scene = d.join("scene.ron");
    let original =
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/scenes/default.ron"))
            .unwrap();
    std::fs::write(&scene, &original).unwrap();
    let recovery = d.join("scene.ron.recovery");
    let _ = std::fs::remove_file(&recovery);
    // Scripted frames are 1/60 s: the edit waits 2 s (120 frames) before it is written.
    let script = format!(
        "0 screenshot {}\n2 set light \"spot\" cone_degrees 25\n60 screenshot {}\n150 quit\n",
        p("unedited.png"),
        p("edited.png"),
    );
    let events = view(&script, &[scene.to_str().unwrap()]);
    let written = events.one("recovery_written");
    assert_eq!(
        Events::text(written, "path"),
        recovery.display().to_string()
    );
    let frame = written["frame"].as_u64().unwrap();
    assert!((120..=130).contains(&frame), "written at frame {frame}");
    assert_eq!(
        std::fs::read(&scene).unwrap(),
        original,
        "the scene file was written"
    );
    let text = std::fs::read_to_string(&recovery).unwrap();
    assert!(text.contains("cone_degrees: 25"), "{text}");

    // The next viewer: found, taken up, then saved over the scene.
    let script = format!(
        "3 recover\n6 screenshot {}\n8 save {}\n10 quit\n",
        p("recovered.png"),
        scene.display(),
    );
    let events = view(&script, &[scene.to_str().unwrap()]);
    assert_eq!(
        Events::text(events.one("recovery_found"), "path"),
        recovery.display().to_string()
    );
    events.one("recovered");
    events.one("saved");
    let (edited, recovered, unedited) = (
        shot("edited.png"),
        shot("recovered.png"),
        shot("unedited.png"),
    );
    let (w, h) = edited.dimensions();
    // Below the overlay's statistics (whose frame time changes every frame).
    assert_eq!(
        changed(&edited, &recovered, (0, w), (170, h), 0),
        0,
        "the recovered scene differs from the edited one"
    );
    assert!(
        changed(&unedited, &recovered, (0, w), (170, h), 12) > 2000,
        "the edit did not come back"
    );
    assert!(
        !recovery.exists(),
        "a Save over the scene leaves the recovery file"
    );
    let saved = std::fs::read_to_string(&scene).unwrap();
    assert!(saved.contains("cone_degrees: 25"), "{saved}");
}

/// The default scene copied into the calling test's folder `sub`, and its bytes.
fn default_scene_in(sub: &str) -> (PathBuf, Vec<u8>) {
    let folder = dir().join(sub);
    if folder.exists() {
        make_writable(&folder);
        std::fs::remove_dir_all(&folder).unwrap();
    }
    std::fs::create_dir_all(&folder).unwrap();
    let original =
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/scenes/default.ron"))
            .unwrap();
    let scene = folder.join("scene.ron");
    std::fs::write(&scene, &original).unwrap();
    (scene, original)
}

fn make_writable(folder: &Path) {
    use std::os::unix::fs::PermissionsExt;
    let _ = std::fs::set_permissions(folder, std::fs::Permissions::from_mode(0o755));
}

/// A recovery file beside `scene` with the spot's cone at 25° (the scene has 22°), ten
/// seconds newer than the scene.
fn newer_recovery_file(scene: &Path, original: &[u8]) -> PathBuf {
    let text = String::from_utf8(original.to_vec()).unwrap();
    assert!(
        text.contains("cone_degrees: 22"),
        "the default scene changed"
    );
    let recovery = PathBuf::from(format!("{}.recovery", scene.display()));
    std::fs::write(
        &recovery,
        text.replace("cone_degrees: 22", "cone_degrees: 25"),
    )
    .unwrap();
    let later =
        std::fs::metadata(scene).unwrap().modified().unwrap() + std::time::Duration::from_secs(10);
    std::fs::File::options()
        .write(true)
        .open(&recovery)
        .unwrap()
        .set_modified(later)
        .unwrap();
    recovery
}

#[test]
#[ignore = "opens a window: needs xvfb-run (Debian xvfb); CI runs it with --ignored"]
fn a_newer_recovery_file_is_offered_f10_deletes_it_and_f9_takes_it_up() {
    let (scene, original) = default_scene_in("offered");
    let arg = scene.to_str().unwrap();
    let p = |n: &str| dir().join(n).display().to_string();

    // Offered, then discarded with F10: the file goes, the scene is as it was.
    let recovery = newer_recovery_file(&scene, &original);
    let script = format!(
        "4 screenshot {}\n5 key F10 press\n8 quit\n",
        p("before.png")
    );
    let events = view(&script, &[arg]);
    assert_eq!(
        Events::text(events.one("recovery_found"), "path"),
        recovery.display().to_string()
    );
    events.one("recovery_discarded");
    assert!(events.of("recovered").is_empty(), "{events:?}");
    assert!(!recovery.exists(), "F10 left the recovery file");
    assert_eq!(std::fs::read(&scene).unwrap(), original);
    // Nothing is offered the next time.
    let events = view("3 quit\n", &[arg]);
    assert!(events.of("recovery_found").is_empty(), "{events:?}");

    // Offered again, taken up with F9: the picture changes, the file is untouched until a
    // Save over it, which writes the edit and removes the recovery file.
    let recovery = newer_recovery_file(&scene, &original);
    let script = format!(
        "3 key F9 press\n6 screenshot {}\n8 save {arg}\n10 quit\n",
        p("taken.png")
    );
    let events = view(&script, &[arg]);
    events.one("recovery_found");
    events.one("recovered");
    events.one("saved");
    let (before, taken) = (shot("before.png"), shot("taken.png"));
    let (w, h) = before.dimensions();
    assert!(
        changed(&before, &taken, (0, w), (170, h), 12) > 2000,
        "F9 did not bring the wider cone"
    );
    assert!(
        !recovery.exists(),
        "a Save over the scene left the recovery file"
    );
    let saved = std::fs::read_to_string(&scene).unwrap();
    assert!(saved.contains("cone_degrees: 25"), "{saved}");
}

/// Checks after a Save into `folder` that failed: its one file byte for byte as it was and
/// nothing else beside it (no partial `.saving` file), the reason in the record and the log.
fn assert_save_failed_cleanly(
    events: &Events,
    log: &str,
    scene: &Path,
    original: &[u8],
    reason: &str,
) {
    let failed = events.one("save_failed");
    assert_eq!(Events::text(failed, "path"), scene.display().to_string());
    let error = Events::text(failed, "error");
    assert!(
        error.contains(reason),
        "the reason is not {reason:?}: {error}"
    );
    assert!(
        log.contains("the scene was not saved") && log.contains(reason),
        "the log does not say why:\n{log}"
    );
    assert_eq!(std::fs::read(scene).unwrap(), original, "the file changed");
    let beside: Vec<_> = std::fs::read_dir(scene.parent().unwrap())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(beside, [scene.file_name().unwrap()], "left beside it");
    assert!(events.of("saved").len() <= 1, "{events:?}");
}

/// A Save into a read-only folder fails, the file stays as it was, the reason is shown, and
/// the edit is still there: a Save elsewhere afterwards writes it. As root (CI) the folder's
/// mode alone does not stop a write, so the viewer runs without CAP_DAC_OVERRIDE (setpriv
/// drops it from the bounding set before exec), as any other user would.
#[test]
#[ignore = "opens a window: needs xvfb-run (Debian xvfb); CI runs it with --ignored"]
fn a_save_into_a_read_only_folder_fails_and_keeps_the_file_and_the_edit() {
    use std::os::unix::fs::PermissionsExt;
    let (scene, original) = default_scene_in("read-only");
    let folder = scene.parent().unwrap().to_path_buf();
    std::fs::set_permissions(&folder, std::fs::Permissions::from_mode(0o555)).unwrap();
    let elsewhere = dir().join("elsewhere.ron");
    let _ = std::fs::remove_file(&elsewhere);
    let root = Command::new("id").arg("-u").output().unwrap().stdout == b"0\n";
    let wrapper: &[&str] = if root {
        &[
            "setpriv",
            "--bounding-set=-dac_override,-dac_read_search",
            "--",
        ]
    } else {
        &[]
    };
    let script = format!(
        "2 set light \"spot\" cone_degrees 25\n3 save {}\n5 save {}\n7 quit\n",
        scene.display(),
        elsewhere.display()
    );
    let (events, log) = view_under(wrapper, &script, &[scene.to_str().unwrap()]);
    make_writable(&folder);
    assert_save_failed_cleanly(&events, &log, &scene, &original, "Permission denied");
    assert_eq!(
        Events::text(events.one("saved"), "path"),
        elsewhere.display().to_string()
    );
    let saved = std::fs::read_to_string(&elsewhere).unwrap();
    assert!(
        saved.contains("cone_degrees: 25"),
        "the edit was lost: {saved}"
    );
}

/// A Save that meets a full disk, simulated by a file size limit on the viewer (`prlimit
/// --fsize`, below the saved scene's length and above the event record's): the write fails
/// part way, the partial file is removed, the original stays byte for byte, and the reason is
/// shown. The same limit stops every later write, so the edit's survival is shown by the
/// read-only test above, which fails the same Save at its first step.
#[test]
#[ignore = "opens a window: needs xvfb-run (Debian xvfb); CI runs it with --ignored"]
fn a_save_past_the_file_size_limit_fails_and_keeps_the_file() {
    let (scene, original) = default_scene_in("full");
    // The saved text (a header comment, pretty RON) is longer than this; the record of this
    // short script (under 1 KiB) is shorter.
    let limit: u64 = 2048;
    let (_, document) = engine::assets::scene_file::load_document(&scene).unwrap();
    let text = engine::assets::scene_file::scene_to_ron(&document).unwrap();
    assert!(
        text.len() as u64 > limit,
        "the saved scene fits: {}",
        text.len()
    );
    let script = format!(
        "2 set light \"spot\" cone_degrees 25\n3 save {}\n5 quit\n",
        scene.display()
    );
    let fsize = format!("--fsize={limit}");
    let (events, log) = view_under(&["prlimit", &fsize], &script, &[scene.to_str().unwrap()]);
    assert_save_failed_cleanly(&events, &log, &scene, &original, "file size limit");
    let record = std::fs::metadata(dir().join("events.jsonl")).unwrap().len();
    assert!(record < limit, "the record ({record} bytes) met the limit");
    assert!(
        events.of("finished").len() == 1,
        "the viewer stopped: {events:?}"
    );
}

/// The default scene with `lights` more point lights without a range (each lights every
/// pixel): per-pixel lighting costs about 16 ns a pixel a light on llvmpipe, so 100 of them
/// make a Phong frame about 25 times the default scene's lighting work.
fn heavy_scene(lights: usize) -> PathBuf {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/scenes/default.ron"),
    )
    .unwrap();
    let extra: String = (0..lights)
        .map(|i| {
            format!(
                "        (name: \"load {i}\", light: Some(Point(colour: (0.02, 0.02, 0.02), \
                 intensity: 1, attenuation: (1, 0, 0))), transform: (translation: ({}, 2.5, {}))),\n",
                (i % 10) as f64 - 4.5,
                (i / 10) as f64 - 4.5
            )
        })
        .collect();
    let anchor = "        (name: \"camera\"";
    assert!(text.contains(anchor), "the default scene changed");
    let path = dir().join("heavy.ron");
    std::fs::write(&path, text.replace(anchor, &(extra + anchor))).unwrap();
    path
}

/// Load held: in a scene whose frames take far longer than usual (100 lights: on llvmpipe at
/// 640×360 a few hundred milliseconds a Phong frame, against tens for the default scene),
/// every key is handled in the frame it comes in, the overlay shows each change, and the
/// picture of each input is on screen within two frames, with never more than one frame
/// submitted and unfinished behind the GPU when the next is submitted: the bound one frame in
/// flight gives (the frame the input went into, and the one recorded while the GPU drew it).
/// Measured by wgpu's own word that a frame's work is done (`viewer/latency.rs`), not by the
/// renderer's bookkeeping. llvmpipe's window present waits for the frame it shows, so there
/// the figures are 1 frame and 0 behind (docs/RELIABILITY.md).
#[test]
#[ignore = "opens a window: needs xvfb-run (Debian xvfb); CI runs it with --ignored"]
fn under_load_each_input_shows_within_two_frames_and_one_frame_at_most_waits_behind_the_gpu() {
    let scene = heavy_scene(100);
    // Flat, then Phong, every third frame: each changes the overlay's mode line.
    let mut script = String::new();
    let presses = 8;
    for i in 0..presses {
        let key = if i % 2 == 0 { 3 } else { 1 };
        script += &format!("{} key {key} press\n", 2 + 3 * i);
    }
    script += &format!("{} quit\n", 2 + 3 * presses + 2);
    let events = view(&script, &[scene.to_str().unwrap(), "--size", "640x360"]);
    let keys = events.of("key");
    assert_eq!(keys.len(), presses, "{events:?}");
    let shown = events.of("input_shown");
    assert_eq!(
        shown
            .iter()
            .map(|e| e["input_frame"].as_u64().unwrap())
            .collect::<Vec<_>>(),
        keys.iter()
            .map(|e| e["frame"].as_u64().unwrap())
            .collect::<Vec<_>>(),
        "every key, once, in the frame it was pressed: {events:?}"
    );
    for e in &shown {
        let frames = e["frames"].as_u64().unwrap();
        assert!(
            (1..=2).contains(&frames),
            "an input took {frames} frames: {e}"
        );
    }
    let finished = events.one("finished");
    assert!(
        finished["max_frames_behind"].as_u64().unwrap() <= 1,
        "more than one frame behind the GPU: {finished}"
    );
    assert_eq!(finished["frames_skipped"], 0, "{finished}");
    // Each switch changed the mode line, so each redrew the overlay (beside the first frame).
    assert!(
        finished["overlay_draws"].as_u64().unwrap() > presses as u64,
        "the overlay did not follow the keys: {finished}"
    );
    assert_eq!(events.values_of("shading").len(), presses, "{events:?}");
}

/// The soak's script: `frames` frames of a 50-frame cycle that opens the lab panel, inspects
/// two pixels, steps the comparison view through split and heat map back to off and closes
/// the panel, so that every sample (every 250 frames, a multiple of the cycle) finds the
/// same things shown.
fn soak_script(frames: u64) -> String {
    let mut script = String::new();
    for c in (0..frames).step_by(50) {
        for (at, line) in [
            (0, "key P press"),
            (10, "click 100 110"),
            (20, "key C press"),
            (25, "key C press"),
            (30, "key C press"),
            (35, "key P press"),
            (40, "click 200 120"),
        ] {
            script += &format!("{} {line}\n", c + at);
        }
    }
    script + &format!("{frames} quit\n")
}

/// Hours without growth, the viewer's half, short form: `light_kinds` played for 1 500 frames
/// with the panel, the inspector and the comparison toggled every 50; from the sample at frame
/// 500 (warm-up: shader variants, the panel's font atlas, the comparison's target, the
/// inspector's readbacks made once) to the last, the device's buffers and textures are as many
/// as they were and their bytes the same (every cache is bounded: docs/RELIABILITY.md), and
/// the resident set grows by at most 8 MiB (allocator slack: freed blocks are reused but not
/// always returned; a leak of one 320×180 frame's pixels a cycle would be 6.6 MiB over
/// these 1 000 frames, one of the window's 1280×720 frames, 3.5 MiB, twice). `SOAK_FRAMES=30000`
/// is the long form (docs/RELIABILITY.md has its figures).
#[test]
#[ignore = "opens a window: needs xvfb-run (Debian xvfb); CI runs it with --ignored"]
fn a_demo_played_for_long_with_the_panels_toggled_keeps_memory_flat() {
    let frames: u64 = std::env::var("SOAK_FRAMES")
        .ok()
        .map(|f| f.parse().expect("SOAK_FRAMES is a number of frames"))
        .unwrap_or(1500);
    let script_path = dir().join("soak.txt");
    std::fs::write(&script_path, soak_script(frames)).unwrap();
    let (events, events_path) = events_arg("events.jsonl");
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/demos/light_kinds.ron");
    let output = Command::new("xvfb-run")
        .args([
            "-a",
            "-s",
            "-screen 0 1280x720x24",
            env!("CARGO_BIN_EXE_game"),
            "demo",
        ])
        .arg(&demo)
        .arg("--script")
        .arg(&script_path)
        .args(events)
        .args(["--size", "320x180"])
        .env("XDG_RUNTIME_DIR", std::env::temp_dir())
        .output()
        .expect("xvfb-run runs (install Debian's xvfb)");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "the viewer failed:\n{stderr}");
    let events = Events::read(&events_path);
    assert_eq!(
        events.values_of("compare").len() as u64,
        3 * frames / 50,
        "{stderr}"
    );
    let samples: Vec<&serde_json::Value> = events
        .of("memory")
        .into_iter()
        .filter(|e| {
            e["frame"].as_u64().unwrap() % 250 == 0 && e["frame"].as_u64().unwrap() < frames
        })
        .collect();
    let figures: Vec<String> = samples
        .iter()
        .map(|e| {
            format!(
                "frame {}: resident {:.1} MiB, GPU {} buffers {} textures {} bind groups, {:.2} MiB; allocator {} of {} bytes",
                e["frame"],
                e["resident_bytes"].as_f64().unwrap() / 1048576.0,
                e["gpu_buffers"],
                e["gpu_textures"],
                e["gpu_bind_groups"],
                (e["gpu_buffer_bytes"].as_f64().unwrap() + e["gpu_texture_bytes"].as_f64().unwrap())
                    / 1048576.0,
                e["allocator_allocated_bytes"],
                e["allocator_reserved_bytes"],
            )
        })
        .collect();
    // Read by the long form's reader (docs/RELIABILITY.md); a passing test prints it with
    // --nocapture.
    println!("{}", figures.join("\n"));
    let warm = samples
        .iter()
        .find(|e| e["frame"].as_u64().unwrap() >= 500)
        .expect("a sample after the warm-up");
    let after: Vec<_> = samples
        .iter()
        .filter(|e| e["frame"].as_u64().unwrap() > warm["frame"].as_u64().unwrap())
        .collect();
    assert!(after.len() >= 2, "too few samples after the warm-up");
    for last in &after {
        for field in [
            "gpu_buffers",
            "gpu_textures",
            "gpu_bind_groups",
            "gpu_buffer_bytes",
            "gpu_texture_bytes",
            "allocator_allocated_bytes",
            "allocator_reserved_bytes",
        ] {
            // Null where the backend has no allocator report (GL): None <= None.
            assert!(
                last[field].as_i64() <= warm[field].as_i64(),
                "{field} grew after the warm-up:\n{}",
                figures.join("\n")
            );
        }
        let growth =
            last["resident_bytes"].as_i64().unwrap() - warm["resident_bytes"].as_i64().unwrap();
        assert!(
            growth <= 8 << 20,
            "the resident set grew by {:.1} MiB after the warm-up:\n{}",
            growth as f64 / 1048576.0,
            figures.join("\n")
        );
    }
}

/// A lost GPU device (`lose-device` destroys it, as a driver reset would lose it): the viewer
/// notices (wgpu's device-lost callback), writes the unsaved edit to the recovery file at once,
/// opens a new adapter, device, renderer and surface on the same window and carries on: the
/// picture after it is the one before, pixel for pixel below the overlay's panel, with the same
/// camera (dragged away from the scene's), the same view setting (Gouraud) and the same lab
/// edit (the ambient light), which a Save then writes.
#[test]
#[ignore = "opens a window: needs xvfb-run (Debian xvfb); CI runs it with --ignored"]
fn a_lost_device_is_replaced_and_the_scene_camera_and_edits_carry_on() {
    let (scene, _) = default_scene_in("lost");
    let p = |n: &str| dir().join(n).display().to_string();
    let script = format!(
        "1 drag 60 -20\n2 key 2 press\n2 set ambient 0.3 0.3 0.35\n\
         4 screenshot {}\n5 lose-device\n12 screenshot {}\n13 save {}\n14 quit\n",
        p("before.png"),
        p("after.png"),
        scene.display()
    );
    let events = view(&script, &[scene.to_str().unwrap()]);
    let lost = events.one("device_lost");
    assert_eq!(lost["frame"], 5, "{events:?}");
    let written = events.one("recovery_written");
    assert_eq!(
        written["frame"], 5,
        "the edit was not kept at once: {events:?}"
    );
    events.one("device_recreated");
    events.one("saved");
    let (before, after) = (shot("before.png"), shot("after.png"));
    let (w, h) = before.dimensions();
    assert_eq!(
        changed(&before, &after, (0, w), (170, h), 0),
        0,
        "the picture changed across the new device"
    );
    let unedited = {
        let (scene, _) = default_scene_in("unedited");
        let script = format!(
            "1 drag 60 -20\n2 key 2 press\n4 screenshot {}\n5 quit\n",
            p("unedited.png")
        );
        view(&script, &[scene.to_str().unwrap()]);
        shot("unedited.png")
    };
    assert!(
        changed(&unedited, &after, (0, w), (170, h), 12) > 2000,
        "the edit did not survive the new device"
    );
    let saved = std::fs::read_to_string(&scene).unwrap();
    assert!(saved.contains("ambient: (0.3, 0.3, 0.35)"), "{saved}");
}

/// Where no adapter comes back after a loss (the script's `lose-device no-adapter`), the
/// viewer ends with an error that says so and where the unsaved edits are, having written
/// them to the recovery file first; it does not panic or hang.
#[test]
#[ignore = "opens a window: run with --ignored under Xvfb"]
fn a_lost_device_with_no_adapter_to_replace_it_ends_saying_where_the_edits_are() {
    let (scene, _) = default_scene_in("lost_for_good");
    let script = "2 set ambient 0.3 0.3 0.35\n4 lose-device no-adapter\n30 quit\n";
    let script_path = dir().join("script.txt");
    std::fs::write(&script_path, script).unwrap();
    let (events, events_path) = events_arg("events.jsonl");
    let output = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x720x24"])
        .args([env!("CARGO_BIN_EXE_game"), "view", "--script"])
        .arg(&script_path)
        .args(events)
        .arg(&scene)
        .env("XDG_RUNTIME_DIR", std::env::temp_dir())
        .output()
        .expect("xvfb-run runs (install Debian's xvfb)");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "the viewer went on:\n{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let recovery = scene.with_extension("ron.recovery");
    assert!(
        stderr.contains("the GPU device was lost and no new one could be opened")
            && stderr.contains(&recovery.display().to_string()),
        "{stderr}"
    );
    let events = Events::read(&events_path);
    events.one("device_lost");
    assert!(events.of("device_recreated").is_empty(), "{events:?}");
    let kept = std::fs::read_to_string(&recovery).expect("the recovery file was written");
    assert!(kept.contains("ambient: (0.3, 0.3, 0.35)"), "{kept}");
}
