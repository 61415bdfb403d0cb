//! SVG plots of frame time against error, one point per cell, one colour per mode. SVG text
//! needs no fonts installed where the benchmark runs (plotters' bitmap backend would).

use std::path::Path;

use anyhow::{Result, anyhow};
use plotters::prelude::*;

use super::{BenchMode, Report};

/// Errors below this are drawn at it (the log axis has no zero).
const ERROR_FLOOR: f64 = 1e-6;

fn colour(mode: BenchMode) -> RGBColor {
    match mode {
        BenchMode::Flat => RGBColor(214, 96, 77),
        BenchMode::Gouraud => RGBColor(230, 171, 2),
        BenchMode::Phong => RGBColor(33, 102, 172),
        BenchMode::Auto => RGBColor(27, 158, 119),
        BenchMode::Floor => RGBColor(120, 120, 120),
    }
}

pub fn write_all(report: &Report, out: &Path) -> Result<()> {
    for (group, title) in [
        ("spheres", "Spheres N×N, K point lights"),
        (
            "tessellation",
            "One sphere, 8×4 to 512×256 segments, n = 8…4096",
        ),
    ] {
        let path = out.join(format!("speed_vs_error_{group}.svg"));
        speed_against_error(report, group, title, false, &path)
            .map_err(|e| anyhow!("cannot draw {}: {e}", path.display()))?;
    }
    // The mirror rows in wall time: the reflection pass has no timestamps of its own.
    let path = out.join("speed_vs_error_mirrors.svg");
    speed_against_error(
        report,
        "mirrors",
        "A planar mirror, with its reflection pass and without (mirror pixels)",
        true,
        &path,
    )
    .map_err(|e| anyhow!("cannot draw {}: {e}", path.display()))?;
    let path = out.join("speed_vs_error_probes.svg");
    speed_against_error(
        report,
        "probes",
        "A curved mirror's environment probe: sizes, parallax correction, kept or redrawn (mirror pixels)",
        true,
        &path,
    )
    .map_err(|e| anyhow!("cannot draw {}: {e}", path.display()))?;
    let path = out.join("speed_vs_error_shadows.svg");
    shadows_against_error(report, &path)
        .map_err(|e| anyhow!("cannot draw {}: {e}", path.display()))?;
    let path = out.join("speed_vs_error_msaa.svg");
    msaa_against_error(report, &path)
        .map_err(|e| anyhow!("cannot draw {}: {e}", path.display()))?;
    Ok(())
}

/// The MSAA rows: frame time against the edge pixels' mean error, one series per scene, each
/// point labelled with its sample count.
fn msaa_against_error(report: &Report, path: &Path) -> Result<(), Box<dyn std::error::Error>> {
    let rows: Vec<(&str, u32, f64, f64)> = report
        .cells
        .iter()
        .filter(|c| c.group == "msaa")
        .filter_map(|c| {
            let m = c.msaa.as_ref()?;
            Some((
                c.scene.as_str(),
                m.samples,
                m.edge_mean_levels.max(1e-3),
                c.frame().median_ms.max(1e-3),
            ))
        })
        .collect();
    if rows.is_empty() {
        return Ok(());
    }
    let (x0, x1, y0, y1) = rows
        .iter()
        .fold((f64::MAX, 0.0f64, f64::MAX, 0.0f64), |(a, b, lo, hi), r| {
            (a.min(r.2), b.max(r.2), lo.min(r.3), hi.max(r.3))
        });
    let root = SVGBackend::new(path, (960, 600)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "MSAA: frame time against edge error ({}, {})",
                report.adapter, report.backend
            ),
            ("sans-serif", 18),
        )
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(64)
        .build_cartesian_2d(
            (x0 / 1.5..x1 * 1.5).log_scale(),
            (y0 / 1.5..y1 * 1.5).log_scale(),
        )?;
    chart
        .configure_mesh()
        .x_desc("edge pixels' mean error against the 4×4 supersampled reference (8-bit levels)")
        .y_desc("median frame time (ms)")
        .light_line_style(RGBColor(238, 238, 238))
        .draw()?;
    let mut scenes: Vec<&str> = rows.iter().map(|r| r.0).collect();
    scenes.dedup();
    let palette = [
        RGBColor(33, 102, 172),
        RGBColor(214, 96, 77),
        RGBColor(27, 158, 119),
        RGBColor(230, 171, 2),
        RGBColor(117, 112, 179),
        RGBColor(102, 102, 102),
    ];
    for (k, scene) in scenes.iter().enumerate() {
        let c = palette[k % palette.len()];
        let points: Vec<_> = rows.iter().filter(|r| r.0 == *scene).collect();
        chart.draw_series(LineSeries::new(points.iter().map(|r| (r.2, r.3)), c))?;
        chart
            .draw_series(points.iter().map(|r| {
                EmptyElement::at((r.2, r.3))
                    + Circle::new((0, 0), 4, c.filled())
                    + Text::new(format!("{}×", r.1), (6, -6), ("sans-serif", 11))
            }))?
            .label(*scene)
            .legend(move |(x, y)| Circle::new((x + 8, y), 4, c.filled()));
    }
    finish(chart, &root)
}

/// The shadow rows: wall time against the share of mismatched shadow pixels, one series per
/// scene, each point labelled with its setting.
fn shadows_against_error(report: &Report, path: &Path) -> Result<(), Box<dyn std::error::Error>> {
    let rows: Vec<(&str, &str, f64, f64)> = report
        .cells
        .iter()
        .filter(|c| c.group == "shadows")
        .filter_map(|c| {
            let s = c.shadow.as_ref()?;
            let f = s.figures?;
            s.on.then_some((
                c.scene.as_str(),
                c.variant.as_str(),
                (f.mismatched * 100.0).max(1e-4),
                c.wall.median_ms.max(1e-3),
            ))
        })
        .collect();
    if rows.is_empty() {
        return Ok(());
    }
    let (x1, y0, y1) = rows
        .iter()
        .fold((0.0f64, f64::MAX, 0.0f64), |(x, lo, hi), r| {
            (x.max(r.2), lo.min(r.3), hi.max(r.3))
        });
    let root = SVGBackend::new(path, (960, 600)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "Shadows: frame time against mismatched pixels ({}, {})",
                report.adapter, report.backend
            ),
            ("sans-serif", 18),
        )
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(64)
        .build_cartesian_2d((1e-4..x1 * 2.0).log_scale(), (y0 / 1.3)..(y1 * 1.2))?;
    chart
        .configure_mesh()
        .x_desc("pixels whose visibility differs from the exact shadow (%)")
        .y_desc("median wall frame time (ms)")
        .x_label_formatter(&|v| format!("{v:.0e}"))
        .light_line_style(RGBColor(238, 238, 238))
        .draw()?;
    let scenes: Vec<&str> = {
        let mut s: Vec<&str> = rows.iter().map(|r| r.0).collect();
        s.dedup();
        s
    };
    for (k, scene) in scenes.iter().enumerate() {
        let c = [RGBColor(33, 102, 172), RGBColor(214, 96, 77)][k % 2];
        let points: Vec<_> = rows.iter().filter(|r| r.0 == *scene).collect();
        chart
            .draw_series(points.iter().map(|r| {
                EmptyElement::at((r.2, r.3))
                    + Circle::new((0, 0), 4, c.filled())
                    + Text::new(r.1.to_string(), (6, -6), ("sans-serif", 11))
            }))?
            .label(*scene)
            .legend(move |(x, y)| Circle::new((x + 8, y), 4, c.filled()));
    }
    finish(chart, &root)
}

/// (interior max error, median frame ms) per mode for the cells of `group`.
/// (error, time) per cell of `group` in `mode`; the time the wall's where `wall`, else the
/// frame's (GPU where timed).
fn points(report: &Report, group: &str, mode: BenchMode, wall: bool) -> Vec<(f64, f64)> {
    report
        .cells
        .iter()
        .filter(|c| c.group == group && c.mode == mode)
        .filter_map(|c| {
            let error = c.error?.interior_max.max(ERROR_FLOOR);
            let time = if wall { c.wall } else { c.frame() };
            // A NaN would be drawn as the best point there is.
            (error.is_finite() && time.median_ms.is_finite())
                .then_some((error, time.median_ms.max(1e-3)))
        })
        .collect()
}

fn speed_against_error(
    report: &Report,
    group: &str,
    title: &str,
    wall: bool,
    path: &Path,
) -> Result<(), Box<dyn std::error::Error>> {
    let modes = [
        BenchMode::Flat,
        BenchMode::Gouraud,
        BenchMode::Phong,
        BenchMode::Auto,
    ];
    let all: Vec<(f64, f64)> = modes
        .iter()
        .flat_map(|&m| points(report, group, m, wall))
        .collect();
    if all.is_empty() {
        return Ok(());
    }
    let (mut y0, mut y1) = (f64::MAX, 0.0f64);
    for &(_, y) in &all {
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    let (x0, x1) = (ERROR_FLOOR / 2.0, 1.0);
    // From a power of ten, so that the log axis has a labelled tick at its foot.
    let (y0, y1) = (10f64.powf((y0 / 1.2).log10().floor()), y1 * 1.5);

    let root = SVGBackend::new(path, (960, 600)).into_drawing_area();
    root.fill(&WHITE)?;
    let caption = format!(
        "{title}: frame time against error ({}, {})",
        report.adapter, report.backend
    );
    let mut chart = ChartBuilder::on(&root)
        .caption(caption, ("sans-serif", 18))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(64)
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())?;
    chart
        .configure_mesh()
        .x_desc(if wall {
            "the mirror pixels' max error against the exact rays (linear, 0–1)"
        } else {
            "interior max error against the f64 Phong reference (linear, 0–1)"
        })
        .y_desc(if !wall && report.cells.iter().any(|c| c.gpu.is_some()) {
            "median GPU frame time (ms)"
        } else {
            "median frame time (ms)"
        })
        .x_label_formatter(&|v| format!("{v:.0e}"))
        .y_label_formatter(&|v| {
            if *v >= 10.0 {
                format!("{v:.0}")
            } else {
                format!("{v:.1}")
            }
        })
        .y_labels(10)
        .light_line_style(RGBColor(238, 238, 238))
        .draw()?;
    let budget = report.auto_budget;
    if !wall {
        chart
            .draw_series(LineSeries::new(
                [(budget, y0), (budget, y1)],
                RGBColor(200, 30, 30).stroke_width(2),
            ))?
            .label(format!("auto's budget, {:.0}/255", budget * 255.0))
            .legend(|(x, y)| {
                PathElement::new([(x, y), (x + 16, y)], RGBColor(200, 30, 30).stroke_width(2))
            });
    }
    for mode in modes {
        if wall && points(report, group, mode, wall).is_empty() {
            continue;
        }
        let c = colour(mode);
        chart
            .draw_series(
                points(report, group, mode, wall)
                    .into_iter()
                    .map(move |p| Circle::new(p, 4, c.filled())),
            )?
            .label(mode.name())
            .legend(move |(x, y)| Circle::new((x + 8, y), 4, c.filled()));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .draw()?;
    root.present()?;
    Ok(())
}

/// Draws the legend in the upper right and writes the plot.
fn finish<'a, DB: DrawingBackend + 'a, X: Ranged, Y: Ranged>(
    mut chart: ChartContext<'a, DB, Cartesian2d<X, Y>>,
    root: &DrawingArea<DB, plotters::coord::Shift>,
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .draw()?;
    root.present()?;
    Ok(())
}
