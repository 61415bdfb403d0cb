//! What `game bench` runs: the matrix of scenes, and how each cell of a scene is drawn.

use std::path::PathBuf;

use engine::render::ClusterMode;
use engine::scene::{Msaa, ShadowFilter, ShadowQuality, ShadowSettings};
use glam::UVec2;

use crate::bench::schema::*;

/// One scene `--only` names.
#[derive(Clone, Debug, PartialEq)]
pub enum Only {
    /// The spheres scene: N×N spheres under K point lights (and one directional).
    Spheres { n: usize, k: usize },
    /// One sphere of SEGMENTS × SEGMENTS/2 under a near point light, of shininess n.
    Tessellation { segments: u32, shininess: f32 },
    /// A built-in scene by name.
    BuiltIn(String),
    /// The shadow rows: spheres N=20 K=8 with the sun casting, and a point light between walls.
    Shadows,
    /// The MSAA rows: spheres N=20 and N=40 K=8 and the tessellation sweep at each sample count.
    Msaa,
    /// The planar mirror rows: `mirror-plane` with its reflection pass and with the mirror
    /// off, per path.
    Mirrors,
    /// A demo's scene as its timeline sets it at `at` seconds (`demo:PATH@SECONDS`): the
    /// frames a headless demo renders, measured cell by cell.
    Demo { path: PathBuf, at: f64 },
    /// N instances of an animated glTF model (the project's animated_arm.gltf unless a path
    /// is given), each playing its "Run" clip (else its first) from its own time, in a grid:
    /// `animated:N[:PATH]`. Each mode's frame with every clock moving on 1/60 s a frame
    /// ("playing") beside the same instances standing still ("still").
    Animated { n: usize, model: Option<PathBuf> },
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

    pub(crate) fn scene_count(&self) -> usize {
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
pub(crate) struct Config {
    pub(crate) mode: BenchMode,
    pub(crate) variant: String,
    pub(crate) instancing: bool,
    pub(crate) light_culling: bool,
    /// Light clusters (`Renderer::clusters`).
    pub(crate) clusters: ClusterMode,
    /// Shadow rows: the scene's shadow settings for this cell.
    pub(crate) shadows: Option<ShadowSettings>,
    /// MSAA rows: the samples per pixel (else the renderer's default).
    pub(crate) msaa: Option<Msaa>,
    /// Animated rows: every animation clock moves on 1/60 s before each of this cell's frames.
    pub(crate) animate: bool,
    /// Probe rows: the environment probes drawn on every frame, not kept.
    pub(crate) probes_every_frame: bool,
}

impl Config {
    pub(crate) fn mode(mode: BenchMode) -> Self {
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
            animate: false,
            probes_every_frame: false,
        }
    }

    /// Phong with the light clusters off or always on: the rows beside Phong's (the default,
    /// which uses them where they pay) that show what they cost and save.
    pub(crate) fn clusters(mode: ClusterMode) -> Self {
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

    pub(crate) fn variant(self, variant: impl Into<String>) -> Self {
        Self {
            variant: variant.into(),
            ..self
        }
    }
}

/// The shadow rows' settings: off, the defaults, the defaults again on a frame where nothing
/// moved (what the cache saves), then one setting at a time from the defaults: map sizes,
/// cascade counts and splits (for a directional light), the wider filters.
pub(crate) fn shadow_configs(directional: bool, quick: bool) -> Vec<Config> {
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
