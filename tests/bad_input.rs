//! The adversarial suite (issue 15): generated bad inputs of every class the issue found, each
//! run as the real `game` binary under a memory limit (`prlimit --as`, 3 GiB) and a wall-time
//! limit, asserting no panic, no signal, an exit within the limit and a message naming the
//! file; accepted inputs that render are rendered on the GPU and by the reference, and must
//! cover the same pixels. Each test prints how many cases it ran.
//!
//! Crafted files go to a temporary folder under target/ (never into the repository). Cases
//! are small (`check` where nothing needs rendering, 48×48 renders otherwise), so the suite
//! takes well under a minute on two cores.

#[path = "support/png.rs"]
mod png;
#[path = "support/scratch.rs"]
mod scratch;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use serde_json::{Value, json};

/// The address-space limit of every run: past it an allocation fails (an abort, not a swap).
const MEMORY_LIMIT: u64 = 3 << 30;
/// The wall-time limit of every run; a run past it is killed and the case fails.
const TIME_LIMIT: Duration = Duration::from_secs(30);

struct Outcome {
    args: Vec<String>,
    code: Option<i32>,
    output: String,
    elapsed: Duration,
}

/// The calling test's own folder (see tests/support/scratch.rs).
fn root() -> PathBuf {
    scratch::test_dir()
}

/// A fresh folder for one group of crafted files.
fn scratch(name: &str) -> PathBuf {
    let dir = root().join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
}

/// Runs `game ARGS` under the memory and time limits; stdout and stderr go to files (a pipe
/// could fill and stall a child that the test is not reading yet).
fn game(args: &[&str], envs: &[(&str, &str)]) -> Outcome {
    static RUN: AtomicUsize = AtomicUsize::new(0);
    let n = RUN.fetch_add(1, Ordering::Relaxed);
    let log = root().join(format!("run_{}_{n}.log", std::process::id()));
    let file = std::fs::File::create(&log).unwrap();
    let mut command = Command::new("prlimit");
    command
        .arg(format!("--as={MEMORY_LIMIT}"))
        .arg("--")
        .arg(env!("CARGO_BIN_EXE_game"))
        .args(args)
        .env("XDG_RUNTIME_DIR", std::env::temp_dir())
        .env("RUST_BACKTRACE", "0")
        .stdin(Stdio::null())
        .stdout(file.try_clone().unwrap())
        .stderr(file);
    for (k, v) in envs {
        command.env(k, v);
    }
    let started = Instant::now();
    let mut child = command.spawn().expect("run prlimit and game");
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if started.elapsed() > TIME_LIMIT {
            let _ = child.kill();
            let _ = child.wait();
            panic!(
                "game {args:?} ran past {TIME_LIMIT:?}:\n{}",
                std::fs::read_to_string(&log).unwrap_or_default()
            );
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let output = String::from_utf8_lossy(&std::fs::read(&log).unwrap()).into_owned();
    let _ = std::fs::remove_file(&log);
    Outcome {
        args: args.iter().map(|a| a.to_string()).collect(),
        code: status.code(),
        output,
        elapsed: started.elapsed(),
    }
}

impl Outcome {
    /// No panic, no signal, no failed allocation.
    fn sane(&self) -> &Self {
        let Outcome { args, output, .. } = self;
        assert!(
            self.code.is_some(),
            "game {args:?} was killed by a signal:\n{output}"
        );
        for bad in [
            "panicked",
            "RUST_BACKTRACE",
            "memory allocation of",
            "stack overflow",
        ] {
            assert!(!output.contains(bad), "game {args:?}: {bad}:\n{output}");
        }
        self
    }

    fn ok(&self) -> bool {
        self.code == Some(0)
    }

    /// Sane, and either accepted or refused with a message naming one of `names`.
    fn accepted_or_named(&self, names: &[&str]) -> &Self {
        self.sane();
        if !self.ok() {
            assert!(
                names.iter().any(|n| self.output.contains(n)),
                "game {:?} failed without naming any of {names:?}:\n{}",
                self.args,
                self.output
            );
        }
        self
    }

    /// Refused naming `path` and `needle` when there is one; else accepted or refused naming
    /// `path`.
    fn as_expected(&self, path: &str, needle: Option<&str>) -> &Self {
        match needle {
            Some(needle) => self.refused(&[path, needle]),
            None => self.accepted_or_named(&[path]),
        }
    }

    /// Sane and refused, the message containing every one of `needles`.
    fn refused(&self, needles: &[&str]) -> &Self {
        self.sane();
        assert!(
            !self.ok(),
            "game {:?} was accepted; expected a refusal naming {needles:?}:\n{}",
            self.args,
            self.output
        );
        for needle in needles {
            assert!(
                self.output.contains(needle),
                "game {:?}: the message lacks {needle:?}:\n{}",
                self.args,
                self.output
            );
        }
        self
    }
}

fn report(class: &str, cases: usize) {
    println!("bad_input: class {class}: {cases} cases");
}

fn write(path: &Path, text: impl AsRef<[u8]>) -> String {
    std::fs::write(path, text).unwrap();
    path.to_str().unwrap().to_string()
}

fn mkfifo(path: &Path) -> String {
    let _ = std::fs::remove_file(path);
    let status = Command::new("mkfifo").arg(path).status().expect("mkfifo");
    assert!(status.success());
    path.to_str().unwrap().to_string()
}

fn symlink(target: &str, link: &Path) -> String {
    let _ = std::fs::remove_file(link);
    std::os::unix::fs::symlink(target, link).unwrap();
    link.to_str().unwrap().to_string()
}

// ---------------------------------------------------------------------------------------------
// Scene files

/// A small lit scene with a placeholder for every value the classes push to extremes.
const SCENE: &str = r#"(
  settings: (clear_colour: (0.0, 0.0, 0.0)),
  materials: { "m": Matte((0.8, 0.8, 0.8)) },
  meshes: {
    "box": Cube(size: SIZE),
    "ball": Sphere(radius: RADIUS, sectors: SECTORS, stacks: STACKS),
    "floor": Plane(size: PLANE, subdivisions: SUBDIV),
  },
  entities: [
    (name: "camera", transform: (translation: (0, 1.5, 5), look_at: Some((0, 0, 0)),
        scale: (CS, CS, CS)),
        camera: Some((projection: PROJECTION))),
    (name: "light", transform: (translation: (2, 3, 2)),
        light: Some(Point(colour: (COLOUR, 1, 1), intensity: INTENSITY, range: Some(RANGE)))),
    (name: "spot", transform: (translation: (0, 3, 0), look_at: Some((0, 0, 0))),
        light: Some(Spot(cone_degrees: CONE, intensity: 2))),
    (name: "box", mesh: Some("box"), material: Some("m"), transform: (scale: (SX, 1, SZ))),
    (name: "ball", mesh: Some("ball"), material: Some("m"), transform: (translation: (1.5, 0, 0))),
    (name: "floor", mesh: Some("floor"), material: Some("m"), transform: (translation: (0, -0.5, 0))),
  ],
)"#;

const DEFAULTS: [(&str, &str); 14] = [
    ("SIZE", "1"),
    ("RADIUS", "0.5"),
    ("SECTORS", "16"),
    ("STACKS", "8"),
    ("PLANE", "6"),
    ("SUBDIV", "2"),
    ("CS", "1"),
    (
        "PROJECTION",
        "Perspective(fov_y_degrees: FOV, near: NEAR, far: Some(FAR))",
    ),
    ("COLOUR", "1"),
    ("INTENSITY", "1"),
    ("RANGE", "20"),
    ("CONE", "30"),
    ("SX", "1"),
    ("SZ", "1"),
];

/// The scene with `overrides` (placeholder, value) applied and the rest at their defaults.
fn scene(overrides: &[(&str, &str)]) -> String {
    let mut text = SCENE.to_string();
    let value = |key: &str, default: &str| {
        overrides
            .iter()
            .find(|(k, _)| *k == key)
            .map_or(default.to_string(), |(_, v)| v.to_string())
    };
    for (key, default) in DEFAULTS {
        text = text.replace(key, &value(key, default));
    }
    for (key, default) in [("FOV", "50"), ("NEAR", "0.1"), ("FAR", "100")] {
        text = text.replace(key, &value(key, default));
    }
    text
}

/// The pixels that are not the background (the top-left pixel's colour), as a mask.
fn coverage(path: &Path) -> Vec<bool> {
    let image = image::open(path).expect("a PNG").to_rgba8();
    let background = image.get_pixel(0, 0).0;
    image.pixels().map(|p| p.0 != background).collect()
}

/// Renders `scene` on the GPU and with the reference at 48×48; both must succeed and cover
/// the same pixels, but for a few along silhouettes (the two rasterisers round differently).
/// With `must_draw`, something must be drawn (a mutated scene may legitimately show nothing:
/// a camera moved 4·10⁹ units away).
fn renders_alike(scene: &str, name: &str, must_draw: bool) {
    let dir = root();
    let gpu = dir.join(format!("{name}_gpu.png"));
    let reference = dir.join(format!("{name}_ref.png"));
    let gpu_s = gpu.to_str().unwrap();
    let ref_s = reference.to_str().unwrap();
    let a = game(&["render", scene, "--size", "48x48", "--out", gpu_s], &[]);
    assert!(a.sane().ok(), "{name}: {}", a.output);
    let b = game(
        &[
            "render",
            scene,
            "--size",
            "48x48",
            "--reference",
            "--out",
            ref_s,
        ],
        &[],
    );
    assert!(b.sane().ok(), "{name}: {}", b.output);
    let (a, b) = (coverage(&gpu), coverage(&reference));
    let differ = a.iter().zip(&b).filter(|(x, y)| x != y).count();
    let covered = a.iter().filter(|x| **x).count();
    let covered_ref = b.iter().filter(|x| **x).count();
    assert!(
        !must_draw || covered > 0,
        "{name}: the GPU drew nothing ({covered_ref} pixels in the reference)"
    );
    assert!(
        differ * 20 <= covered.max(covered_ref).max(20),
        "{name}: GPU and reference coverage differ in {differ} pixels (GPU {covered}, reference {covered_ref})"
    );
}

#[test]
fn class_1_values_past_f32_are_refused_where_written() {
    let dir = scratch("class1");
    let fields = [
        "SIZE",
        "RADIUS",
        "PLANE",
        "COLOUR",
        "INTENSITY",
        "RANGE",
        "CONE",
        "SX",
        "SZ",
        "CS",
        "NEAR",
        "FAR",
        "FOV",
    ];
    let values = ["1e39", "4e38", "-1e39", "1e-300", "1e-46", "0", "1e308"];
    let mut cases = 0;
    for field in fields {
        for value in values {
            let file = dir.join(format!("{field}_{value}.ron"));
            let path = write(&file, scene(&[(field, value)]));
            let out = game(&["check", &path], &[]);
            out.accepted_or_named(&[&path]);
            if !out.ok() {
                // Placed at line:column, and the value as written rather than "inf".
                assert!(
                    out.output.contains(&format!("{path}:")),
                    "{path}: no place:\n{}",
                    out.output
                );
                assert!(!out.output.contains(" inf "), "{path}:\n{}", out.output);
            }
            cases += 1;
        }
    }
    // The reproductions of the issue, with what the message must say.
    for (overrides, needle) in [
        (&[("SIZE", "1e39")][..], "1e39 is too large"),
        (&[("RADIUS", "4e38")][..], "4e38 is too large"),
        (&[("PLANE", "1e39")][..], "1e39 is too large"),
    ] {
        let file = dir.join(format!("repro_{cases}.ron"));
        let path = write(&file, scene(overrides));
        game(&["check", &path], &[]).refused(&[&path, needle]);
        cases += 1;
    }
    // The base scene is accepted and renders the same coverage on both renderers.
    let base = write(&dir.join("base.ron"), scene(&[]));
    assert!(game(&["check", &base], &[]).sane().ok());
    renders_alike(&base, "class1_base", true);
    cases += 1;
    report("1 (finite in f64, too big or too small for f32)", cases);
}

#[test]
fn class_3_meshes_past_the_limits_are_refused_not_clamped() {
    let dir = scratch("class3");
    let mut cases = 0;
    type Case<'a> = (&'a [(&'a str, &'a str)], Option<&'a str>);
    let cases_list: &[Case] = &[
        (
            &[("SECTORS", "4096"), ("STACKS", "2000")],
            Some("limit per mesh"),
        ),
        (&[("SECTORS", "100000")], Some("must be 3 to 4096")),
        (&[("SECTORS", "2")], Some("must be 3 to 4096")),
        (&[("STACKS", "1")], Some("must be 2 to 4096")),
        (&[("STACKS", "0")], Some("must be 2 to 4096")),
        (&[("SECTORS", "4294967296")], None),
        (&[("SECTORS", "-1")], None),
        (&[("SUBDIV", "1000000")], Some("must be 1 to 4096")),
        (&[("SUBDIV", "0")], Some("must be 1 to 4096")),
        (&[("SUBDIV", "4096")], Some("limit per mesh")),
        (&[("SUBDIV", "1448")], Some("limit per mesh")),
        (&[("SUBDIV", "1000")], None),
        (&[("SECTORS", "2048"), ("STACKS", "512")], None),
        (
            &[("SECTORS", "4096"), ("STACKS", "4096")],
            Some("limit per mesh"),
        ),
    ];
    for (overrides, needle) in cases_list {
        let file = dir.join(format!("mesh_{cases}.ron"));
        let path = write(&file, scene(overrides));
        let out = game(&["check", &path], &[]);
        out.as_expected(&path, *needle);
        cases += 1;
    }
    // Several big meshes together pass the per-scene limit.
    let mut meshes = String::new();
    let mut entities = String::new();
    for i in 0..5 {
        meshes += &format!("\"s{i}\": Sphere(radius: 1, sectors: 1024, stacks: 500),");
        entities += &format!("(name: \"e{i}\", mesh: Some(\"s{i}\")),");
    }
    let path = write(
        &dir.join("many.ron"),
        format!("(meshes: {{ {meshes} }}, entities: [{entities}])"),
    );
    game(&["check", &path], &[]).refused(&[&path, "limit per scene"]);
    cases += 1;
    report("3 (meshes too big for the adapter)", cases);
}

/// `n` entities in chains of `length` (each the parent of the next), optionally closed into
/// a cycle (one chain only).
fn chain(n: usize, cycle: bool, length: usize) -> String {
    let mut text = String::from("(entities: [\n");
    for i in 0..n {
        let parent = if i % length > 0 {
            format!("Some(\"e{}\")", i - 1)
        } else if cycle {
            format!("Some(\"e{}\")", n - 1)
        } else {
            "None".into()
        };
        text += &format!("(name: \"e{i}\", parent: {parent}),\n");
    }
    text + "])"
}

#[test]
fn class_4_deep_and_cyclic_hierarchies_and_fifos_finish_quickly() {
    let dir = scratch("class4");
    let mut cases = 0;
    for (n, cycle, needle) in [
        (1000, false, None),
        (
            1001,
            false,
            Some("levels deep in the hierarchy; the limit is 1000"),
        ),
        (3000, false, Some("levels deep")),
        (10_000, false, Some("levels deep")),
        (100_000, false, Some("entity \"e1000\" is 1001 levels deep")),
        (
            100_000,
            true,
            Some("the hierarchy has a cycle: e0 → e99999 → e99998"),
        ),
        (2, true, Some("the hierarchy has a cycle")),
    ] {
        let path = write(
            &dir.join(format!("chain_{n}_{cycle}.ron")),
            chain(n, cycle, n),
        );
        let out = game(&["check", &path], &[]);
        match needle {
            Some(needle) => {
                out.refused(&[&path, needle]);
            }
            None => assert!(out.sane().ok(), "{}", out.output),
        }
        println!(
            "bad_input: chain of {n}{}: checked in {:.3} s (the process included)",
            if cycle { " closed into a cycle" } else { "" },
            out.elapsed.as_secs_f64()
        );
        cases += 1;
    }
    // 100 000 entities in 100 chains of 1000: accepted, and the check is linear.
    let path = write(&dir.join("chains.ron"), chain(100_000, false, 1000));
    let out = game(&["check", &path], &[]);
    assert!(out.sane().ok(), "{}", out.output);
    println!(
        "bad_input: 100 chains of 1000: loaded and checked in {:.3} s (the process included)",
        out.elapsed.as_secs_f64()
    );
    cases += 1;
    // Nesting 100 000 deep, in RON and in glTF's JSON: the parsers' recursion limits refuse it.
    let deep = "[".repeat(100_000);
    let path = write(&dir.join("nested.ron"), format!("(entities: {deep}"));
    game(&["check", &path], &[]).refused(&[&path]);
    let path = write(&dir.join("nested.gltf"), format!("{{\"asset\": {deep}"));
    game(&["check", &path], &[]).refused(&[&path]);
    cases += 2;
    // A FIFO in every place a file is read: nothing opens it, so nothing blocks.
    let fifo = mkfifo(&dir.join("pipe.ron"));
    game(&["check", &fifo], &[]).refused(&[&fifo, "is a FIFO"]);
    let fifo_gltf = mkfifo(&dir.join("pipe.gltf"));
    game(&["check", &fifo_gltf], &[]).refused(&[&fifo_gltf, "is a FIFO"]);
    let fifo_png = mkfifo(&dir.join("pipe.png"));
    let uses = [
        "(textures: { \"t\": (path: \"pipe.png\") }, entities: [])",
        "(entities: [(name: \"m\", model: Some((path: \"pipe.gltf\")))])",
        "(meshes: { \"g\": Gltf(path: \"pipe.gltf\") }, entities: [])",
    ];
    for (i, text) in uses.iter().enumerate() {
        let path = write(&dir.join(format!("uses_fifo_{i}.ron")), text);
        game(&["check", &path], &[]).refused(&[&path, "is a FIFO"]);
    }
    let demo = write(
        &dir.join("fifo_demo.ron"),
        "(scene: \"pipe.ron\", duration: 1)",
    );
    game(
        &["demo", &demo, "--headless", "--out", dir.to_str().unwrap()],
        &[],
    )
    .refused(&[&demo, "is a FIFO"]);
    let _ = fifo_png;
    cases += 7;
    report("4 (hangs: deep chains, cycles, FIFOs)", cases);
}

#[test]
fn class_5_special_files_are_refused_for_what_they_are() {
    let dir = scratch("class5");
    let mut cases = 0;
    let zero_ron = symlink("/dev/zero", &dir.join("zero.ron"));
    let zero_gltf = symlink("/dev/zero", &dir.join("zero.gltf"));
    let zero_glb = symlink("/dev/zero", &dir.join("zero.glb"));
    let _zero_png = symlink("/dev/zero", &dir.join("zero.png"));
    let folder = dir.join("folder.ron");
    std::fs::create_dir_all(&folder).unwrap();
    let folder_s = folder.to_str().unwrap().to_string();
    for (file, needle) in [
        (zero_ron.as_str(), "is a character device"),
        (zero_gltf.as_str(), "is a character device"),
        (zero_glb.as_str(), "is a character device"),
        (folder_s.as_str(), "is a directory"),
    ] {
        game(&["check", file], &[]).refused(&[file, needle]);
        game(
            &[
                "render",
                file,
                "--size",
                "8x8",
                "--out",
                &format!("{file}.png"),
            ],
            &[],
        )
        .refused(&[needle]);
        cases += 2;
    }
    for (i, (text, needle)) in [
        (
            "(textures: { \"t\": (path: \"zero.png\") }, entities: [])",
            "is a character device",
        ),
        (
            "(textures: { \"t\": (path: \"/dev/zero\") }, entities: [])",
            "is a character device",
        ),
        (
            "(textures: { \"t\": (path: \".\") }, entities: [])",
            "is a directory",
        ),
        (
            "(entities: [(name: \"m\", model: Some((path: \"zero.gltf\")))])",
            "is a character device",
        ),
        (
            "(entities: [(name: \"m\", model: Some((path: \"/dev/zero\")))])",
            "is a character device",
        ),
        (
            "(meshes: { \"g\": Gltf(path: \"folder.ron\") }, entities: [])",
            "is a directory",
        ),
    ]
    .iter()
    .enumerate()
    {
        let path = write(&dir.join(format!("uses_{i}.ron")), text);
        game(&["check", &path], &[]).refused(&[&path, needle]);
        cases += 1;
    }
    report("5 (special files read without limit)", cases);
}

// ---------------------------------------------------------------------------------------------
// glTF files

/// A textured triangle: positions, texture coordinates and normals in `tri.bin`.
fn triangle() -> Value {
    json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1, "NORMAL": 2}, "material": 0}]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
        "textures": [{"source": 0}],
        "images": [{"uri": "tex.png"}],
        "buffers": [{"uri": "tri.bin", "byteLength": 96}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 36},
            {"buffer": 0, "byteOffset": 36, "byteLength": 24},
            {"buffer": 0, "byteOffset": 60, "byteLength": 36}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
             "min": [-1.0, -1.0, 0.0], "max": [1.0, 1.0, 0.0]},
            {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"},
            {"bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC3"}
        ]
    })
}

/// The triangle's buffer, with `patch` (float index, value) applied.
fn triangle_bin(patch: &[(usize, f32)]) -> Vec<u8> {
    let mut floats: Vec<f32> = vec![
        -1.0, -1.0, 0.0, 1.0, -1.0, 0.0, 0.0, 1.0, 0.0, // positions
        0.0, 0.0, 1.0, 0.0, 0.5, 1.0, // uvs
        0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, // normals
    ];
    for &(i, v) in patch {
        floats[i] = v;
    }
    floats.iter().flat_map(|f| f.to_le_bytes()).collect()
}

/// A 4×4 RGBA PNG, its alpha `alpha` everywhere.
fn png(alpha: u8) -> Vec<u8> {
    let image = image::RgbaImage::from_pixel(4, 4, image::Rgba([200, 120, 40, alpha]));
    let mut bytes = Vec::new();
    image
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .unwrap();
    bytes
}

/// Writes a model folder (`model.gltf`, `tri.bin`, `tex.png`) and returns the model's path.
fn model(dir: &Path, name: &str, gltf: &Value, bin: &[u8]) -> String {
    let folder = dir.join(name);
    std::fs::create_dir_all(&folder).unwrap();
    std::fs::write(folder.join("tri.bin"), bin).unwrap();
    std::fs::write(folder.join("tex.png"), png(255)).unwrap();
    write(
        &folder.join("model.gltf"),
        serde_json::to_vec(gltf).unwrap(),
    )
}

type Mutation = (&'static str, Box<dyn Fn(&mut Value)>, Option<&'static str>);

fn mutations() -> Vec<Mutation> {
    let mut m: Vec<Mutation> = Vec::new();
    // Strides: smaller than the element, odd, past the view.
    for view in 0..3 {
        for stride in [1u64, 2, 4, 8, 12, 252, 256] {
            let expect = match (view, stride) {
                (0 | 2, s) if s < 12 => Some("is smaller than the 12-byte elements"),
                (1, s) if s < 8 => Some("is smaller than the 8-byte elements"),
                _ => None,
            };
            m.push((
                "stride",
                Box::new(move |j: &mut Value| j["bufferViews"][view]["byteStride"] = stride.into()),
                expect,
            ));
        }
    }
    // Image sources.
    m.push((
        "image_empty",
        Box::new(|j| j["images"] = json!([{}])),
        Some("images[0]: has neither a uri nor a bufferView"),
    ));
    m.push((
        "image_view_no_mime",
        Box::new(|j| j["images"] = json!([{"bufferView": 0}])),
        Some("images[0]: has a bufferView but no mimeType"),
    ));
    m.push((
        "image_both",
        Box::new(|j| {
            j["images"] = json!([{"bufferView": 0, "uri": "tex.png", "mimeType": "image/png"}])
        }),
        Some("has both"),
    ));
    m.push((
        "image_view_missing",
        Box::new(|j| j["images"] = json!([{"bufferView": 9, "mimeType": "image/png"}])),
        Some("images[0]"),
    ));
    m.push((
        "image_view_not_png",
        Box::new(|j| j["images"] = json!([{"bufferView": 0, "mimeType": "image/png"}])),
        None,
    ));
    m.push((
        "texture_source_missing",
        Box::new(|j| j["textures"][0]["source"] = 7.into()),
        Some("textures[0]"),
    ));
    // Cameras whose type names the member they lack, and bad values.
    let perspective = json!({"yfov": 0.8, "znear": 0.1});
    let orthographic = json!({"xmag": 1.0, "ymag": 1.0, "znear": 0.1, "zfar": 10.0});
    for (name, camera, expect) in [
        (
            "camera_ortho_without",
            json!({"type": "orthographic", "perspective": perspective}),
            Some("cameras[0]: type is \"orthographic\" but it has no \"orthographic\" member"),
        ),
        (
            "camera_persp_without",
            json!({"type": "perspective", "orthographic": orthographic}),
            Some("cameras[0]: type is \"perspective\" but it has no \"perspective\" member"),
        ),
        (
            "camera_bogus",
            json!({"type": "fisheye", "perspective": perspective}),
            Some("cameras[0]"),
        ),
        (
            "camera_near_zero",
            json!({"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.0}}),
            Some("cameras[0]"),
        ),
        (
            "camera_near_tiny",
            json!({"type": "perspective", "perspective": {"yfov": 0.8, "znear": 1e-45}}),
            Some("cameras[0]"),
        ),
        (
            "camera_ymag_tiny",
            json!({"type": "orthographic", "orthographic": {"xmag": 1e-45, "ymag": 1e-45, "znear": 0.1, "zfar": 10.0}}),
            Some("cameras[0]"),
        ),
        (
            "camera_fov_huge",
            json!({"type": "perspective", "perspective": {"yfov": 1e39, "znear": 0.1}}),
            Some("cameras[0]"),
        ),
    ] {
        m.push((
            name,
            Box::new(move |j| {
                j["cameras"] = json!([camera.clone()]);
                j["nodes"] = json!([{"mesh": 0}, {"camera": 0, "translation": [0, 0, 3]}]);
                j["scenes"][0]["nodes"] = json!([0, 1]);
            }),
            expect,
        ));
    }
    // Lights: a spot without its member, values past f32, a missing light.
    for (name, light, expect) in [
        (
            "light_spot_without",
            json!({"type": "spot"}),
            Some("lights[0]: type is \"spot\" but it has no \"spot\" member"),
        ),
        (
            "light_intensity_huge",
            json!({"type": "point", "intensity": 1e39}),
            Some(
                "extensions.KHR_lights_punctual.lights[0]: (the light of nodes[1]) intensity 1e39",
            ),
        ),
        (
            "light_colour_huge",
            json!({"type": "directional", "color": [1e39, 1, 1]}),
            Some("extensions.KHR_lights_punctual.lights[0]"),
        ),
        (
            "light_power_overflow",
            json!({"type": "point", "color": [3e38, 1, 1], "intensity": 10}),
            Some("overflows a 32-bit float"),
        ),
        (
            "light_range_zero",
            json!({"type": "point", "range": 0}),
            Some("range 0"),
        ),
        (
            "light_negative",
            json!({"type": "point", "intensity": -1}),
            Some("lights[0]"),
        ),
        (
            "light_cone_huge",
            json!({"type": "spot", "spot": {"outerConeAngle": 1e39}}),
            Some("lights[0]"),
        ),
        ("light_fine", json!({"type": "point", "intensity": 5}), None),
    ] {
        m.push((
            name,
            Box::new(move |j| {
                j["extensionsUsed"] = json!(["KHR_lights_punctual"]);
                j["extensions"] = json!({"KHR_lights_punctual": {"lights": [light.clone()]}});
                j["nodes"] = json!([{"mesh": 0}, {"extensions": {"KHR_lights_punctual": {"light": 0}}, "translation": [0, 0, 3]}]);
                j["scenes"][0]["nodes"] = json!([0, 1]);
            }),
            expect,
        ));
    }
    m.push((
        "light_missing",
        Box::new(|j| {
            j["extensionsUsed"] = json!(["KHR_lights_punctual"]);
            j["extensions"] = json!({"KHR_lights_punctual": {"lights": []}});
            j["nodes"][0]["extensions"] = json!({"KHR_lights_punctual": {"light": 3}});
        }),
        Some("nodes[0]"),
    ));
    // Node graphs: cycles, a node used by many parents, depth, missing children.
    m.push((
        "node_own_child",
        Box::new(|j| j["nodes"][0]["children"] = json!([0])),
        Some("the node hierarchy has a cycle"),
    ));
    m.push((
        "node_two_cycle",
        Box::new(|j| {
            j["nodes"] = json!([{"mesh": 0, "children": [1]}, {"children": [0]}]);
        }),
        Some("cycle"),
    ));
    m.push((
        "node_doubling",
        Box::new(|j| {
            let mut nodes: Vec<Value> = (0..40)
                .map(|i| json!({"children": [i + 1, i + 1]}))
                .collect();
            nodes.push(json!({"mesh": 0}));
            j["nodes"] = Value::Array(nodes);
        }),
        Some("entities; the limit is 1000000"),
    ));
    m.push((
        "node_deep",
        Box::new(|j| {
            let mut nodes: Vec<Value> = (0..5000).map(|i| json!({"children": [i + 1]})).collect();
            nodes.push(json!({"mesh": 0}));
            j["nodes"] = Value::Array(nodes);
        }),
        Some("levels deep; the limit is 1000"),
    ));
    m.push((
        "node_scale_extreme",
        Box::new(|j| j["nodes"][0]["scale"] = json!([1e-30, 1.0, 1e30])),
        Some("nodes[0]: its scale (1e-30, 1, 1e30) has a factor of 1e-30"),
    ));
    m.push((
        "node_scale_zero",
        Box::new(|j| j["nodes"][0]["scale"] = json!([0.0, 1.0, 1.0])),
        None,
    ));
    m.push((
        "node_child_missing",
        Box::new(|j| j["nodes"][0]["children"] = json!([42])),
        Some("nodes"),
    ));
    m.push((
        "scene_node_missing",
        Box::new(|j| j["scenes"][0]["nodes"] = json!([42])),
        Some("model.gltf"),
    ));
    // Accessors.
    m.push((
        "accessor_count_zero",
        Box::new(|j| j["accessors"][0]["count"] = 0.into()),
        Some("accessors[0]"),
    ));
    m.push((
        "accessor_count_huge",
        Box::new(|j| j["accessors"][0]["count"] = 3_000_000_000u64.into()),
        Some("model.gltf"),
    ));
    m.push((
        "accessor_count_past_limit",
        Box::new(|j| j["accessors"][0]["count"] = 3_000_000.into()),
        Some("vertices; the limit per mesh is 2097152"),
    ));
    m.push((
        "accessor_sparse",
        Box::new(|j| {
            j["accessors"][1]["sparse"] = json!({"count": 1,
                "indices": {"bufferView": 1, "componentType": 5123},
                "values": {"bufferView": 1}});
        }),
        Some("sparse accessors are not supported"),
    ));
    m.push((
        "accessor_missing",
        Box::new(|j| j["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 99.into()),
        Some("refers to accessor 99"),
    ));
    m.push((
        "accessor_component_bogus",
        Box::new(|j| j["accessors"][0]["componentType"] = 9999.into()),
        Some("model.gltf"),
    ));
    m.push((
        "accessor_type_bogus",
        Box::new(|j| j["accessors"][0]["type"] = "VEC9".into()),
        Some("model.gltf"),
    ));
    m.push((
        "accessor_view_missing",
        Box::new(|j| j["accessors"][1]["bufferView"] = 17.into()),
        Some("model.gltf"),
    ));
    m.push((
        "view_offset_huge",
        Box::new(|j| j["bufferViews"][0]["byteOffset"] = 18_446_744_073_709_551_000u64.into()),
        Some("model.gltf"),
    ));
    m.push((
        "mode_bogus",
        Box::new(|j| j["meshes"][0]["primitives"][0]["mode"] = 77.into()),
        Some("model.gltf"),
    ));
    m.push((
        "buffer_huge",
        Box::new(|j| j["buffers"][0]["byteLength"] = 1u64.wrapping_shl(40).into()),
        Some("declares 1099511627776 bytes"),
    ));
    m.push(("unchanged", Box::new(|_| {}), None));
    m
}

#[test]
fn class_2_crafted_gltf_files_never_panic_the_gltf_crate() {
    let dir = scratch("class2");
    let mut cases = 0;
    for (name, mutate, expect) in mutations() {
        let mut gltf = triangle();
        mutate(&mut gltf);
        let path = model(&dir, &format!("{name}_{cases}"), &gltf, &triangle_bin(&[]));
        let out = game(&["check", &path], &[]);
        out.as_expected(&path, expect);
        cases += 1;
    }
    // NaN and infinite vertex data: refused, naming the accessor and the vertex.
    for (what, float, value, needle) in [
        (
            "position_nan",
            4,
            f32::NAN,
            "POSITION (accessors[0]): vertex 1",
        ),
        (
            "position_inf",
            0,
            f32::INFINITY,
            "POSITION (accessors[0]): vertex 0",
        ),
        ("uv_nan", 9, f32::NAN, "TEXCOORD_0 (accessors[1]): vertex 0"),
        (
            "uv_all_nan",
            14,
            f32::NAN,
            "TEXCOORD_0 (accessors[1]): vertex 2",
        ),
        (
            "normal_nan",
            20,
            f32::NAN,
            "NORMAL (accessors[2]): vertex 1",
        ),
    ] {
        let path = model(&dir, what, &triangle(), &triangle_bin(&[(float, value)]));
        game(&["check", &path], &[]).refused(&[&path, needle, "must be finite"]);
        cases += 1;
    }
    // The unchanged triangle renders alike on the GPU and in the reference.
    let path = model(&dir, "render", &triangle(), &triangle_bin(&[]));
    renders_alike(&path, "class2_triangle", true);
    cases += 1;
    report(
        "2 (crafted glTF: strides, sources, cameras, lights, graphs, accessors)",
        cases,
    );
}

#[test]
fn class_5_gltf_uris_naming_special_files_are_refused() {
    let dir = scratch("class5_gltf");
    let fifo = mkfifo(&dir.join("pipe.bin"));
    let _ = fifo;
    let deep = "../".repeat(40) + "dev/zero";
    let mut cases = 0;
    for (name, buffer_uri, length, image_uri, needle) in [
        (
            "buffer_zero",
            "/dev/zero",
            0u64,
            "tex.png",
            "is a character device",
        ),
        (
            "buffer_zero_len",
            "/dev/zero",
            96,
            "tex.png",
            "is a character device",
        ),
        (
            "buffer_climbing",
            deep.as_str(),
            0,
            "tex.png",
            "is a character device",
        ),
        ("buffer_fifo", "../pipe.bin", 96, "tex.png", "is a FIFO"),
        ("buffer_dir", ".", 0, "tex.png", "is a directory"),
        (
            "image_zero",
            "tri.bin",
            96,
            "/dev/zero",
            "is a character device",
        ),
        (
            "image_climbing",
            "tri.bin",
            96,
            deep.as_str(),
            "is a character device",
        ),
        ("image_fifo", "tri.bin", 96, "../pipe.bin", "is a FIFO"),
        ("image_dir", "tri.bin", 96, ".", "is a directory"),
    ] {
        let mut gltf = triangle();
        gltf["buffers"][0]["uri"] = buffer_uri.into();
        gltf["buffers"][0]["byteLength"] = length.into();
        gltf["images"][0]["uri"] = image_uri.into();
        let path = model(&dir, name, &gltf, &triangle_bin(&[]));
        let out = game(&["check", &path], &[]);
        if name.starts_with("image") {
            // A texture that cannot be read is a visible placeholder with a warning that says
            // why; the model loads.
            assert!(out.sane().ok(), "{name}: {}", out.output);
            assert!(
                out.output.contains(needle) && out.output.contains("magenta checker"),
                "{name}: {}",
                out.output
            );
        } else {
            out.refused(&[&path, needle]);
        }
        cases += 1;
    }
    report("5 (glTF URIs naming special files)", cases);
}

// ---------------------------------------------------------------------------------------------
// Images

#[test]
fn class_6_decompression_bombs_are_refused_from_the_header() {
    let dir = scratch("class6");
    let mut cases = 0;
    // A real 5000×5000 grey PNG (25 MB decoded, a few KB encoded).
    let big = image::GrayImage::new(5000, 5000);
    big.save(dir.join("big_5000.png")).unwrap();
    for (w, h, needle) in [
        (16_384, 16_384, "the limit is 16777216 texels"),
        (20_000, 20_000, "each side must be 1 to 16384"),
        (65_535, 1, "each side must be 1 to 16384"),
        (1, 0, "texture"),
        (16_384, 1025, "the limit is 16777216 texels"),
    ] {
        std::fs::write(dir.join(format!("bomb_{w}x{h}.png")), png::png_header(w, h)).unwrap();
        let scene = write(
            &dir.join(format!("bomb_{w}x{h}.ron")),
            format!("(textures: {{ \"t\": (path: \"bomb_{w}x{h}.png\") }}, entities: [])"),
        );
        game(&["check", &scene], &[]).refused(&[&scene, needle]);
        // The same image as a glTF texture.
        let mut gltf = triangle();
        gltf["images"][0]["uri"] = format!("../bomb_{w}x{h}.png").into();
        let path = model(&dir, &format!("gltf_{w}x{h}"), &gltf, &triangle_bin(&[]));
        let out = game(&["check", &path], &[]);
        out.accepted_or_named(&[&path]);
        if w * h > 1 && (w > 16_384 || w as u64 * h as u64 > 1 << 24) {
            assert!(!out.ok(), "{path}: {}", out.output);
            assert!(out.output.contains("images[0]"), "{}", out.output);
        }
        cases += 2;
    }
    let scene = write(
        &dir.join("big.ron"),
        "(textures: { \"t\": (path: \"big_5000.png\") }, entities: [])",
    );
    game(&["check", &scene], &[]).refused(&[&scene, "5000x5000", "the limit is 16777216"]);
    // Textures that each pass but together pass the scene's budget (512 MiB).
    image::GrayImage::new(4096, 4096)
        .save(dir.join("t4096.png"))
        .unwrap();
    let textures: String = (0..7)
        .map(|i| format!("\"t{i}\": (path: \"t4096.png\"),"))
        .collect();
    let scene = write(
        &dir.join("many.ron"),
        format!("(textures: {{ {textures} }}, entities: [])"),
    );
    game(&["check", &scene], &[]).refused(&[&scene, "the limit is 512 MiB"]);
    cases += 2;
    // A glTF whose JSON passes its limit (the parsed document is several times the text).
    let mut json = vec![b' '; 65 << 20];
    json.extend(b"{}");
    let path = write(&dir.join("huge.gltf"), json);
    game(&["check", &path], &[])
        .refused(&[&path, "its JSON is 68157442 bytes; the limit is 67108864"]);
    cases += 1;
    report("6 (decompression bombs)", cases);
}

// ---------------------------------------------------------------------------------------------
// The command line

#[test]
fn class_7_sizes_and_output_paths_are_checked_before_rendering() {
    let dir = scratch("class7");
    let out = dir.join("out.png");
    let out_s = out.to_str().unwrap();
    let dir_s = dir.to_str().unwrap();
    let mut cases = 0;
    // A file where a demo's --out needs a folder.
    std::fs::write(&out, b"").unwrap();
    for (args, needle) in [
        (
            vec!["render", "--size", "16384x16384", "--out", out_s],
            "the limit is 2048 MiB",
        ),
        (
            vec!["render", "--size", "100000x100000", "--out", out_s],
            "is not allowed",
        ),
        (
            vec!["render", "--size", "4294967295x4294967295", "--out", out_s],
            "is not allowed",
        ),
        (
            vec![
                "render",
                "--size",
                "8192x8192",
                "--reference",
                "--out",
                out_s,
            ],
            "the f64 reference would need",
        ),
        (
            // --compare renders the one-sample and the supersampled reference.
            vec!["render", "--size", "8192x8192", "--compare", "--out", out_s],
            "the GPU frame and 2 f64 references",
        ),
        (
            vec!["render", "--size", "0x5", "--out", out_s],
            "at least 1",
        ),
        (
            vec!["render", "--size", "65536x1", "--out", out_s],
            "is not allowed",
        ),
        (
            vec!["render", "--size=-1x5", "--out", out_s],
            "not a whole number",
        ),
        (
            vec!["render", "--size", "99999999999x1", "--out", out_s],
            "not a whole number",
        ),
        (
            vec!["render", "--size", "8x8", "--out", dir_s],
            "it is a directory",
        ),
        (
            vec!["render", "--size", "8x8", "--out", "/nonexistent-dir/x.png"],
            "cannot write /nonexistent-dir/x.png",
        ),
        (
            vec!["render", "--size", "8x8", "--out", "/dev/zero"],
            "cannot write /dev/zero",
        ),
        (
            vec!["render", "--size", "8x8", "--out", "picture.jpeg"],
            "must end in .png",
        ),
        (
            vec![
                "demo",
                "../assets/demos/light_kinds.ron",
                "--headless",
                "--gif",
                dir_s,
                "--size",
                "8x8",
            ],
            "it is a directory",
        ),
        (
            vec![
                "demo",
                "../assets/demos/light_kinds.ron",
                "--headless",
                "--gif",
                "/nonexistent-dir/a.gif",
                "--size",
                "8x8",
            ],
            "cannot write /nonexistent-dir/a.gif",
        ),
        (
            vec![
                "demo",
                "../assets/demos/light_kinds.ron",
                "--headless",
                "--out",
                out_s,
                "--size",
                "8x8",
            ],
            "not a directory",
        ),
        (
            vec![
                "demo",
                "../assets/demos/light_kinds.ron",
                "--headless",
                "--out",
                dir_s,
                "--size",
                "0x8",
            ],
            "at least 1",
        ),
        (
            vec![
                "demo",
                "../assets/demos/light_kinds.ron",
                "--headless",
                "--out",
                dir_s,
                "--size",
                "16384x16384",
            ],
            "the limit is 2048 MiB",
        ),
    ] {
        let started = Instant::now();
        // The demo paths are relative to the game crate's folder, where cargo runs tests.
        game(&args, &[]).refused(&[needle]);
        assert!(
            started.elapsed() < Duration::from_secs(10),
            "{args:?} was refused only after {:?}",
            started.elapsed()
        );
        cases += 1;
    }
    // The GIF is written as frames are rendered: three frames, a three-frame GIF.
    let gif = dir.join("three.gif");
    let run = game(
        &[
            "demo",
            "../assets/demos/light_kinds.ron",
            "--headless",
            "--frames",
            "0..3",
            "--gif",
            gif.to_str().unwrap(),
            "--size",
            "32x24",
        ],
        &[],
    );
    assert!(run.sane().ok(), "{}", run.output);
    let decoder = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(
        std::fs::File::open(&gif).unwrap(),
    ))
    .unwrap();
    use image::AnimationDecoder;
    assert_eq!(decoder.into_frames().count(), 3);
    cases += 1;
    report("7 (render sizes, output paths, streaming GIF)", cases);
}

#[test]
fn class_8_wrong_pictures_are_errors_and_opaque_materials_write_alpha_1() {
    let dir = scratch("class8");
    let mut cases = 0;
    let ortho = |h: &str| format!("Orthographic(height: {h}, near: 0.1, far: 100)");
    let (tiny, tinier) = (ortho("1e-300"), ortho("1e-40"));
    for (overrides, needle) in [
        (
            &[("COLOUR", "3e38"), ("INTENSITY", "10")][..],
            "colour (3e38, 1, 1) × intensity 10 overflows a 32-bit float",
        ),
        (&[("NEAR", "1e-300")][..], "near = 1e-300"),
        (&[("FOV", "1e-10")][..], "1e-10 is not a field of view"),
        (&[("PROJECTION", tiny.as_str())][..], "height = 1e-300"),
        (&[("PROJECTION", tinier.as_str())][..], "height = 1e-40"),
        (
            &[("SX", "1e-30"), ("SZ", "1e30")][..],
            "1e-30 is not a scale factor",
        ),
        (&[("CS", "0")][..], "0 is not a scale factor"),
    ] {
        let path = write(&dir.join(format!("case_{cases}.ron")), scene(overrides));
        game(&["check", &path], &[]).refused(&[&path, needle]);
        let png = dir.join("x.png");
        game(
            &[
                "render",
                &path,
                "--size",
                "16x16",
                "--out",
                png.to_str().unwrap(),
            ],
            &[],
        )
        .refused(&[&path, needle]);
        cases += 1;
    }
    // An opaque material textured with a half-transparent PNG: alpha 1 in the output on both
    // renderers (the texture's alpha is not the material's opacity).
    std::fs::write(dir.join("half.png"), png(128)).unwrap();
    let text = r#"(textures: { "half": (path: "half.png") },
          materials: { "m": Phong(ka: (0.5,0.5,0.5), kd: (0.8,0.8,0.8), ks: (0,0,0), shininess: 1,
                                    texture: Some("half")) },
          meshes: { "floor": Plane(size: 40) },
          entities: [
            (name: "camera", transform: (translation: (0, 2, 0.01), look_at: Some((0, 0, 0))),
                camera: Some((projection: Perspective(fov_y_degrees: 60, near: 0.1)))),
            (name: "sun", transform: (look_at: Some((0, -1, 0))), light: Some(Directional(intensity: 1))),
            (name: "floor", mesh: Some("floor"), material: Some("m")),
          ])"#;
    let path = write(&dir.join("opaque.ron"), text);
    for reference in [false, true] {
        let out = dir.join(format!("opaque_{reference}.png"));
        let mut args = vec![
            "render",
            &path,
            "--size",
            "24x24",
            "--out",
            out.to_str().unwrap(),
        ];
        if reference {
            args.push("--reference");
        }
        let run = game(&args, &[]);
        assert!(run.sane().ok(), "{}", run.output);
        let image = image::open(&out).unwrap().to_rgba8();
        assert!(
            image.pixels().all(|p| p.0[3] == 255),
            "an opaque material wrote alpha below 1 (reference: {reference})"
        );
        cases += 1;
    }
    // The same through glTF: an OPAQUE material whose texture is half transparent.
    let gltf_dir = dir.join("gltf_opaque");
    std::fs::create_dir_all(&gltf_dir).unwrap();
    let model_path = model(&dir, "gltf_opaque", &triangle(), &triangle_bin(&[]));
    std::fs::write(gltf_dir.join("tex.png"), png(128)).unwrap();
    let out = dir.join("gltf_opaque.png");
    let run = game(
        &[
            "render",
            &model_path,
            "--size",
            "24x24",
            "--out",
            out.to_str().unwrap(),
        ],
        &[],
    );
    assert!(run.sane().ok(), "{}", run.output);
    let image = image::open(&out).unwrap().to_rgba8();
    assert!(
        image.pixels().all(|p| p.0[3] == 255),
        "glTF OPAQUE wrote alpha below 1"
    );
    cases += 1;
    report("8 (exit 0 with a wrong picture)", cases);
}

#[test]
fn class_9_messages_name_the_file_the_place_and_what_was_written() {
    let dir = scratch("class9");
    let mut cases = 0;
    // Values past f32: the number as written, at line:column.
    let path = write(&dir.join("f32.ron"), scene(&[("INTENSITY", "1e39")]));
    game(&["check", &path], &[]).refused(&[&format!("{path}:14:"), "1e39 is too large"]);
    cases += 1;
    // Whole-scene problems at the entity's line:column, not at "entities".
    let path = write(
        &dir.join("flaps.ron"),
        "(entities: [\n  (name: \"w\", light: Some(Warn(concentration: 1, flaps: (x: (Some(2), Some(1)))))),\n])",
    );
    let out = game(&["check", &path], &[]);
    out.refused(&[&format!("{path}:2:"), "entity \"w\""]);
    assert!(!out.output.contains(":entities:"), "{}", out.output);
    cases += 1;
    // A FIFO, a directory and a device as texture, model or demo scene: said for what they are.
    let fifo = mkfifo(&dir.join("pipe.png"));
    let _ = fifo;
    std::fs::create_dir_all(dir.join("folder.gltf")).unwrap();
    for (text, needle) in [
        (
            "(textures: { \"t\": (path: \"pipe.png\") }, entities: [])",
            "pipe.png is a FIFO (named pipe), not a regular file",
        ),
        (
            "(entities: [(name: \"m\", model: Some((path: \"folder.gltf\")))])",
            "folder.gltf is a directory, not a regular file",
        ),
        (
            "(entities: [(name: \"m\", model: Some((path: \"/dev/null\")))])",
            "/dev/null is a character device, not a regular file",
        ),
    ] {
        let path = write(&dir.join(format!("special_{cases}.ron")), text);
        game(&["check", &path], &[]).refused(&[&path, needle]);
        cases += 1;
    }
    let demo = write(
        &dir.join("demo.ron"),
        "(scene: \"folder.gltf\", duration: 1)",
    );
    game(
        &["demo", &demo, "--headless", "--out", dir.to_str().unwrap()],
        &[],
    )
    .refused(&[&demo, "is a directory"]);
    cases += 1;
    // `--out DIR`.
    game(
        &["render", "--size", "8x8", "--out", dir.to_str().unwrap()],
        &[],
    )
    .refused(&["it is a directory"]);
    cases += 1;
    // Invalid UTF-8 at its line and column; a byte-order mark is fine.
    let path = write(
        &dir.join("latin1.ron"),
        b"(entities: [\n  (name: \"caf\xe9\"),\n])",
    );
    game(&["check", &path], &[]).refused(&[&format!("{path}:2:14"), "not UTF-8"]);
    let path = write(
        &dir.join("bom.ron"),
        b"\xEF\xBB\xBF(entities: [(name: \"a\")])",
    );
    assert!(game(&["check", &path], &[]).sane().ok());
    cases += 2;
    // WGPU_BACKEND=bogus.
    let out = game(
        &[
            "render",
            "--size",
            "8x8",
            "--out",
            dir.join("b.png").to_str().unwrap(),
        ],
        &[("WGPU_BACKEND", "bogus")],
    );
    out.refused(&["WGPU_BACKEND=\"bogus\" names no backend"]);
    assert!(!out.output.contains("Backends(0x0)"), "{}", out.output);
    cases += 1;
    // fps: 0 and fps past the limit, where written; a demo too long.
    std::fs::write(dir.join("s.ron"), "(entities: [])").unwrap();
    for (text, needle) in [
        (
            "(scene: \"s.ron\", duration: 1,\n fps: 0)",
            ":2:7: fps 0 is not a frame rate",
        ),
        (
            "(scene: \"s.ron\", duration: 1,\n fps: 1000)",
            "fps 1000 is not a frame rate",
        ),
        (
            "(scene: \"s.ron\",\n duration: 1e9, fps: 30)",
            "frames; the limit is 100000",
        ),
    ] {
        let path = write(&dir.join(format!("demo_{cases}.ron")), text);
        game(
            &["demo", &path, "--headless", "--out", dir.to_str().unwrap()],
            &[],
        )
        .refused(&[&path, needle]);
        cases += 1;
    }
    // A demo track whose key is past f32, where the track is written.
    std::fs::write(
        dir.join("lit.ron"),
        "(entities: [(name: \"lamp\", light: Some(Point(intensity: 1)))])",
    )
    .unwrap();
    let path = write(
        &dir.join("track.ron"),
        "(scene: \"lit.ron\", duration: 1,\n tracks: [(entity: \"lamp\", property: Intensity, keys: [(0, 1e39)])])",
    );
    game(
        &["demo", &path, "--headless", "--out", dir.to_str().unwrap()],
        &[],
    )
    .refused(&[
        &format!("{path}:2:"),
        "the Intensity track of \"lamp\" at t = 0: 1e39 is too large",
    ]);
    cases += 1;
    // glTF lights at the file and extensions…lights[j], not an entity id.
    let mut gltf = triangle();
    gltf["extensionsUsed"] = json!(["KHR_lights_punctual"]);
    gltf["extensions"] = json!({"KHR_lights_punctual": {"lights": [{"type": "point"}, {"type": "point", "intensity": -2}]}});
    gltf["nodes"] = json!([{"mesh": 0}, {"extensions": {"KHR_lights_punctual": {"light": 1}}}]);
    gltf["scenes"][0]["nodes"] = json!([0, 1]);
    let path = model(&dir, "lights", &gltf, &triangle_bin(&[]));
    let out = game(&["check", &path], &[]);
    out.refused(&[&format!(
        "{path}:extensions.KHR_lights_punctual.lights[1]: (the light of nodes[1]) intensity -2"
    )]);
    assert!(!out.output.contains("entity "), "{}", out.output);
    cases += 1;
    report("9 (messages)", cases);
}

// ---------------------------------------------------------------------------------------------
// Mutations of the project's own files

/// A small deterministic generator (xorshift), so failures reproduce.
struct Random(u64);

impl Random {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

#[test]
fn class_9_mirror_and_glass_values_are_refused_where_written() {
    let dir = scratch("class9_optics");
    let material = |fields: &str| {
        format!(
            "(materials: {{ \"m\": Phong(ka: (0.1, 0.1, 0.1), kd: (0.5, 0.5, 0.5), ks: (0.3, 0.3, 0.3), shininess: 10,\n  {fields}) }},\n entities: [])"
        )
    };
    let mut cases = 0;
    for (text, needle) in [
        (material("ior: 0"), ":2:8: 0 must be a finite number > 0"),
        (
            material("ior: -1.5"),
            ":2:8: -1.5 must be a finite number > 0",
        ),
        (
            material("ior: inf"),
            ":2:8: inf must be a finite number > 0",
        ),
        (material("kr: 1.5"), ":2:7: 1.5 must be a number in [0, 1]"),
        (
            material("kt: -0.25"),
            ":2:7: -0.25 must be a number in [0, 1]",
        ),
        (material("fresnel: 1"), ":2:11: Expected boolean"),
        (
            "(settings: (optics: (depth: 17)), entities: [])".to_string(),
            "a depth of 17 bounces is past the limit of 16",
        ),
        (
            "(settings: (optics: (depth: 1, bounces: 2)), entities: [])".to_string(),
            "bounces",
        ),
        (
            "(settings: (optics: (probe_size: 4)), entities: [])".to_string(),
            "a probe size of 4 texels is outside 8 ..= 1024",
        ),
        (
            "(settings: (optics: (probe_bounces: 0)), entities: [])".to_string(),
            "0 probe bounces is outside 1 ..= 4",
        ),
        (
            "(settings: (optics: (probe_size: 4294967297)), entities: [])".to_string(),
            "a probe size of 4294967297 texels is outside 8 ..= 1024",
        ),
        (
            "(settings: (optics: (room: Some(((1, 0, 1), (-1, 3, 2))))), entities: [])".to_string(),
            "optics room = ([1.0, 0.0, 1.0], [-1.0, 3.0, 2.0]) is not a box",
        ),
        (
            "(settings: (optics: (room: Some(((-1e300, 0, 1), (1, 3, 2))))), entities: [])"
                .to_string(),
            "is not a box: its corners must be finite (as f32",
        ),
        (
            "(settings: (optics: (room: Some(((inf, 0, 1), (1, 3, 2))))), entities: [])"
                .to_string(),
            ":1:35: inf is not a finite number",
        ),
    ] {
        let path = write(&dir.join(format!("case_{cases}.ron")), &text);
        game(&["check", &path], &[]).refused(&[&path, needle]);
        cases += 1;
    }
    // kd + ks + kr above 1 is fine unless the scene asks for energy conservation; then the
    // material is named at its line.
    let text = |conserve: bool| {
        format!(
            "(settings: (optics: (energy_conservation: {conserve})),\n materials: {{\n  \"shiny\": Phong(ka: (0, 0, 0), kd: (0.5, 0.5, 0.5), ks: (0.3, 0.3, 0.3), shininess: 10, kr: 0.4) }},\n entities: [])"
        )
    };
    let path = write(&dir.join("energy_off.ron"), text(false));
    assert!(game(&["check", &path], &[]).sane().ok());
    let path = write(&dir.join("energy_on.ron"), text(true));
    game(&["check", &path], &[]).refused(&[
        &format!("{path}:3:"),
        "material \"shiny\"",
        "kd + ks + kr + kt = 1.2",
        "energy conservation",
    ]);
    cases += 2;
    report("9 (mirrors and glass)", cases);
}

/// Copies of the scene folders beside a link to the models, so relative paths resolve.
fn mutation_tree() -> PathBuf {
    let dir = scratch("mutations");
    for sub in ["scenes", "demos"] {
        std::fs::create_dir_all(dir.join(sub)).unwrap();
    }
    std::os::unix::fs::symlink(repo("assets/models"), dir.join("models")).unwrap();
    for sub in ["scenes", "demos"] {
        for entry in std::fs::read_dir(repo(&format!("assets/{sub}"))).unwrap() {
            let path = entry.unwrap().path();
            // Files only: assets/demos/with-samples needs the samples beside the project.
            if path.is_file() {
                std::fs::copy(&path, dir.join(sub).join(path.file_name().unwrap())).unwrap();
            }
        }
    }
    dir
}

#[test]
fn class_10_mutations_of_the_shipped_scenes_and_models_never_crash() {
    let dir = mutation_tree();
    let mut random = Random(0x9E37_79B9_7F4A_7C15);
    let mut cases = 0;
    let mut accepted = 0;
    let mut rendered = 0;
    let mut files: Vec<(String, Vec<u8>)> = Vec::new();
    for folder in ["scenes", "demos"] {
        for entry in std::fs::read_dir(repo(&format!("assets/{folder}"))).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "ron") {
                let name = format!("{folder}/{}", path.file_name().unwrap().to_str().unwrap());
                files.push((name, std::fs::read(&path).unwrap()));
            }
        }
    }
    files.sort();
    let numbers = [
        "1e39",
        "-1e39",
        "1e-300",
        "0",
        "-1",
        "NaN",
        "inf",
        "4294967296",
        "1e308",
    ];
    for (name, bytes) in &files {
        let text = String::from_utf8_lossy(bytes).into_owned();
        let mut variants: Vec<Vec<u8>> = Vec::new();
        for _ in 0..3 {
            variants.push(bytes[..random.below(bytes.len())].to_vec());
        }
        for _ in 0..3 {
            let mut b = bytes.clone();
            for _ in 0..1 + random.below(3) {
                let i = random.below(b.len());
                b[i] = random.next() as u8;
            }
            variants.push(b);
        }
        // Extreme numbers in place of numbers that are written.
        let spots: Vec<usize> = text
            .char_indices()
            .filter(|&(i, c)| {
                c.is_ascii_digit()
                    && !text[..i]
                        .chars()
                        .last()
                        .is_some_and(|p| p.is_ascii_alphanumeric() || p == '.' || p == '_')
            })
            .map(|(i, _)| i)
            .collect();
        for _ in 0..4 {
            if spots.is_empty() {
                break;
            }
            let at = spots[random.below(spots.len())];
            let end = text[at..]
                .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e' || c == '-'))
                .map_or(text.len(), |e| at + e);
            let number = numbers[random.below(numbers.len())];
            variants.push(format!("{}{number}{}", &text[..at], &text[end..]).into_bytes());
        }
        for (k, variant) in variants.iter().enumerate() {
            let file = dir.join(name.replace(".ron", &format!(".m{k}.ron")));
            let path = write(&file, variant);
            let out = if name.starts_with("demos/") && !name.contains(".scene.") {
                let frames = dir.join("frames");
                std::fs::create_dir_all(&frames).unwrap();
                game(
                    &[
                        "demo",
                        &path,
                        "--headless",
                        "--frames",
                        "0..1",
                        "--size",
                        "16x16",
                        "--out",
                        frames.to_str().unwrap(),
                    ],
                    &[],
                )
            } else {
                game(&["check", &path], &[])
            };
            // A failure names this file or a file it refers to (a demo's scene, a model).
            out.accepted_or_named(&[&path, "assets/models/", "demos/", "scenes/"]);
            accepted += out.ok() as usize;
            // Accepted scenes with a swapped number are rendered by
            // both renderers, which must cover the same pixels.
            if out.ok() && k >= 6 && name.starts_with("scenes/") {
                renders_alike(
                    &path,
                    &format!("mutation_{k}_{}", name.replace('/', "_")),
                    false,
                );
                rendered += 1;
            }
            cases += 1;
        }
    }
    // The models: truncated and flipped GLB bytes, swapped glTF fields.
    for model in ["hierarchy.glb", "lights_camera.gltf", "textured_box.gltf"] {
        let bytes = std::fs::read(repo(&format!("assets/models/{model}"))).unwrap();
        let folder = dir.join("model_mutations");
        std::fs::create_dir_all(&folder).unwrap();
        for sibling in ["textured_box.bin", "checker.png"] {
            let _ = std::fs::copy(
                repo(&format!("assets/models/{sibling}")),
                folder.join(sibling),
            );
        }
        for k in 0..12 {
            let mut b = bytes.clone();
            if k < 4 {
                b.truncate(random.below(b.len()));
            } else {
                for _ in 0..1 + random.below(4) {
                    let i = random.below(b.len());
                    b[i] = random.next() as u8;
                }
            }
            let path = write(&folder.join(format!("m{k}_{model}")), b);
            game(&["check", &path], &[]).accepted_or_named(&[&path]);
            cases += 1;
        }
        if model.ends_with(".gltf") {
            let json: Value = serde_json::from_slice(&bytes).unwrap();
            // Swap two top-level arrays' first elements' fields with each other's values.
            let keys = [
                "accessors",
                "bufferViews",
                "nodes",
                "meshes",
                "materials",
                "cameras",
            ];
            for k in 0..8 {
                let mut j = json.clone();
                let a = keys[random.below(keys.len())];
                let b = keys[random.below(keys.len())];
                if let (Some(x), Some(y)) = (j.get(a).cloned(), j.get(b).cloned()) {
                    j[a] = y;
                    j[b] = x;
                }
                let path = write(
                    &folder.join(format!("swap{k}_{model}")),
                    serde_json::to_vec(&j).unwrap(),
                );
                game(&["check", &path], &[]).accepted_or_named(&[&path]);
                cases += 1;
            }
        }
    }
    println!("bad_input: mutations accepted: {accepted}, of them rendered alike: {rendered}");
    report(
        "10 (mutations of the project's scenes, demos and models)",
        cases,
    );
}

/// The shipped animated model's JSON, and its buffer (embedded as a data URI) decoded.
fn animated_arm() -> (Value, Vec<u8>) {
    use base64::Engine as _;
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/models/animated_arm.gltf");
    let json: Value = serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
    let uri = json["buffers"][0]["uri"].as_str().unwrap().to_string();
    let payload = uri.split_once(";base64,").unwrap().1;
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(payload)
        .unwrap();
    (json, bytes)
}

/// Writes `json` with `buffer` embedded again as `NAME.gltf` in `dir`.
fn animated_model(dir: &Path, name: &str, mut json: Value, buffer: &[u8]) -> String {
    use base64::Engine as _;
    let encoded = base64::engine::general_purpose::STANDARD.encode(buffer);
    json["buffers"][0]["uri"] = format!("data:application/octet-stream;base64,{encoded}").into();
    json["buffers"][0]["byteLength"] = buffer.len().into();
    write(
        &dir.join(format!("{name}.gltf")),
        serde_json::to_vec(&json).unwrap(),
    )
}

/// The byte offset of accessor `a`'s first element.
fn accessor_offset(json: &Value, a: usize) -> usize {
    let view = json["accessors"][a]["bufferView"].as_u64().unwrap() as usize;
    json["bufferViews"][view]["byteOffset"]
        .as_u64()
        .unwrap_or(0) as usize
        + json["accessors"][a]["byteOffset"].as_u64().unwrap_or(0) as usize
}

type MotionCase = (
    &'static str,
    Box<dyn Fn(&mut Value, &mut Vec<u8>)>,
    &'static [&'static str],
);

#[test]
fn class_11_broken_animation_skins_and_morph_targets_are_named_errors() {
    let dir = scratch("class11");
    let float = |json: &Value, a: usize, i: usize| accessor_offset(json, a) + 4 * i;
    let set_f32 = move |json: &Value, buffer: &mut Vec<u8>, a: usize, i: usize, v: f32| {
        let at = float(json, a, i);
        buffer[at..at + 4].copy_from_slice(&v.to_le_bytes());
    };
    // Accessors of assets/models/animated_arm.gltf (assets/models/generate.py writes them in
    // this order): 4 WEIGHTS_0 (floats), 5 JOINTS_0 (bytes), 8 the inverse bind matrices,
    // 13 the morph target's POSITION deltas, 15/16 "Bend"'s first sampler (3 times, 3
    // rotations), 17/18 its cubic rotation (2 times, 6 values).
    let cases: Vec<MotionCase> = vec![
        (
            "times_not_increasing",
            Box::new(move |j, b| set_f32(j, b, 15, 1, 0.0)),
            &[
                "animations[0].channels[0]",
                "keyframe time 1 (0) is not after time 0",
                "times must increase",
            ],
        ),
        (
            "time_nan",
            Box::new(move |j, b| set_f32(j, b, 15, 2, f32::NAN)),
            &["animations[0].samplers[0]", "times must be finite"],
        ),
        (
            "output_infinite",
            Box::new(move |j, b| set_f32(j, b, 16, 5, f32::INFINITY)),
            &["animations[0].samplers[0]", "outputs must be finite"],
        ),
        (
            "cubic_needs_three_per_key",
            Box::new(|j, _| j["animations"][0]["samplers"][1]["output"] = 16.into()),
            &[
                "animations[0].samplers[1]",
                "CubicSpline with 4 numbers per value needs 24",
            ],
        ),
        (
            // An output declared far longer than its keys need is refused before it is read.
            "output_count_huge",
            Box::new(|j, _| j["accessors"][16]["count"] = 200_000_000.into()),
            &[
                "animations[0].samplers[0]",
                "800000000 output numbers",
                "needs 12",
            ],
        ),
        (
            "linear_count_mismatch",
            Box::new(|j, _| j["animations"][0]["samplers"][0]["output"] = 18.into()),
            &["animations[0].samplers[0]", "needs 12"],
        ),
        (
            "target_node_missing",
            Box::new(|j, _| j["animations"][0]["channels"][0]["target"]["node"] = 42.into()),
            &["animations[0].channels[0].target.node", "refers to node 42"],
        ),
        (
            "sampler_missing",
            Box::new(|j, _| j["animations"][1]["channels"][2]["sampler"] = 9.into()),
            &["animations[1].channels[2].sampler", "refers to sampler 9"],
        ),
        (
            "path_bogus",
            Box::new(|j, _| j["animations"][0]["channels"][1]["target"]["path"] = "colour".into()),
            &[
                "animations[0].channels[1].target.path",
                "is not a glTF 2.0 property",
            ],
        ),
        (
            "interpolation_bogus",
            Box::new(|j, _| j["animations"][0]["samplers"][2]["interpolation"] = "SPLINE".into()),
            &[
                "animations[0].samplers[2].interpolation",
                "is not STEP, LINEAR or CUBICSPLINE",
            ],
        ),
        (
            "weights_without_morph_targets",
            Box::new(|j, _| j["animations"][0]["channels"][3]["target"]["node"] = 0.into()),
            &[
                "animations[0].channels[3].target",
                "nodes[0], whose mesh has no morph targets",
            ],
        ),
        (
            "joint_past_the_skin",
            Box::new(|j, b| b[accessor_offset(j, 5)] = 7),
            &[
                "JOINTS_0 (accessors[5])",
                "vertex 0 names joint 7, but its skin has 3",
            ],
        ),
        (
            "joints_as_floats",
            Box::new(|j, _| j["accessors"][5]["componentType"] = 5126.into()),
            &["JOINTS_0 (accessors[5])", "expected Vec4 of [U8, U16]"],
        ),
        (
            "inverse_bind_count",
            Box::new(|j, _| j["skins"][0]["joints"] = json!([1, 2])),
            &[
                "skins[0].inverseBindMatrices (accessors[8])",
                "holds 3 matrices for 2 joints",
            ],
        ),
        (
            "inverse_bind_singular",
            Box::new(move |j, b| set_f32(j, b, 8, 0, 0.0)),
            &[
                "skins[0].inverseBindMatrices",
                "matrix 0 is not a finite, invertible affine matrix",
            ],
        ),
        (
            "skeleton_cycle",
            Box::new(|j, _| j["nodes"][2]["children"] = json!([3, 1])),
            &["cycle"],
        ),
        (
            "skin_missing",
            Box::new(|j, _| j["nodes"][0]["skin"] = 5.into()),
            &["nodes[0].skin", "refers to skin 5"],
        ),
        (
            "joint_node_missing",
            Box::new(|j, _| j["skins"][0]["joints"][2] = 99.into()),
            &["skins[0].joints[2]", "refers to node 99"],
        ),
        (
            "weight_negative",
            Box::new(move |j, b| set_f32(j, b, 4, 0, -0.5)),
            &["WEIGHTS_0 (accessors[4])", "vertex 0 has weight -0.5"],
        ),
        (
            "weights_sum_to_zero",
            Box::new(move |j, b| set_f32(j, b, 4, 0, 0.0)),
            &["WEIGHTS_0", "vertex 0's weights sum to 0"],
        ),
        (
            "joints_past_the_limit",
            Box::new(|j, _| j["skins"][0]["joints"] = json!(vec![1; 1025])),
            &["skins[0].joints", "has 1025 joints; a skin has 1 to 1024"],
        ),
        (
            "keyframes_past_the_limit",
            Box::new(|j, _| j["accessors"][15]["count"] = 2_000_000.into()),
            &[
                "animations",
                "2000014 keyframes; the limit per file is 1048576",
            ],
        ),
        (
            "morph_targets_past_the_limit",
            Box::new(|j, _| {
                j["meshes"][1]["primitives"][0]["targets"] =
                    json!(vec![json!({"POSITION": 13}); 257])
            }),
            &["meshes[1].primitives[0].targets", "257 morph targets"],
        ),
        (
            "morph_delta_count",
            Box::new(|j, _| j["meshes"][1]["primitives"][0]["targets"][0]["POSITION"] = 0.into()),
            &[
                "targets[0].POSITION (accessors[0])",
                "holds 112 deltas for 49 vertices",
            ],
        ),
        (
            "morph_delta_nan",
            Box::new(move |j, b| set_f32(j, b, 13, 4, f32::NAN)),
            &["targets[0].POSITION", "delta 1 is not finite"],
        ),
    ];
    let mut count = 0;
    for (name, mutate, needles) in cases {
        let (mut json, mut buffer) = animated_arm();
        mutate(&mut json, &mut buffer);
        let path = animated_model(&dir, name, json, &buffer);
        let mut wanted = vec![path.as_str()];
        wanted.extend_from_slice(needles);
        game(&["check", &path], &[]).refused(&wanted);
        count += 1;
    }
    // Accepted with a note: weights that do not sum to 1 (normalised, as the spec allows),
    // and morph targets of attributes the engine does not play.
    let notes: Vec<MotionCase> = vec![
        (
            "weights_not_summing_to_one",
            Box::new(move |j, b| set_f32(j, b, 4, 0, 0.5)),
            &["1 vertices' weights did not sum to 1 and were normalised"],
        ),
        (
            "texcoord_target",
            Box::new(|j, _| {
                j["meshes"][1]["primitives"][0]["targets"][0]["TEXCOORD_0"] = 10.into()
            }),
            &[
                "meshes[1].primitives[0].targets[0].TEXCOORD_0: morph targets of TEXCOORD_0 are not played",
            ],
        ),
    ];
    for (name, mutate, needles) in notes {
        let (mut json, mut buffer) = animated_arm();
        mutate(&mut json, &mut buffer);
        let path = animated_model(&dir, name, json, &buffer);
        let out = game(&["check", &path], &[]);
        out.sane();
        assert!(out.ok(), "{name} was refused:\n{}", out.output);
        for needle in needles {
            assert!(
                out.output.contains(needle),
                "{name}: no {needle:?} in\n{}",
                out.output
            );
        }
        count += 1;
    }
    report("11 (animation, skins, morph targets)", count);
}
