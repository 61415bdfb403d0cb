//! The review's winit application: keys, clicks and script lines become actions on the
//! [`Review`]; each redraw composes the window's picture when what it shows changed, uploads
//! it and the status bar (the overlay), and presents them through the viewer's present pass,
//! which also composes the screenshots asked for, so that a screenshot is what the window
//! shows.

use std::time::Instant;

use anyhow::{Context, Result, anyhow};
use engine::render::GpuContext;
use glam::UVec2;
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, WindowEvent};
use winit::event_loop::ActiveEventLoop;
use winit::keyboard::PhysicalKey;
use winit::window::WindowId;

use super::keys::{self, Action};
use super::view::{Case, Decision, Review};
use crate::viewer::keys::Command;
use crate::viewer::overlay::{Canvas, GLYPH, SCALE};
use crate::viewer::present::{Compare, Presenter};
use crate::viewer::screenshot::{self, Screenshots};
use crate::viewer::script::Script;
use crate::viewer::window::{SurfaceSize, WindowSurface};

/// Writes or puts back a golden: (case, the new decision, the one it replaces).
pub type Decide<'a> = &'a mut dyn FnMut(usize, Decision, Option<Decision>) -> Result<()>;

pub struct ReviewApp<'a> {
    cases: &'a [Case],
    pub review: Review,
    script: Option<Script>,
    decide: Decide<'a>,
    size: UVec2,
    state: Option<State>,
    pub error: Option<anyhow::Error>,
    quit: bool,
    started: Instant,
    frame: u64,
}

/// What lives only while there is a window.
struct State {
    surface: WindowSurface,
    gpu: GpuContext,
    presenter: Presenter,
    /// The window's picture, composed on the CPU (`view`).
    picture: wgpu::Texture,
    canvas: Canvas,
    /// What the picture and the bar show now (None: compose them again).
    shown: Option<Shown>,
    screenshots: Screenshots,
    cursor: (f64, f64),
}

/// What decides the window's pixels.
#[derive(PartialEq)]
struct Shown {
    size: UVec2,
    picture: image::RgbaImage,
    lines: Vec<(String, [u8; 4])>,
}

impl<'a> ReviewApp<'a> {
    pub fn new(cases: &'a [Case], script: Option<Script>, size: UVec2, decide: Decide<'a>) -> Self {
        Self {
            cases,
            review: Review::new(cases),
            script,
            decide,
            size,
            state: None,
            error: None,
            quit: false,
            started: Instant::now(),
            frame: 0,
        }
    }

    fn start(&mut self, event_loop: &ActiveEventLoop) -> Result<()> {
        let (surface, gpu) = WindowSurface::open(event_loop, self.size, true)?;
        let size = surface.size();
        let presenter = Presenter::new(
            &gpu.device,
            &[surface.format(), screenshot::FORMAT],
            &[],
            &[],
            size,
        );
        surface.window.set_title("game snapshot --review");
        self.state = Some(State {
            picture: picture_texture(&gpu.device, size),
            canvas: Canvas::new(size.x, size.y),
            surface,
            gpu,
            presenter,
            shown: None,
            screenshots: Screenshots::default(),
            cursor: (0.0, 0.0),
        });
        Ok(())
    }

    /// Seconds into the review: a fixed 1/60 s a frame when scripted (the flicker's turns
    /// fall on the same frames in every run), else the wall time.
    fn time(&self) -> f64 {
        if self.script.is_some() {
            self.frame as f64 / 60.0
        } else {
            self.started.elapsed().as_secs_f64()
        }
    }

    fn apply(&mut self, command: Command) {
        let Some(state) = self.state.as_mut() else {
            return;
        };
        let cases = self.cases;
        let review = &mut self.review;
        let action = match command {
            Command::Key(code, true) => keys::action(code),
            Command::Click(x, y) => {
                review.click(
                    &cases[review.current],
                    UVec2::new(x, y),
                    state.surface.size(),
                );
                None
            }
            Command::Screenshot { path, .. } => {
                state.screenshots.request(path, false);
                None
            }
            Command::Quit => Some(Action::Quit),
            _ => None,
        };
        match action {
            Some(Action::Accept) => self.decide(Decision::Accept),
            Some(Action::Reject) => self.decide(Decision::Reject),
            Some(Action::Next) => review.go(1, cases.len()),
            Some(Action::Previous) => review.go(-1, cases.len()),
            Some(Action::Show(mode)) => review.mode = mode,
            Some(Action::Zoom) => review.zoom = !review.zoom,
            Some(Action::Worst) => {
                review.picked[review.current] = cases[review.current].worst_pixel()
            }
            Some(Action::Screenshot) => state.screenshots.request(None, false),
            Some(Action::Quit) => self.quit = true,
            None => {}
        }
    }

    /// Decides the current case through the caller (who writes or puts back its golden),
    /// then moves on. A refusal is said in the bar; a scripted one ends the review with it.
    fn decide(&mut self, decision: Decision) {
        let review = &mut self.review;
        let i = review.current;
        let before = review.decisions[i];
        if before == Some(decision) {
            return;
        }
        match (self.decide)(i, decision, before) {
            Ok(()) => {
                review.decisions[i] = Some(decision);
                let said = match decision {
                    Decision::Accept => "accepted: the golden is now the actual picture",
                    Decision::Reject => "rejected: the golden stays",
                };
                review.go(1, self.cases.len());
                if review.current == i {
                    let left = review.decisions.iter().filter(|d| d.is_none()).count();
                    review.message =
                        Some((format!("{said}; {left} undecided; Esc to finish"), false));
                } else {
                    review.message = Some((format!("{}: {said}", self.cases[i].name), false));
                }
            }
            Err(e) if self.script.is_some() => {
                self.error =
                    Some(e.context(format!("{}: the script's decision", self.cases[i].name)));
                self.quit = true;
            }
            Err(e) => review.message = Some((format!("{e:#}"), true)),
        }
    }

    fn redraw(&mut self) -> Result<()> {
        if let Some(script) = &self.script {
            let commands: Vec<Command> = script.at(self.frame).cloned().collect();
            self.quit |= self.frame > script.last_frame();
            for command in commands {
                self.apply(command);
            }
        }
        let time = self.time();
        let Some(state) = self.state.as_mut() else {
            return Ok(());
        };
        if !state.surface.drawable() {
            return Ok(());
        }
        let size = state.surface.size();
        let case = &self.cases[self.review.current];
        let columns = (size.x / (GLYPH * SCALE)).saturating_sub(1) as usize;
        let shown = Shown {
            size,
            picture: self.review.compose(case, size, time),
            lines: self
                .review
                .lines(self.cases, size, time, &keys::help_lines(columns)),
        };
        let gpu = &state.gpu;
        if state.shown.as_ref() != Some(&shown) {
            upload_picture(&gpu.queue, &state.picture, &shown.picture);
            state.canvas.clear();
            let y = size.y.saturating_sub(super::view::BAR);
            state.canvas.text_block(0, y, &shown.lines);
            state
                .presenter
                .upload_overlay(&gpu.device, &gpu.queue, &state.canvas);
            state.shown = Some(shown);
        }
        if let Some(texture) = state.surface.acquire(&gpu.device) {
            let view = texture.texture.create_view(&Default::default());
            let mut encoder = gpu.device.create_command_encoder(&Default::default());
            state.presenter.draw(
                &gpu.device,
                &gpu.queue,
                &mut encoder,
                &view,
                state.surface.format(),
                &state.picture,
                Compare::Off,
                None,
            );
            gpu.queue.submit([encoder.finish()]);
            state.surface.present(&gpu.queue, texture);
        }
        let (presenter, picture) = (&state.presenter, &state.picture);
        state.screenshots.take(|path, _| {
            screenshot::save_frame(path, gpu, presenter, picture, Compare::Off, size, None)
        })?;
        self.frame += 1;
        Ok(())
    }

    fn resize(&mut self, width: u32, height: u32) {
        let Some(state) = self.state.as_mut() else {
            return;
        };
        if let SurfaceSize::Configured { size, .. } =
            state.surface.resize(&state.gpu.device, width, height)
        {
            state.presenter.resize(&state.gpu.device, size);
            state.picture = picture_texture(&state.gpu.device, size);
            state.canvas = Canvas::new(size.x, size.y);
            state.shown = None;
        }
    }
}

/// The texture the window's picture is uploaded into: sRGB bytes, as the PNGs hold them and
/// as the present pass reads a rendered frame.
fn picture_texture(device: &wgpu::Device, size: UVec2) -> wgpu::Texture {
    crate::viewer::present::texture(
        device,
        "review picture",
        size,
        wgpu::TextureFormat::Rgba8UnormSrgb,
        wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
    )
}

fn upload_picture(queue: &wgpu::Queue, texture: &wgpu::Texture, picture: &image::RgbaImage) {
    queue.write_texture(
        texture.as_image_copy(),
        picture.as_raw(),
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(4 * picture.width()),
            rows_per_image: Some(picture.height()),
        },
        wgpu::Extent3d {
            width: picture.width(),
            height: picture.height(),
            depth_or_array_layers: 1,
        },
    );
}

impl ApplicationHandler for ReviewApp<'_> {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.state.is_none()
            && let Err(e) = self.start(event_loop)
        {
            self.error = Some(e);
            event_loop.exit();
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(state) = self.state.as_mut() else {
            return;
        };
        // A script is the only input while it plays.
        let scripted = self.script.is_some();
        let command = match event {
            WindowEvent::CloseRequested => Some(Command::Quit),
            WindowEvent::Resized(size) => {
                self.resize(size.width, size.height);
                None
            }
            WindowEvent::KeyboardInput { event, .. } if !scripted && !event.repeat => {
                match event.physical_key {
                    PhysicalKey::Code(code) => {
                        Some(Command::Key(code, event.state == ElementState::Pressed))
                    }
                    _ => None,
                }
            }
            WindowEvent::CursorMoved { position, .. } => {
                state.cursor = (position.x, position.y);
                None
            }
            WindowEvent::MouseInput {
                state: ElementState::Pressed,
                button: MouseButton::Left,
                ..
            } if !scripted => {
                let (x, y) = state.cursor;
                Some(Command::Click(x.max(0.0) as u32, y.max(0.0) as u32))
            }
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.redraw() {
                    self.error = Some(e);
                    self.quit = true;
                }
                None
            }
            _ => None,
        };
        if let Some(command) = command {
            self.apply(command);
        }
        if self.quit {
            event_loop.exit();
        }
    }

    fn about_to_wait(&mut self, _event_loop: &ActiveEventLoop) {
        if let Some(state) = &self.state {
            state.surface.window.request_redraw();
        }
    }
}

/// The commands a review script may hold: keys of the review's table, clicks, screenshots
/// and quit; a viewer line (drag, set, save) is an error naming the script.
pub fn check_script(script: &Script, path: &std::path::Path) -> Result<()> {
    for (frame, command) in &script.commands {
        if !matches!(
            command,
            Command::Key(..) | Command::Click(..) | Command::Screenshot { .. } | Command::Quit
        ) {
            return Err(anyhow!(
                "{}: frame {frame}: the review takes key, click, screenshot and quit lines, not {command:?}",
                path.display()
            ));
        }
    }
    Ok(())
}

/// Reads a review script with the review's key names.
pub fn load_script(path: &std::path::Path) -> Result<Script> {
    let table = crate::viewer::script::KeyTable {
        by_name: keys::by_name,
        commands: keys::key_commands,
    };
    let script = Script::load_with(path, &table)
        .with_context(|| format!("the review script {}", path.display()))?;
    check_script(&script, path)?;
    Ok(script)
}
