//! The benchmark's report: every figure in report.json, tables in report.md.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};

use super::{BenchMode, Cell, Report};

fn write_file(path: &Path, contents: &str) -> Result<()> {
    std::fs::write(path, contents).with_context(|| format!("cannot write {}", path.display()))
}

pub fn write(report: &Report, out: &Path) -> Result<()> {
    let json = serde_json::to_string_pretty(report).context("serialising the report")?;
    write_file(&out.join("report.json"), &json)?;
    write_file(&out.join("report.md"), &markdown(report))
}

fn error_columns(cell: &Cell) -> String {
    match cell.error {
        Some(e) => format!(
            "{:.2e} | {:.2e} | {:.1} | {:.3} | {:.4}",
            e.interior_rmse, e.interior_max, e.interior_max_levels, e.peak_ratio, e.flip
        ),
        None => "– | – | – | – | –".into(),
    }
}

fn auto_column(cell: &Cell, budget: f64) -> String {
    match (cell.mode, cell.auto) {
        (BenchMode::Auto, Some(a)) => {
            let within = cell.error.is_some_and(|e| e.interior_max <= budget);
            format!(
                "P {} / G {} / F {}{}",
                a.objects[0],
                a.objects[1],
                a.objects[2],
                if within { "" } else { " **over budget**" }
            )
        }
        _ => String::new(),
    }
}

fn frame_columns(cell: &Cell) -> String {
    let frame = cell.frame();
    format!(
        "{:.2} | {:.2} | {} | {:.2} | {:.3}",
        frame.median_ms,
        frame.p90_ms,
        cell.floor_ratio.map_or("–".into(), |r| format!("{r:.2}")),
        cell.wall.median_ms,
        cell.systems_median_ms
    )
}

/// A matrix row from the mode on: timing, counts, error, and what auto chose.
fn mode_columns(cell: &Cell, budget: f64) -> String {
    let mode = if cell.variant.is_empty() {
        cell.mode.name().to_string()
    } else {
        format!("{} ({})", cell.mode.name(), cell.variant)
    };
    let mut lights = cell.lights_evaluated.to_string();
    if let Some(f) = cell.fragment_lights {
        lights += &format!(" (per fragment mean {:.2}, max {})", f.mean, f.max);
    }
    format!(
        "{} | {} | {} | {} | {} | {} | {}",
        mode,
        frame_columns(cell),
        cell.draws,
        cell.triangles,
        lights,
        error_columns(cell),
        auto_column(cell, budget)
    )
}

pub fn markdown(report: &Report) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Benchmark report\n\n\
         Adapter: **{}** ({}, {}). Build: {}. {}×{}, {} frames measured after {} of warm-up.\n\n\
         Frame time: {}. \"× floor\" is the frame time over the floor's (the same geometry \
         unlit, constant colour). Errors are against the f64 reference renderer's per-pixel \
         Phong, over interior pixels (silhouettes excluded), in linear colour 0–1 (RMSE, max), \
         8-bit sRGB levels (max lv), the brightest interior luminance over the reference's \
         (peak) and mean FLIP. The auto mode's budget is an interior max of {:.4} \
         ({:.0}/255).\n\n\
         Reproduce: `{}`\n",
        report.adapter,
        report.backend,
        format!("{} {}", report.driver, report.driver_info).trim(),
        if report.profile.is_empty() {
            "not recorded"
        } else {
            &report.profile
        },
        report.width,
        report.height,
        report.frames,
        report.warmup,
        report.timing,
        report.auto_budget,
        report.auto_budget * 255.0,
        report.command
    );
    let header = "| median ms | p90 ms | × floor | wall ms | systems ms | draws | triangles | lights evaluated | RMSE | max | max lv | peak | FLIP | auto chose |";
    let rule = "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|";
    let has = |group: &str| report.cells.iter().any(|c| c.group == group);
    if has("spheres") {
        let _ = writeln!(
            md,
            "## The spheres scene (N×N spheres, K point lights)\n\n![frame time against error](speed_vs_error_spheres.svg)\n\n\
         | N | K | mode {header}\n|---|---|---{rule}"
        );
        for c in report.cells.iter().filter(|c| c.group == "spheres") {
            let _ = writeln!(
                md,
                "| {} | {} | {} |",
                c.n.unwrap_or(0),
                c.k.unwrap_or(0),
                mode_columns(c, report.auto_budget)
            );
        }
    }
    if has("tessellation") {
        let _ = writeln!(
            md,
            "\n## Tessellation sweep (one sphere under a near point light)\n\n![frame time against error](speed_vs_error_tessellation.svg)\n\n\
         | segments | n | mode {header}\n|---|---|---{rule}"
        );
        for c in report.cells.iter().filter(|c| c.group == "tessellation") {
            let segments = c.segments.unwrap_or(0);
            let _ = writeln!(
                md,
                "| {}×{} | {} | {} |",
                segments,
                segments / 2,
                c.shininess.unwrap_or(0.0),
                mode_columns(c, report.auto_budget)
            );
        }
    }
    if has("scene") {
        let _ = writeln!(
            md,
            "\n## Built-in scenes\n\n| scene | mode {header}\n|---|---{rule}"
        );
        for c in report.cells.iter().filter(|c| c.group == "scene") {
            let _ = writeln!(
                md,
                "| {} | {} |",
                c.scene,
                mode_columns(c, report.auto_budget)
            );
        }
    }
    if has("instancing") {
        let _ = writeln!(
            md,
            "\n## Instanced drawing (spheres, K = 8, Phong)\n\n\
         The GPU time barely moves on llvmpipe; what instancing saves is CPU time recording \
         draws (\"record ms\": extraction, uploads and command recording after the systems).\n\n\
         | N | variant | draws | objects | median ms | p90 ms | wall ms | record ms | systems ms |\n|---|---|---|---|---|---|---|---|---|"
        );
        for c in report.cells.iter().filter(|c| c.group == "instancing") {
            let frame = c.frame();
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {:.2} | {:.2} | {:.2} | {:.3} | {:.3} |",
                c.n.unwrap_or(0),
                c.variant,
                c.draws,
                c.objects,
                frame.median_ms,
                frame.p90_ms,
                c.wall.median_ms,
                c.record_median_ms,
                c.systems_median_ms
            );
        }
    }
    if has("shadows") {
        let _ = writeln!(
            md,
            "\n## Shadows (Phong)\n\n             Wall time per frame (the shadow pass is not among the timestamped passes), as a \
             ratio to shadows off in the same run; each setting changes one thing from the \
             defaults and draws its maps every frame, except \"nothing moved\", whose maps come \
             from the cache. Shadow figures: the first shadow-casting light's visibility \
             against exact shadow rays over interior pixels; colour error against the \
             reference with exact shadows.\n\n             ![frame time against mismatched shadow pixels](speed_vs_error_shadows.svg)\n\n             | scene | setting | wall ms | × off | maps drawn | wrong px | acne | leaks | worst px from edge | RMSE | max lv |\n             |---|---|---|---|---|---|---|---|---|---|---|"
        );
        for c in report.cells.iter().filter(|c| c.group == "shadows") {
            let Some(s) = &c.shadow else { continue };
            let percent = |v: f64| format!("{:.3}%", v * 100.0);
            let (wrong, acne, leaks, worst) = match s.figures {
                Some(f) => (
                    percent(f.mismatched),
                    percent(f.acne),
                    percent(f.leaks),
                    format!("{:.1}", f.max_edge_distance),
                ),
                None => ("–".into(), "–".into(), "–".into(), "–".into()),
            };
            let (rmse, max) = c.error.map_or(("–".into(), "–".into()), |e| {
                (
                    format!("{:.2e}", e.interior_rmse),
                    format!("{:.0}", e.interior_max_levels),
                )
            });
            let _ = writeln!(
                md,
                "| {} | {} | {:.2} | {:.2} | {}/{} | {wrong} | {acne} | {leaks} | {worst} | {rmse} | {max} |",
                c.scene, c.variant, c.wall.median_ms, s.off_ratio, s.maps_drawn, s.maps,
            );
        }
    }
    if has("msaa") {
        let _ = writeln!(
            md,
            "\n## MSAA (Phong)\n\n\
             Frame time at each sample count the adapter has, as a ratio to 1× in the same run; \
             the edge pixels' error (8-bit sRGB levels, FLIP) against the 4×4 supersampled \
             reference, the interior's against the one-sample reference.\n\n\
             ![frame time against edge error](speed_vs_error_msaa.svg)\n\n\
             | scene | samples | ms | × 1× | edge px | edge mean lv | edge p99 lv | edge max lv | edge FLIP | interior mean lv |\n\
             |---|---|---|---|---|---|---|---|---|---|"
        );
        for c in report.cells.iter().filter(|c| c.group == "msaa") {
            let Some(m) = &c.msaa else { continue };
            let _ = writeln!(
                md,
                "| {} | {} | {:.2} | {:.2} | {} | {:.2} | {:.1} | {:.1} | {:.4} | {:.3} |",
                c.scene,
                m.samples,
                c.frame().median_ms,
                m.off_ratio,
                m.edge_pixels,
                m.edge_mean_levels,
                m.edge_p99_levels,
                m.edge_max_levels,
                m.edge_flip,
                m.interior_mean_levels,
            );
        }
    }
    if has("mirrors") {
        let _ = writeln!(
            md,
            "\n## A planar mirror (mirror-plane)\n\n\
             The frame with the mirror's reflection pass against the same frame with the \
             mirror off (kr = 0), per path, one after the other, in wall time (the reflection pass \
             has no timestamps of its own); the error is the mirror pixels' against the \
             exact rays.\n\n\
             | path | variant | wall median ms | × mirror off | mirror px | rmse linear | max lv |\n\
             |---|---|---|---|---|---|---|"
        );
        let mirrors: Vec<&Cell> = report
            .cells
            .iter()
            .filter(|c| c.group == "mirrors")
            .collect();
        for c in &mirrors {
            let off = mirrors
                .iter()
                .find(|o| o.mode == c.mode && o.variant == "mirror off")
                .map_or(f64::NAN, |o| c.wall.median_ms / o.wall.median_ms);
            let (pixels, rmse, max) = c.error.map_or((0, f64::NAN, f64::NAN), |e| {
                (e.interior_pixels, e.interior_rmse, e.interior_max_levels)
            });
            let _ = writeln!(
                md,
                "| {:?} | {} | {:.2} | {off:.2} | {pixels} | {rmse:.2e} | {max:.0} |",
                c.mode, c.variant, c.wall.median_ms,
            );
        }
    }
    if has("probes") {
        let _ = writeln!(
            md,
            "\n## A curved mirror's environment probe (chrome-room)\n\n\
             The chrome sphere read from its probe, against the same frame with its mirror off \
             (kr = 0: no probe), per path, in wall time; the probe is drawn once and kept \
             unless the row says every frame. The error is the mirror pixels' against the \
             exact rays.\n\n\
             | path | variant | wall median ms | × mirror off | mirror px | mean lv | p99 lv | max lv |\n\
             |---|---|---|---|---|---|---|---|"
        );
        let probes: Vec<&Cell> = (report.cells.iter())
            .filter(|c| c.group == "probes")
            .collect();
        for c in &probes {
            let off = (probes.iter())
                .find(|o| o.mode == c.mode && o.variant == "mirror off")
                .map_or(f64::NAN, |o| c.wall.median_ms / o.wall.median_ms);
            let (pixels, mean, p99, max) = c.error.map_or((0, f64::NAN, f64::NAN, f64::NAN), |e| {
                (
                    e.interior_pixels,
                    e.interior_mean_levels,
                    e.interior_p99_levels,
                    e.interior_max_levels,
                )
            });
            let _ = writeln!(
                md,
                "| {:?} | {} | {:.2} | {off:.2} | {pixels} | {mean:.2} | {p99:.1} | {max:.0} |",
                c.mode, c.variant, c.wall.median_ms,
            );
        }
    }
    if has("lights") {
        let _ = writeln!(
            md,
            "\n## Light culling (256 point lights over 256 spheres, Phong)\n\n\
         | variant | lights | lights evaluated | median ms | p90 ms | wall ms |\n|---|---|---|---|---|---|"
        );
        for c in report.cells.iter().filter(|c| c.group == "lights") {
            let frame = c.frame();
            let _ = writeln!(
                md,
                "| {} | {} | {} | {:.2} | {:.2} | {:.2} |",
                c.variant,
                c.lights,
                c.lights_evaluated,
                frame.median_ms,
                frame.p90_ms,
                c.wall.median_ms
            );
        }
    }
    if let Some(costs) = report.auto_costs {
        let _ = writeln!(
            md,
            "\n## What the auto mode measured on this adapter ({:.2} s)\n\n\
             The lighting stage (Phong's fragments, Gouraud's and flat's vertices) per light \
             evaluation plus one; the other stage per vertex or fragment.\n\n\
             | path | ns per vertex | ns per fragment |\n|---|---|---|",
            report.auto_calibration_s
        );
        for (i, name) in ["phong", "gouraud", "flat"].iter().enumerate() {
            let _ = writeln!(
                md,
                "| {name} | {:.1} | {:.2} |",
                costs.vertex_ns[i], costs.fragment_ns[i]
            );
        }
    }
    md
}
