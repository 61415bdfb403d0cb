//! Snapshot tests: a rendered picture held to a golden PNG under a stated tolerance.
//!
//! The policy is the project's own, for its goldens and for a user's:
//!
//! - a golden is written or rewritten only when asked: [`UPDATE_VAR`] (`UPDATE_GOLDENS=1`) or
//!   [`Snapshot::update`]; a missing golden is an error otherwise, never a silent pass that
//!   writes it (the trap of harnesses that create what they should have compared);
//! - the tolerance is made of the engine's own figures ([`Limits`]): the largest per-channel
//!   difference in 8-bit levels, the share of pixels past a level, and mean FLIP; silhouette
//!   edges may get limits of their own ([`Tolerance::edges`]), told apart by the f64
//!   reference's object coverage ([`crate::metrics::Masks`]);
//! - on a failure the actual picture, the golden and a heat map of their difference are
//!   written side by side into one folder, and the error names the three files.
//!
//! Opening a device costs seconds on a CPU rasteriser, so the caller passes the [`Renderer`]
//! (one for many snapshots); [`default_renderer`] is the one the project's goldens use.
//! Rejected: a renderer opened inside each check (hidden work, and a device per snapshot).
//!
//! ```no_run
//! use engine::snapshot::{Snapshot, Tolerance, default_renderer};
//!
//! let mut renderer = default_renderer()?;
//! let mut world = engine::scenes::default_scene();
//! Snapshot::new("tests/goldens/my_scene.png")
//!     .size(320, 180)
//!     .tolerance(Tolerance::LIT)
//!     .assert_world(&mut renderer, &mut world)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use bevy_ecs::world::World;
use glam::UVec2;
use image::{Rgba, RgbaImage};
use serde::{Deserialize, Serialize};

use crate::assets::AssetError;
use crate::assets::files::read_capped;
use crate::error::EngineError;
use crate::limits::MAX_IMAGE_FILE_BYTES;
use crate::metrics::{Masks, flip_mean};
use crate::render::{RenderSettings, Renderer};
use crate::scene::Msaa;

/// The environment variable that writes or rewrites goldens when set to `1`: the same for
/// the project's own golden tests, this API and `game snapshot`.
pub const UPDATE_VAR: &str = "UPDATE_GOLDENS";

/// Whether [`UPDATE_VAR`] asks for goldens to be written.
pub fn updating_from_env() -> bool {
    std::env::var_os(UPDATE_VAR).is_some_and(|v| v == "1")
}

/// A headless renderer with the settings goldens are made with: one sample a pixel unless
/// the scene asks for MSAA, so that a golden made on llvmpipe (whose default is 1×) holds on
/// a GPU (whose default is 4×).
pub fn default_renderer() -> Result<Renderer, EngineError> {
    let mut renderer = Renderer::new_headless()?;
    renderer.settings = golden_settings();
    Ok(renderer)
}

/// The render settings goldens are made with (see [`default_renderer`]).
pub fn golden_settings() -> RenderSettings {
    RenderSettings {
        default_msaa: Some(Msaa::OFF),
        ..RenderSettings::default()
    }
}

/// How far one set of pixels may stray from the golden.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// No channel (R, G or B, in 8-bit sRGB levels) may differ by more than this.
    pub max_levels: u8,
    /// A pixel whose largest channel difference is past this many levels counts as different…
    pub past_level: u8,
    /// …and different pixels may be at most this share of the set's pixels (0 to 1).
    pub max_share_past: f64,
    /// Mean FLIP over the set at most this (0 to 1); `None` leaves FLIP unchecked.
    #[serde(default)]
    pub max_mean_flip: Option<f64>,
}

/// How far a picture may stray from its golden.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tolerance {
    /// The limits for every pixel or, when [`Tolerance::edges`] is set, for every pixel off a
    /// silhouette (the objects' interiors and the background).
    pub limits: Limits,
    /// Limits of their own for silhouette pixels, where coverage depends on sub-pixel
    /// snapping that differs between rasterisers. The edge mask comes from the f64
    /// reference's coverage of the same World (a CPU render at the snapshot's size).
    #[serde(default)]
    pub edges: Option<Limits>,
}

impl Tolerance {
    /// Lit scenes, as the project's goldens hold them. Lavapipe and GL-llvmpipe compile the
    /// same WGSL through different front ends and may round the last bit differently:
    /// measured on the default scene at 320×180 (goldens from lavapipe, compared on GL), no
    /// channel differed by more than 1 level. 2 levels are allowed, and pixels past 1 level
    /// on at most 0.15% of pixels (86 of 57 600: the share of channels the project allowed
    /// before, counted in pixels), to absorb a driver update; a wrong light, material or mode
    /// changes thousands of pixels by tens of levels. FLIP is left unchecked: the level
    /// limits are the tighter ones here (one level off on every pixel of a dark gradient
    /// measures a mean FLIP of 0.02, which no FLIP limit worth having would refuse); it is for
    /// looser tolerances, across GPUs or on edges.
    pub const LIT: Tolerance = Tolerance {
        limits: Limits {
            max_levels: 2,
            past_level: 1,
            max_share_past: 0.0015,
            max_mean_flip: None,
        },
        edges: None,
    };

    /// Goldens made on one of this machine's backends and checked on the other (lavapipe and
    /// GL-llvmpipe, docs/SNAPSHOTS.md): off the silhouettes [`Tolerance::LIT`]'s limits; on
    /// them, any difference on at most 0.5% of the edge pixels. Measured over every built-in
    /// scene in each shading path at 320×180, the off-edge pixels differed by 1 level at most
    /// and none by more; the edges of one scene (`shadow-point-walls`) differed by up to 143
    /// levels on 0.14% of its edge pixels (where a wall's coverage rounds the other way), every
    /// other scene's by 1 level at most. The edge mask costs a reference render of the World.
    pub const ACROSS_BACKENDS: Tolerance = Tolerance {
        limits: Tolerance::LIT.limits,
        edges: Some(Limits {
            max_levels: 255,
            past_level: 1,
            max_share_past: 0.005,
            max_mean_flip: None,
        }),
    };

    /// Byte for byte, for unlit flat colours and logic tests.
    pub const EXACT: Tolerance = Tolerance {
        limits: Limits {
            max_levels: 0,
            past_level: 0,
            max_share_past: 0.0,
            max_mean_flip: None,
        },
        edges: None,
    };
}

impl Default for Tolerance {
    fn default() -> Self {
        Tolerance::LIT
    }
}

/// What one set of pixels measured against the golden.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Figures {
    /// Pixels in the set.
    pub pixels: usize,
    /// The largest channel difference, in 8-bit levels.
    pub max_levels: u8,
    /// Where it is (x, y), to look at.
    pub worst: (u32, u32),
    /// Pixels past [`Limits::past_level`], as a share of the set's.
    pub share_past: f64,
    /// Mean FLIP over the set (0 to 1).
    pub mean_flip: f64,
}

impl Figures {
    /// What about these figures breaks `limits`, one line each (empty: within them).
    fn breaches(&self, limits: &Limits, set: &str) -> Vec<String> {
        let mut out = Vec::new();
        if self.max_levels > limits.max_levels {
            out.push(format!(
                "{set}: max {} levels at ({}, {}), allowed {}",
                self.max_levels, self.worst.0, self.worst.1, limits.max_levels
            ));
        }
        if self.share_past > limits.max_share_past {
            out.push(format!(
                "{set}: {:.4}% of pixels past {} levels, allowed {:.4}%",
                self.share_past * 100.0,
                limits.past_level,
                limits.max_share_past * 100.0
            ));
        }
        if let Some(max) = limits.max_mean_flip
            && self.mean_flip > max
        {
            out.push(format!(
                "{set}: mean FLIP {:.5}, allowed {max:.5}",
                self.mean_flip
            ));
        }
        out
    }
}

impl std::fmt::Display for Figures {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} px: max {} levels at ({}, {}), {:.4}% past the level, mean FLIP {:.5}",
            self.pixels,
            self.max_levels,
            self.worst.0,
            self.worst.1,
            self.share_past * 100.0,
            self.mean_flip
        )
    }
}

/// The figures of a comparison: one set, or the rest and the edges apart.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Measurement {
    /// Every pixel, or every pixel off a silhouette when the tolerance splits the edges.
    pub pixels: Figures,
    /// The silhouette pixels, when the tolerance splits them.
    pub edges: Option<Figures>,
}

impl std::fmt::Display for Measurement {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.edges {
            None => write!(f, "{}", self.pixels),
            Some(edges) => write!(f, "off edges {}; edges {edges}", self.pixels),
        }
    }
}

/// The three pictures a failure leaves side by side in one folder.
#[derive(Clone, Debug, PartialEq)]
pub struct FailureFiles {
    pub actual: PathBuf,
    pub golden: PathBuf,
    pub diff: PathBuf,
}

/// What a check decided.
#[derive(Clone, Debug, PartialEq)]
pub enum Verdict {
    /// Within the tolerance.
    Passed,
    /// Past it: each breached limit, and where the pictures were written.
    Failed {
        breaches: Vec<String>,
        files: FailureFiles,
    },
    /// The golden was written (updating was asked for).
    Updated,
}

/// One check's result: its verdict and, where a golden was compared, the figures and the
/// heat map (black where equal, yellow within the largest difference allowed, red past it).
#[derive(Clone, Debug)]
pub struct Outcome {
    pub golden: PathBuf,
    pub verdict: Verdict,
    pub figures: Option<Measurement>,
    pub diff: Option<RgbaImage>,
}

impl Outcome {
    pub fn passed(&self) -> bool {
        !matches!(self.verdict, Verdict::Failed { .. })
    }
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let golden = self.golden.display();
        match &self.verdict {
            Verdict::Updated => write!(f, "golden {golden} written"),
            Verdict::Passed => match &self.figures {
                Some(figures) => write!(f, "golden {golden} holds: {figures}"),
                None => write!(f, "golden {golden} holds"),
            },
            Verdict::Failed { breaches, files } => {
                write!(f, "golden {golden} differs: {}", breaches.join("; "))?;
                write!(
                    f,
                    "\n  actual: {}\n  golden: {}\n  diff:   {}\n  if the change is meant, \
                     rewrite the golden with {UPDATE_VAR}=1 and commit it",
                    files.actual.display(),
                    files.golden.display(),
                    files.diff.display()
                )
            }
        }
    }
}

/// Why a snapshot could not be checked (or, from the `assert_` methods, why it failed).
#[derive(Debug, thiserror::Error)]
pub enum SnapshotError {
    /// The golden is not there (or not a readable regular file) and updating was not asked;
    /// `reason` names the file.
    #[error("golden {reason}; render it with {UPDATE_VAR}=1, look at it, and commit it")]
    MissingGolden { path: PathBuf, reason: String },
    /// The golden is there but is not a PNG this can read.
    #[error("golden {} is not a readable PNG image: {reason}", path.display())]
    BadGolden { path: PathBuf, reason: String },
    /// The golden and the picture differ in size.
    #[error(
        "golden {} is {}x{}, the picture {}x{}: render at the golden's size, or rewrite it \
         with {UPDATE_VAR}=1",
        path.display(), golden.x, golden.y, actual.x, actual.y
    )]
    SizeMismatch {
        path: PathBuf,
        golden: UVec2,
        actual: UVec2,
    },
    /// The tolerance splits the edges, but the masks to tell them apart are missing or of
    /// another size.
    #[error("golden {}: {reason}", path.display())]
    Masks { path: PathBuf, reason: String },
    /// The scene file could not be loaded.
    #[error(transparent)]
    Scene(#[from] AssetError),
    /// Rendering failed.
    #[error(transparent)]
    Engine(#[from] EngineError),
    /// A golden, a failure picture or a folder could not be written.
    #[error("cannot write {}: {reason}", path.display())]
    Write { path: PathBuf, reason: String },
    /// The picture is past its tolerance (only from the `assert_` methods).
    #[error("{0}")]
    Mismatch(Box<Outcome>),
}

/// One golden and how to hold a picture to it. The builder methods set what [`Snapshot::new`]
/// leaves at its default.
#[derive(Clone, Debug)]
pub struct Snapshot {
    /// The golden PNG.
    pub golden: PathBuf,
    /// The size a World or scene file is rendered at (320×180 by default: small goldens).
    pub size: UVec2,
    pub tolerance: Tolerance,
    /// Where a failure writes its pictures: by default `target/snapshot-failures` under the
    /// working folder, which `cargo test` sets to the package's (in a workspace member that
    /// is the member's folder, not the workspace's `target/`: set it where it is ignored).
    pub failures: PathBuf,
    /// Write the golden instead of comparing (default: [`updating_from_env`]).
    pub update: bool,
}

impl Snapshot {
    pub fn new(golden: impl Into<PathBuf>) -> Self {
        Self {
            golden: golden.into(),
            size: UVec2::new(320, 180),
            tolerance: Tolerance::default(),
            failures: PathBuf::from("target/snapshot-failures"),
            update: updating_from_env(),
        }
    }

    pub fn size(mut self, width: u32, height: u32) -> Self {
        self.size = UVec2::new(width, height);
        self
    }

    pub fn tolerance(mut self, tolerance: Tolerance) -> Self {
        self.tolerance = tolerance;
        self
    }

    pub fn failures(mut self, dir: impl Into<PathBuf>) -> Self {
        self.failures = dir.into();
        self
    }

    pub fn update(mut self, update: bool) -> Self {
        self.update = update;
        self
    }

    /// Renders `world` at the snapshot's size on `renderer` and checks the picture. With edge
    /// limits the f64 reference renders the World too, for its coverage.
    pub fn check_world(
        &self,
        renderer: &mut Renderer,
        world: &mut World,
    ) -> Result<(Outcome, RgbaImage), SnapshotError> {
        let actual = renderer.render(world, self.size)?;
        let masks = match self.tolerance.edges {
            Some(_) if !self.update => Some(Masks::from_reference(
                &crate::reference::render_reference(world, self.size)?,
            )),
            _ => None,
        };
        Ok((self.check_image(&actual, masks.as_ref())?, actual))
    }

    /// Loads a scene file (`.ron`, or a `.gltf` / `.glb` model) and checks it as
    /// [`Snapshot::check_world`] does.
    pub fn check_scene_file(
        &self,
        renderer: &mut Renderer,
        path: &Path,
    ) -> Result<(Outcome, RgbaImage), SnapshotError> {
        let mut world = load_scene_file(path)?;
        self.check_world(renderer, &mut world)
    }

    /// Checks a picture already rendered. `masks` tells the edges apart; it is needed only
    /// when the tolerance has edge limits.
    pub fn check_image(
        &self,
        actual: &RgbaImage,
        masks: Option<&Masks>,
    ) -> Result<Outcome, SnapshotError> {
        if self.update {
            write_png(actual, &self.golden)?;
            return Ok(Outcome {
                golden: self.golden.clone(),
                verdict: Verdict::Updated,
                figures: None,
                diff: None,
            });
        }
        let size = |i: &RgbaImage| UVec2::new(i.width(), i.height());
        let golden = read_golden(&self.golden, size(actual))?;
        let masks_error = |reason: String| SnapshotError::Masks {
            path: self.golden.clone(),
            reason,
        };
        let pixels = actual.pixels().len();
        let edge_mask = match (self.tolerance.edges, masks) {
            (None, _) => None,
            (Some(_), Some(masks)) if masks.edge.len() == pixels => Some(masks.edge.as_slice()),
            (Some(_), Some(masks)) => {
                return Err(masks_error(format!(
                    "the edge mask holds {} pixels, the picture {pixels}",
                    masks.edge.len()
                )));
            }
            (Some(_), None) => {
                return Err(masks_error(
                    "the tolerance has edge limits, which need the edge mask (check a World, \
                     or pass masks)"
                        .into(),
                ));
            }
        };
        let compared = compare(actual, &golden, &self.tolerance, edge_mask);
        let verdict = if compared.breaches.is_empty() {
            Verdict::Passed
        } else {
            let files = write_side_by_side(
                &self.failures,
                &stem(&self.golden),
                actual,
                &golden,
                &compared.diff,
            )?;
            Verdict::Failed {
                breaches: compared.breaches,
                files,
            }
        };
        Ok(Outcome {
            golden: self.golden.clone(),
            verdict,
            figures: Some(compared.figures),
            diff: Some(compared.diff),
        })
    }

    /// [`Snapshot::check_world`], with a failure as [`SnapshotError::Mismatch`].
    pub fn assert_world(
        &self,
        renderer: &mut Renderer,
        world: &mut World,
    ) -> Result<Outcome, SnapshotError> {
        mismatch_as_error(self.check_world(renderer, world)?.0)
    }

    /// [`Snapshot::check_image`], with a failure as [`SnapshotError::Mismatch`].
    pub fn assert_image(
        &self,
        actual: &RgbaImage,
        masks: Option<&Masks>,
    ) -> Result<Outcome, SnapshotError> {
        mismatch_as_error(self.check_image(actual, masks)?)
    }
}

fn mismatch_as_error(outcome: Outcome) -> Result<Outcome, SnapshotError> {
    if outcome.passed() {
        Ok(outcome)
    } else {
        Err(SnapshotError::Mismatch(Box::new(outcome)))
    }
}

/// A scene file by its extension: `.ron` (the engine's scene format) or a glTF model.
pub fn load_scene_file(path: &Path) -> Result<World, SnapshotError> {
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    Ok(match extension.as_deref() {
        Some("gltf" | "glb") => crate::assets::gltf::load_world(path)?,
        Some("ron") => crate::assets::scene_file::load(path)?,
        _ => {
            return Err(AssetError::Read {
                file: path.into(),
                reason: "not a scene file: give a .ron scene, or a .gltf or .glb model".into(),
            }
            .into());
        }
    })
}

/// A comparison of two pictures of one size, without files.
#[derive(Clone, Debug)]
struct Compared {
    figures: Measurement,
    /// Each limit breached, one line each (empty: within the tolerance).
    breaches: Vec<String>,
    diff: RgbaImage,
}

/// Measures `actual` against `golden` and holds the figures to `tolerance`. `edge` marks the
/// silhouette pixels; it is read only when the tolerance has edge limits. The caller has
/// checked that the pictures and the mask are of one size.
fn compare(
    actual: &RgbaImage,
    golden: &RgbaImage,
    tolerance: &Tolerance,
    edge: Option<&[bool]>,
) -> Compared {
    assert_eq!(
        actual.dimensions(),
        golden.dimensions(),
        "compare needs pictures of one size"
    );
    let width = actual.width();
    let worst: Vec<u8> = actual
        .pixels()
        .zip(golden.pixels())
        .map(|(a, g)| (0..3).map(|c| a[c].abs_diff(g[c])).max().unwrap_or(0))
        .collect();
    let pixels = worst.len();
    let split = tolerance.edges.zip(edge);
    let on_edge = |i: usize| split.is_some_and(|(_, edge)| edge[i]);
    let rest: Vec<bool> = (0..pixels).map(|i| !on_edge(i)).collect();
    let figures_of = |mask: &[bool], limits: &Limits| {
        let mut f = Figures::default();
        let mut past = 0usize;
        for (i, (&w, _)) in worst.iter().zip(mask).enumerate().filter(|(_, (_, m))| **m) {
            f.pixels += 1;
            if w > f.max_levels {
                f.max_levels = w;
                f.worst = (i as u32 % width, i as u32 / width);
            }
            past += (w > limits.past_level) as usize;
        }
        if f.pixels > 0 {
            f.share_past = past as f64 / f.pixels as f64;
            // Equal pixels have no FLIP error: the map is not worth its cost then.
            f.mean_flip = if f.max_levels > 0 {
                flip_mean(actual, golden, mask)
            } else {
                0.0
            };
        }
        f
    };
    let mut breaches = Vec::new();
    let whole = figures_of(&rest, &tolerance.limits);
    let figures = match split {
        None => {
            breaches.extend(whole.breaches(&tolerance.limits, "pixels"));
            Measurement {
                pixels: whole,
                edges: None,
            }
        }
        Some((edge_limits, edge)) => {
            let edges = figures_of(edge, &edge_limits);
            breaches.extend(whole.breaches(&tolerance.limits, "off edges"));
            breaches.extend(edges.breaches(&edge_limits, "edges"));
            Measurement {
                pixels: whole,
                edges: Some(edges),
            }
        }
    };
    let diff = RgbaImage::from_fn(actual.width(), golden.height(), |x, y| {
        let i = (y * width + x) as usize;
        let allowed = match split {
            Some((edge_limits, edge)) if edge[i] => edge_limits.max_levels,
            _ => tolerance.limits.max_levels,
        };
        let w = worst[i];
        let v = if w == 0 {
            0
        } else {
            w.saturating_mul(32).max(64)
        };
        Rgba([v, if w > allowed { 0 } else { v }, 0, 255])
    });
    Compared {
        figures,
        breaches,
        diff,
    }
}

/// Writes `STEM.actual.png`, `STEM.golden.png` and `STEM.diff.png` into `dir`.
pub fn write_side_by_side(
    dir: &Path,
    stem: &str,
    actual: &RgbaImage,
    golden: &RgbaImage,
    diff: &RgbaImage,
) -> Result<FailureFiles, SnapshotError> {
    let file = |kind: &str| dir.join(format!("{stem}.{kind}.png"));
    let files = FailureFiles {
        actual: file("actual"),
        golden: file("golden"),
        diff: file("diff"),
    };
    write_png(actual, &files.actual)?;
    write_png(golden, &files.golden)?;
    write_png(diff, &files.diff)?;
    Ok(files)
}

fn stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "snapshot".into())
}

/// Reads a golden: a regular file (a FIFO would block a plain open), a PNG of the size
/// `expected` (checked from its header before it is decoded, so a small file declaring a huge
/// image is refused, not allocated), decoded to RGBA.
fn read_golden(path: &Path, expected: UVec2) -> Result<RgbaImage, SnapshotError> {
    let bytes =
        read_capped(path, MAX_IMAGE_FILE_BYTES).map_err(|reason| SnapshotError::MissingGolden {
            path: path.into(),
            reason,
        })?;
    let bad = |reason: String| SnapshotError::BadGolden {
        path: path.into(),
        reason,
    };
    let format = image::guess_format(&bytes).map_err(|e| bad(e.to_string()))?;
    if format != image::ImageFormat::Png {
        return Err(bad(format!("it holds {format:?}, not PNG")));
    }
    let (width, height) =
        crate::scene::Texture::encoded_dimensions(&bytes).map_err(|e| bad(e.to_string()))?;
    if UVec2::new(width, height) != expected {
        return Err(SnapshotError::SizeMismatch {
            path: path.into(),
            golden: UVec2::new(width, height),
            actual: expected,
        });
    }
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(width);
    limits.max_image_height = Some(height);
    // The decoded image (up to 16 bytes a pixel for 16-bit RGBA) and its RGBA8 copy.
    limits.max_alloc = Some(width as u64 * height as u64 * 20 + (1 << 20));
    let mut reader = image::ImageReader::with_format(std::io::Cursor::new(&bytes), format);
    reader.limits(limits);
    let decoded = reader.decode().map_err(|e| bad(e.to_string()))?;
    Ok(decoded.to_rgba8())
}

fn write_png(image: &RgbaImage, path: &Path) -> Result<(), SnapshotError> {
    let failed = |reason: String| SnapshotError::Write {
        path: path.into(),
        reason,
    };
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| failed(e.to_string()))?;
    }
    image.save(path).map_err(|e| failed(e.to_string()))
}

/// Tolerances per case, read from a RON file beside the goldens (`tolerances.ron`): a map
/// from a golden's name (its file stem) to a [`Tolerance`], `"*"` for every case the file
/// does not name. A case neither names gets [`Tolerance::ACROSS_BACKENDS`], so that goldens
/// made on one backend hold on the other.
///
/// ```ron
/// {
///     "*": (limits: (max_levels: 2, past_level: 1, max_share_past: 0.0015)),
///     "studio": (
///         limits: (max_levels: 4, past_level: 1, max_share_past: 0.01, max_mean_flip: Some(0.02)),
///         edges: Some((max_levels: 64, past_level: 8, max_share_past: 0.05)),
///     ),
/// }
/// ```
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Tolerances {
    pub cases: BTreeMap<String, Tolerance>,
}

impl Tolerances {
    /// The file's name in a goldens folder.
    pub const FILE: &str = "tolerances.ron";

    /// Reads `DIR/tolerances.ron`; no such file gives the defaults.
    pub fn load(goldens: &Path) -> Result<Self, AssetError> {
        let path = goldens.join(Self::FILE);
        if !path.exists() {
            return Ok(Self::default());
        }
        let text = crate::assets::files::read_text(&path)?;
        Self::parse(&text, &path)
    }

    /// Parses the file's text; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self, AssetError> {
        let cases: BTreeMap<String, Tolerance> =
            ron::from_str(text).map_err(|e| AssetError::Invalid {
                file: path.into(),
                place: format!("{}:{}", e.span.start.line, e.span.start.col),
                message: e.code.to_string(),
            })?;
        for (name, tolerance) in &cases {
            for limits in std::iter::once(&tolerance.limits).chain(&tolerance.edges) {
                let share_ok = (0.0..=1.0).contains(&limits.max_share_past);
                let flip_ok = limits
                    .max_mean_flip
                    .is_none_or(|f| (0.0..=1.0).contains(&f));
                if !share_ok || !flip_ok {
                    return Err(AssetError::Invalid {
                        file: path.into(),
                        place: format!("{name:?}"),
                        message: "max_share_past and max_mean_flip are shares, from 0 to 1".into(),
                    });
                }
            }
        }
        Ok(Self { cases })
    }

    /// The tolerance of the case named `name`.
    pub fn for_case(&self, name: &str) -> Tolerance {
        self.cases
            .get(name)
            .or_else(|| self.cases.get("*"))
            .copied()
            .unwrap_or(Tolerance::ACROSS_BACKENDS)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn picture(level: u8) -> RgbaImage {
        RgbaImage::from_fn(64, 32, |x, y| {
            Rgba([level, (x * 4) as u8, (y * 8) as u8, 255])
        })
    }

    #[test]
    fn a_picture_one_level_off_everywhere_holds_under_lit() {
        let golden = picture(100);
        let compared = compare(&picture(101), &golden, &Tolerance::LIT, None);
        assert!(compared.breaches.is_empty(), "{:?}", compared.breaches);
        assert_eq!(compared.figures.pixels.max_levels, 1);
        assert_eq!(compared.figures.pixels.share_past, 0.0);
        // The same picture against a FLIP limit below what it measures.
        let flip = compared.figures.pixels.mean_flip;
        assert!(flip > 0.0);
        let mut tight = Tolerance::LIT;
        tight.limits.max_mean_flip = Some(flip / 2.0);
        let breaches = compare(&picture(101), &golden, &tight, None).breaches;
        assert!(
            breaches.len() == 1 && breaches[0].contains("FLIP"),
            "{breaches:?}"
        );
    }

    #[test]
    fn a_few_pixels_far_off_breach_the_levels_and_the_share() {
        let golden = picture(100);
        let mut actual = golden.clone();
        for x in 0..10 {
            actual.put_pixel(x, 3, Rgba([200, 0, 0, 255]));
        }
        let compared = compare(&actual, &golden, &Tolerance::LIT, None);
        assert_eq!(compared.figures.pixels.max_levels, 100);
        assert_eq!(compared.figures.pixels.worst, (0, 3));
        assert!((compared.figures.pixels.share_past - 10.0 / 2048.0).abs() < 1e-12);
        assert_eq!(compared.breaches.len(), 2, "{:?}", compared.breaches);
        assert_eq!(compared.diff.get_pixel(0, 3).0, [255, 0, 0, 255]);
        assert_eq!(compared.diff.get_pixel(0, 4).0, [0, 0, 0, 255]);
    }

    #[test]
    fn edge_limits_hold_the_edge_pixels_apart() {
        let golden = picture(100);
        let mut actual = golden.clone();
        actual.put_pixel(5, 5, Rgba([200, 20, 40, 255]));
        let mut edge = vec![false; 64 * 32];
        edge[5 * 64 + 5] = true;
        let split = Tolerance {
            edges: Some(Limits {
                max_levels: 255,
                past_level: 8,
                max_share_past: 1.0,
                max_mean_flip: None,
            }),
            ..Tolerance::LIT
        };
        let compared = compare(&actual, &golden, &split, Some(&edge));
        assert!(compared.breaches.is_empty(), "{:?}", compared.breaches);
        let edges = compared.figures.edges.expect("edges measured apart");
        assert_eq!((edges.pixels, edges.max_levels), (1, 100));
        assert_eq!(compared.figures.pixels.max_levels, 0);
        // Without the split the same pixel fails.
        assert!(
            !compare(&actual, &golden, &Tolerance::LIT, None)
                .breaches
                .is_empty()
        );
    }

    #[test]
    fn the_tolerance_file_names_cases_and_a_fallback() {
        let text = r#"{
            "*": (limits: (max_levels: 3, past_level: 1, max_share_past: 0.01)),
            "studio": (limits: (max_levels: 0, past_level: 0, max_share_past: 0.0),
                       edges: Some((max_levels: 9, past_level: 2, max_share_past: 0.5))),
        }"#;
        let file = Tolerances::parse(text, Path::new("tolerances.ron")).unwrap();
        assert_eq!(file.for_case("studio").limits.max_levels, 0);
        assert_eq!(file.for_case("studio").edges.unwrap().max_levels, 9);
        assert_eq!(file.for_case("other").limits.max_levels, 3);
        assert_eq!(
            Tolerances::default().for_case("x"),
            Tolerance::ACROSS_BACKENDS
        );
        let bad = Tolerances::parse(
            r#"{"a": (limits: (max_levels: 1, past_level: 1, max_share_past: 2.0))}"#,
            Path::new("t.ron"),
        );
        assert!(bad.unwrap_err().to_string().contains("t.ron"));
        let unknown = Tolerances::parse(
            r#"{"a": (limits: (max_level: 1, past_level: 1, max_share_past: 0.0))}"#,
            Path::new("t.ron"),
        );
        assert!(unknown.unwrap_err().to_string().contains("t.ron:1:"));
    }
}
