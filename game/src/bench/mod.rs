//! `game bench`: the engine measuring itself, headless: how fast each shading path is, how
//! wrong it is against the f64 reference, and what lighting costs above the floor (the same
//! geometry unlit).
//!
//! Frame time is GPU time from timestamp queries around the scene passes where the adapter has
//! them, else wall time around submit and wait; wall time is recorded in every case. Median
//! and 90th percentile over the measured frames after warm-up; the ECS systems' CPU time apart.

mod args;
mod plot;
mod report;

pub use args::{BenchArgs, Only, main};

use std::path::Path;
use std::time::Duration;

use anyhow::{Context, Result};
use bevy_ecs::world::World;
use engine::lighting::ShadingMode;
use engine::metrics::{
    Masks, ShadowFigures, compare_antialiased, compare_linear, shadow_comparison,
};
use engine::render::ClusterMode;
use engine::render::{RenderSettings, Renderer};
use engine::scene::{
    AutoSummary, DirectionalLight, LightCulling, Msaa, Shading, ShadowFilter, ShadowQuality,
    ShadowSettings,
};
use engine::scenes::{self, LightKind};
use engine::systems::ShadingCosts;
use glam::UVec2;
use serde::{Deserialize, Serialize};

/// What a cell draws with: one of the shading paths, the automatic choice, or the floor.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BenchMode {
    /// The same geometry unlit, in a constant colour: the cost of transforming and rasterising.
    Floor,
    Flat,
    Gouraud,
    Phong,
    Auto,
}

impl BenchMode {
    pub const ALL: [BenchMode; 5] = [
        BenchMode::Floor,
        BenchMode::Flat,
        BenchMode::Gouraud,
        BenchMode::Phong,
        BenchMode::Auto,
    ];

    pub fn name(self) -> &'static str {
        match self {
            BenchMode::Floor => "floor",
            _ => self.shading().name(),
        }
    }

    /// A mode by name (`--modes`): flat, gouraud, phong, auto, or floor (always measured).
    pub fn parse(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|m| m.name().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| {
                format!(
                    "unknown mode {s:?}: give flat, gouraud, phong or auto, comma-separated \
                     (the floor is always measured beside them)"
                )
            })
    }

    /// The cameras' shading setting this cell draws with (the floor draws Phong's geometry,
    /// unlit).
    fn shading(self) -> Shading {
        match self {
            BenchMode::Floor | BenchMode::Phong => Shading::Fixed(ShadingMode::Phong),
            BenchMode::Gouraud => Shading::Fixed(ShadingMode::Gouraud),
            BenchMode::Flat => Shading::Fixed(ShadingMode::Flat),
            BenchMode::Auto => Shading::AUTO,
        }
    }

    fn apply(self, renderer: &mut Renderer, world: &mut World) -> Result<()> {
        renderer.settings.unlit = self == BenchMode::Floor;
        crate::setup::apply_shading(world, self.shading());
        if self == BenchMode::Auto && !world.contains_resource::<ShadingCosts>() {
            renderer.calibrate_auto_shading(world)?;
        }
        Ok(())
    }
}

/// Median and 90th percentile of a set of frame times, in milliseconds.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct Percentiles {
    pub median_ms: f64,
    pub p90_ms: f64,
}

impl Percentiles {
    fn of(mut times: Vec<Duration>) -> Self {
        times.sort();
        let at =
            |p: f64| times[((times.len() - 1) as f64 * p).round() as usize].as_secs_f64() * 1e3;
        Self {
            median_ms: at(0.5),
            p90_ms: at(0.9),
        }
    }
}

/// Error against the f64 reference (Phong, per pixel), over interior pixels.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct ErrorFigures {
    /// Linear colour, 0–1.
    pub interior_rmse: f64,
    pub interior_max: f64,
    /// The largest difference in 8-bit sRGB levels.
    pub interior_max_levels: f64,
    /// Brightest interior luminance over the reference's: below 1, a highlight was lost.
    pub peak_ratio: f64,
    /// Mean FLIP (perceptual, 0 = identical) over interior pixels.
    pub flip: f64,
    pub interior_pixels: usize,
}

impl ErrorFigures {
    fn of(c: &engine::metrics::Comparison) -> Self {
        Self {
            interior_rmse: c.interior.rmse_linear,
            interior_max: c.interior.max_linear,
            interior_max_levels: c.interior.max_srgb_levels,
            peak_ratio: c.peak_ratio,
            flip: c.flip_interior,
            interior_pixels: c.interior.pixels,
        }
    }
}

/// One measured configuration.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Cell {
    /// "spheres", "tessellation", "instancing" or "lights".
    pub group: String,
    pub scene: String,
    pub n: Option<usize>,
    pub k: Option<usize>,
    pub segments: Option<u32>,
    pub shininess: Option<f32>,
    pub mode: BenchMode,
    /// What else differs from the defaults (instancing off, light culling off).
    pub variant: String,
    pub width: u32,
    pub height: u32,
    pub frames: usize,
    /// From timestamp queries, where the adapter has them.
    pub gpu: Option<Percentiles>,
    pub wall: Percentiles,
    pub systems_median_ms: f64,
    /// CPU time after the systems until the submit: extraction, uploads, recording draws.
    pub record_median_ms: f64,
    pub draws: usize,
    pub objects: usize,
    pub triangles: usize,
    pub lights: usize,
    pub lights_evaluated: usize,
    /// Lights per light cluster, mean and largest over the clusters (clusters on).
    #[serde(default)]
    pub cluster_lights: Option<(f64, u32)>,
    /// Lights evaluated per shaded Phong fragment, counted on the CPU (rows with Phong).
    #[serde(default)]
    pub fragment_lights: Option<engine::reference::overdraw::FragmentLights>,
    /// The scene's overdraw, counted on the CPU (the same for every cell of a scene).
    #[serde(default)]
    pub overdraw: Option<engine::reference::overdraw::Overdraw>,
    /// Frame time over the floor's, same scene and adapter.
    pub floor_ratio: Option<f64>,
    pub error: Option<ErrorFigures>,
    pub auto: Option<AutoSummary>,
    /// Shadow rows: the first shadow-casting light's shadow figures against exact rays.
    #[serde(default)]
    pub shadow: Option<ShadowCell>,
    /// MSAA rows: the sample count and the edge pixels' error against the supersampled
    /// reference.
    #[serde(default)]
    pub msaa: Option<MsaaCell>,
}

/// An MSAA row's samples and edge figures (against the 4×4 supersampled reference, 8-bit
/// sRGB levels).
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct MsaaCell {
    pub samples: u32,
    pub edge_pixels: usize,
    pub edge_mean_levels: f64,
    pub edge_p99_levels: f64,
    pub edge_max_levels: f64,
    pub edge_flip: f64,
    /// Interior mean error (levels) against the one-sample reference.
    pub interior_mean_levels: f64,
    /// Frame time over the 1× row's, same scene, same run.
    pub off_ratio: f64,
}

/// A shadow row's settings and figures.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ShadowCell {
    pub on: bool,
    pub map_size: u32,
    pub cascades: u32,
    pub filter: String,
    /// Shadow maps drawn in the last measured frame, of those the frame reads.
    pub maps_drawn: usize,
    pub maps: usize,
    /// Wall time over the shadows-off row's, same scene, same run.
    pub off_ratio: f64,
    pub figures: Option<ShadowFigureCell>,
}

/// [`ShadowFigures`] in the report.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct ShadowFigureCell {
    pub pixels: usize,
    pub mismatched: f64,
    pub acne: f64,
    pub leaks: f64,
    pub max_edge_distance: f64,
}

impl From<ShadowFigures> for ShadowFigureCell {
    fn from(f: ShadowFigures) -> Self {
        Self {
            pixels: f.pixels,
            mismatched: f.mismatched,
            acne: f.acne,
            leaks: f.leaks,
            max_edge_distance: f.max_edge_distance,
        }
    }
}

impl Cell {
    /// The headline frame time: GPU time where measured, else wall time.
    pub fn frame(&self) -> Percentiles {
        self.gpu.unwrap_or(self.wall)
    }
}

#[derive(Debug, Serialize, Deserialize)]
pub struct Report {
    /// "debug" or "release" (empty in reports from before it was recorded).
    #[serde(default)]
    pub profile: String,
    pub adapter: String,
    pub backend: String,
    /// wgpu's `AdapterInfo::driver` and `driver_info` (e.g. "llvmpipe", "Mesa 22.3.6").
    pub driver: String,
    #[serde(default)]
    pub driver_info: String,
    /// Where the frame times come from.
    pub timing: String,
    pub command: String,
    pub width: u32,
    pub height: u32,
    pub warmup: usize,
    pub frames: usize,
    /// The auto mode's error budget (linear, per channel) and the costs it used.
    pub auto_budget: f64,
    pub auto_costs: Option<ShadingCosts>,
    pub auto_calibration_s: f64,
    pub cells: Vec<Cell>,
}

/// The matrix `game bench` runs.
pub struct Matrix {
    pub size: UVec2,
    pub warmup: usize,
    pub frames: usize,
    pub grid: Vec<usize>,
    pub point_lights: Vec<usize>,
    pub segments: Vec<u32>,
    pub shininess: Vec<f32>,
    /// The modes each scene is drawn in: the floor first, then the others in
    /// [`BenchMode::ALL`]'s order.
    pub modes: Vec<BenchMode>,
    /// Only these scenes (`--only`), instead of the grid, the sweep and the instancing and
    /// light-culling groups.
    pub only: Option<Vec<Only>>,
}

impl Matrix {
    pub fn full() -> Self {
        Self {
            size: UVec2::new(1280, 720),
            warmup: 3,
            frames: 30,
            grid: vec![10, 20, 40],
            point_lights: vec![1, 8, 64],
            segments: vec![8, 16, 32, 64, 128, 256, 512],
            shininess: vec![8.0, 64.0, 512.0, 4096.0],
            modes: BenchMode::ALL.to_vec(),
            only: None,
        }
    }

    /// Every kind of cell, small and few: seconds, for CI.
    pub fn quick() -> Self {
        Self {
            size: UVec2::new(320, 180),
            warmup: 1,
            frames: 5,
            grid: vec![10],
            point_lights: vec![1, 8],
            segments: vec![8, 64],
            shininess: vec![8.0, 512.0],
            modes: BenchMode::ALL.to_vec(),
            only: None,
        }
    }

    /// Measures only the modes `modes` (the floor always, first), in a fixed order.
    pub fn with_modes(self, modes: &[BenchMode]) -> Self {
        let modes = BenchMode::ALL
            .into_iter()
            .filter(|m| *m == BenchMode::Floor || modes.contains(m))
            .collect();
        Self { modes, ..self }
    }

    fn scene_count(&self) -> usize {
        if let Some(only) = &self.only {
            return only.len();
        }
        self.grid.len() * self.point_lights.len()
            + self.segments.len() * self.shininess.len()
            + self.grid.len()
            + 3
            + if self.frames < 10 { 1 } else { 6 }
    }
}

/// How one cell of a scene is drawn.
#[derive(Clone, Debug)]
struct Config {
    mode: BenchMode,
    variant: String,
    instancing: bool,
    light_culling: bool,
    /// Light clusters (`Renderer::clusters`).
    clusters: ClusterMode,
    /// Shadow rows: the scene's shadow settings for this cell.
    shadows: Option<ShadowSettings>,
    /// MSAA rows: the samples per pixel (else the renderer's default).
    msaa: Option<Msaa>,
}

impl Config {
    fn mode(mode: BenchMode) -> Self {
        Self {
            mode,
            variant: String::new(),
            instancing: true,
            light_culling: true,
            clusters: ClusterMode::default(),
            shadows: None,
            // One sample a pixel unless a row says otherwise, on every adapter, so that rows
            // compare across adapters and with earlier reports.
            msaa: Some(Msaa::OFF),
        }
    }

    /// Phong with the light clusters off or always on: the rows beside Phong's (the default,
    /// which uses them where they pay) that show what they cost and save.
    fn clusters(mode: ClusterMode) -> Self {
        let label = match mode {
            ClusterMode::Off => "clusters off",
            ClusterMode::On => "clusters on",
            ClusterMode::Auto => "",
        };
        Self {
            clusters: mode,
            ..Config::mode(BenchMode::Phong).variant(label)
        }
    }

    fn variant(self, variant: impl Into<String>) -> Self {
        Self {
            variant: variant.into(),
            ..self
        }
    }
}

/// One configuration's measured frames.
#[derive(Default)]
struct Samples {
    gpu: Vec<Duration>,
    wall: Vec<Duration>,
    systems: Vec<Duration>,
    cpu: Vec<Duration>,
    stats: engine::render::FrameStats,
}

/// A scene of the matrix and how to label its cells.
struct Scene {
    group: &'static str,
    label: String,
    n: Option<usize>,
    k: Option<usize>,
    segments: Option<u32>,
    shininess: Option<f32>,
    world: World,
}

struct Bench<'a> {
    renderer: &'a mut Renderer,
    matrix: &'a Matrix,
    bar: indicatif::ProgressBar,
}

impl Bench<'_> {
    /// Renders `world` with each configuration, `warmup` frames each, then `frames` rounds
    /// of one frame per configuration in turn, and summarises each configuration's frames.
    /// Interleaving spreads the machine's drift (other load, clocks) over every
    /// configuration alike, so their ratios hold even when absolute times wander.
    fn time(&mut self, scene: &mut Scene, configs: &[Config]) -> Result<Vec<Cell>> {
        let (size, world) = (self.matrix.size, &mut scene.world);
        let renderer = &mut *self.renderer;
        let saved = renderer.settings;
        let apply = |renderer: &mut Renderer, world: &mut World, config: &Config| {
            renderer.settings = RenderSettings {
                instancing: config.instancing,
                msaa_override: config.msaa,
                clusters: config.clusters,
                ..saved
            };
            config.mode.apply(renderer, world)?;
            if world.get_resource::<LightCulling>().map(|c| c.0) != Some(config.light_culling) {
                world.insert_resource(LightCulling(config.light_culling));
            }
            if let Some(shadows) = config.shadows
                && world.get_resource::<ShadowSettings>() != Some(&shadows)
            {
                world.insert_resource(shadows);
            }
            Ok::<(), anyhow::Error>(())
        };
        for config in configs {
            apply(renderer, world, config)?;
            for _ in 0..self.matrix.warmup {
                renderer.render_timed(world, size)?;
            }
        }
        let mut samples: Vec<Samples> = configs.iter().map(|_| Samples::default()).collect();
        for _ in 0..self.matrix.frames {
            for (config, samples) in configs.iter().zip(&mut samples) {
                apply(renderer, world, config)?;
                let t = renderer.render_timed(world, size)?;
                samples.gpu.extend(t.gpu);
                samples.wall.push(t.total);
                samples.systems.push(t.systems);
                samples.cpu.push(t.cpu.saturating_sub(t.systems));
                samples.stats = renderer.stats;
            }
        }
        renderer.settings = saved;
        Ok(configs
            .iter()
            .zip(samples)
            .map(|(config, samples)| {
                let stats = samples.stats;
                Cell {
                    group: scene.group.into(),
                    scene: scene.label.clone(),
                    n: scene.n,
                    k: scene.k,
                    segments: scene.segments,
                    shininess: scene.shininess,
                    mode: config.mode,
                    variant: config.variant.clone(),
                    width: size.x,
                    height: size.y,
                    frames: self.matrix.frames,
                    gpu: (samples.gpu.len() == samples.wall.len())
                        .then(|| Percentiles::of(samples.gpu)),
                    wall: Percentiles::of(samples.wall),
                    systems_median_ms: Percentiles::of(samples.systems).median_ms,
                    record_median_ms: Percentiles::of(samples.cpu).median_ms,
                    draws: stats.draws,
                    objects: stats.objects,
                    triangles: stats.triangles,
                    lights: stats.lights,
                    lights_evaluated: stats.lights_evaluated,
                    overdraw: None,
                    fragment_lights: None,
                    cluster_lights: (stats.cluster_lights_max > 0)
                        .then_some((stats.cluster_lights_mean, stats.cluster_lights_max)),
                    floor_ratio: None,
                    error: None,
                    auto: stats.auto,
                    shadow: config.shadows.map(|s| ShadowCell {
                        on: s.force != Some(false),
                        map_size: s.quality.map_size,
                        cascades: s.quality.cascades,
                        filter: s.quality.filter.name().into(),
                        maps_drawn: stats.shadow_maps_drawn,
                        maps: stats.shadow_maps,
                        off_ratio: 0.0,
                        figures: None,
                    }),
                    msaa: None,
                }
            })
            .collect())
    }

    /// Every mode on `scene`, each with its error against the f64 Phong reference and its
    /// ratio to the floor.
    fn modes(&mut self, mut scene: Scene) -> Result<Vec<Cell>> {
        self.bar.set_message(scene.label.clone());
        let size = self.matrix.size;
        BenchMode::Phong.apply(self.renderer, &mut scene.world)?;
        let reference = engine::reference::render_reference(&mut scene.world, size)
            .with_context(|| format!("{}: the reference", scene.label))?;
        let masks = Masks::from_reference(&reference);
        let overdraw = engine::reference::overdraw::count_overdraw(&mut scene.world, size)?;
        let mut configs: Vec<Config> = self.matrix.modes.iter().map(|&m| Config::mode(m)).collect();
        if self.matrix.modes.contains(&BenchMode::Phong) {
            configs.push(Config::clusters(ClusterMode::Off));
            configs.push(Config::clusters(ClusterMode::On));
        }
        let mut cells = self.time(&mut scene, &configs)?;
        for (cell, config) in cells.iter_mut().zip(&configs) {
            if cell.mode != BenchMode::Floor {
                let saved = self.renderer.settings;
                cell.mode.apply(self.renderer, &mut scene.world)?;
                self.renderer.settings.clusters = config.clusters;
                let linear = self.renderer.render_linear(&mut scene.world, size);
                self.renderer.settings = saved;
                let linear = linear?;
                let counted = engine::reference::overdraw::count_fragment_lights(
                    &mut scene.world,
                    size,
                    self.renderer.cluster_lists(),
                )?;
                cell.fragment_lights = Some(counted).filter(|f| f.fragments > 0);
                let c = compare_linear(&linear, &reference, &masks);
                cell.error = Some(ErrorFigures::of(&c));
            }
        }
        for cell in &mut cells {
            cell.overdraw = Some(overdraw);
        }
        debug_assert_eq!(
            cells[0].mode,
            BenchMode::Floor,
            "the floor is measured first"
        );
        let floor = cells[0].frame().median_ms;
        for cell in &mut cells {
            cell.floor_ratio = Some(cell.frame().median_ms / floor);
        }
        self.bar.inc(1);
        Ok(cells)
    }
}

/// The shadow rows' settings: off, the defaults, the defaults again on a frame where nothing
/// moved (what the cache saves), then one setting at a time from the defaults: map sizes,
/// cascade counts and splits (for a directional light), the wider filters.
fn shadow_configs(directional: bool, quick: bool) -> Vec<Config> {
    let defaults = ShadowQuality::default();
    let settings = |force: Option<bool>, quality: ShadowQuality| ShadowSettings { quality, force };
    let row = |label: String, s: ShadowSettings| Config {
        shadows: Some(s),
        ..Config::mode(BenchMode::Phong).variant(label)
    };
    let mut configs = vec![
        row("off".into(), settings(Some(false), defaults)),
        row("defaults".into(), settings(None, defaults)),
        row("defaults, nothing moved".into(), settings(None, defaults)),
    ];
    if quick {
        return configs;
    }
    for map_size in [512, 1024, 4096] {
        let q = ShadowQuality {
            map_size,
            ..defaults
        };
        configs.push(row(format!("map {map_size}"), settings(None, q)));
    }
    if directional {
        for cascades in [1, 2, 4] {
            let q = ShadowQuality {
                cascades,
                ..defaults
            };
            configs.push(row(format!("{cascades} cascades"), settings(None, q)));
        }
        for cascade_split in [0.25, 0.5, 0.95] {
            let q = ShadowQuality {
                cascade_split,
                ..defaults
            };
            configs.push(row(format!("split {cascade_split}"), settings(None, q)));
        }
    }
    for filter in [ShadowFilter::Pcf3, ShadowFilter::Pcf5] {
        let q = ShadowQuality { filter, ..defaults };
        configs.push(row(format!("filter {}", filter.name()), settings(None, q)));
    }
    configs
}

impl Bench<'_> {
    /// The shadow rows of `scene` (Phong): frame time with shadows off and at each setting,
    /// timed one after another as [`Bench::time`] does (so every setting but "nothing moved"
    /// draws its maps each frame), each with its colour error against the reference's exact
    /// shadows and the first shadow-casting light's shadow figures.
    fn shadows(&mut self, mut scene: Scene, directional: bool) -> Result<Vec<Cell>> {
        self.bar.set_message(scene.label.clone());
        let size = self.matrix.size;
        let quick = self.matrix.frames < 10;
        let configs = shadow_configs(directional, quick);
        BenchMode::Phong.apply(self.renderer, &mut scene.world)?;
        scene.world.insert_resource(ShadowSettings::default());
        let reference = engine::reference::render_reference(&mut scene.world, size)
            .with_context(|| format!("{}: the reference", scene.label))?;
        let masks = Masks::from_reference(&reference);
        // "Nothing moved" follows "defaults" in each round, so its frame finds every map in
        // the cache.
        let mut cells = self.time(&mut scene, &configs)?;
        let off = cells[0].wall.median_ms;
        for (cell, config) in cells.iter_mut().zip(&configs) {
            let shadows = config.shadows.expect("shadow rows set shadows");
            scene.world.insert_resource(shadows);
            let linear = self.renderer.render_linear(&mut scene.world, size)?;
            let c = compare_linear(&linear, &reference, &masks);
            cell.error = Some(ErrorFigures::of(&c));
            let shown = self.renderer.render_visibility(&mut scene.world, size)?;
            let figures = shadow_comparison(&shown, &reference)?;
            if let Some(s) = cell.shadow.as_mut() {
                s.off_ratio = cell.wall.median_ms / off;
                s.figures = figures.first().copied().map(ShadowFigureCell::from);
            }
        }
        self.bar.inc(1);
        Ok(cells)
    }
}

impl Bench<'_> {
    /// The MSAA rows of `scene` (Phong): frame time at each sample count the adapter has,
    /// with the edge pixels' error against the 4×4 supersampled reference and the interior's
    /// against the one-sample reference.
    fn msaa(&mut self, mut scene: Scene) -> Result<Vec<Cell>> {
        self.bar.set_message(scene.label.clone());
        let size = self.matrix.size;
        scene.group = "msaa";
        BenchMode::Phong.apply(self.renderer, &mut scene.world)?;
        let reference = engine::reference::render_reference(&mut scene.world, size)
            .with_context(|| format!("{}: the reference", scene.label))?;
        let supersampled =
            engine::reference::render_reference_supersampled(&mut scene.world, size, 4)
                .with_context(|| format!("{}: the supersampled reference", scene.label))?;
        let configs: Vec<Config> = self
            .renderer
            .msaa_counts(engine::render::OutputFormat::Srgb8)
            .into_iter()
            .map(|n| Config {
                msaa: Some(Msaa::new(n).expect("a count the adapter has")),
                ..Config::mode(BenchMode::Phong).variant(format!("{n}× MSAA"))
            })
            .collect();
        let mut cells = self.time(&mut scene, &configs)?;
        let one = cells[0].frame().median_ms;
        for (cell, config) in cells.iter_mut().zip(&configs) {
            let saved = self.renderer.settings;
            self.renderer.settings.msaa_override = config.msaa;
            let shown = self.renderer.render(&mut scene.world, size);
            self.renderer.settings = saved;
            let shown = shown?;
            let c = compare_antialiased(&shown, &reference, &supersampled);
            cell.error = Some(ErrorFigures::of(&c));
            cell.msaa = Some(MsaaCell {
                samples: config.msaa.map_or(1, |m| m.samples()),
                edge_pixels: c.edge.pixels,
                edge_mean_levels: c.edge.mean_srgb_levels,
                edge_p99_levels: c.edge.p99_srgb_levels,
                edge_max_levels: c.edge.max_srgb_levels,
                edge_flip: c.flip_edge,
                interior_mean_levels: c.interior.mean_srgb_levels,
                off_ratio: cell.frame().median_ms / one,
            });
        }
        self.bar.inc(1);
        Ok(cells)
    }

    /// Every MSAA row: the spheres at N = 20 and N = 40 (sub-pixel triangles), K = 8, and
    /// the tessellation sweep at n = 64.
    fn msaa_rows(&mut self, quick: bool) -> Result<Vec<Cell>> {
        let mut cells = self.msaa(spheres(20, 8))?;
        if quick {
            return Ok(cells);
        }
        cells.extend(self.msaa(spheres(40, 8))?);
        for segments in [8, 32, 128, 512] {
            cells.extend(self.msaa(tessellation(segments, 64.0))?);
        }
        Ok(cells)
    }
}

/// The spheres scene with only its directional light casting shadows.
fn spheres_with_sun_shadows(n: usize, k: usize) -> Scene {
    let mut scene = spheres(n, k);
    scene.group = "shadows";
    scene.label = format!("spheres N={n} K={k}, sun casting");
    let mut suns = scene.world.query::<&mut DirectionalLight>();
    for mut sun in suns.iter_mut(&mut scene.world) {
        sun.shadows = true;
    }
    scene
}

/// A point light between two walls, casting (a cube map).
fn point_light_shadows() -> Scene {
    Scene {
        group: "shadows",
        label: "shadow-point-walls".into(),
        n: None,
        k: Some(1),
        segments: None,
        shininess: None,
        world: scenes::build("shadow-point-walls").expect("a built-in scene"),
    }
}

/// A demo's scene at `at` seconds of its timeline (camera, intensities and shading as the
/// timeline sets them there): the light_kinds rows, where a lavapipe slowdown hid (issue 18).
fn demo_scene(path: &Path, at: f64) -> Result<Scene> {
    let (mut world, timeline) = engine::assets::timeline::load(path)?;
    timeline.apply(&mut world, at);
    let name = path.file_stem().map_or_else(
        || path.display().to_string(),
        |s| s.to_string_lossy().into_owned(),
    );
    Ok(Scene {
        group: "scene",
        label: format!("{name} @{at} s"),
        n: None,
        k: None,
        segments: None,
        shininess: None,
        world,
    })
}

fn spheres(n: usize, k: usize) -> Scene {
    Scene {
        group: "spheres",
        label: format!("spheres N={n} K={k}"),
        n: Some(n),
        k: Some(k),
        segments: None,
        shininess: None,
        world: scenes::spheres_scene(n, k),
    }
}

fn tessellation(segments: u32, shininess: f32) -> Scene {
    Scene {
        group: "tessellation",
        label: format!("sphere {segments}×{} n={shininess}", segments / 2),
        n: None,
        k: None,
        segments: Some(segments),
        shininess: Some(shininess),
        world: scenes::sphere_scene(LightKind::Point, segments, shininess),
    }
}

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
