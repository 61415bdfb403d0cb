//! `game bench`: the engine measuring itself, headless: how fast each shading path is, how
//! wrong it is against the f64 reference, and what lighting costs above the floor (the same
//! geometry unlit).
//!
//! Frame time is GPU time from timestamp queries around the scene passes where the adapter has
//! them, else wall time around submit and wait; wall time is recorded in every case. Median
//! and 90th percentile over the measured frames after warm-up; the ECS systems' CPU time apart.

mod args;
mod matrix;
mod measure;
mod plot;
mod report;
mod schema;
mod workloads;

pub use args::{BenchArgs, main};
pub use matrix::{Matrix, Only};
pub use schema::{BenchMode, Cell, Report};

use std::path::Path;

use anyhow::{Context, Result};
use engine::render::Renderer;
use engine::scene::Shading;
use engine::scenes::{self};

use crate::bench::matrix::Config;
use crate::bench::measure::Bench;
use crate::bench::workloads::*;

/// Rewrites `dir/report.md` and the plots from `dir/report.json` (after a change to how they
/// are drawn, without measuring again).
pub fn replot(dir: &Path) -> Result<Report> {
    let path = dir.join("report.json");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let report: Report = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a benchmark report", path.display()))?;
    report::write(&report, dir)?;
    plot::write_all(&report, dir)?;
    Ok(report)
}

/// Runs `matrix` and writes `out/report.md`, `out/report.json` and the plots.
pub fn run(matrix: &Matrix, command: &str, out: &Path) -> Result<Report> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut renderer = Renderer::new_headless()?;
    let info = renderer.gpu.info.clone();
    let timestamps = renderer
        .gpu
        .device
        .features()
        .contains(wgpu::Features::TIMESTAMP_QUERY);
    let bar = indicatif::ProgressBar::new(matrix.scene_count() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg:24} [{bar:40}] {pos}/{len} scenes, {eta} left",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    let mut bench = Bench {
        renderer: &mut renderer,
        matrix,
        bar,
    };
    let mut cells = Vec::new();
    if let Some(only) = &matrix.only {
        for scene in only {
            if *scene == Only::Shadows {
                cells.extend(bench.shadows(spheres_with_sun_shadows(20, 8), true)?);
                cells.extend(bench.shadows(point_light_shadows(), false)?);
                continue;
            }
            if *scene == Only::Msaa {
                cells.extend(bench.msaa_rows(matrix.frames < 10)?);
                continue;
            }
            if *scene == Only::Mirrors {
                cells.extend(bench.mirrors()?);
                continue;
            }
            if let Only::Animated { .. } = scene {
                cells.extend(bench.animated(scene.build()?)?);
                continue;
            }
            cells.extend(bench.modes(scene.build()?)?);
        }
        bench.bar.finish_and_clear();
        drop(bench);
        return finish(&renderer, matrix, command, out, timestamps, info, cells);
    }
    for &n in &matrix.grid {
        for &k in &matrix.point_lights {
            cells.extend(bench.modes(spheres(n, k))?);
        }
    }
    for &segments in &matrix.segments {
        for &shininess in &matrix.shininess {
            cells.extend(bench.modes(tessellation(segments, shininess))?);
        }
    }
    // Draw calls with and without instancing, Phong, K = 8.
    for &n in &matrix.grid {
        let mut scene = spheres(n, 8);
        scene.group = "instancing";
        let configs = [
            Config::mode(BenchMode::Phong).variant("instanced"),
            Config {
                instancing: false,
                ..Config::mode(BenchMode::Phong).variant("one draw per object")
            },
        ];
        cells.extend(bench.time(&mut scene, &configs)?);
        bench.bar.inc(1);
    }
    // Shadows: the sun's cascades over the spheres, a point light's cube between walls.
    let n = if matrix.frames < 10 { 10 } else { 20 };
    cells.extend(bench.shadows(spheres_with_sun_shadows(n, 8), true)?);
    cells.extend(bench.shadows(point_light_shadows(), false)?);
    // MSAA: each sample count on the spheres and the tessellation sweep.
    cells.extend(bench.msaa_rows(matrix.frames < 10)?);
    // A planar mirror: the frame with its reflection pass against the frame without.
    cells.extend(bench.mirrors()?);
    // Light culling: 256 small point lights over 256 spheres.
    let mut scene = Scene {
        group: "lights",
        label: "256 point lights".into(),
        n: None,
        k: Some(256),
        segments: None,
        shininess: None,
        world: scenes::many_lights_scene(16),
    };
    let configs = [
        Config::mode(BenchMode::Phong).variant("per-object light lists"),
        Config {
            light_culling: false,
            ..Config::mode(BenchMode::Phong).variant("every light per object")
        },
    ];
    cells.extend(bench.time(&mut scene, &configs)?);
    bench.bar.inc(1);
    bench.bar.finish_and_clear();
    drop(bench);
    finish(&renderer, matrix, command, out, timestamps, info, cells)
}

/// The build profile of this binary: a debug build's CPU side (the systems, recording) is
/// several times slower, so its frame times are not the engine's.
pub fn build_profile() -> &'static str {
    if cfg!(debug_assertions) {
        "debug"
    } else {
        "release"
    }
}

/// Writes the report of the measured `cells`.
fn finish(
    renderer: &Renderer,
    matrix: &Matrix,
    command: &str,
    out: &Path,
    timestamps: bool,
    info: wgpu::AdapterInfo,
    cells: Vec<Cell>,
) -> Result<Report> {
    let report = Report {
        profile: build_profile().into(),
        adapter: info.name,
        backend: format!("{:?}", info.backend),
        driver: info.driver,
        driver_info: info.driver_info,
        timing: format!(
            "{}; Mesa's shader disk cache {}",
            if timestamps {
                "GPU time of the scene passes from timestamp queries (wall time around submit and wait also given)"
            } else {
                "wall time from the ECS schedule to the GPU going idle (the adapter has no timestamp queries)"
            },
            match std::env::var("MESA_SHADER_CACHE_DISABLE").as_deref() {
                Ok("true" | "1") => "off",
                _ => "on",
            }
        ),
        command: command.into(),
        width: matrix.size.x,
        height: matrix.size.y,
        warmup: matrix.warmup,
        frames: matrix.frames,
        auto_budget: Shading::DEFAULT_AUTO_BUDGET,
        auto_costs: renderer.shading_costs,
        auto_calibration_s: renderer.calibration_time.as_secs_f64(),
        cells,
    };
    report::write(&report, out)?;
    plot::write_all(&report, out)?;
    Ok(report)
}
