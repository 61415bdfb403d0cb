//! The window and its surface: opening both on a GPU that can present to it, the surface's
//! configuration, resizing, and getting a texture to draw into.
//!
//! A size with a side of 0 (what a minimised window reports on Windows) hides the surface:
//! its configuration stays as it was (wgpu refuses a zero-sized one) and no frame is drawn
//! until a size with both sides above 0 comes back. A side past the device's largest 2D
//! texture (`max_texture_dimension_2d`; wgpu refuses a larger surface) is clamped to it, with
//! a note in the log and the event record; the window's picture then covers the clamped part.
//! Rejected: asking the window back to the clamped size, which fights a user's drag and a
//! window manager's tiling.

use std::sync::Arc;

use anyhow::{Context, Result};
use engine::render::GpuContext;
use glam::UVec2;
use winit::event_loop::ActiveEventLoop;
use winit::window::Window;

pub struct WindowSurface {
    pub window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    /// The format and view formats the window's texture has when the frame is not drawn into
    /// it directly.
    usual: (wgpu::TextureFormat, Vec<wgpu::TextureFormat>),
    /// The frame's own format (`Rgba8UnormSrgb`), where the surface offers it and its usual
    /// format is another that the adapter cannot view it as (GL): then the texture can be
    /// configured in it, for the renderer to draw the frame straight into the window
    /// ([`WindowSurface::draw_frame_directly`]).
    frame_format: Option<wgpu::TextureFormat>,
    /// The last size given had a side of 0 (minimised): no frames until another comes.
    hidden: bool,
}

/// What a new window size did to the surface.
#[derive(Debug, PartialEq, Eq)]
pub enum SurfaceSize {
    /// A side was 0: the old configuration stays and frames are skipped.
    Hidden,
    /// The same size as configured, and frames were being drawn: nothing to do.
    Unchanged,
    /// Configured at `size`; `asked` is the window's size where that was clamped to the
    /// device's largest texture.
    Configured { size: UVec2, asked: Option<UVec2> },
}

impl WindowSurface {
    /// Opens a window of `size` pixels and a GPU context that can present to it. Without
    /// vsync, the first of Immediate and Mailbox the surface offers (Fifo if neither).
    pub fn open(
        event_loop: &ActiveEventLoop,
        size: UVec2,
        vsync: bool,
    ) -> Result<(Self, GpuContext)> {
        let attributes = Window::default_attributes()
            .with_title("scene engine")
            .with_inner_size(winit::dpi::PhysicalSize::new(size.x, size.y));
        let window = Arc::new(
            event_loop
                .create_window(attributes)
                .context("cannot create the window")?,
        );
        Self::on_window(event_loop, window, vsync)
    }

    /// A surface on `window` and a GPU context that can present to it: a new instance,
    /// adapter and device (what a lost device needs; see `device_loss`).
    pub fn on_window(
        event_loop: &ActiveEventLoop,
        window: Arc<Window>,
        vsync: bool,
    ) -> Result<(Self, GpuContext)> {
        let display = Box::new(event_loop.owned_display_handle());
        let instance = wgpu::Instance::new(
            wgpu::InstanceDescriptor::new_with_display_handle_from_env(display),
        );
        let surface = instance
            .create_surface(window.clone())
            .context("cannot create a surface for the window")?;
        let gpu = GpuContext::for_surface(instance, &surface)?;
        let caps = surface.get_capabilities(&gpu.adapter);
        let srgb = caps.formats.iter().copied().find(|f| f.is_srgb());
        // Without views of another format (GL), a plain format where the surface has one: the
        // frame's sRGB bytes are copied into it as they are (see `plain_format`).
        let views = gpu
            .adapter
            .get_downlevel_capabilities()
            .flags
            .contains(wgpu::DownlevelFlags::SURFACE_VIEW_FORMATS);
        let plain = srgb
            .map(|f| f.remove_srgb_suffix())
            .filter(|f| !views && caps.formats.contains(f));
        let format = plain
            .or(srgb)
            .or(caps.formats.first().copied())
            .context("the surface offers no format")?;
        let offered = |mode| caps.present_modes.contains(&mode);
        let present_mode = if vsync {
            wgpu::PresentMode::Fifo
        } else if offered(wgpu::PresentMode::Immediate) {
            wgpu::PresentMode::Immediate
        } else if offered(wgpu::PresentMode::Mailbox) {
            wgpu::PresentMode::Mailbox
        } else {
            wgpu::PresentMode::Fifo
        };
        let panel_format = panel_view_format(&gpu.adapter, format);
        let frame_format = engine::render::OutputFormat::Srgb8.texture_format();
        let frame_format =
            (!views && format != frame_format && caps.formats.contains(&frame_format))
                .then_some(frame_format);
        tracing::info!(?format, formats = ?caps.formats, usages = ?caps.usages, ?frame_format, "window surface");
        let inner = window.inner_size();
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            width: inner.width.max(1),
            height: inner.height.max(1),
            present_mode,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps.alpha_modes.first().copied().unwrap_or_default(),
            view_formats: vec![panel_format],
            color_space: Default::default(),
        };
        surface.configure(&gpu.device, &config);
        Ok((
            Self {
                window,
                surface,
                usual: (config.format, config.view_formats.clone()),
                config,
                frame_format,
                hidden: false,
            },
            gpu,
        ))
    }

    /// The view format the lab panel draws in (see [`panel_view_format`]).
    pub fn panel_format(&self) -> wgpu::TextureFormat {
        self.config
            .view_formats
            .first()
            .copied()
            .unwrap_or(self.config.format)
    }

    pub fn size(&self) -> UVec2 {
        UVec2::new(self.config.width, self.config.height)
    }

    pub fn format(&self) -> wgpu::TextureFormat {
        self.config.format
    }

    /// The format of a plain (not sRGB) view of the window's texture, through which the
    /// frame's sRGB bytes can be copied as they are: the texture's own format when it is plain
    /// (GL), else its plain view format where the adapter has views (Vulkan); None otherwise.
    pub fn plain_format(&self) -> Option<wgpu::TextureFormat> {
        let format = self.config.format;
        if !format.is_srgb() {
            return Some(format);
        }
        let view = self.panel_format();
        (view != format).then_some(view)
    }

    /// The frame's own format, where the window's texture can be configured in it (see
    /// [`WindowSurface::draw_frame_directly`]).
    pub fn frame_format(&self) -> Option<wgpu::TextureFormat> {
        self.frame_format
    }

    /// Whether the renderer may draw this frame straight into the window's texture, when
    /// `wanted` (nothing compared, no panel, no screenshot): only where the texture can take
    /// the frame's own format. Reconfigures the texture's format when it changes: the frame's
    /// while drawn directly, else the usual one, in which the panel draws in gamma space and
    /// the frame is copied in byte for byte (GL: a copy and a full-window draw, which drawing
    /// directly saves; docs/PERFORMANCE.md, "The viewer against headless").
    pub fn draw_frame_directly(&mut self, device: &wgpu::Device, wanted: bool) -> bool {
        let Some(frame_format) = self.frame_format else {
            return false;
        };
        let (format, view_formats) = if wanted {
            (frame_format, Vec::new())
        } else {
            self.usual.clone()
        };
        if self.config.format != format {
            self.config.format = format;
            self.config.view_formats = view_formats;
            self.surface.configure(device, &self.config);
        }
        wanted
    }

    /// Reconfigures for a new window size: a side of 0 hides the surface, a side past the
    /// device's largest texture is clamped to it (see the module's doc).
    pub fn resize(&mut self, device: &wgpu::Device, width: u32, height: u32) -> SurfaceSize {
        if width == 0 || height == 0 {
            self.hidden = true;
            return SurfaceSize::Hidden;
        }
        let largest = device.limits().max_texture_dimension_2d;
        let asked = UVec2::new(width, height);
        let size = asked.min(UVec2::splat(largest));
        let was_hidden = std::mem::replace(&mut self.hidden, false);
        if size == self.size() && !was_hidden {
            return SurfaceSize::Unchanged;
        }
        let asked = (size != asked).then(|| {
            tracing::warn!(
                "the window is {}x{}; its picture is clamped to {}x{} (the GPU's largest texture side is {largest})",
                asked.x,
                asked.y,
                size.x,
                size.y
            );
            asked
        });
        self.config.width = size.x;
        self.config.height = size.y;
        self.surface.configure(device, &self.config);
        SurfaceSize::Configured { size, asked }
    }

    /// Whether a frame can be drawn now (not minimised, no side of 0).
    pub fn drawable(&self) -> bool {
        !self.hidden && self.window.is_minimized() != Some(true)
    }

    /// The texture to draw this frame into; None (the frame skipped) when the surface was
    /// outdated or lost, which reconfigures it for the next frame, or gave nothing.
    pub fn acquire(&self, device: &wgpu::Device) -> Option<wgpu::SurfaceTexture> {
        match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t)
            | wgpu::CurrentSurfaceTexture::Suboptimal(t) => Some(t),
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.surface.configure(device, &self.config);
                None
            }
            other => {
                tracing::warn!("no surface texture this frame: {other:?}");
                None
            }
        }
    }

    pub fn present(&self, queue: &wgpu::Queue, texture: wgpu::SurfaceTexture) {
        self.window.pre_present_notify();
        queue.present(texture);
    }
}

/// egui blends in gamma space, so the lab panel draws into a non-sRGB view of an sRGB target
/// where the adapter can give one (Vulkan); on GL the window's texture is itself plain where
/// the surface offers a plain format (`WindowSurface::open`), and the panel draws into it;
/// else into the sRGB target itself, where egui-wgpu's shader for linear targets encodes its
/// colours (its text edges blend a little differently, and it logs a warning saying so).
pub fn panel_view_format(
    adapter: &wgpu::Adapter,
    format: wgpu::TextureFormat,
) -> wgpu::TextureFormat {
    let views = adapter
        .get_downlevel_capabilities()
        .flags
        .contains(wgpu::DownlevelFlags::SURFACE_VIEW_FORMATS);
    if views {
        format.remove_srgb_suffix()
    } else {
        format
    }
}
