//! `game`: the engine's command-line front end.
//!
//! - `game render [SCENE] --mode phong|gouraud|flat|auto --size WxH --out FILE.png`: one frame,
//!   headless, to a PNG.
//! - `game bench [--quick] [--out DIR]`: the speed-against-error matrix (see `bench`).
//! - `game gif DIR --out FILE.gif`: a GIF of frames rendered by `game demo` (see `gif`).
//! - `game snapshot SCENE… --goldens DIR`: each scene held to its golden (see `snapshot`).
//! - `game scenes`: the built-in scenes `render` accepts.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use engine::lighting::ShadingMode;
use engine::render::Renderer;
use engine::scene::Shading;
use engine::scenes;

mod args;
mod bench;
mod demo;
mod gif;
mod setup;
mod shard;
mod snapshot;
mod viewer;
use args::{check_output, check_size, parse_shading, parse_size, parse_switch};
use glam::UVec2;
use setup::{apply_shading, apply_shadows, calibrate_if_auto, load_scene, uses_auto_shading};

#[derive(Parser)]
#[command(
    name = "game",
    version,
    about = "The scene engine: render, view and measure scenes lit by the Phong model"
)]
struct Cli {
    /// What to do; without one, the viewer opens on the built-in default scene.
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Walk through a scene in a window (the default command).
    View(ViewArgs),
    /// Play a demo timeline in the window, or render its frames headless.
    Demo(demo::DemoArgs),
    /// Render one frame headless (no window) to a PNG file.
    Render(RenderArgs),
    /// List the built-in scenes.
    Scenes,
    /// Load scene files or glTF models and report what they hold, or the first error.
    Check {
        /// The files to check.
        #[arg(required = true)]
        files: Vec<String>,
    },
    /// Measure frame times headless and write DIR/report.md and DIR/report.json.
    Bench(bench::BenchArgs),
    /// Assemble frame_NNNNN.png files rendered anywhere (e.g. by shards) into one GIF.
    Gif(gif::GifArgs),
    /// Render scenes and compare each with its golden PNG; non-zero exit on any failure.
    Snapshot(snapshot::SnapshotArgs),
    /// Check that ARGS form a valid `game` command line, without running it (for scripts and
    /// manifests; see docs/BATCH.md).
    #[command(hide = true)]
    CheckArgs {
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<String>,
    },
}

#[derive(clap::Args, Default)]
struct ViewArgs {
    /// A scene file (.ron), a glTF model (.gltf, .glb) or a built-in scene name.
    scene: Option<String>,
    /// Present as fast as possible instead of waiting for the display (vsync).
    #[arg(long)]
    no_vsync: bool,
    /// Play an input script (frame-numbered keys, drags, clicks, screenshots) and exit.
    #[arg(long)]
    script: Option<PathBuf>,
    /// The window's size as WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x720", value_parser = parse_size)]
    size: UVec2,
    /// Plays each shading mode for N frames without vsync and prints the frame figures at
    /// exit (scripts/viewer_ratio.sh reads them).
    #[arg(long, hide = true, conflicts_with = "script")]
    measure_frames: Option<u32>,
    /// Write what the viewer does (keys, settings, saves, reloads, errors) to this file, one
    /// JSON object a line, for tests and scripts.
    #[arg(long)]
    events: Option<PathBuf>,
}

#[derive(clap::Args)]
struct RenderArgs {
    /// A scene file (.ron), a glTF model (.gltf, .glb) or a built-in scene name (see
    /// `game scenes`); the built-in default scene when absent.
    scene: Option<String>,
    /// Shading path for every object without its own override: phong, gouraud, flat, or auto
    /// (per object, the cheapest path predicted within 2/255 of Phong). Defaults to the scene
    /// camera's mode.
    #[arg(long, value_parser = parse_shading)]
    mode: Option<Shading>,
    /// Image size as WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x720", value_parser = parse_size)]
    size: UVec2,
    /// Where to write the PNG.
    #[arg(long, default_value = "scene.png")]
    out: PathBuf,
    /// Render on the CPU with the f64 reference renderer instead of the GPU.
    #[arg(long)]
    reference: bool,
    /// Also render the reference and log the GPU image's error against it (and, with
    /// shadows, each shadow-casting light's shadow figures).
    #[arg(long, conflicts_with = "reference")]
    compare: bool,
    /// Shadows from every light (on) or from none (off), whatever the scene says.
    #[arg(long, value_parser = parse_switch)]
    shadows: Option<bool>,
    /// MSAA samples per pixel (1, 2, 4 or 8, as the adapter has them), whatever the scene
    /// says; the scene's setting, else the adapter's default, when absent.
    #[arg(long)]
    msaa: Option<engine::scene::Msaa>,
    /// The reference's samples per pixel side (1 to 8): `--reference` renders N×N samples a
    /// pixel, box-filtered; `--compare` measures the edge pixels against it (4 when absent).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=8))]
    samples: Option<u32>,
    /// The animation clip to pose every animated model in, by name or number (from 0); each
    /// model's first clip when absent.
    #[arg(long)]
    clip: Option<String>,
    /// Seconds into the clip of the posed frame (0 when absent; the clip's loop mode folds a
    /// time past its end).
    #[arg(long)]
    time: Option<f64>,
}

/// `WGPU_BACKEND` must name backends wgpu knows: otherwise wgpu finds none and the message was
/// `Backends(0x0)`.
fn check_backend_env() -> Result<()> {
    let Ok(value) = std::env::var("WGPU_BACKEND") else {
        return Ok(());
    };
    const KNOWN: [&str; 11] = [
        "vulkan", "vk", "dx12", "d3d12", "metal", "mtl", "opengl", "gles", "gl", "webgpu", "noop",
    ];
    let unknown: Vec<&str> = value
        .split(',')
        .map(str::trim)
        .filter(|b| !KNOWN.contains(&b.to_ascii_lowercase().as_str()))
        .collect();
    if !unknown.is_empty() {
        bail!(
            "WGPU_BACKEND={value:?} names no backend wgpu knows ({}): use vulkan or gl here \
             (also dx12, metal; a comma-separated list is allowed)",
            unknown.join(", ")
        );
    }
    Ok(())
}

fn render(args: RenderArgs) -> Result<()> {
    let name = args.scene.as_deref().unwrap_or("default");
    // Fail on a bad size or output path before paying for the scene or the adapter.
    if args.samples.is_some() && !args.reference && !args.compare {
        bail!("--samples sets the reference's samples: it needs --reference or --compare");
    }
    // --compare holds the one-sample reference and the supersampled one.
    let references = if args.compare {
        2
    } else {
        args.reference as u64
    };
    check_size(args.size, references, !args.reference)?;
    check_output(&args.out, "png")?;
    let mut world = load_scene(name)?;
    if args.clip.is_some() || args.time.is_some() {
        engine::scene::pose_players_at(&mut world, args.clip.as_deref(), args.time.unwrap_or(0.0))
            .map_err(|e| anyhow::anyhow!("--clip/--time: {e}"))?;
    }
    if let Some(shading) = args.mode {
        apply_shading(&mut world, shading);
    }
    if let Some(on) = args.shadows {
        apply_shadows(&mut world, on);
    }
    engine::scene::validate_scene(&mut world).with_context(|| format!("scene {name:?}"))?;
    if args.reference && uses_auto_shading(&mut world) {
        // The reference draws what auto would choose on this adapter.
        Renderer::new_headless()?.calibrate_auto_shading(&mut world)?;
    }
    let started = Instant::now();
    if args.reference {
        let grid = args.samples.unwrap_or(1);
        let image = engine::reference::render_reference_supersampled(&mut world, args.size, grid)?
            .to_srgb8();
        let elapsed = started.elapsed();
        image
            .save(&args.out)
            .with_context(|| format!("cannot write {}", args.out.display()))?;
        tracing::info!(
            scene = name,
            renderer = "f64 CPU reference",
            samples_per_pixel = grid * grid,
            frame_ms = elapsed.as_secs_f64() * 1e3,
            "rendered {}",
            args.out.display()
        );
        return Ok(());
    }
    let mut renderer = Renderer::new_headless()?;
    renderer.settings.msaa_override = args.msaa;
    calibrate_if_auto(&mut renderer, &mut world)?;
    let ready = started.elapsed();
    let image = renderer.render(&mut world, args.size)?;
    let rendered = started.elapsed();
    image
        .save(&args.out)
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    let stats = renderer.stats;
    if args.compare {
        let reference = engine::reference::render_reference(&mut world, args.size)?;
        let grid = args.samples.unwrap_or(4);
        let supersampled =
            engine::reference::render_reference_supersampled(&mut world, args.size, grid)?;
        let comparison = engine::metrics::compare_antialiased(&image, &reference, &supersampled);
        tracing::info!(
            msaa = stats.samples,
            "against the f64 reference (edges against {grid}×{grid} samples a pixel): {comparison}"
        );
        for line in engine::metrics::optics_report(&image, &reference) {
            tracing::info!("{line}");
        }
        if !reference.visibility.is_empty() {
            let shown = renderer.render_visibility(&mut world, args.size)?;
            for line in engine::metrics::shadow_report(&shown, &reference) {
                tracing::info!("{line}");
            }
        }
    }
    if let Some(auto) = stats.auto {
        let chosen: Vec<String> = ShadingMode::ALL
            .iter()
            .map(|m| format!("{} {}", m.name(), auto.objects[m.index()]))
            .collect();
        tracing::info!(
            objects = %chosen.join(", "),
            max_predicted_error = auto.max_predicted_error,
            "auto shading chose"
        );
    }
    tracing::info!(
        scene = name,
        adapter = %renderer.gpu.describe(),
        draws = stats.draws,
        culled = stats.culled,
        lights = stats.lights,
        triangles = stats.triangles,
        device_ms = ready.as_secs_f64() * 1e3,
        frame_ms = (rendered - ready).as_secs_f64() * 1e3,
        "rendered {}", args.out.display()
    );
    Ok(())
}

/// What moves in a loaded world: each model's clips (name, duration, channels), its skins
/// (joints, the most joints moving one vertex) and morphed meshes (targets).
fn motion_lines(world: &mut bevy_ecs::world::World) -> Vec<String> {
    use engine::scene::{AnimationClips, Deform};
    let mut lines = Vec::new();
    let mut models = world.query::<&AnimationClips>();
    for clips in models.iter(world) {
        for (i, clip) in clips.clips.iter().enumerate() {
            lines.push(format!(
                "clip {i} \"{}\": {:.3} s, {} channels",
                clip.name,
                clip.duration,
                clip.channels.len()
            ));
        }
    }
    let mut deformed = world.query::<&Deform>();
    let mut skins = std::collections::BTreeMap::<usize, (usize, usize)>::new();
    let mut morphs = std::collections::BTreeMap::<usize, usize>::new();
    for deform in deformed.iter(world) {
        if let Some(skin) = &deform.skin {
            let influences = deform
                .data
                .weights
                .iter()
                .map(|w| w.iter().filter(|&&w| w > 0.0).count());
            let entry = skins.entry(skin.joints.len()).or_default();
            entry.0 += 1;
            entry.1 = entry.1.max(influences.max().unwrap_or(0));
        }
        if !deform.data.morph_positions.is_empty() {
            *morphs.entry(deform.data.morph_positions.len()).or_default() += 1;
        }
    }
    for (joints, (meshes, influences)) in skins {
        lines.push(format!(
            "skinned: {meshes} meshes on {joints} joints, up to {influences} per vertex"
        ));
    }
    for (targets, meshes) in morphs {
        lines.push(format!("morphed: {meshes} meshes with {targets} targets"));
    }
    lines
}

fn check(files: &[String]) -> Result<()> {
    let mut failed = 0;
    for file in files {
        match load_scene(file).and_then(|mut world| {
            engine::scene::validate_scene(&mut world)?;
            Ok(world)
        }) {
            Ok(mut world) => {
                let meshes = world.resource::<engine::scene::MeshStore>().len();
                let entities = world
                    .query::<bevy_ecs::entity::Entity>()
                    .iter(&world)
                    .count();
                println!("ok    {file}: {entities} entities, {meshes} meshes");
                for line in motion_lines(&mut world) {
                    println!("      {line}");
                }
            }
            Err(error) => {
                println!("error {error:#}");
                failed += 1;
            }
        }
    }
    if failed > 0 {
        bail!("{failed} of {} files failed to load", files.len());
    }
    Ok(())
}

/// A write past the file size limit (`ulimit -f`, `prlimit --fsize`: a quota a batch
/// scheduler may set) sends SIGXFSZ, whose default kills the process with no word said.
/// Handled (by a flag nobody reads), the write fails with EFBIG instead, and the error names
/// the file like any other failed write (a frame, a Save). Rejected: `SIG_IGN` through libc,
/// a dependency for one call that signal-hook already makes.
fn write_errors_past_the_size_limit() -> anyhow::Result<()> {
    let noted = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    signal_hook::flag::register(signal_hook::consts::SIGXFSZ, noted)
        .map(|_| ())
        .map_err(|e| anyhow::anyhow!("cannot handle SIGXFSZ: {e}"))
}

fn main() -> std::process::ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| "info,wgpu_core=warn,wgpu_hal=warn,naga=warn".into()),
        )
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .init();
    let cli = Cli::parse();
    if let Err(error) = write_errors_past_the_size_limit() {
        eprintln!("error: {error:#}");
        return std::process::ExitCode::FAILURE;
    }
    if let Err(error) = check_backend_env() {
        eprintln!("error: {error:#}");
        return std::process::ExitCode::FAILURE;
    }
    let command = cli.command.unwrap_or(Command::View(ViewArgs {
        size: UVec2::new(1280, 720),
        ..Default::default()
    }));
    let result = match command {
        Command::Demo(args) => demo::run(args),
        Command::View(args) => viewer::run(viewer::ViewerOptions {
            scene: args.scene,
            demo: None,
            vsync: !args.no_vsync,
            script: args.script,
            size: args.size,
            measure_frames: args.measure_frames,
            events: args.events,
        }),
        Command::Render(args) => render(args),
        Command::Bench(args) => bench::main(args),
        Command::Gif(args) => gif::run(&args).map(|frames| {
            println!("{frames} frames written to {}", args.out.display());
        }),
        Command::CheckArgs { args } => {
            let line = std::iter::once("game".to_string()).chain(args);
            Cli::try_parse_from(line)
                .map(|_| println!("a valid game command line"))
                .map_err(|e| {
                    let e = e.to_string();
                    anyhow::anyhow!(
                        "not a valid game command line: {}",
                        e.trim_start_matches("error: ")
                    )
                })
        }
        Command::Check { files } => check(&files),
        Command::Snapshot(args) => snapshot::run(args),
        Command::Scenes => {
            for (name, what) in scenes::all_built_in() {
                println!("{name:18} {what}");
            }
            Ok(())
        }
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
