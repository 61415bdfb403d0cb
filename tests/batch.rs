//! Batch rendering (docs/BATCH.md): a demo rendered as shards into one folder makes the files
//! of a whole render; `game gif` assembles them into the GIF `game demo --gif` writes, and
//! refuses folders it cannot; the deployment files run valid `game` command lines; a render
//! stopped by a signal leaves whole files only and a rerun finishes it.

#[path = "support/png.rs"]
mod png;
#[path = "support/scratch.rs"]
mod scratch;

use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
}

fn game(args: &[&str], envs: &[(&str, &str)]) -> Output {
    let mut command = Command::new(env!("CARGO_BIN_EXE_game"));
    command
        .args(args)
        .env("XDG_RUNTIME_DIR", std::env::temp_dir())
        .env_remove("JOB_COMPLETION_INDEX")
        .env_remove("SLURM_ARRAY_TASK_ID");
    for (k, v) in envs {
        command.env(k, v);
    }
    command.output().expect("run game")
}

fn assert_ok(output: &Output) -> String {
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert!(output.status.success(), "failed:\n{stderr}");
    stderr
}

/// Fails unless the command failed with a message containing `needle` and no panic.
fn assert_refused(output: &Output, needle: &str) {
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "expected a refusal:\n{stderr}");
    assert!(!stderr.contains("panicked"), "panicked:\n{stderr}");
    assert!(
        stderr.contains(needle),
        "stderr lacks {needle:?}:\n{stderr}"
    );
}

/// The frames in `dir` (its hidden `.render` key left out), with their bytes; no
/// half-written frame may be there.
fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().into_string().unwrap(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .filter(|(name, _)| {
            assert!(!name.ends_with(".partial"), "a half-written {name} is left");
            !name.starts_with('.')
        })
        .collect();
    files.sort();
    files
}

const DEMO: &str = "assets/demos/spot_cone.ron";
/// Seven frames in three shards: 3, 2 and 2, so the uneven rule is exercised.
const FRAMES: &str = "20..27";
const SIZE: &str = "32x18";

fn render_demo(out: &Path, extra: &[&str], envs: &[(&str, &str)]) -> Output {
    let demo = repo(DEMO);
    let mut args = vec![
        "demo",
        demo.to_str().unwrap(),
        "--headless",
        "--out",
        out.to_str().unwrap(),
        "--frames",
        FRAMES,
        "--size",
        SIZE,
    ];
    args.extend(extra);
    game(&args, envs)
}

#[test]
fn three_shards_in_one_folder_make_the_files_of_a_whole_render() {
    let (whole, sharded) = (scratch::fresh("whole"), scratch::fresh("sharded"));
    assert_ok(&render_demo(&whole, &[], &[]));
    // Out of order, as a scheduler may run them; the last through the Kubernetes variable.
    for shard in ["2/3", "0/3"] {
        assert_ok(&render_demo(&sharded, &["--shard", shard], &[]));
    }
    let stderr = assert_ok(&render_demo(
        &sharded,
        &["--shard", "auto/3"],
        &[("JOB_COMPLETION_INDEX", "1")],
    ));
    assert!(
        stderr.contains("shard 1 of 3 (0-based), the index from JOB_COMPLETION_INDEX"),
        "where the index came from is not said:\n{stderr}"
    );
    assert!(
        stderr.contains("renders frames 23..25 of 20..27"),
        "shard 1 of 3 over 20..27 is not 23..25:\n{stderr}"
    );
    let (a, b) = (files(&whole), files(&sharded));
    let names: Vec<&str> = a.iter().map(|(n, _)| n.as_str()).collect();
    let expected: Vec<String> = (20..27).map(|f| format!("frame_{f:05}.png")).collect();
    assert_eq!(names, expected, "the whole render's files");
    assert_eq!(
        b.iter().map(|(n, _)| n).collect::<Vec<_>>(),
        a.iter().map(|(n, _)| n).collect::<Vec<_>>(),
        "the shards wrote other files than the whole render"
    );
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert!(
            x == y,
            "{name} differs between the whole render and its shard"
        );
    }
}

#[test]
fn a_shard_starting_mid_demo_matches_the_frame_of_a_run_from_the_start() {
    // Shard 3/4 of 0..8 starts at frame 6, in a fresh process; the whole run renders 0..8
    // before it. A timeline that accumulated state would differ here.
    let (whole, shard) = (scratch::fresh("whole"), scratch::fresh("shard"));
    let demo = repo("assets/demos/harmony.ron");
    let run = |out: &Path, extra: &[&str]| {
        let mut args = vec![
            "demo",
            demo.to_str().unwrap(),
            "--headless",
            "--out",
            out.to_str().unwrap(),
            "--frames",
            "0..8",
            "--size",
            SIZE,
        ];
        args.extend(extra);
        assert_ok(&game(&args, &[]));
    };
    run(&whole, &[]);
    run(&shard, &["--shard", "3/4"]);
    let shard_files = files(&shard);
    assert_eq!(shard_files.len(), 2, "3/4 of 8 frames is 2");
    for (name, bytes) in shard_files {
        assert!(
            std::fs::read(whole.join(&name)).unwrap() == bytes,
            "{name} depends on the frames rendered before it"
        );
    }
}

#[test]
fn bad_shards_are_clear_errors() {
    let out = scratch::fresh("out");
    for (shard, envs, needle) in [
        ("3/3", &[][..], "the index 3 is not below the count 3"),
        ("0/0", &[][..], "the count must be at least 1"),
        ("1-3", &[][..], "must look like I/N"),
        (
            "auto/3",
            &[][..],
            "neither JOB_COMPLETION_INDEX nor SLURM_ARRAY_TASK_ID is set",
        ),
        (
            "auto/3",
            &[("SLURM_ARRAY_TASK_ID", "x1")][..],
            "SLURM_ARRAY_TASK_ID=\"x1\" is not a shard index",
        ),
        ("auto/3", &[("SLURM_ARRAY_TASK_ID", "3")][..], "--array=0-2"),
    ] {
        assert_refused(&render_demo(&out, &["--shard", shard], envs), needle);
    }
    assert!(
        std::fs::read_dir(&out).unwrap().next().is_none(),
        "a refused shard wrote frames"
    );
    let demo = repo(DEMO);
    let gif = out.join("x.gif");
    assert_refused(
        &game(
            &[
                "demo",
                demo.to_str().unwrap(),
                "--gif",
                gif.to_str().unwrap(),
                "--shard",
                "0/2",
            ],
            &[],
        ),
        "cannot be used with '--shard",
    );
}

#[test]
fn game_gif_of_a_whole_render_is_the_gif_demo_writes() {
    let dir = scratch::fresh("frames");
    let direct = scratch::test_dir().join("direct.gif");
    assert_ok(&render_demo(
        &dir,
        &["--gif", direct.to_str().unwrap()],
        &[],
    ));
    let assembled = scratch::test_dir().join("assembled.gif");
    let demo = repo(DEMO);
    let output = game(
        &[
            "gif",
            dir.to_str().unwrap(),
            "--out",
            assembled.to_str().unwrap(),
            "--demo",
            demo.to_str().unwrap(),
        ],
        &[],
    );
    // --demo asks for all of the demo's frames; this folder holds 20..27 of them.
    assert_refused(&output, "frame_00000.png is missing");
    assert!(!assembled.exists(), "a refused GIF was left behind");
    assert_ok(&game(
        &[
            "gif",
            dir.to_str().unwrap(),
            "--out",
            assembled.to_str().unwrap(),
            "--fps",
            "30",
        ],
        &[],
    ));
    assert!(
        std::fs::read(&assembled).unwrap() == std::fs::read(&direct).unwrap(),
        "the GIF assembled from the PNG frames differs from the one demo --gif wrote"
    );
    let decoder = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(
        std::fs::File::open(&assembled).unwrap(),
    ))
    .unwrap();
    let frames = image::AnimationDecoder::into_frames(decoder)
        .collect_frames()
        .unwrap();
    assert_eq!(frames.len(), 7);
    assert_eq!(frames[0].buffer().dimensions(), (32, 18));
}

#[test]
fn game_gif_refuses_gaps_mixed_sizes_and_files_that_are_not_frames() {
    let frame = |dir: &Path, n: u32, w: u32, h: u32| {
        image::RgbaImage::new(w, h)
            .save(dir.join(format!("frame_{n:05}.png")))
            .unwrap();
    };
    let gif = |dir: &Path| {
        let out = dir.with_extension("gif");
        let output = game(
            &["gif", dir.to_str().unwrap(), "--out", out.to_str().unwrap()],
            &[],
        );
        assert!(
            !out.exists(),
            "{}: a refused GIF was left behind",
            dir.display()
        );
        output
    };

    let gap = scratch::fresh("gap");
    for n in [0, 1, 3] {
        frame(&gap, n, 8, 8);
    }
    assert_refused(&gif(&gap), "frame_00002.png is missing");

    let mixed = scratch::fresh("mixed");
    frame(&mixed, 0, 8, 8);
    frame(&mixed, 1, 8, 6);
    assert_refused(
        &gif(&mixed),
        "frame_00001.png is 8x6, but the frames before it are 8x8",
    );

    let not_png = scratch::fresh("not_png");
    frame(&not_png, 0, 8, 8);
    std::fs::write(not_png.join("frame_00001.png"), "not an image").unwrap();
    assert_refused(&gif(&not_png), "frame_00001.png is not a PNG file");

    let jpeg_named = scratch::fresh("jpeg_named");
    frame(&jpeg_named, 0, 8, 8);
    std::fs::write(jpeg_named.join("frame_00001.jpg"), "").unwrap();
    assert_refused(&gif(&jpeg_named), "frame_00001.jpg is not a frame's name");

    // 20 000 × 20 000 is 6 GB as the renderer's frame: refused from its 80-byte header.
    let bomb = scratch::fresh("bomb");
    frame(&bomb, 0, 8, 8);
    std::fs::write(
        bomb.join("frame_00001.png"),
        png::png_header(20_000, 20_000),
    )
    .unwrap();
    let started = std::time::Instant::now();
    assert_refused(
        &gif(&bomb),
        "frame_00001.png: render size 20000x20000 is not allowed",
    );
    assert!(started.elapsed().as_secs() < 10, "the bomb was decoded");

    // A header that passes but data that does not: found while encoding, the GIF removed.
    let truncated = scratch::fresh("truncated");
    frame(&truncated, 0, 8, 8);
    std::fs::write(truncated.join("frame_00001.png"), png::png_header(8, 8)).unwrap();
    assert_refused(&gif(&truncated), "frame_00001.png: not a readable PNG");

    let folder = scratch::fresh("folder");
    frame(&folder, 0, 8, 8);
    std::fs::create_dir(folder.join("frame_00001.png")).unwrap();
    assert_refused(
        &gif(&folder),
        "frame_00001.png is a directory, not a regular file",
    );

    let empty = scratch::fresh("empty");
    assert_refused(&gif(&empty), "holds no frames");

    // Other files are left alone: a volume's lost+found, a hidden partial frame, logs.
    let others = scratch::fresh("others");
    frame(&others, 4, 8, 8);
    frame(&others, 5, 8, 8);
    std::fs::create_dir(others.join("lost+found")).unwrap();
    std::fs::write(others.join(".frame_00006.png.partial"), "").unwrap();
    std::fs::write(others.join("render.log"), "").unwrap();
    let out = others.with_extension("gif");
    let output = game(
        &[
            "gif",
            others.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        &[],
    );
    assert_ok(&output);
    assert!(String::from_utf8_lossy(&output.stdout).contains("2 frames written"));
}

// ---------------------------------------------------------------------------------------------
// The deployment files (deploy/, Dockerfile). No cluster or image is built here; instead each
// `game` command line they run is checked by the binary's own parser (`game check-args`), and
// then run as the job would run it, on this machine: /app/… (the image's files) read from the
// repository, the shared volume a scratch folder, and --size made tiny so that every shard
// of the demo renders in a second.

fn text(path: &str) -> String {
    std::fs::read_to_string(repo(path)).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// Fails unless `args` (without the leading `game`) is a valid command line of this binary.
fn assert_valid_command(args: &[String], whence: &str) {
    let mut all = vec!["check-args".to_string()];
    all.extend(args.iter().cloned());
    let all: Vec<&str> = all.iter().map(String::as_str).collect();
    let output = game(&all, &[]);
    assert!(
        output.status.success(),
        "{whence}: `game {}` is not a valid command line:\n{}",
        args.join(" "),
        String::from_utf8_lossy(&output.stderr)
    );
}

/// `args` as this machine runs them: the image's /app from the repository, `volume` (the
/// path the job mounts its shared storage at) as `shared`, and a tiny --size.
fn localised(args: &[String], volume: &str, shared: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut size_next = false;
    for arg in args {
        let arg = if size_next {
            "32x18".to_string()
        } else if let Some(rest) = arg.strip_prefix("/app/") {
            let path = repo(rest);
            assert!(
                path.exists(),
                "{arg} is not in the image: no {}",
                path.display()
            );
            path.to_str().unwrap().to_string()
        } else if let Some(rest) = arg.strip_prefix(volume) {
            format!("{}{rest}", shared.display())
        } else {
            arg.clone()
        };
        size_next = arg == "--size";
        out.push(arg);
    }
    out
}

fn run_localised(args: &[String], envs: &[(&str, &str)]) -> String {
    let all: Vec<&str> = args.iter().map(String::as_str).collect();
    let output = game(&all, envs);
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert!(
        output.status.success(),
        "`game {}` failed:\n{stderr}",
        args.join(" ")
    );
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// The value of the first `key: value` line of a YAML file (a line parser: the manifests keep
/// to one value a line, and their `args` are JSON-style flow lists).
fn yaml_value<'a>(yaml: &'a str, key: &str) -> &'a str {
    yaml.lines()
        .find_map(|line| line.trim().strip_prefix(&format!("{key}:")))
        .unwrap_or_else(|| panic!("no {key}: line"))
        .trim()
}

/// The container `args` lists of a manifest.
fn yaml_args(yaml: &str) -> Vec<Vec<String>> {
    yaml.lines()
        .filter_map(|line| line.trim().strip_prefix("args:"))
        .map(|list| serde_json::from_str(list).expect("args is a flow list of strings"))
        .collect()
}

/// The N of `--shard auto/N` in `args`.
fn shard_count(args: &[String]) -> u32 {
    let i = args.iter().position(|a| a == "--shard").expect("a --shard");
    args[i + 1]
        .strip_prefix("auto/")
        .expect("--shard auto/N")
        .parse()
        .unwrap()
}

#[test]
fn the_dockerfile_runs_game_with_a_valid_command_and_ships_what_it_names() {
    let dockerfile = text("Dockerfile");
    let instruction = |name: &str| -> Vec<String> {
        let line = dockerfile
            .lines()
            .find_map(|l| l.strip_prefix(&format!("{name} ")))
            .unwrap_or_else(|| panic!("no {name}"));
        serde_json::from_str(line).unwrap_or_else(|e| panic!("{name} is not a JSON list: {e}"))
    };
    assert_eq!(instruction("ENTRYPOINT"), ["game"]);
    let cmd = instruction("CMD");
    assert_valid_command(&cmd, "Dockerfile CMD");
    for needed in [
        "FROM rust:1.95-bookworm AS build",
        "cargo build --release --locked -p game",
        "FROM debian:bookworm-slim",
        "mesa-vulkan-drivers libvulkan1 libegl1 libgl1-mesa-dri",
        "COPY --from=build /src/target/release/game /usr/local/bin/game",
        "COPY assets /app/assets",
    ] {
        assert!(
            dockerfile.contains(needed),
            "the Dockerfile lacks {needed:?}"
        );
    }
    let ignore = text(".dockerignore");
    assert!(
        ignore.lines().any(|l| l == "target"),
        "the build context would hold target/"
    );
    let frames = scratch::fresh("frames");
    run_localised(&localised(&cmd, "/frames", &frames), &[]);
    assert_eq!(files(&frames).len(), 240, "light_kinds has 8 s at 30 fps");
}

#[test]
fn the_kubernetes_indexed_job_renders_every_frame_and_its_check_passes() {
    let job = text("deploy/k8s-demo-job.yaml");
    let check = text("deploy/k8s-demo-gif.yaml");
    assert_eq!(yaml_value(&job, "completionMode"), "Indexed");
    let completions: u32 = yaml_value(&job, "completions").parse().unwrap();
    let parallelism: u32 = yaml_value(&job, "parallelism").parse().unwrap();
    assert_eq!(parallelism, completions, "every shard at once");
    for yaml in [&job, &check] {
        assert!(
            !yaml.lines().any(|l| l.trim().starts_with("command:")),
            "a command: would replace the image's ENTRYPOINT (game)"
        );
        assert_eq!(yaml_value(yaml, "claimName"), "demo-frames");
        assert_eq!(yaml_value(yaml, "mountPath"), "/frames");
    }
    assert!(
        job.contains("kind: PersistentVolumeClaim\nmetadata:\n  name: demo-frames\n"),
        "the job file declares the claim it mounts"
    );
    let (render, gif) = (yaml_args(&job), yaml_args(&check));
    assert_eq!((render.len(), gif.len()), (1, 1), "one container each");
    let (render, gif) = (&render[0], &gif[0]);
    assert_valid_command(render, "k8s-demo-job.yaml");
    assert_valid_command(gif, "k8s-demo-gif.yaml");
    assert_eq!(
        shard_count(render),
        completions,
        "--shard auto/N against completions"
    );
    let shared = scratch::fresh("pvc");
    let render = localised(render, "/frames", &shared);
    for index in (0..completions).rev() {
        run_localised(&render, &[("JOB_COMPLETION_INDEX", &index.to_string())]);
    }
    let stdout = run_localised(&localised(gif, "/frames", &shared), &[]);
    assert!(stdout.contains("240 frames written"), "{stdout}");
}

/// Runs a Slurm script with bash, a stand-in `apptainer` on the PATH that records its
/// arguments; the bind mount's (host, container) folders and the `game` arguments it was given.
fn slurm_command(script: &str, frames: &Path) -> ((String, String), Vec<String>) {
    let dir = scratch::test_dir();
    let bin = dir.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let fake = bin.join("apptainer");
    std::fs::write(
        &fake,
        "#!/bin/sh\nprintf '%s\\0' \"$@\" > \"$APPTAINER_LOG\"\n",
    )
    .unwrap();
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    let log = dir.join(format!("{script}.args"));
    let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap());
    let output = Command::new("bash")
        .arg(repo(&format!("deploy/{script}")))
        .env("PATH", path)
        .env("APPTAINER_LOG", &log)
        .env("FRAMES", frames)
        .env("IMAGE", "scene-engine.sif")
        .env("SLURM_ARRAY_TASK_ID", "0")
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{script}: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let args: Vec<String> = std::fs::read_to_string(&log)
        .unwrap_or_else(|_| panic!("{script} did not run apptainer"))
        .split_terminator('\0')
        .map(String::from)
        .collect();
    assert_eq!(args[0], "exec", "{args:?}");
    let bind = args.iter().position(|a| a == "--bind").expect("a --bind");
    let (host, container) = args[bind + 1]
        .split_once(':')
        .expect("--bind HOST:CONTAINER");
    let image = args
        .iter()
        .position(|a| a == "scene-engine.sif")
        .expect("$IMAGE");
    assert_eq!(args[image + 1], "game", "{args:?}");
    (
        (host.to_string(), container.to_string()),
        args[image + 2..].to_vec(),
    )
}

#[test]
fn the_slurm_array_renders_every_frame_and_its_check_passes() {
    let script = text("deploy/slurm-demo.sh");
    let array = script
        .lines()
        .find_map(|l| l.strip_prefix("#SBATCH --array="))
        .expect("an #SBATCH --array= line");
    let (first, last) = array.split_once('-').expect("--array=0-LAST");
    assert_eq!(first, "0", "the task id is the 0-based shard index");
    let tasks: u32 = last.parse::<u32>().unwrap() + 1;
    let shared = scratch::fresh("shared");
    let ((host, container), render) = slurm_command("slurm-demo.sh", &shared);
    assert_eq!(Path::new(&host), shared, "frames go to $FRAMES");
    assert_valid_command(&render, "slurm-demo.sh");
    assert_eq!(
        shard_count(&render),
        tasks,
        "--shard auto/N against --array"
    );
    let ((host, container_gif), gif) = slurm_command("slurm-demo-gif.sh", &shared);
    assert_eq!(
        (Path::new(&host), &container_gif),
        (shared.as_path(), &container)
    );
    assert_valid_command(&gif, "slurm-demo-gif.sh");
    let render = localised(&render, &container, &shared);
    for task in 0..tasks {
        run_localised(&render, &[("SLURM_ARRAY_TASK_ID", &task.to_string())]);
    }
    let stdout = run_localised(&localised(&gif, &container, &shared), &[]);
    assert!(stdout.contains("240 frames written"), "{stdout}");
}

/// A scheduler's SIGTERM in the middle of a batch render: the run stops after the frame in
/// hand and says how far it got, every file it left is a whole frame (the very bytes of an
/// uninterrupted render), and the same command run again renders only the rest. Frames of
/// another render in the folder are refused unless --overwrite.
#[test]
fn a_render_stopped_by_a_signal_leaves_whole_frames_and_a_rerun_finishes_it() {
    let demo = repo(DEMO);
    let args = |out: &Path| -> Vec<String> {
        [
            "demo",
            demo.to_str().unwrap(),
            "--headless",
            "--out",
            out.to_str().unwrap(),
            "--frames",
            "0..180",
            "--size",
            "160x90",
        ]
        .map(String::from)
        .to_vec()
    };
    let whole = scratch::fresh("whole");
    assert_ok(&game(&as_strs(&args(&whole)), &[]));
    let whole_files = files(&whole);
    assert_eq!(whole_files.len(), 180);

    let stopped = scratch::fresh("stopped");
    let child = Command::new(env!("CARGO_BIN_EXE_game"))
        .args(args(&stopped))
        .env("XDG_RUNTIME_DIR", std::env::temp_dir())
        .stderr(std::process::Stdio::piped())
        .stdout(std::process::Stdio::null())
        .spawn()
        .expect("run game");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    // Counted by name: while the render runs, a frame being written is there as a partial file.
    let frames_written = |dir: &Path| {
        std::fs::read_dir(dir)
            .unwrap()
            .filter(|e| {
                let name = e.as_ref().unwrap().file_name();
                let name = name.to_string_lossy();
                name.starts_with("frame_") && name.ends_with(".png")
            })
            .count()
    };
    while frames_written(&stopped) < 5 {
        assert!(std::time::Instant::now() < deadline, "no frames written");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    // SAFETY: kill(2) on our own child's pid, which has not been waited for yet.
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGTERM) }, 0);
    let output = child.wait_with_output().expect("wait for game");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        !output.status.success(),
        "a stopped render exited 0:\n{stderr}"
    );
    assert!(stderr.contains("stopped by a signal"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let left = files(&stopped);
    assert!(
        (5..180).contains(&left.len()),
        "{} frames left: the signal came too late to test anything",
        left.len()
    );
    for (name, bytes) in &left {
        let same = whole_files
            .iter()
            .find(|(n, _)| n == name)
            .expect("a frame of the demo");
        assert!(
            &same.1 == bytes,
            "{name} differs from the uninterrupted render's"
        );
    }

    let rerun = assert_ok(&game(&as_strs(&args(&stopped)), &[]));
    assert!(
        rerun.contains(&format!("{} frames already written", left.len())),
        "the rerun did not skip the frames there:\n{rerun}"
    );
    assert!(files(&stopped) == whole_files, "the resumed render differs");

    let mut other = args(&stopped);
    let last = other.len() - 1;
    other[last] = "32x18".into();
    assert_refused(
        &game(&as_strs(&other), &[]),
        "holds frames of another render",
    );
    other.push("--overwrite".into());
    assert_ok(&game(&as_strs(&other), &[]));
    assert_eq!(files(&stopped).len(), 180);
}

fn as_strs(args: &[String]) -> Vec<&str> {
    args.iter().map(String::as_str).collect()
}

/// Special files where a rerun looks for its earlier frames: a FIFO as the folder's `.render`
/// is a clear error naming it, and a FIFO named like a frame is not taken for one (nor
/// opened: that would block); the render writes the frame in its place.
#[test]
fn special_files_in_a_frame_folder_neither_hang_nor_pass_for_frames() {
    let demo = repo(DEMO);
    let out = scratch::fresh("fifos");
    let mkfifo = |path: &Path| {
        let made = Command::new("mkfifo").arg(path).status().expect("mkfifo");
        assert!(made.success());
    };
    let args = [
        "demo",
        demo.to_str().unwrap(),
        "--headless",
        "--out",
        out.to_str().unwrap(),
        "--frames",
        "0..2",
        "--size",
        SIZE,
    ];
    mkfifo(&out.join(".render"));
    assert_refused(&game(&args, &[]), ".render");
    std::fs::remove_file(out.join(".render")).unwrap();
    mkfifo(&out.join("frame_00000.png"));
    assert_ok(&game(&args, &[]));
    let frames = files(&out);
    assert_eq!(frames.len(), 2);
    assert!(
        frames
            .iter()
            .all(|(_, bytes)| bytes.starts_with(b"\x89PNG"))
    );
}
