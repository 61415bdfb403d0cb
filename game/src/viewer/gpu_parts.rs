//! The parts of the window that live on the GPU device: made when the window opens, and
//! again on a new instance, adapter and device when the old device was lost (`App`'s
//! `replace_device`; docs/RELIABILITY.md, "A lost GPU").

use engine::render::{GpuContext, Renderer};

use super::lab::Lab;
use super::present::Presenter;
use super::screenshot;
use super::window::{self, WindowSurface};

/// The window's parts that live on the GPU device: made when the window opens, and again on a
/// new device when the old one was lost.
pub struct GpuParts {
    pub surface: WindowSurface,
    pub renderer: Renderer,
    pub presenter: Presenter,
    pub lab: Lab,
    pub lost: crate::setup::LostFlag,
}

impl GpuParts {
    pub fn new(surface: WindowSurface, gpu: GpuContext) -> Self {
        let size = surface.size();
        // Where the window's texture is plain or has a plain view, the frame's bytes are
        // copied into it as they are.
        let copy_formats: Vec<wgpu::TextureFormat> = surface.plain_format().into_iter().collect();
        let presenter = Presenter::new(
            &gpu.device,
            &[surface.format(), screenshot::FORMAT],
            &copy_formats,
            &surface.frame_format().into_iter().collect::<Vec<_>>(),
            size,
        );
        let shot_format = window::panel_view_format(&gpu.adapter, screenshot::FORMAT);
        let lab = Lab::new(
            &surface.window,
            &gpu.device,
            surface.panel_format(),
            shot_format,
        );
        let lost = crate::setup::LostFlag::watch(&gpu.device);
        Self {
            surface,
            renderer: Renderer::with_context(gpu),
            presenter,
            lab,
            lost,
        }
    }
}
