//! `game snapshot`: each scene rendered and held to its golden, for a CI job over scene
//! files. The comparison is the engine's snapshot API (`engine::snapshot`), the one the
//! project's own goldens go through; this adds the scene list, per-case tolerances from the
//! goldens folder, a report a person (HTML) and a CI server (JUnit XML) can read, and the
//! review of a run's failures in a window (`review`: `--review DIR`), fed by the manifest a
//! failing run leaves beside its pictures.

mod review;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, anyhow, bail};
use engine::snapshot::{Outcome, Snapshot, SnapshotError, Tolerances, UPDATE_VAR, Verdict};
use glam::UVec2;
use image::RgbaImage;

use crate::args::{check_size, parse_shading, parse_size};
use crate::setup::{apply_shading, calibrate_if_auto, load_scene};

#[derive(clap::Args)]
pub(crate) struct SnapshotArgs {
    /// Scene files (.ron, .gltf, .glb) or built-in scene names; each is a case named after
    /// the file's stem (or the built-in name), its golden `GOLDENS/NAME.png`.
    #[arg(required_unless_present_any = ["demo", "review"])]
    scenes: Vec<String>,
    /// A demo timeline (repeatable), rendered at each of `--at`'s times: the case
    /// `STEM-at-Ts` for each time T.
    #[arg(long, requires = "at")]
    demo: Vec<PathBuf>,
    /// The times, in seconds from the demo's start, at which each `--demo` is rendered
    /// (comma-separated).
    #[arg(long, value_delimiter = ',', requires = "demo")]
    at: Vec<f64>,
    /// The folder of golden PNGs, and of `tolerances.ron` (see README.md).
    #[arg(long, required_unless_present = "review")]
    goldens: Option<PathBuf>,
    /// Render size as WIDTHxHEIGHT.
    #[arg(long, default_value = "320x180", value_parser = parse_size)]
    size: UVec2,
    /// Shading path for every camera (phong, gouraud, flat, auto); the case's name, and so
    /// its golden, takes it as a suffix: `NAME-MODE`.
    #[arg(long)]
    mode: Option<String>,
    /// Write every case's golden instead of comparing (as `UPDATE_GOLDENS=1` does).
    #[arg(long)]
    update: bool,
    /// Write DIR/index.html (each case's golden, actual, diff and figures, the images
    /// beside it) and DIR/junit.xml. Failure pictures go here too.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Review the failed cases a run left in DIR (its `--report` folder, else
    /// `target/snapshot-failures`) in a window: accept (the golden written) or reject each.
    #[arg(
        long,
        value_name = "DIR",
        conflicts_with_all = ["scenes", "demo", "goldens", "update", "report"]
    )]
    review: Option<PathBuf>,
    /// With `--review`: an input script (the viewer's format, the review's keys) instead of
    /// the keyboard, for tests.
    #[arg(long, requires = "review")]
    script: Option<PathBuf>,
}

/// What a case renders.
enum Source {
    Scene(String),
    Demo(PathBuf, f64),
}

impl Source {
    fn describe(&self) -> String {
        match self {
            Source::Scene(scene) => scene.clone(),
            Source::Demo(demo, t) => format!("{} at {t} s", demo.display()),
        }
    }

    /// The World to render: the scene, or the demo's scene with its timeline applied at `t`.
    fn world(&self) -> Result<bevy_ecs::world::World> {
        match self {
            Source::Scene(scene) => load_scene(scene),
            Source::Demo(demo, t) => {
                let (mut world, timeline) = engine::assets::timeline::load(demo)?;
                if !(0.0..=timeline.duration).contains(t) {
                    bail!(
                        "{}: --at {t} is outside the demo, which lasts {} s",
                        demo.display(),
                        timeline.duration
                    );
                }
                timeline.apply(&mut world, *t);
                Ok(world)
            }
        }
    }
}

/// One case: what was checked and how it went.
struct Case {
    name: String,
    scene: String,
    golden: PathBuf,
    seconds: f64,
    result: Result<(Outcome, RgbaImage), String>,
}

impl Case {
    fn failed(&self) -> bool {
        !matches!(&self.result, Ok((outcome, _)) if outcome.passed())
    }
}

pub(crate) fn run(args: SnapshotArgs) -> Result<()> {
    if let Some(dir) = &args.review {
        return review::review(dir, args.script.as_deref());
    }
    // clap's `requires` lets it through beside scenes (which `--review` conflicts with).
    if let Some(script) = &args.script {
        bail!(
            "--script {} drives a review: give it with --review DIR",
            script.display()
        );
    }
    let goldens = args
        .goldens
        .clone()
        .context("--goldens DIR is needed to render and compare")?;
    let shading = args
        .mode
        .as_deref()
        .map(parse_shading)
        .transpose()
        .map_err(anyhow::Error::msg)?;
    // One reference may render beside the GPU (edge limits need its coverage).
    check_size(args.size, 1, true)?;
    let mut sources: Vec<Source> = args.scenes.iter().cloned().map(Source::Scene).collect();
    for demo in &args.demo {
        sources.extend(args.at.iter().map(|t| Source::Demo(demo.clone(), *t)));
    }
    let names: Vec<String> = sources
        .iter()
        .map(|source| case_name(source, args.mode.as_deref()))
        .collect();
    for (i, name) in names.iter().enumerate() {
        if names[..i].contains(name) {
            bail!("two scenes make the case {name:?}: their goldens would be one file");
        }
    }
    let tolerances = Tolerances::load(&goldens)?;
    let update = args.update || engine::snapshot::updating_from_env();
    let failures = args
        .report
        .clone()
        .unwrap_or_else(|| PathBuf::from("target/snapshot-failures"));
    let mut renderer = engine::snapshot::default_renderer()?;
    tracing::info!(adapter = %renderer.gpu.describe(), "snapshots render here");

    let mut cases = Vec::new();
    for (source, name) in sources.iter().zip(names) {
        let golden = goldens.join(format!("{name}.png"));
        let snapshot = Snapshot::new(&golden)
            .size(args.size.x, args.size.y)
            .tolerance(tolerances.for_case(&name))
            .failures(&failures)
            .update(update);
        let started = Instant::now();
        let result = (|| -> Result<(Outcome, RgbaImage)> {
            let mut world = source.world()?;
            if let Some(shading) = shading {
                apply_shading(&mut world, shading);
            }
            engine::scene::validate_scene(&mut world)?;
            calibrate_if_auto(&mut renderer, &mut world)?;
            snapshot
                .check_world(&mut renderer, &mut world)
                .map_err(worded_for_the_cli)
        })()
        .map_err(|e| format!("{e:#}"));
        let case = Case {
            name,
            scene: source.describe(),
            golden,
            seconds: started.elapsed().as_secs_f64(),
            result,
        };
        match &case.result {
            Ok((outcome, _)) if outcome.passed() => println!("ok     {}: {outcome}", case.name),
            Ok((outcome, _)) => println!("FAILED {}: {outcome}", case.name),
            Err(error) => println!("ERROR  {}: {error}", case.name),
        }
        cases.push(case);
    }

    if let Some(dir) = &args.report {
        write_report(dir, &cases)?;
        println!(
            "report: {} and {}",
            dir.join("index.html").display(),
            dir.join("junit.xml").display()
        );
    }
    if !update {
        let entries = cases
            .iter()
            .filter_map(|case| match &case.result {
                Ok((outcome, _)) => match &outcome.verdict {
                    Verdict::Failed { breaches, files } => Some(review::Entry::new(
                        &case.name,
                        &case.golden,
                        files,
                        breaches,
                    )),
                    _ => None,
                },
                Err(_) => None,
            })
            .collect::<Result<Vec<_>>>()?;
        if let Some(manifest) = review::write_manifest(&failures, &entries)?
            && !entries.is_empty()
        {
            println!(
                "review the failures: game snapshot --review {} (accept or reject each;                  manifest {}), or rewrite every golden with --update",
                failures.display(),
                manifest.display()
            );
        }
    }
    let failed = cases.iter().filter(|c| c.failed()).count();
    if failed > 0 {
        bail!("{failed} of {} snapshots failed", cases.len());
    }
    Ok(())
}

/// The engine's snapshot error, worded for this command: here a golden is written with
/// `--update` as well as with `UPDATE_GOLDENS=1`.
fn worded_for_the_cli(error: SnapshotError) -> anyhow::Error {
    match error {
        SnapshotError::MissingGolden { reason, .. } => anyhow!(
            "golden {reason}; render it with --update (or {UPDATE_VAR}=1), look at it, and \
             commit it"
        ),
        SnapshotError::SizeMismatch {
            path,
            golden,
            actual,
        } => anyhow!(
            "golden {} is {}x{}, the picture {}x{}: render at the golden's size (--size {}x{}), \
             or rewrite it with --update (or {UPDATE_VAR}=1)",
            path.display(),
            golden.x,
            golden.y,
            actual.x,
            actual.y,
            golden.x,
            golden.y
        ),
        other => other.into(),
    }
}

/// The case's name: the scene file's stem or the built-in name (a demo's stem and its time),
/// with the mode as a suffix.
fn case_name(source: &Source, mode: Option<&str>) -> String {
    let stem = |path: &Path| {
        path.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| path.display().to_string())
    };
    let stem = match source {
        Source::Scene(scene) => stem(Path::new(scene)),
        Source::Demo(demo, t) => format!("{}-at-{t}s", stem(demo)),
    };
    match mode {
        Some(mode) => format!("{stem}-{}", mode.to_ascii_lowercase()),
        None => stem,
    }
}

/// Writes the pictures of every case beside `index.html` and `junit.xml` in `dir`.
fn write_report(dir: &Path, cases: &[Case]) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    for case in cases {
        if let Ok((outcome, actual)) = &case.result {
            write_pictures(dir, &case.name, outcome, actual)?;
        }
    }
    let html = dir.join("index.html");
    std::fs::write(&html, html_report(cases))
        .with_context(|| format!("cannot write {}", html.display()))?;
    let junit = dir.join("junit.xml");
    std::fs::write(&junit, junit_report(cases))
        .with_context(|| format!("cannot write {}", junit.display()))?;
    Ok(())
}

/// `NAME.actual.png`, and where a golden was compared `NAME.golden.png` and `NAME.diff.png`
/// (a failure wrote them already: the report folder is the failures folder).
fn write_pictures(dir: &Path, name: &str, outcome: &Outcome, actual: &RgbaImage) -> Result<()> {
    if matches!(outcome.verdict, Verdict::Failed { .. }) {
        return Ok(());
    }
    let file = |kind: &str| dir.join(format!("{name}.{kind}.png"));
    let save = |image: &RgbaImage, path: PathBuf| {
        image
            .save(&path)
            .with_context(|| format!("cannot write {}", path.display()))
    };
    save(actual, file("actual"))?;
    if let Some(diff) = &outcome.diff {
        save(diff, file("diff"))?;
        std::fs::copy(&outcome.golden, file("golden"))
            .with_context(|| format!("cannot copy {}", outcome.golden.display()))?;
    }
    Ok(())
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
        .replace('\'', "&apos;")
}

/// A file name as a relative URL: the characters a path may hold that a URL may not, escaped.
fn url(name: &str) -> String {
    name.bytes()
        .map(|b| match b {
            b'a'..=b'z' | b'A'..=b'Z' | b'0'..=b'9' | b'-' | b'_' | b'.' => (b as char).to_string(),
            _ => format!("%{b:02X}"),
        })
        .collect()
}

fn html_report(cases: &[Case]) -> String {
    let failed = cases.iter().filter(|c| c.failed()).count();
    let mut out = String::new();
    let _ = write!(
        out,
        "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>Snapshots: {failed} of {} \
         failed</title>\n<style>body{{font-family:sans-serif;background:#222;color:#ddd}}\
         section{{margin:1em 0;padding:.5em 1em;border-left:6px solid #4a4}}\
         section.failed{{border-color:#d33}}figure{{display:inline-block;margin:0 1em 0 0}}\
         img{{image-rendering:pixelated;max-width:480px}}code{{color:#fc6}}</style></head>\n\
         <body><h1>Snapshots: {failed} of {} failed</h1>\n",
        cases.len(),
        cases.len()
    );
    for case in cases {
        let (class, status) = match &case.result {
            Ok((outcome, _)) => match outcome.verdict {
                Verdict::Passed => ("passed", "passed"),
                Verdict::Updated => ("passed", "golden written"),
                Verdict::Failed { .. } => ("failed", "FAILED"),
            },
            Err(_) => ("failed", "ERROR"),
        };
        let _ = write!(
            out,
            "<section class=\"{class}\"><h2>{} — {status}</h2>\n<p>scene <code>{}</code>, golden \
             <code>{}</code>, {:.2} s</p>\n",
            escape(&case.name),
            escape(&case.scene),
            escape(&case.golden.display().to_string()),
            case.seconds
        );
        match &case.result {
            Err(error) => {
                let _ = writeln!(out, "<pre>{}</pre>", escape(error));
            }
            Ok((outcome, _)) => {
                if let Some(figures) = &outcome.figures {
                    let _ = writeln!(out, "<p>{}</p>", escape(&figures.to_string()));
                }
                if let Verdict::Failed { breaches, .. } = &outcome.verdict {
                    out.push_str("<ul>");
                    for breach in breaches {
                        let _ = write!(out, "<li>{}</li>", escape(breach));
                    }
                    out.push_str("</ul>\n");
                }
                let kinds: &[&str] = if outcome.diff.is_some() {
                    &["golden", "actual", "diff"]
                } else {
                    &["actual"]
                };
                out.push_str("<div>");
                for kind in kinds {
                    let file = url(&format!("{}.{kind}.png", case.name));
                    let _ = write!(
                        out,
                        "<figure><a href=\"{file}\"><img src=\"{file}\" alt=\"{kind}\"></a>\
                         <figcaption>{kind}</figcaption></figure>"
                    );
                }
                out.push_str("</div>\n");
            }
        }
        out.push_str("</section>\n");
    }
    out.push_str("</body></html>\n");
    out
}

/// The JUnit XML that GitLab, Jenkins and GitHub's test reporters read: one testcase a case,
/// a `failure` past the tolerance, an `error` where it could not be checked.
fn junit_report(cases: &[Case]) -> String {
    let failures = cases
        .iter()
        .filter(|c| matches!(&c.result, Ok((o, _)) if !o.passed()))
        .count();
    let errors = cases.iter().filter(|c| c.result.is_err()).count();
    let seconds: f64 = cases.iter().map(|c| c.seconds).sum();
    let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(
        out,
        "<testsuites tests=\"{n}\" failures=\"{failures}\" errors=\"{errors}\" time=\"{seconds:.3}\">\n\
         <testsuite name=\"game snapshot\" tests=\"{n}\" failures=\"{failures}\" errors=\"{errors}\" \
         time=\"{seconds:.3}\">",
        n = cases.len()
    );
    for case in cases {
        let _ = write!(
            out,
            "<testcase classname=\"snapshot\" name=\"{}\" time=\"{:.3}\"",
            escape(&case.name),
            case.seconds
        );
        match &case.result {
            Ok((outcome, _)) if outcome.passed() => {
                let _ = writeln!(
                    out,
                    "><system-out>{}</system-out></testcase>",
                    escape(&outcome.to_string())
                );
            }
            Ok((outcome, _)) => {
                let message = match &outcome.verdict {
                    Verdict::Failed { breaches, .. } => breaches.join("; "),
                    _ => String::new(),
                };
                let _ = writeln!(
                    out,
                    "><failure message=\"{}\" type=\"snapshot mismatch\">{}</failure></testcase>",
                    escape(&message),
                    escape(&outcome.to_string())
                );
            }
            Err(error) => {
                let _ = writeln!(
                    out,
                    "><error message=\"{}\" type=\"snapshot error\"/></testcase>",
                    escape(error)
                );
            }
        }
    }
    out.push_str("</testsuite>\n</testsuites>\n");
    out
}
