//! The texture formats a frame's targets use, named for what they hold (below the GPU
//! resources: shaders and pipelines are composed for a format).

/// What the colour target holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum OutputFormat {
    /// 8-bit sRGB-encoded, what a screen or PNG shows (`Rgba8UnormSrgb`).
    Srgb8,
    /// The linear colour as the shader computed it, its f32 bits stored in an `Rgba32Uint`
    /// target, before any quantisation: for measuring the shading paths' own error.
    Linear32,
}

impl OutputFormat {
    pub fn texture_format(self) -> wgpu::TextureFormat {
        match self {
            OutputFormat::Srgb8 => wgpu::TextureFormat::Rgba8UnormSrgb,
            OutputFormat::Linear32 => wgpu::TextureFormat::Rgba32Uint,
        }
    }

    pub fn bytes_per_pixel(self) -> u32 {
        match self {
            OutputFormat::Srgb8 => 4,
            OutputFormat::Linear32 => 16,
        }
    }
}
/// Reverse-Z: cleared to 0 (infinitely far), nearer wins with `Greater`.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
