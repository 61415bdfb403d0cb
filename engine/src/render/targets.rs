//! The colour and depth textures a frame renders into.

use glam::UVec2;

use crate::render::formats::{DEPTH_FORMAT, OutputFormat};

#[derive(Clone)]
pub struct Targets {
    pub size: UVec2,
    pub format: OutputFormat,
    /// Samples per pixel of the colour and depth the scene passes draw into (1: no MSAA).
    pub samples: u32,
    /// The finished picture, one sample per pixel: what readback copies and a window shows.
    pub colour: wgpu::Texture,
    pub colour_view: wgpu::TextureView,
    /// Under MSAA, the multisampled colour the scene passes draw into, resolved into
    /// `colour` at the end of the last pass (by hand for the integer linear target).
    pub multisampled_view: Option<wgpu::TextureView>,
    /// Depth, with `samples` samples per pixel.
    pub depth_view: wgpu::TextureView,
}

impl Targets {
    /// `gamma_view`: the sRGB colour target may also be viewed as plain `Rgba8Unorm` (its
    /// bytes as they are), for a window that copies them without decoding and encoding
    /// (`Renderer::colour_gamma_view`); only where the adapter can reinterpret views.
    pub fn new(
        device: &wgpu::Device,
        size: UVec2,
        format: OutputFormat,
        samples: u32,
        gamma_view: bool,
    ) -> Self {
        let extent = wgpu::Extent3d {
            width: size.x,
            height: size.y,
            depth_or_array_layers: 1,
        };
        let texture = |label, format, usage, sample_count, view_formats: &[wgpu::TextureFormat]| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: extent,
                mip_level_count: 1,
                sample_count,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats,
            })
        };
        let gamma = gamma_view && format == OutputFormat::Srgb8;
        let colour = texture(
            "colour target",
            format.texture_format(),
            wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::TEXTURE_BINDING,
            1,
            if gamma {
                &[wgpu::TextureFormat::Rgba8Unorm]
            } else {
                &[]
            },
        );
        let multisampled = (samples > 1).then(|| {
            texture(
                "multisampled colour target",
                format.texture_format(),
                // The integer target is bound for its hand resolve; nothing else is (wgpu's GL
                // backend cannot render into a multisampled texture that may be bound).
                match format {
                    OutputFormat::Srgb8 => wgpu::TextureUsages::RENDER_ATTACHMENT,
                    OutputFormat::Linear32 => {
                        wgpu::TextureUsages::RENDER_ATTACHMENT
                            | wgpu::TextureUsages::TEXTURE_BINDING
                    }
                },
                samples,
                &[],
            )
        });
        let depth = texture(
            "depth target",
            DEPTH_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
            samples,
            &[],
        );
        Self {
            size,
            format,
            samples,
            colour_view: colour.create_view(&Default::default()),
            multisampled_view: multisampled.map(|t| t.create_view(&Default::default())),
            depth_view: depth.create_view(&Default::default()),
            colour,
        }
    }

    /// These targets with `texture` (of the same size and format) as the finished picture:
    /// depth and the multisampled colour stay the renderer's.
    pub fn drawing_into(&self, texture: &wgpu::Texture) -> Self {
        Self {
            colour_view: texture.create_view(&Default::default()),
            colour: texture.clone(),
            ..self.clone()
        }
    }
}
