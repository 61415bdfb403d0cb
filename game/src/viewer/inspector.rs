//! The overlay's content: frame statistics, the help (from the key table), a failed reload's
//! error and the lighting inspector (the illumination equation at a clicked pixel, with its
//! vectors). `overlay.rs` draws; this decides what.
//!
//! The overlay is drawn again (and uploaded) only when what it shows changed: the lines, the
//! help, the inspection. The frame-rate line would change every frame, so its figures are
//! refreshed [`RATE_REFRESH_S`] apart: in wall time without a script (so a frame that takes a
//! second still refreshes it), in a script's fixed 1/60 s steps with one (every 15 frames, the
//! same in every run).

use std::time::Duration;

use bevy_ecs::prelude::{Entity, World};
use engine::inspect::{Inspection, inspect_pixel};
use engine::render::FrameStats;
use engine::scene::{Camera, CameraView, Shading};
use glam::{DVec3, DVec4, UVec2};

use super::keys;
use super::overlay::{self, Canvas};
use super::present::Compare;
use super::settings::{self, Display};

/// Frames the FPS figure averages over.
const FPS_WINDOW: usize = 60;

/// Seconds between two refreshes of the frame-rate line (see the module's doc).
pub const RATE_REFRESH_S: f64 = 0.25;

pub struct Inspector {
    pub canvas: Canvas,
    frame_times: Vec<Duration>,
    /// The clicked pixel and what the equation gave there.
    inspection: Option<(u32, u32, Inspection)>,
    /// The frame-rate line shown, and the viewer seconds since it was made.
    rate_line: Option<String>,
    since_rate: f64,
    /// What the canvas shows now (None: draw it again).
    shown: Option<Shown>,
    /// Times the canvas was drawn, for the log at exit.
    pub redraws: u64,
}

/// What decides the overlay's pixels, but for an inspection (whose vectors move with the
/// camera: an inspected pixel redraws every frame).
#[derive(PartialEq)]
struct Shown {
    lines: Vec<(String, [u8; 4])>,
    help: bool,
}

/// What the overlay reports besides the settings.
pub struct FrameReport<'a> {
    pub frame_time: Duration,
    pub stats: FrameStats,
    pub reload_error: Option<&'a str>,
    /// Where the eye is, to size the inspector's vectors.
    pub eye: DVec3,
}

impl Inspector {
    pub fn new(size: UVec2) -> Self {
        Self {
            canvas: Canvas::new(size.x, size.y),
            frame_times: Vec::new(),
            inspection: None,
            rate_line: None,
            since_rate: 0.0,
            shown: None,
            redraws: 0,
        }
    }

    /// A new window size: a new canvas, and the inspected pixel no longer where it was.
    pub fn resize(&mut self, size: UVec2) {
        self.canvas = Canvas::new(size.x, size.y);
        self.inspection = None;
        self.shown = None;
    }

    /// The overlay is drawn again at the next frame (a new device's overlay texture is blank).
    pub fn invalidate(&mut self) {
        self.shown = None;
    }

    /// The entity at the inspected pixel, if one is inspected.
    pub fn inspected_entity(&self) -> Option<Entity> {
        self.inspection.as_ref().map(|(_, _, i)| i.entity)
    }

    pub fn close(&mut self) {
        self.inspection = None;
        self.shown = None;
    }

    /// Inspects the pixel (x, y) of the last frame (clamped into the window); where a light
    /// casts a shadow there, its shadow map's visibility at the pixel too (one extra frame).
    pub fn click(
        &mut self,
        renderer: &mut engine::render::Renderer,
        world: &mut World,
        size: UVec2,
        x: u32,
        y: u32,
    ) {
        let (x, y) = (
            x.min(size.x.saturating_sub(1)),
            y.min(size.y.saturating_sub(1)),
        );
        let mut inspection = inspect_pixel(world, size, x, y);
        if let Some(i) = inspection.as_mut()
            && i.lights.iter().any(|t| t.shadow.is_some())
        {
            match renderer.render_visibility(world, size) {
                Ok(shown) => {
                    let casting: Vec<usize> = world
                        .resource::<engine::scene::GatheredLights>()
                        .shadows
                        .iter()
                        .enumerate()
                        .filter(|(_, s)| s.is_some())
                        .map(|(k, _)| k)
                        .take(4)
                        .collect();
                    let pixel = shown[(y * size.x + x) as usize];
                    for t in &mut i.lights {
                        t.map_shadow = casting
                            .iter()
                            .position(|&k| k == t.index)
                            .map(|slot| pixel[slot]);
                    }
                }
                Err(e) => tracing::warn!("inspector: the shadow maps' visibility: {e}"),
            }
        }
        self.inspection = inspection.map(|i| (x, y, i));
        self.shown = None;
    }

    /// Draws the overlay when what it shows changed (true then: upload it); with
    /// `readout_elsewhere` (the lab panel shows it) the inspector's text is left out, its
    /// vectors still drawn at the point. `dt`: the viewer seconds this frame advanced.
    pub fn draw(
        &mut self,
        world: &mut World,
        display: &Display,
        report: &FrameReport,
        readout_elsewhere: bool,
        dt: f64,
    ) -> bool {
        self.frame_times.push(report.frame_time);
        if self.frame_times.len() > FPS_WINDOW {
            self.frame_times.remove(0);
        }
        self.since_rate += dt;
        if self.rate_line.is_none() || self.since_rate >= RATE_REFRESH_S {
            self.rate_line = Some(self.rate_line(report));
            self.since_rate = 0.0;
        }
        let lines = self.stats_lines(world, display, report);
        let shown = Shown {
            lines,
            help: display.help,
        };
        if self.inspection.is_none() && self.shown.as_ref() == Some(&shown) {
            return false;
        }
        self.redraws += 1;
        self.canvas.clear();
        self.canvas.text_block(8, 8, &shown.lines);
        self.shown = Some(shown);
        // The inspector's panel stays above the help, which sits at the bottom.
        let mut bottom = self.canvas.height;
        if display.help {
            let lines: Vec<_> = keys::help_lines()
                .into_iter()
                .map(|l| (l, overlay::WHITE))
                .collect();
            let y = self
                .canvas
                .height
                .saturating_sub(lines.len() as u32 * overlay::LINE_HEIGHT + 20);
            self.canvas.text_block(8, y, &lines);
            bottom = y;
        }
        if let Some((x, y, inspection)) = self.inspection.take() {
            self.draw_inspection(
                world,
                (x, y),
                &inspection,
                report.eye,
                bottom,
                readout_elsewhere,
            );
            self.inspection = Some((x, y, inspection));
        }
        true
    }

    /// "12.3 ms  81 fps": the last frame's time and the rate over the last frames.
    fn rate_line(&self, report: &FrameReport) -> String {
        let mean = self.frame_times.iter().sum::<Duration>().as_secs_f64()
            / self.frame_times.len().max(1) as f64;
        format!(
            "{:.1} ms  {:.0} fps",
            report.frame_time.as_secs_f64() * 1e3,
            1.0 / mean.max(1e-6)
        )
    }

    fn stats_lines(
        &self,
        world: &mut World,
        display: &Display,
        report: &FrameReport,
    ) -> Vec<(String, [u8; 4])> {
        let stats = &report.stats;
        let view = settings::view(world);
        let mode = match display.compare {
            Compare::Off => match (settings::shading_shown(world), stats.auto) {
                (Shading::Auto { .. }, Some(a)) => format!(
                    "auto: {} phong, {} gouraud, {} flat",
                    a.objects[0], a.objects[1], a.objects[2]
                ),
                (mode, _) => mode.name().to_string(),
            },
            Compare::Split | Compare::HeatMap => {
                let (a, b) = display.compared().expect("comparing");
                match display.compare {
                    Compare::Split => format!("split: {a} | {b}"),
                    _ => format!("heat map |{a} - {b}| x8"),
                }
            }
        };
        let lights = settings::solo_label(world, &view);
        let mut lines = vec![
            (self.rate_line.clone().unwrap_or_default(), overlay::WHITE),
            (
                format!(
                    "mode {mode}{}, MSAA {}x",
                    if view.blinn_everywhere {
                        ", blinn-phong"
                    } else {
                        ""
                    },
                    stats.samples.max(1)
                ),
                overlay::WHITE,
            ),
            (
                format!(
                    "objects {} drawn in {} draw calls, {} culled",
                    stats.objects, stats.draws, stats.culled
                ),
                overlay::GREY,
            ),
            (
                format!(
                    "shadows {}: {} maps, {} drawn this frame",
                    settings::shadows_label(&view),
                    stats.shadow_maps,
                    stats.shadow_maps_drawn
                ),
                overlay::GREY,
            ),
            (
                format!(
                    "lights {} ({lights}), {} evaluated",
                    stats.lights, stats.lights_evaluated
                ),
                overlay::GREY,
            ),
            ("F1 help".to_string(), overlay::GREY),
        ];
        if let Some(status) = engine::scene::animation_status(world) {
            lines.insert(lines.len() - 1, (status, overlay::GREY));
        }
        if let Some(error) = report.reload_error {
            lines.push(("reload failed, last good scene kept:".into(), overlay::RED));
            for chunk in error.as_bytes().chunks(70) {
                lines.push((String::from_utf8_lossy(chunk).into_owned(), overlay::RED));
            }
        }
        lines
    }

    /// The inspector's readout, one coloured line each, when a pixel is inspected.
    pub fn readout(&self) -> Option<Vec<(String, [u8; 4])>> {
        self.inspection.as_ref().map(|(_, _, i)| readout_lines(i))
    }

    /// The panel for the point at (`x`, `y`), kept above row `bottom` (left out when the lab
    /// panel shows it), and the vectors at the point.
    fn draw_inspection(
        &mut self,
        world: &mut World,
        (x, y): (u32, u32),
        i: &Inspection,
        eye: DVec3,
        bottom: u32,
        readout_elsewhere: bool,
    ) {
        let lines = readout_lines(i);
        // Keep the panel clear of the inspected point: above it if there is room below the
        // stats, else below it, else at the bottom (above the help, when it is shown).
        let panel = lines.len() as u32 * overlay::LINE_HEIGHT + 8;
        let height = bottom;
        let top = if y >= 130 + panel + 24 {
            y - panel - 24
        } else if y + 24 + panel <= height {
            y + 24
        } else {
            height.saturating_sub(panel)
        };
        if !readout_elsewhere {
            self.canvas.text_block(8, top, &lines);
        }
        // N, V, and per light L and R, as short lines from the point.
        let size = UVec2::new(self.canvas.width, self.canvas.height);
        let Some(project) = projector(world, size) else {
            return;
        };
        let scale = (eye - i.position).length() * 0.08;
        let origin = (x as f64 + 0.5, y as f64 + 0.5);
        let mut arrow = |dir: DVec3, colour| {
            if let Some(end) = project(i.position + dir * scale) {
                self.canvas.line(origin, end, colour);
            }
        };
        arrow(i.normal, overlay::GREEN);
        arrow(i.to_viewer, overlay::CYAN);
        for t in i.lights.iter().take(4) {
            arrow(t.breakdown.to_light, overlay::YELLOW);
            arrow(t.breakdown.reflected, overlay::MAGENTA);
        }
        // A mirror's or glass's rays: the mirror ray white, the refracted red, each on to
        // the surfaces its stronger branch meets and out along where it leaves.
        if let Some(s) = &i.surroundings {
            let directions = [s.bounce.reflected, s.bounce.refracted];
            for (((path, escapes), first), colour) in s
                .paths
                .iter()
                .zip(directions)
                .zip([overlay::WHITE, overlay::RED])
            {
                if first == DVec3::ZERO {
                    continue;
                }
                let mut from = i.position;
                let mut direction = first;
                for step in path {
                    if let (Some(a), Some(b)) = (project(from), project(step.point)) {
                        self.canvas.line(a, b, colour);
                    }
                    (from, direction) = (step.point, step.direction);
                }
                let out = escapes.unwrap_or(direction);
                if let (Some(a), Some(b)) = (project(from), project(from + out * scale * 2.0)) {
                    self.canvas.line(a, b, colour);
                }
            }
        }
    }
}

/// The illumination equation at an inspected point, term by term.
fn readout_lines(i: &Inspection) -> Vec<(String, [u8; 4])> {
    {
        let v3 = |v: DVec3| format!("({:.2}, {:.2}, {:.2})", v.x, v.y, v.z);
        let m = &i.material;
        let mut lines = vec![
            (
                format!(
                    "{} at {}",
                    i.name.clone().unwrap_or_else(|| format!("{}", i.entity)),
                    v3(i.position)
                ),
                overlay::WHITE,
            ),
            (
                format!("N {}  V {}", v3(i.normal), v3(i.to_viewer)),
                overlay::GREY,
            ),
            (
                format!("ka {}  kd {}", v3(m.ka.as_dvec3()), v3(m.kd.as_dvec3())),
                overlay::GREY,
            ),
            (
                format!("ks {}  n {}", v3(m.ks.as_dvec3()), m.shininess),
                overlay::GREY,
            ),
            (format!("ka.Ia = {}", v3(i.ambient)), overlay::GREY),
        ];
        for (k, t) in i.lights.iter().enumerate() {
            let kind = t.light.kind.name();
            let b = &t.breakdown;
            lines.push((
                format!(
                    "#{k} {kind}: f_att {:.3}  f_dir {:.3}  share {:.0}%",
                    b.f_att,
                    b.f_dir,
                    t.share * 100.0
                ),
                overlay::YELLOW,
            ));
            lines.push((
                format!("   kd(N.L) {}  ks(R.V)^n {}", v3(b.diffuse), v3(b.specular)),
                overlay::YELLOW,
            ));
            if let Some(s) = t.shadow {
                let map = t.map_shadow.map_or("-".to_string(), |m| format!("{m:.2}"));
                lines.push((
                    format!("   shadow S exact {s:.0}  map {map}"),
                    overlay::YELLOW,
                ));
            }
        }
        if let Some(s) = &i.surroundings {
            lines.push((
                format!(
                    "kr {}  kt {}  ior {}{}",
                    m.kr,
                    m.kt,
                    m.ior,
                    if m.fresnel { "  Fresnel" } else { "" }
                ),
                overlay::GREY,
            ));
            lines.push((
                format!(
                    "w_r {:.3} w_r.I_r {}  w_t {:.3} w_t.I_t {}",
                    s.bounce.reflect_weight,
                    v3(s.terms[0]),
                    s.bounce.refract_weight,
                    v3(s.terms[1])
                ),
                overlay::WHITE,
            ));
        }
        lines.push((format!("I = {}", v3(i.total)), overlay::WHITE));
        lines
    }
}

/// World point → window pixel for the render camera, if it is in front.
fn projector(world: &mut World, size: UVec2) -> Option<impl Fn(DVec3) -> Option<(f64, f64)>> {
    let mut cameras = world.query::<(Entity, &Camera)>();
    let camera = engine::systems::render_camera(cameras.iter(world))?;
    let view = *world.get::<CameraView>(camera)?;
    Some(move |p: DVec3| {
        let c = view.clip_from_world * DVec4::new(p.x, p.y, p.z, 1.0);
        (c.w > 1e-9).then(|| {
            (
                ((c.x / c.w) + 1.0) * 0.5 * size.x as f64,
                (1.0 - c.y / c.w) * 0.5 * size.y as f64,
            )
        })
    })
}
