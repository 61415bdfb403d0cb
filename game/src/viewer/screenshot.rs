//! Screenshots: the window's picture (frame, comparison and overlay, and the lab panel when
//! asked) composed again off-screen into an sRGB texture and read back (the surface is
//! configured as a render target only). The window's own presenter composes it, from the
//! textures the window shows; the frame may still be in flight on the GPU, and the readback,
//! submitted after it on the same queue, sees it finished.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use engine::render::passes::readback::read_texture;
use engine::render::{GpuContext, Renderer};
use glam::UVec2;

use super::present::{Compare, Presenter};

/// Screenshots asked for since the last frame, taken once it is drawn.
#[derive(Default)]
pub struct Screenshots {
    /// None: a numbered file in the working directory (F12); with the lab panel when true.
    pending: Vec<(Option<PathBuf>, bool)>,
    numbered: u32,
}

impl Screenshots {
    /// Whether none is waiting to be taken.
    pub fn is_empty(&self) -> bool {
        self.pending.is_empty()
    }

    pub fn request(&mut self, path: Option<PathBuf>, with_panel: bool) {
        self.pending.push((path, with_panel));
    }

    /// Saves each one asked for with `save`. A named one (a script's) failing is an error; a
    /// numbered one is logged, so that a full disk does not close the window.
    pub fn take(&mut self, mut save: impl FnMut(&Path, bool) -> Result<()>) -> Result<()> {
        for (path, with_panel) in std::mem::take(&mut self.pending) {
            match path {
                Some(path) => save(&path, with_panel)?,
                None => {
                    self.numbered += 1;
                    let path = PathBuf::from(format!("screenshot-{:03}.png", self.numbered));
                    if let Err(e) = save(&path, with_panel) {
                        tracing::error!("screenshot failed: {e:#}");
                    }
                }
            }
        }
        Ok(())
    }
}

/// The screenshot's format.
pub const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;

/// Draws over the composed picture (the lab panel): device, queue, encoder, target view.
pub type Paint<'a> =
    &'a mut dyn FnMut(&wgpu::Device, &wgpu::Queue, &mut wgpu::CommandEncoder, &wgpu::TextureView);

/// Composes the last rendered frame as `presenter` shows it (and `panel` over it, when
/// given, drawn into a view of the given format) and saves it to `path`. The presenter must
/// have been made for [`FORMAT`].
pub fn save(
    path: &Path,
    renderer: &Renderer,
    presenter: &Presenter,
    compare: Compare,
    size: UVec2,
    panel: Option<(wgpu::TextureFormat, Paint)>,
) -> Result<()> {
    let frame_a = renderer.colour_texture().context("nothing rendered yet")?;
    save_frame(
        path,
        &renderer.gpu,
        presenter,
        frame_a,
        compare,
        size,
        panel,
    )
}

/// [`save`] of `frame_a` as `presenter` shows it: the renderer's frame, or a picture the
/// snapshot review composed.
pub fn save_frame(
    path: &Path,
    gpu: &GpuContext,
    presenter: &Presenter,
    frame_a: &wgpu::Texture,
    compare: Compare,
    size: UVec2,
    panel: Option<(wgpu::TextureFormat, Paint)>,
) -> Result<()> {
    let format = FORMAT;
    let panel_format = panel.as_ref().map(|(f, _)| *f);
    let view_formats: Vec<wgpu::TextureFormat> =
        panel_format.into_iter().filter(|f| *f != format).collect();
    let target = gpu.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("screenshot"),
        size: wgpu::Extent3d {
            width: size.x,
            height: size.y,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        // The lab panel may draw into a non-sRGB view of it (egui blends in gamma space).
        view_formats: &view_formats,
    });
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    let view = target.create_view(&Default::default());
    presenter.draw(
        &gpu.device,
        &gpu.queue,
        &mut encoder,
        &view,
        format,
        frame_a,
        compare,
        None,
    );
    if let Some((panel_format, paint)) = panel {
        let gamma = target.create_view(&wgpu::TextureViewDescriptor {
            format: Some(panel_format),
            ..Default::default()
        });
        paint(&gpu.device, &gpu.queue, &mut encoder, &gamma);
    }
    let pixels = read_texture(&gpu.device, &gpu.queue, encoder, &target, 4)
        .context("reading the screenshot back")?;
    let image = image::RgbaImage::from_raw(size.x, size.y, pixels).context("screenshot size")?;
    image
        .save(path)
        .with_context(|| format!("cannot write {}", path.display()))?;
    tracing::info!("screenshot saved to {}", path.display());
    Ok(())
}
