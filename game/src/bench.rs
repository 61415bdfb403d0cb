//! `game bench`: the engine measuring itself, headless. Frame times are wall time around
//! submit and wait (llvmpipe has no timestamp queries), median and 90th percentile over the
//! measured frames after warm-up; the ECS systems' CPU time is measured apart.

use std::path::Path;
use std::time::Duration;

use anyhow::{Context, Result};
use bevy_ecs::world::World;
use engine::render::Renderer;
use engine::systems::LightCulling;
use glam::UVec2;
use serde::Serialize;

/// One measured configuration.
#[derive(Clone, Debug, Serialize)]
pub struct Cell {
    pub scenario: String,
    pub variant: String,
    pub width: u32,
    pub height: u32,
    pub frames: usize,
    pub median_ms: f64,
    pub p90_ms: f64,
    pub systems_median_ms: f64,
    pub draws: usize,
    pub triangles: usize,
    pub lights: usize,
    pub lights_evaluated: usize,
}

#[derive(Debug, Serialize)]
pub struct Report {
    pub adapter: String,
    pub backend: String,
    pub driver: String,
    pub timing: &'static str,
    pub cells: Vec<Cell>,
}

fn percentile(sorted: &[Duration], p: f64) -> f64 {
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i].as_secs_f64() * 1e3
}

/// Renders `world` `warmup + frames` times and summarises the measured frames.
pub fn measure(
    renderer: &mut Renderer,
    world: &mut World,
    size: UVec2,
    warmup: usize,
    frames: usize,
    scenario: &str,
    variant: &str,
) -> Result<Cell> {
    for _ in 0..warmup {
        renderer.render_timed(world, size)?;
    }
    let mut totals = Vec::with_capacity(frames);
    let mut systems = Vec::with_capacity(frames);
    for _ in 0..frames {
        let t = renderer.render_timed(world, size)?;
        totals.push(t.total);
        systems.push(t.systems);
    }
    totals.sort();
    systems.sort();
    let stats = renderer.stats;
    Ok(Cell {
        scenario: scenario.into(),
        variant: variant.into(),
        width: size.x,
        height: size.y,
        frames,
        median_ms: percentile(&totals, 0.5),
        p90_ms: percentile(&totals, 0.9),
        systems_median_ms: percentile(&systems, 0.5),
        draws: stats.draws,
        triangles: stats.triangles,
        lights: stats.lights,
        lights_evaluated: stats.lights_evaluated,
    })
}

/// The 256-light scene with and without per-object light lists.
fn lights_scenario(renderer: &mut Renderer, quick: bool, cells: &mut Vec<Cell>) -> Result<()> {
    let size = if quick {
        UVec2::new(320, 180)
    } else {
        UVec2::new(1280, 720)
    };
    let frames = if quick { 5 } else { 30 };
    for culling in [true, false] {
        let mut world = engine::scenes::many_lights_scene(16);
        world.insert_resource(LightCulling(culling));
        let variant = if culling {
            "per-object light lists"
        } else {
            "every light per object"
        };
        cells.push(measure(
            renderer,
            &mut world,
            size,
            3,
            frames,
            "256 point lights",
            variant,
        )?);
    }
    Ok(())
}

fn write_report(report: &Report, out: &Path) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let json = serde_json::to_string_pretty(report).context("serialising the report")?;
    let json_path = out.join("report.json");
    std::fs::write(&json_path, json)
        .with_context(|| format!("cannot write {}", json_path.display()))?;
    let mut md = format!(
        "# Benchmark report\n\nAdapter: {} ({}, {}). Frame time: {}.\n\n\
         | scenario | variant | size | median ms | p90 ms | systems ms | draws | triangles | lights | lights evaluated |\n\
         |---|---|---|---|---|---|---|---|---|---|\n",
        report.adapter, report.backend, report.driver, report.timing
    );
    for c in &report.cells {
        md += &format!(
            "| {} | {} | {}×{} | {:.2} | {:.2} | {:.3} | {} | {} | {} | {} |\n",
            c.scenario,
            c.variant,
            c.width,
            c.height,
            c.median_ms,
            c.p90_ms,
            c.systems_median_ms,
            c.draws,
            c.triangles,
            c.lights,
            c.lights_evaluated
        );
    }
    let md_path = out.join("report.md");
    std::fs::write(&md_path, md).with_context(|| format!("cannot write {}", md_path.display()))?;
    Ok(())
}

/// Runs the benchmark matrix and writes `out/report.md` and `out/report.json`.
pub fn run(quick: bool, out: &Path) -> Result<Report> {
    let mut renderer = Renderer::new_headless()?;
    let info = renderer.gpu.info.clone();
    let mut cells = Vec::new();
    lights_scenario(&mut renderer, quick, &mut cells)?;
    let report = Report {
        adapter: info.name,
        backend: format!("{:?}", info.backend),
        driver: format!("{} {}", info.driver, info.driver_info)
            .trim()
            .to_string(),
        timing: "wall time from the ECS schedule to the GPU going idle (submit and wait)",
        cells,
    };
    write_report(&report, out)?;
    Ok(report)
}
