//! `game bench`'s command line: the whole matrix, the quick one, or one configuration aimed at
//! with `--only SCENE --modes A,B --frames N`, measured in seconds.

use std::path::PathBuf;

use anyhow::Result;
use engine::scenes;

use crate::bench::matrix::{Matrix, Only};
use crate::bench::schema::BenchMode;
use crate::bench::workloads::{self, Scene};

#[derive(clap::Args)]
pub struct BenchArgs {
    /// The small, fast matrix (CI runs it): 320x180, few frames. With --only, its size and
    /// warm-up for the scenes named.
    #[arg(long)]
    pub quick: bool,
    /// Where the report goes.
    #[arg(long, default_value = "target/bench")]
    pub out: PathBuf,
    /// Measure nothing: redraw report.md and the plots from OUT/report.json.
    #[arg(long, conflicts_with_all = ["quick", "only", "modes", "frames"])]
    pub replot: bool,
    /// Only these scenes, comma-separated: spheres:N:K (N×N spheres, K point lights),
    /// tessellation:SEGMENTS:SHININESS (one sphere), a built-in scene (see `game scenes`), or
    /// shadows (the shadow rows: off, defaults, map sizes, cascades, filters), or msaa (each
    /// sample count the adapter has, with the edge pixels' error), or animated:N[:MODEL] (N
    /// instances of an animated glTF model, each playing from its own time, against the same
    /// instances standing still).
    #[arg(long, value_delimiter = ',', value_parser = Only::parse)]
    pub only: Vec<Only>,
    /// Only these modes, comma-separated: flat, gouraud, phong, auto. The unlit floor is
    /// always measured beside them, so their ratios to it come from the same run.
    #[arg(long, value_delimiter = ',', value_parser = BenchMode::parse)]
    pub modes: Vec<BenchMode>,
    /// Frames measured for each configuration, after the warm-up (1 to 10000).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub frames: Option<u32>,
}

/// The largest N of `spheres:N:K`: 40 000 spheres, 25 times the full matrix's largest.
const MAX_GRID: usize = 200;
/// The most point lights of `spheres:N:K`: the engine's lights, less the directional one.
const MAX_POINT_LIGHTS: usize = engine::limits::MAX_LIGHTS - 1;
/// The most segments of `tessellation:SEGMENTS:…`: 1024 × 512 is 2²⁰ triangles, the limit of
/// one mesh (docs/LIMITS.md).
const MAX_SPHERE_SEGMENTS: u32 = 1024;
const _: () = assert!(MAX_SPHERE_SEGMENTS <= engine::limits::MAX_SEGMENTS);
/// The most instances of `animated:N`.
const MAX_ANIMATED: usize = 10_000;

impl Only {
    /// `spheres:N:K`, `tessellation:SEGMENTS:SHININESS` or a built-in scene's name.
    pub fn parse(s: &str) -> Result<Self, String> {
        if let Some(rest) = s.trim().strip_prefix("demo:") {
            let (path, at) = rest.rsplit_once('@').ok_or_else(|| {
                format!(
                    "--only {s:?}: give demo:PATH@SECONDS, e.g. demo:assets/demos/light_kinds.ron@3"
                )
            })?;
            let at: f64 = at
                .trim()
                .parse()
                .map_err(|e| format!("--only {s:?}: SECONDS {at:?} is not a number ({e})"))?;
            if !(at.is_finite() && at >= 0.0) {
                return Err(format!("--only {s:?}: SECONDS {at} must be 0 or more"));
            }
            return Ok(Only::Demo {
                path: PathBuf::from(path),
                at,
            });
        }
        let parts: Vec<&str> = s.trim().split(':').collect();
        let number = |what: &str, v: &str| {
            v.trim()
                .parse::<u64>()
                .map_err(|e| format!("--only {s:?}: {what} {v:?} is not a whole number ({e})"))
        };
        let within = |what: &str, v: u64, min: u64, max: u64| {
            if (min..=max).contains(&v) {
                Ok(v)
            } else {
                Err(format!("--only {s:?}: {what} {v} must be {min} to {max}"))
            }
        };
        match parts.as_slice() {
            ["animated", n, model @ ..] if model.len() <= 1 => Ok(Only::Animated {
                n: within("N", number("N", n)?, 1, MAX_ANIMATED as u64)? as usize,
                model: model.first().map(|m| PathBuf::from(m.trim())),
            }),
            ["shadows"] => Ok(Only::Shadows),
            ["msaa"] => Ok(Only::Msaa),
            ["mirrors"] => Ok(Only::Mirrors),
            ["spheres", n, k] => {
                let n = within("N", number("N", n)?, 1, MAX_GRID as u64)? as usize;
                let k = within("K", number("K", k)?, 0, MAX_POINT_LIGHTS as u64)? as usize;
                Ok(Only::Spheres { n, k })
            }
            ["tessellation", segments, shininess] => {
                let segments = within(
                    "SEGMENTS",
                    number("SEGMENTS", segments)?,
                    4,
                    MAX_SPHERE_SEGMENTS as u64,
                )? as u32;
                let shininess: f32 = shininess.trim().parse().map_err(|e| {
                    format!("--only {s:?}: SHININESS {shininess:?} is not a number ({e})")
                })?;
                if !(shininess.is_finite() && shininess > 0.0 && shininess <= 1e6) {
                    return Err(format!(
                        "--only {s:?}: SHININESS {shininess} must be above 0 and at most 1e6"
                    ));
                }
                Ok(Only::Tessellation {
                    segments,
                    shininess,
                })
            }
            ["spheres" | "tessellation", ..] => Err(format!(
                "--only {s:?}: give spheres:N:K (e.g. spheres:20:8) or \
                 tessellation:SEGMENTS:SHININESS (e.g. tessellation:64:512)"
            )),
            [name] if scenes::all_built_in().any(|(n, _)| n == *name) => {
                Ok(Only::BuiltIn(name.to_string()))
            }
            _ => {
                let names: Vec<_> = scenes::all_built_in().map(|(n, _)| n).collect();
                Err(format!(
                    "--only {s:?} is not a bench scene: give spheres:N:K, \
                     tessellation:SEGMENTS:SHININESS, or a built-in scene ({})",
                    names.join(", ")
                ))
            }
        }
    }

    /// As written on the command line.
    fn spec(&self) -> String {
        match self {
            Only::Spheres { n, k } => format!("spheres:{n}:{k}"),
            Only::Tessellation {
                segments,
                shininess,
            } => format!("tessellation:{segments}:{shininess}"),
            Only::BuiltIn(name) => name.clone(),
            Only::Shadows => "shadows".into(),
            Only::Msaa => "msaa".into(),
            Only::Mirrors => "mirrors".into(),
            Only::Demo { path, at } => format!("demo:{}@{at}", path.display()),
            Only::Animated { n, model: None } => format!("animated:{n}"),
            Only::Animated {
                n,
                model: Some(path),
            } => format!("animated:{n}:{}", path.display()),
        }
    }

    /// The scene, labelled as the matrix labels it, so that its cells sit in the same tables.
    pub(super) fn build(&self) -> Result<Scene> {
        Ok(match self {
            &Only::Spheres { n, k } => workloads::spheres(n, k),
            &Only::Tessellation {
                segments,
                shininess,
            } => workloads::tessellation(segments, shininess),
            Only::Shadows => {
                anyhow::bail!("the shadow rows are two scenes: `bench::run` runs them")
            }
            Only::Msaa => anyhow::bail!("the MSAA rows are several scenes: `bench::run` runs them"),
            Only::Mirrors => {
                anyhow::bail!("the mirror rows are two scenes: `bench::run` runs them")
            }
            Only::Demo { path, at } => workloads::demo_scene(path, *at)?,
            Only::Animated { n, model } => workloads::animated(*n, model.as_deref())?,
            Only::BuiltIn(name) => Scene {
                group: "scene",
                label: name.clone(),
                n: None,
                k: None,
                segments: None,
                shininess: None,
                world: scenes::build(name)
                    .ok_or_else(|| anyhow::anyhow!("no built-in scene {name:?}"))?,
            },
        })
    }
}

/// Turns Mesa's on-disk shader cache off for this process (unless the caller set
/// `MESA_SHADER_CACHE_DISABLE` either way): a driver that compiles a shader again at every
/// draw (lavapipe inlining a uniform; docs/PERFORMANCE.md, "The lavapipe slowdown in
/// light_kinds") then shows it in the frame time instead of hiding it behind cache hits on a
/// warm machine. The warm-up frames still absorb each pipeline's first compilation.
fn disable_mesa_shader_cache() {
    if std::env::var_os("MESA_SHADER_CACHE_DISABLE").is_none() {
        // SAFETY: called on the main thread before the renderer, the GPU driver or any
        // thread pool exists, so no other thread reads the environment meanwhile.
        unsafe { std::env::set_var("MESA_SHADER_CACHE_DISABLE", "true") };
    }
}

/// The command line that reproduces a run, for the report.
fn command_line(args: &BenchArgs) -> String {
    let mut command = if args.quick || !args.only.is_empty() {
        "game bench".to_string()
    } else {
        "cargo run --release -p game -- bench".to_string()
    };
    if args.quick {
        command += " --quick";
    }
    if !args.only.is_empty() {
        let only: Vec<String> = args.only.iter().map(Only::spec).collect();
        command += &format!(" --only {}", only.join(","));
    }
    if !args.modes.is_empty() {
        let modes: Vec<&str> = args.modes.iter().map(|m| m.name()).collect();
        command += &format!(" --modes {}", modes.join(","));
    }
    if let Some(frames) = args.frames {
        command += &format!(" --frames {frames}");
    }
    command
}

/// Runs `game bench` as `args` say, and prints where the report went (and, for an aimed run,
/// each cell's frame time).
pub fn main(args: BenchArgs) -> Result<()> {
    if args.replot {
        let report = super::replot(&args.out)?;
        println!(
            "{} cells redrawn in {}",
            report.cells.len(),
            args.out.display()
        );
        return Ok(());
    }
    let mut matrix = if args.quick {
        Matrix::quick()
    } else {
        Matrix::full()
    };
    if !args.modes.is_empty() {
        matrix = matrix.with_modes(&args.modes);
    }
    if let Some(frames) = args.frames {
        matrix.frames = frames as usize;
    }
    if !args.only.is_empty() {
        matrix.only = Some(args.only.clone());
    }
    disable_mesa_shader_cache();
    let report = super::run(&matrix, &command_line(&args), &args.out)?;
    if matrix.only.is_some() {
        let mut last_scene = None;
        for cell in &report.cells {
            if let Some(o) = cell.overdraw
                && last_scene != Some(&cell.scene)
            {
                println!(
                    "{:24} overdraw: {:.2} fragments rasterised, {:.2} pass depth in draw order, \
                     {:.2} front to back, per covered pixel ({} pixels)",
                    cell.scene, o.rasterised, o.in_draw_order, o.front_to_back, o.covered_pixels
                );
            }
            last_scene = Some(&cell.scene);
            let frame = cell.frame();
            let mode = if cell.variant.is_empty() {
                cell.mode.name().to_string()
            } else {
                format!("{} ({})", cell.mode.name(), cell.variant)
            };
            println!(
                "{:24} {:22} median {:8.3} ms  p90 {:8.3} ms  × floor {}{}",
                cell.scene,
                mode,
                frame.median_ms,
                frame.p90_ms,
                cell.floor_ratio.map_or("–".into(), |r| format!("{r:.2}")),
                cell.fragment_lights.map_or(String::new(), |f| format!(
                    "  lights per fragment mean {:.2} max {} (loop turns {:.2})",
                    f.mean, f.max, f.turns_mean
                ))
            );
        }
    }
    println!(
        "{} cells, {} build, on {} ({}, {}); report: {}",
        report.cells.len(),
        report.profile,
        report.adapter,
        report.backend,
        format!("{} {}", report.driver, report.driver_info).trim(),
        args.out.join("report.md").display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_values_parse_or_say_what_is_expected() {
        assert_eq!(
            Only::parse("spheres:20:8"),
            Ok(Only::Spheres { n: 20, k: 8 })
        );
        assert_eq!(
            Only::parse("tessellation:64:512"),
            Ok(Only::Tessellation {
                segments: 64,
                shininess: 512.0
            })
        );
        assert_eq!(
            Only::parse("many-lights"),
            Ok(Only::BuiltIn("many-lights".into()))
        );
        assert_eq!(
            Only::parse("demo:assets/demos/light_kinds.ron@3"),
            Ok(Only::Demo {
                path: "assets/demos/light_kinds.ron".into(),
                at: 3.0
            })
        );
        for (bad, needle) in [
            ("spheres:20", "give spheres:N:K"),
            ("spheres:0:8", "N 0 must be 1 to 200"),
            ("spheres:20:999", "K 999 must be 0 to 255"),
            ("spheres:x:8", "N \"x\" is not a whole number"),
            ("tessellation:2:8", "SEGMENTS 2 must be 4 to 1024"),
            ("tessellation:64:-1", "SHININESS -1 must be above 0"),
            ("tessellation:64:nan", "SHININESS NaN must be above 0"),
            ("cubes", "is not a bench scene"),
            (
                "demo:assets/demos/light_kinds.ron",
                "give demo:PATH@SECONDS",
            ),
            ("demo:x.ron@soon", "SECONDS \"soon\" is not a number"),
        ] {
            let e = Only::parse(bad).unwrap_err();
            assert!(e.contains(needle), "{bad}: {e}");
        }
    }

    #[test]
    fn modes_keep_the_floor_first_and_their_own_order() {
        let matrix = Matrix::quick().with_modes(&[BenchMode::Phong, BenchMode::Flat]);
        assert_eq!(
            matrix.modes,
            vec![BenchMode::Floor, BenchMode::Flat, BenchMode::Phong]
        );
        assert!(
            BenchMode::parse("smooth")
                .unwrap_err()
                .contains("unknown mode \"smooth\"")
        );
        assert_eq!(BenchMode::parse("Gouraud"), Ok(BenchMode::Gouraud));
    }
}
