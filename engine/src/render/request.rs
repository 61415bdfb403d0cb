//! What one frame is asked for: what it shows, in which format, and where it ends. One value
//! instead of flags that exclude each other.

use glam::UVec2;

use crate::render::formats::OutputFormat;

/// What a frame shows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum FrameContent {
    /// The scene in its shading paths: the picture.
    #[default]
    Lit,
    /// Every object unlit in a constant colour, with the smooth paths' geometry: the
    /// benchmark's floor, the cost of the same geometry without lighting.
    Unlit,
    /// The visibility S of the frame's first four shadow-casting lights at each pixel's opaque
    /// surface, one per channel (one sample per pixel; no transparent pass).
    Visibility,
    /// The first shadow-casting light's visibility as grey, a directional light's cascades
    /// tinted (red, green, blue, yellow from the nearest); no transparent pass.
    ShadowDebug,
}

impl FrameContent {
    /// Whether the frame shows shading (and so reads light clusters, draws the transparent
    /// items and each item in its own shading mode).
    pub fn is_lit(self) -> bool {
        self == FrameContent::Lit
    }

    /// Whether the frame reads the shadow maps through the shadowed shader variants even when
    /// no light casts (the visibility and debug outputs live only there).
    pub fn needs_shadow_variants(self) -> bool {
        matches!(self, FrameContent::Visibility | FrameContent::ShadowDebug)
    }
}

/// Where a frame ends.
#[derive(Clone, Copy, Debug)]
pub enum FrameEnd<'t> {
    /// Waited for and copied to the CPU (headless rendering, measurements).
    ReadBack,
    /// Waited for and left on the GPU, with GPU timestamps where the adapter has them (timing).
    Waited,
    /// Submitted and left running in the renderer's own target (a window's frame).
    InFlight,
    /// Submitted and left running, drawn straight into the caller's texture (a window's).
    InFlightInto(&'t wgpu::Texture),
}

impl FrameEnd<'_> {
    pub fn reads_back(self) -> bool {
        matches!(self, FrameEnd::ReadBack)
    }

    pub fn waits(self) -> bool {
        matches!(self, FrameEnd::ReadBack | FrameEnd::Waited)
    }
}

/// One frame, as asked of [`crate::render::Renderer::render_request`].
#[derive(Clone, Copy, Debug)]
pub struct FrameRequest<'t> {
    pub size: UVec2,
    pub format: OutputFormat,
    pub content: FrameContent,
    pub end: FrameEnd<'t>,
}

impl<'t> FrameRequest<'t> {
    /// The lit picture at `size` in `format`, ending as `end`.
    pub fn new(size: UVec2, format: OutputFormat, end: FrameEnd<'t>) -> Self {
        Self {
            size,
            format,
            content: FrameContent::Lit,
            end,
        }
    }

    /// The same frame showing `content`.
    pub fn showing(self, content: FrameContent) -> Self {
        Self { content, ..self }
    }
}
