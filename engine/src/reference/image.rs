//! The reference's picture: linear f64 colour with what covered each pixel.

use glam::{DVec3, UVec2};

use crate::scene::DrawRecord;

/// A rendered frame in linear f64, with what covered each pixel.
#[derive(Clone, Debug)]
pub struct ReferenceImage {
    pub width: u32,
    pub height: u32,
    /// Linear RGB, clamped to [0, 1] as the GPU's output stage clamps; the clear colour where
    /// nothing was drawn.
    pub colour: Vec<DVec3>,
    /// The lit colour before clamping (the clear colour where nothing was drawn).
    pub unclamped: Vec<DVec3>,
    /// Reverse-Z depth: 0 where nothing was drawn.
    pub depth: Vec<f64>,
    /// Which surface covers each pixel, [`NO_OBJECT`] where none does. A surface is a piece
    /// of one object across which shading is continuous: a connected set of triangles sharing
    /// vertices (a sphere is one surface, a cube six), or a single face under flat shading.
    /// Pixels next to a change of surface are silhouette or crease pixels, whose coverage
    /// hangs on sub-pixel snapping; the metrics count them apart.
    /// Where transparent surfaces cover an opaque one, the id stands for the pile (an edge
    /// seen through glass is an edge too).
    pub object: Vec<u32>,
    /// The draw list's items in the order they were rasterised.
    pub drawn: Vec<DrawRecord>,
    /// With shadows: per pixel, the exact visibility of the frame's first four
    /// shadow-casting lights at its opaque surface (the GPU's `render_visibility` channels);
    /// NaN where the light cannot reach it (outside its range, cone or flaps) or nothing
    /// opaque is drawn. Empty when no light casts shadows.
    pub visibility: Vec<[f64; 4]>,
    /// Per pixel, bit k: light k's visibility counts in the shadow figures there (its term is
    /// not negligible: N·L at least [`shadow::MIN_COMPARED_N_DOT_L`]). Where it does not, the
    /// visibility still places the exact shadow edge (a terminator band's edge lies in it).
    ///
    /// [`shadow::MIN_COMPARED_N_DOT_L`]: crate::reference::shadow::MIN_COMPARED_N_DOT_L
    pub visibility_compared: Vec<u8>,
    /// Per pixel, what its nearest surface shows of the objects around it (Whitted's two
    /// terms, exactly) and whether it is a mirror or glass; empty when no material in the
    /// scene shows its surroundings.
    pub optics: Vec<PixelOptics>,
}

/// A pixel's reflected and refracted terms.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PixelOptics {
    /// w_r·I_r, linear, unclamped.
    pub reflected: DVec3,
    /// w_t·I_t, linear, unclamped.
    pub refracted: DVec3,
    pub kind: OpticalKind,
    /// What the pixel shows along its stronger branch: by the exact rays, and by the GPU's
    /// approximation there ([`crate::reference::approximations`]).
    pub seen: [crate::reference::trace::Seen; 2],
}

/// What a pixel's surface is, for the figures that count mirrors and glass apart.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum OpticalKind {
    /// kr = kt = 0 (or nothing drawn).
    #[default]
    Plain,
    /// kr > 0, kt = 0.
    Mirror,
    /// kt > 0.
    Glass,
}

impl OpticalKind {
    pub fn of(material: &crate::scene::Material) -> Self {
        if material.kt > 0.0 {
            OpticalKind::Glass
        } else if material.kr > 0.0 {
            OpticalKind::Mirror
        } else {
            OpticalKind::Plain
        }
    }
}

/// The object id of an uncovered pixel.
pub const NO_OBJECT: u32 = u32::MAX;

impl ReferenceImage {
    /// The picture as the GPU's Rgba8UnormSrgb target would hold it (rounded to nearest).
    pub fn to_srgb8(&self) -> image::RgbaImage {
        crate::colour::encode_srgb8(&self.colour, self.width, self.height)
    }

    /// A `size` image showing only `clear`, nothing drawn yet.
    pub fn blank(size: UVec2, clear: DVec3) -> Self {
        let n = (size.x * size.y) as usize;
        Self {
            width: size.x,
            height: size.y,
            colour: vec![clear; n],
            unclamped: vec![clear; n],
            depth: vec![0.0; n],
            object: vec![NO_OBJECT; n],
            drawn: Vec::new(),
            visibility: vec![[f64::NAN; 4]; n],
            visibility_compared: vec![0; n],
            optics: vec![PixelOptics::default(); n],
        }
    }

    pub fn index(&self, x: u32, y: u32) -> usize {
        (y * self.width + x) as usize
    }
}
