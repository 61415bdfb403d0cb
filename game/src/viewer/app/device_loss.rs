//! A lost GPU device, survived: the parts of the window that live on the device
//! ([`GpuParts`]) are made anew on a new instance, adapter and device, and everything else
//! the viewer holds (the World with its scene, lab edits and view settings; the walk; the
//! panel's state; the clock and the script) carries on. How the loss is noticed is
//! `setup::LostFlag`; docs/RELIABILITY.md, "A lost GPU", says what is promised.

use winit::event_loop::ActiveEventLoop;

use super::{App, Event, Lab, Presenter, Renderer, State, WindowSurface, screenshot};

/// The window's parts that live on the GPU device: made when the window opens, and again on a
/// new device when the old one was lost.
pub(super) struct GpuParts {
    pub surface: WindowSurface,
    pub renderer: Renderer,
    pub presenter: Presenter,
    pub lab: Lab,
    pub lost: crate::setup::LostFlag,
}

impl GpuParts {
    pub fn new(surface: WindowSurface, gpu: engine::render::GpuContext) -> Self {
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
        let shot_format =
            crate::viewer::window::panel_view_format(&gpu.adapter, screenshot::FORMAT);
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

impl App {
    /// The device was lost: the unsaved edits go to the recovery file at once, every GPU
    /// object is dropped, and a new instance, adapter, device, renderer, surface, present pass
    /// and lab panel take over on the same window. The World (scene, lab edits, view
    /// settings), the walk (camera), the panel's state and the clock stay. Where no device
    /// comes back the viewer ends with an error that says where the edits are.
    pub(super) fn replace_device(&mut self, event_loop: &ActiveEventLoop, why: String) {
        tracing::error!("the GPU device was lost ({why}): opening a new one");
        self.events.record(Event::DeviceLost { reason: why });
        let kept = self.write_recovery_now();
        let Some(old) = self.state.take() else {
            return;
        };
        let State {
            surface,
            renderer,
            presenter,
            mut lab,
            walk,
            display,
            mut inspector,
            clock,
            screenshots,
            measurements,
            frames_direct,
            content,
            mut latency,
            lost: _,
        } = old;
        let settings = renderer.settings;
        let (open, panel) = (lab.open, std::mem::take(&mut lab.panel));
        let window = surface.window.clone();
        // The old device's objects go before a new surface is made on the same window.
        drop((lab, presenter, renderer, surface));
        let opened = WindowSurface::on_window(event_loop, window, self.vsync);
        let (surface, gpu) = match opened {
            Ok(opened) => opened,
            Err(e) => {
                let edits = match kept {
                    Some(path) => format!("; the unsaved edits are in {}", path.display()),
                    None => String::new(),
                };
                self.error = Some(e.context(format!(
                    "the GPU device was lost and no new one could be opened{edits}"
                )));
                self.quit = true;
                event_loop.exit();
                return;
            }
        };
        let adapter = gpu.describe();
        let mut parts = GpuParts::new(surface, gpu);
        parts.renderer.settings = settings;
        parts.lab.open = open;
        parts.lab.panel = panel;
        inspector.resize(parts.surface.size());
        inspector.invalidate();
        latency.restart();
        tracing::info!("a new GPU device took over: {adapter}");
        self.events.record(Event::DeviceRecreated { adapter });
        self.state = Some(State {
            surface: parts.surface,
            renderer: parts.renderer,
            presenter: parts.presenter,
            lab: parts.lab,
            lost: parts.lost,
            walk,
            display,
            inspector,
            clock,
            screenshots,
            measurements,
            frames_direct,
            content,
            latency,
        });
    }

    /// Writes the waiting edits to the recovery file now; where they are, if any.
    fn write_recovery_now(&mut self) -> Option<std::path::PathBuf> {
        let document = self.document.as_ref()?;
        let from = document.path.as_ref()?;
        match self.recovery.write_now(&document.scene, from)? {
            Ok(path) => {
                self.events
                    .record(Event::RecoveryWritten { path: path.clone() });
                Some(path)
            }
            Err(e) => {
                tracing::error!("the recovery file was not written: {e}");
                None
            }
        }
    }
}
