//! The report's schema: what one cell of the matrix records (report.json), and the modes
//! a cell draws with.

use std::time::Duration;

use anyhow::Result;
use bevy_ecs::world::World;
use engine::lighting::ShadingMode;
use engine::metrics::ShadowFigures;
use engine::render::{FrameContent, Renderer};
use engine::scene::{AutoSummary, Shading};
use engine::systems::ShadingCosts;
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
    pub(crate) fn shading(self) -> Shading {
        match self {
            BenchMode::Floor | BenchMode::Phong => Shading::Fixed(ShadingMode::Phong),
            BenchMode::Gouraud => Shading::Fixed(ShadingMode::Gouraud),
            BenchMode::Flat => Shading::Fixed(ShadingMode::Flat),
            BenchMode::Auto => Shading::AUTO,
        }
    }

    /// What this cell's frames show: the floor's are unlit.
    pub(crate) fn content(self) -> FrameContent {
        match self {
            BenchMode::Floor => FrameContent::Unlit,
            _ => FrameContent::Lit,
        }
    }

    pub(crate) fn apply(self, renderer: &mut Renderer, world: &mut World) -> Result<()> {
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
    pub(crate) fn of(mut times: Vec<Duration>) -> Self {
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
    /// The mean and 99th percentile of the interior difference in 8-bit sRGB levels.
    #[serde(default)]
    pub interior_mean_levels: f64,
    #[serde(default)]
    pub interior_p99_levels: f64,
}

impl ErrorFigures {
    pub(crate) fn of(c: &engine::metrics::Comparison) -> Self {
        Self {
            interior_rmse: c.interior.rmse_linear,
            interior_max: c.interior.max_linear,
            interior_max_levels: c.interior.max_srgb_levels,
            peak_ratio: c.peak_ratio,
            flip: c.flip_interior,
            interior_pixels: c.interior.pixels,
            interior_mean_levels: c.interior.mean_srgb_levels,
            interior_p99_levels: c.interior.p99_srgb_levels,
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
