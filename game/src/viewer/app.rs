//! The winit application that glues the parts: window events and script lines become
//! [`Command`]s, [`App::apply`] applies them, and each redraw advances the walk and the demo,
//! renders, draws the overlay and the lab panel, presents and takes the screenshots asked
//! for. The panel's widgets give commands too, applied after the frame they were drawn in.
//!
//! A frame never waits for the GPU to finish it: the renderer submits it and returns
//! ([`Renderer::render_submit`]), the present pass follows it on the same queue, and the CPU
//! goes on to the next frame while the GPU draws this one (at most one frame in flight beside
//! the one being recorded). Screenshots and the inspector's readbacks are submitted after the
//! frame they ask for, so they see it finished.

use std::collections::{BTreeMap, HashSet};
use std::time::{Duration, Instant};

use anyhow::{Result, anyhow};
use bevy_ecs::world::World;
use engine::assets::timeline::Timeline;
use engine::render::{FrameContent, FrameEnd, FrameRequest, OutputFormat, Renderer};
use glam::UVec2;
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow};
use winit::keyboard::{KeyCode, PhysicalKey};
use winit::window::WindowId;

use super::events::{Event, Events, Setting};
use super::gpu_parts::GpuParts;
use super::inspector::{FrameReport, Inspector};
use super::keys::{self, Command};
use super::lab::{Document, Lab};
use super::measure::{Measurements, Split};
use super::present::{ByteCopy, Compare, Presenter};
use super::reload::{Loaded, Reload, Reloaded};
use super::screenshot::{self, Screenshots};
use super::script::Script;
use super::settings::{self, Display};
use super::walk::Walk;
use super::window::{SurfaceSize, WindowSurface};

/// Frames between two looks at the watched files' stamps (four times a second at a display's
/// usual 60 frames a second); a change is reloaded at the first look that finds it settled
/// (`Reload::poll`), a quarter to half a second after its last write.
const RELOAD_POLL_FRAMES: u64 = 15;

/// The time between two frames while the window is hidden and no script plays: such a frame
/// draws nothing, and the loop would otherwise spin a core.
const HIDDEN_FRAME: Duration = Duration::from_millis(50);

pub struct App {
    size: UVec2,
    vsync: bool,
    script: Option<Script>,
    reload: Reload,
    world: World,
    /// The scene file the World came from, which the lab edits with it and saves.
    document: Option<Document>,
    demo: Option<Demo>,
    /// None until the window opens.
    state: Option<State>,
    error: Option<anyhow::Error>,
    quit: bool,
    started: Instant,
    /// `--measure-frames N`: N frames per mode, headless blocks between, the figures printed
    /// at exit.
    measure: Option<u32>,
    /// What happened, for tests and scripts (`--events`).
    events: Events,
    /// Unsaved edits on their way to the scene's recovery file.
    recovery: super::recovery::Recovery,
    /// A newer recovery file found at the start, said in the lab panel once the window opens.
    recovery_notice: Option<String>,
    /// A script's `lose-device no-adapter`: the next device lost finds no adapter to replace
    /// it (what a machine whose GPU went away for good does), so that path can be tested.
    no_adapter_after_loss: bool,
}

/// What lives only while there is a window.
struct State {
    surface: WindowSurface,
    renderer: Renderer,
    presenter: Presenter,
    walk: Walk,
    display: Display,
    inspector: Inspector,
    lab: Lab,
    clock: Clock,
    screenshots: Screenshots,
    measurements: Measurements,
    /// Window frames the renderer drew straight into the window's texture, for the log.
    frames_direct: u64,
    /// What the window's frames show: the picture, or the shadow debug view (D).
    content: FrameContent,
    /// Input-to-screen latency and the frames behind the GPU, in frames.
    latency: super::latency::Latency,
    /// Raised when the device is lost.
    lost: crate::setup::LostFlag,
}

/// A demo's timeline and where it is.
struct Demo {
    timeline: Timeline,
    /// Seconds into the demo.
    time: f64,
    paused: bool,
}

/// Frames counted and timed.
struct Clock {
    /// Frames drawn and presented.
    frame: u64,
    /// Frames that ran but drew nothing (hidden window, no texture); a frame's number (the
    /// script's) counts both.
    skipped: u64,
    last: Instant,
    /// Wall time between presented frames, per shading mode, for the summary at exit.
    per_mode: BTreeMap<String, (u32, Duration)>,
}

impl App {
    pub fn new(
        size: UVec2,
        vsync: bool,
        script: Option<Script>,
        reload: Reload,
        loaded: Loaded,
        measure: Option<u32>,
        events: Events,
    ) -> Self {
        let Loaded {
            world,
            timeline,
            document,
        } = loaded;
        let mut events = events;
        let found = document
            .as_ref()
            .and_then(|(_, path)| path.as_deref())
            .and_then(super::recovery::newer_recovery);
        let recovery_notice = found.map(|path| {
            let notice = format!(
                "{} holds unsaved edits newer than the scene: F9 (`recover`) takes them up, F10 (`discard-recovery`) deletes them",
                path.display()
            );
            tracing::warn!("{notice}");
            events.record(Event::RecoveryFound { path });
            notice
        });
        Self {
            size,
            vsync,
            script,
            reload,
            world,
            document: document.map(|(scene, path)| Document { scene, path }),
            demo: timeline.map(|timeline| Demo {
                timeline,
                time: 0.0,
                paused: false,
            }),
            state: None,
            error: None,
            quit: false,
            started: Instant::now(),
            measure,
            events,
            recovery: Default::default(),
            recovery_notice,
            no_adapter_after_loss: false,
        }
    }

    /// Logs the frame times per mode and records what the frames did; the error that ended
    /// the viewer (its own, else `loop_error`), if one did.
    pub fn finish(mut self, loop_error: Option<anyhow::Error>) -> Result<()> {
        if let Some(state) = &self.state {
            let figures = engine::memory::MemoryFigures::settled(&state.renderer.gpu.device);
            self.events.record(Event::Memory { figures });
            self.events.record(Event::Finished {
                frames: state.clock.frame,
                frames_skipped: state.clock.skipped,
                frames_direct: state.frames_direct,
                overlay_draws: state.inspector.redraws,
                overlay_uploads: state.presenter.overlay_uploads,
                frames_behind: state.latency.frames_behind,
                max_frames_behind: state.latency.max_behind,
                max_input_latency: state.latency.max_latency(),
            });
            let latency = &state.latency;
            tracing::info!(
                "input to screen: {} inputs, at most {} frames; {} of {} frames found the frame before them still on the GPU, at most {} behind",
                latency.shown.len(),
                latency.max_latency().unwrap_or(0),
                latency.frames_behind,
                latency.frames,
                latency.max_behind
            );
            let size = state.surface.size();
            for (mode, (frames, total)) in &state.clock.per_mode {
                let ms = total.as_secs_f64() * 1e3 / *frames as f64;
                tracing::info!(
                    "{mode}: {frames} frames, {ms:.2} ms per frame, {:.1} fps ({}x{})",
                    1e3 / ms,
                    size.x,
                    size.y
                );
            }
            tracing::info!(
                "overlay: drawn {} times, uploaded {} times ({} KiB) over {} frames",
                state.inspector.redraws,
                state.presenter.overlay_uploads,
                state.presenter.overlay_bytes / 1024,
                state.clock.frame
            );
            tracing::info!(
                "window: {} of {} frames drawn straight into the window's texture",
                state.frames_direct,
                state.clock.frame
            );
            if self.measure.is_some() {
                for line in state.measurements.lines() {
                    println!("{line}");
                }
            }
            let (frames, total) = state.lab.cost;
            if frames > 0 {
                tracing::info!(
                    "lab panel: {frames} frames, {:.2} ms per frame on the CPU (layout, tessellation, upload, recording)",
                    total.as_secs_f64() * 1e3 / frames as f64
                );
            }
        }
        match self.error.or(loop_error) {
            Some(e) => {
                self.events.record(Event::Error {
                    message: format!("{e:#}"),
                });
                Err(e)
            }
            None => Ok(()),
        }
    }

    fn start(&mut self, event_loop: &ActiveEventLoop) -> Result<()> {
        let (surface, gpu) = WindowSurface::open(event_loop, self.size, self.vsync)?;
        let GpuParts {
            surface,
            renderer,
            presenter,
            lab,
            lost,
        } = GpuParts::new(surface, gpu);
        let size = surface.size();
        let walk = Walk::start(&mut self.world);
        self.world.init_resource::<engine::scene::ViewSettings>();
        self.events.record(Event::Opened {
            width: size.x,
            height: size.y,
            direct: surface.frame_format().is_some(),
        });
        self.state = Some(State {
            surface,
            renderer,
            lost,
            content: FrameContent::Lit,
            presenter,
            walk,
            display: Display::default(),
            inspector: Inspector::new(size),
            lab,
            clock: Clock {
                frame: 0,
                skipped: 0,
                last: Instant::now(),
                per_mode: BTreeMap::new(),
            },
            screenshots: Screenshots::default(),
            measurements: Measurements::default(),
            frames_direct: 0,
            latency: Default::default(),
        });
        tracing::info!(
            "viewer open in {:.0} ms",
            self.started.elapsed().as_secs_f64() * 1e3
        );
        Ok(())
    }

    /// The one place a command takes effect, whichever input it came from.
    fn apply(&mut self, command: Command) {
        let Some(state) = self.state.as_mut() else {
            return;
        };
        let world = &mut self.world;
        match command {
            Command::Key(code, true) => {
                // Applied before the draw of the frame about to start (or under way).
                state.latency.input(state.clock.frame + state.clock.skipped);
                state.walk.input.held.insert(code);
                if let Some(key) = keys::name_of(code) {
                    self.events.record(Event::Key { key });
                }
            }
            Command::Key(code, false) => {
                state.walk.input.held.remove(&code);
            }
            Command::SetShading(_)
            | Command::ToggleBlinn
            | Command::CycleLights
            | Command::CycleShadows
            | Command::CycleMsaa => {
                let renderer = &state.renderer;
                let change = settings::apply(world, &command, |world| {
                    let now = settings::view(world)
                        .msaa
                        .unwrap_or_else(|| renderer.msaa_for(world));
                    (
                        now,
                        renderer.msaa_counts(engine::render::OutputFormat::Srgb8),
                    )
                });
                self.events
                    .record(change.expect("settings::apply takes every view key's command"));
            }
            Command::ToggleShadowDebug => {
                state.content = match state.content {
                    FrameContent::ShadowDebug => FrameContent::Lit,
                    _ => FrameContent::ShadowDebug,
                };
                let debug = state.content == FrameContent::ShadowDebug;
                self.events
                    .record(Event::setting(Setting::ShadowDebug, debug));
            }
            Command::CycleCompare => {
                state.display.cycle_compare();
                let compare = format!("{:?}", state.display.compare);
                self.events
                    .record(Event::setting(Setting::Compare, compare));
            }
            Command::ToggleHelp => {
                state.display.help = !state.display.help;
                self.events
                    .record(Event::setting(Setting::Help, state.display.help));
            }
            Command::Screenshot { path, with_panel } => state.screenshots.request(path, with_panel),
            Command::TogglePanel => {
                state.lab.open = !state.lab.open;
                self.events
                    .record(Event::setting(Setting::Panel, state.lab.open));
            }
            Command::Set { edit, at } => {
                let result = match self.document.as_mut() {
                    Some(document) => {
                        engine::assets::scene_file::edit::apply(world, &mut document.scene, &edit)
                            .map_err(|e| e.to_string())
                    }
                    None => Err("this scene has no scene file to edit".to_string()),
                };
                match (result, at) {
                    (Ok(()), at) => {
                        state.lab.panel.message = None;
                        self.recovery.edited();
                        self.events.record(Event::Edited { at });
                    }
                    (Err(e), None) => {
                        self.events.record(Event::Refused {
                            command: "set",
                            at: None,
                            error: e.clone(),
                        });
                        state.lab.panel.message = Some((e, true));
                    }
                    (Err(e), Some(at)) => {
                        self.events.record(Event::Refused {
                            command: "set",
                            at: Some(at.clone()),
                            error: e.clone(),
                        });
                        self.error = Some(anyhow!("{at}: set: {e}"));
                        self.quit = true;
                    }
                }
            }
            Command::Save { path, at } => {
                let result = match &self.document {
                    Some(document) => {
                        let from = document
                            .path
                            .clone()
                            .unwrap_or_else(|| "assets/scenes/default.ron".into());
                        engine::assets::scene_file::save_as(&document.scene, &from, &path)
                            .map_err(|e| SaveError::Write(e.to_string()))
                    }
                    None => Err(SaveError::NoFile),
                };
                match (result, at) {
                    (Err(SaveError::Write(error)), _) => {
                        // The disk or the folder, not the script: the file stays as it was,
                        // the edits stay here (and on their way to the recovery file), and
                        // the user is told; a script goes on, as a person would.
                        tracing::error!("the scene was not saved: {error}");
                        state.lab.panel.message = Some((format!("not saved: {error}"), true));
                        self.events.record(Event::SaveFailed { path, error });
                    }
                    (Ok(()), _) => {
                        // The viewer's own write is not a change to reload.
                        self.reload.saved(&path);
                        if let Some(scene) = self.document.as_ref().and_then(|d| d.path.as_ref())
                            && same_file(scene, &path)
                        {
                            self.recovery.saved(scene);
                        }
                        tracing::info!("scene saved to {}", path.display());
                        state.lab.panel.message =
                            Some((format!("saved to {}", path.display()), false));
                        self.events.record(Event::Saved { path });
                    }
                    (Err(SaveError::NoFile), at) => {
                        let e = "this scene has no scene file to save".to_string();
                        self.events.record(Event::Refused {
                            command: "save",
                            at: at.clone(),
                            error: e.clone(),
                        });
                        match at {
                            None => state.lab.panel.message = Some((e, true)),
                            Some(at) => {
                                self.error = Some(anyhow!("{at}: save: {e}"));
                                self.quit = true;
                            }
                        }
                    }
                }
            }
            Command::Recover => {
                let Some(scene) = self.document.as_ref().and_then(|d| d.path.clone()) else {
                    return;
                };
                let path = super::recovery::recovery_path(&scene);
                let loaded =
                    engine::assets::files::read_capped(&path, engine::limits::MAX_SCENE_FILE_BYTES)
                        .map_err(|e| format!("{}: {e}", path.display()))
                        .and_then(|text| {
                            let text = String::from_utf8(text)
                                .map_err(|e| format!("{}: not UTF-8 text ({e})", path.display()))?;
                            // Read as the scene itself: its relative paths are the scene's.
                            engine::assets::scene_file::load_document_str(&text, &scene)
                                .map_err(|e| e.to_string())
                        });
                match loaded {
                    Ok((mut loaded, file)) => {
                        settings::carry_over(world, &mut loaded);
                        *world = loaded;
                        self.document = Some(Document {
                            scene: file,
                            path: Some(scene),
                        });
                        // Unsaved still: it goes on to the recovery file with the next edit.
                        state.lab.panel.message =
                            Some((format!("recovered the edits in {}", path.display()), false));
                        self.events.record(Event::Recovered { path });
                    }
                    Err(error) => {
                        state.lab.panel.message = Some((error.clone(), true));
                        self.events.record(Event::Refused {
                            command: "recover",
                            at: None,
                            error,
                        });
                    }
                }
            }
            Command::DiscardRecovery => {
                let Some(scene) = self.document.as_ref().and_then(|d| d.path.clone()) else {
                    return;
                };
                let path = super::recovery::recovery_path(&scene);
                match std::fs::remove_file(&path) {
                    Ok(()) => {
                        tracing::info!("{} deleted: its edits are discarded", path.display());
                        state.lab.panel.message =
                            Some((format!("discarded the edits in {}", path.display()), false));
                        self.events.record(Event::RecoveryDiscarded { path });
                    }
                    Err(e) => {
                        let error = format!("{}: {e}", path.display());
                        state.lab.panel.message = Some((error.clone(), true));
                        self.events.record(Event::Refused {
                            command: "discard-recovery",
                            at: None,
                            error,
                        });
                    }
                }
            }
            Command::Reload => {
                let (mut loaded, bytes) = match self.reload.reload() {
                    Reloaded::Applied { loaded, bytes } => (*loaded, bytes),
                    Reloaded::Failed { bytes } => {
                        let error = self.reload.error.clone().unwrap_or_default();
                        self.events.record(Event::ReloadFailed { error, bytes });
                        return;
                    }
                    Reloaded::WrittenWhileRead => {
                        self.events.record(Event::ReloadDropped);
                        return;
                    }
                };
                settings::carry_over(world, &mut loaded.world);
                *world = loaded.world;
                if let (Some(demo), Some(timeline)) = (self.demo.as_mut(), loaded.timeline) {
                    demo.timeline = timeline;
                }
                self.document = loaded
                    .document
                    .map(|(scene, path)| Document { scene, path });
                // The selection is a name: kept where the new file still has it.
                if let (Some(selected), Some(document)) =
                    (&state.lab.panel.selected, &self.document)
                    && !document.scene.entities.iter().any(|e| &e.name == selected)
                {
                    state.lab.panel.selected = None;
                }
                state.inspector.close();
                // The walk goes on from where it is.
                self.events.record(Event::Reloaded { bytes });
            }
            Command::TogglePause => {
                if let Some(demo) = self.demo.as_mut() {
                    demo.paused = !demo.paused;
                }
            }
            Command::ToggleAnimation => {
                engine::scene::edit_players(&mut self.world, |p, _| p.playing = !p.playing)
            }
            Command::StepAnimation(seconds) => {
                engine::scene::edit_players(&mut self.world, |p, _| p.clock += seconds)
            }
            Command::NextClip => engine::scene::edit_players(&mut self.world, |p, clips| {
                p.cross_fade_to((p.clip + 1) % clips.clips.len().max(1), 0.25)
            }),
            Command::AnimationSpeed(factor) => {
                engine::scene::edit_players(&mut self.world, |p, _| p.set_speed(p.speed * factor))
            }
            Command::Quit => self.quit = true,
            Command::LoseDevice { no_adapter } => {
                self.no_adapter_after_loss |= no_adapter;
                state.renderer.gpu.device.destroy()
            }
            Command::Click(x, y) => {
                let size = state.surface.size();
                state
                    .inspector
                    .click(&mut state.renderer, world, size, x, y);
                if let Some(entity) = state.inspector.inspected_entity() {
                    state
                        .lab
                        .panel
                        .select(world, self.document.as_ref(), entity);
                }
            }
            Command::Drag(dx, dy) => {
                state.walk.input.look.0 += dx;
                state.walk.input.look.1 += dy;
            }
            Command::Wheel(notches) => state.walk.input.wheel += notches,
            // X11 cannot make a zero-sized window: a side of 0 goes to the viewer as the size
            // a minimised window reports (script.rs).
            Command::Resize(width, height) if width == 0 || height == 0 => {
                state.resize(&mut self.events, width, height)
            }
            Command::Resize(width, height) => {
                let asked = winit::dpi::PhysicalSize::new(width, height);
                if let Some(size) = state.surface.window.request_inner_size(asked) {
                    state.resize(&mut self.events, size.width, size.height);
                }
            }
            // A window manager may ignore the request (Xvfb has none): the viewer takes the
            // minimised path itself, and the window's own size again on restore.
            Command::Minimize(minimized) => {
                state.surface.window.set_minimized(minimized);
                let size = state.surface.window.inner_size();
                let (width, height) = if minimized {
                    (0, 0)
                } else {
                    (size.width, size.height)
                };
                state.resize(&mut self.events, width, height);
            }
        }
    }

    /// One frame: the script's commands for it, the demo, the hot reload, then the picture.
    fn redraw(&mut self) -> Result<()> {
        let Some(state) = self.state.as_mut() else {
            return Ok(());
        };
        let drawable = state.surface.drawable();
        let label = drawable.then(|| state.display.label(&mut self.world));
        let (dt, wall) = state.clock.tick(self.script.is_some(), label);
        let frame = state.clock.frame + state.clock.skipped;
        self.events.frame = frame;
        if let Some(script) = &self.script {
            let commands: Vec<Command> = script.at(frame).cloned().collect();
            self.quit |= frame > script.last_frame();
            for command in commands {
                self.apply(command);
            }
        }
        self.keep_recovery(dt);
        if frame.is_multiple_of(RELOAD_POLL_FRAMES) && self.reload.poll() {
            self.apply(Command::Reload);
        }
        let state = self.state.as_mut().expect("checked above");
        if !state.surface.drawable() {
            // Hidden (minimised): the clock, the script and the reload go on; nothing is
            // drawn and the surface keeps its configuration.
            state.clock.skipped += 1;
            return Ok(());
        }
        if let Some(frames) = self.measure
            && super::measure::headless_before(frames, frame)
        {
            state.measure_headless(&mut self.world)?;
        }
        match self.demo.as_mut() {
            // A demo's time is the players' clock (Timeline::apply sets it).
            Some(demo) => {
                if demo.advance(&mut self.world, &state.walk.input.held, dt) {
                    state.walk.follow(&mut self.world);
                }
            }
            None => engine::scene::advance_players(&mut self.world, dt),
        }
        // The frame-rate line refreshes in the viewer's time: a script's fixed steps, else
        // the wall time (not the walk's, capped at 0.1 s, which would refresh it only every
        // third frame of a frame that takes a second).
        let overlay_dt = match self.script {
            Some(_) => dt,
            None => wall.as_secs_f64(),
        };
        let drawn = state.draw(
            &mut self.world,
            self.document.as_ref(),
            (dt, wall, overlay_dt, frame),
            self.reload.error.as_deref(),
        );
        for (input_frame, frames) in state.latency.take_fresh() {
            self.events.record(Event::InputShown {
                input_frame,
                frames,
            });
        }
        if frame.is_multiple_of(super::events::MEMORY_SAMPLE_FRAMES) {
            let figures = engine::memory::MemoryFigures::settled(&state.renderer.gpu.device);
            self.events.record(Event::Memory { figures });
        }
        let Some(panel_commands) = drawn? else {
            // No texture to draw into (the surface outdated or lost, now reconfigured).
            state.clock.skipped += 1;
            return Ok(());
        };
        state.take_screenshots(&mut self.events)?;
        for command in panel_commands {
            self.apply(command);
        }
        Ok(())
    }
}

impl App {
    /// Writes the lab's unsaved edits to the recovery file once they have waited, and says a
    /// newer recovery file found at the start in the panel.
    fn keep_recovery(&mut self, dt: f64) {
        let Some(state) = self.state.as_mut() else {
            return;
        };
        if let Some(notice) = self.recovery_notice.take() {
            state.lab.panel.message = Some((notice, true));
        }
        let Some(document) = &self.document else {
            return;
        };
        let Some(from) = &document.path else {
            return;
        };
        match self.recovery.tick(dt, &document.scene, from) {
            Some(Ok(path)) => self.events.record(Event::RecoveryWritten { path }),
            Some(Err(e)) => {
                tracing::warn!("the recovery file was not written: {e}");
                state.lab.panel.message = Some((format!("recovery file: {e}"), true));
            }
            None => {}
        }
    }
}

impl App {
    /// The device was lost: the unsaved edits go to the recovery file at once, every GPU
    /// object is dropped, and a new instance, adapter, device, renderer, surface, present pass
    /// and lab panel take over on the same window. The World (scene, lab edits, view
    /// settings), the walk (camera), the panel's state and the clock stay. Where no device
    /// comes back the viewer ends with an error that says where the edits are.
    fn replace_device(&mut self, event_loop: &ActiveEventLoop, why: String) {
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
        let opened = if self.no_adapter_after_loss {
            Err(anyhow::anyhow!(
                "no GPU adapter came back (the script's `lose-device no-adapter`)"
            ))
        } else {
            WindowSurface::on_window(event_loop, window, self.vsync)
        };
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

/// Why a Save did not happen: nothing to save (a script's mistake, which stops it), or the
/// write failed (the disk or the folder: said, and the viewer goes on with the edits).
enum SaveError {
    NoFile,
    Write(String),
}

/// Whether `a` and `b` name one file (either may not exist yet).
fn same_file(a: &std::path::Path, b: &std::path::Path) -> bool {
    let canonical =
        |p: &std::path::Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    canonical(a) == canonical(b)
}

impl Clock {
    /// Starts a frame and returns the seconds it advances: a fixed 1/60 s when scripted (so
    /// that a script is deterministic), else the wall time since the last frame, at most
    /// 0.1 s; and the wall time since the last frame. Files the wall time under `label` once
    /// the first frames are past (None: a frame that draws nothing, not filed).
    fn tick(&mut self, scripted: bool, label: Option<String>) -> (f64, Duration) {
        let now = Instant::now();
        let since = now.duration_since(self.last);
        self.last = now;
        if self.frame > 2
            && let Some(label) = label
        {
            let entry = self.per_mode.entry(label).or_default();
            entry.0 += 1;
            entry.1 += since;
        }
        let dt = if scripted {
            1.0 / 60.0
        } else {
            since.as_secs_f64().min(0.1)
        };
        (dt, since)
    }
}

impl Demo {
    /// Moves the demo on by `dt` seconds (Left/Right held scrub it at twice the speed, also
    /// while paused); whether its timeline drives the camera.
    fn advance(&mut self, world: &mut World, held: &HashSet<KeyCode>, dt: f64) -> bool {
        let scrub = (held.contains(&KeyCode::ArrowRight) as i32
            - held.contains(&KeyCode::ArrowLeft) as i32) as f64;
        let step = if scrub != 0.0 {
            scrub * 2.0 * dt
        } else if self.paused {
            0.0
        } else {
            dt
        };
        self.time = (self.time + step).rem_euclid(self.timeline.duration);
        self.timeline.apply(world, self.time);
        self.timeline.drives_camera()
    }
}

impl State {
    /// Moves, renders (twice when comparing), draws the overlay and the lab panel and
    /// presents; the commands the panel's widgets gave, None where there was no texture to
    /// draw into. `dt`: the viewer seconds the frame advances; `wall`: the wall time since
    /// the last frame; `overlay_dt`: the seconds the overlay's frame-rate line moves on;
    /// `frame`: the frame's number (the script's).
    fn draw(
        &mut self,
        world: &mut World,
        document: Option<&Document>,
        (dt, wall, overlay_dt, frame): (f64, Duration, f64, u64),
        reload_error: Option<&str>,
    ) -> Result<Option<Vec<Command>>> {
        let mut split = Split::default();
        let mut lap = Instant::now();
        // Each lap since the last goes to `part` (added: a frame drawn straight into the
        // window acquires its texture before the render, so `acquire` gets two laps).
        let mut next = |part: &mut Duration| {
            let now = Instant::now();
            *part += now - lap;
            lap = now;
        };
        self.walk.step(world, dt);
        let size = self.surface.size();
        let content = self.content;
        let in_flight = |end| FrameRequest::new(size, OutputFormat::Srgb8, end).showing(content);
        // A comparison draws its two frames with their own shading, then puts the view's back.
        let compared = self.display.compared();
        let own_shading = settings::view(world).shading;
        let shade = |world: &mut World, shading| {
            world
                .get_resource_or_init::<engine::scene::ViewSettings>()
                .shading = shading;
        };
        if let Some((first, second)) = compared {
            shade(world, Some(second));
            self.renderer
                .render_request(world, &in_flight(FrameEnd::InFlight))?;
            let gpu = &self.renderer.gpu;
            let mut encoder = gpu.device.create_command_encoder(&Default::default());
            let source = self.renderer.colour_texture().expect("just rendered");
            encoder.copy_texture_to_texture(
                source.as_image_copy(),
                self.presenter.frame_b.as_image_copy(),
                source.size(),
            );
            gpu.queue.submit([encoder.finish()]);
            shade(world, Some(first));
        }
        settings::calibrate_if_auto(&mut self.renderer, world)?;
        // Straight into the window's texture where it can take the frame's format and nothing
        // else needs the frame (a comparison, the panel's gamma-space target, a screenshot):
        // then the texture is acquired first.
        let wanted = compared.is_none() && !self.lab.open && self.screenshots.is_empty();
        let device = &self.renderer.gpu.device;
        let direct = self.surface.draw_frame_directly(device, wanted);
        let mut acquired = None;
        if direct {
            let Some(texture) = self.surface.acquire(device) else {
                return Ok(None);
            };
            next(&mut split.acquire);
            let into = in_flight(FrameEnd::InFlightInto(&texture.texture));
            self.renderer.render_request(world, &into)?;
            acquired = Some(texture);
            self.frames_direct += 1;
        } else {
            self.renderer
                .render_request(world, &in_flight(FrameEnd::InFlight))?;
        }
        // The renderer polled the device before it submitted: what is done is known.
        self.latency.rendering(frame);
        shade(world, own_shading);
        next(&mut split.render);
        let report = FrameReport {
            frame_time: wall,
            stats: self.renderer.stats,
            reload_error,
            eye: self.walk.camera.position,
        };
        // With the lab panel open, the inspector's readout is in the panel (the overlay's would
        // run under it).
        let redrawn = self
            .inspector
            .draw(world, &self.display, &report, self.lab.open, overlay_dt);
        let gpu = &self.renderer.gpu;
        if redrawn {
            self.presenter
                .upload_overlay(&gpu.device, &gpu.queue, &self.inspector.canvas);
        }
        next(&mut split.overlay);

        // What the file's models play, for the panel's animation widgets.
        let motion = if self.lab.open {
            super::lab::model_motion(world)
        } else {
            Vec::new()
        };
        let Some(texture) = acquired.or_else(|| self.surface.acquire(&gpu.device)) else {
            return Ok(None);
        };
        next(&mut split.acquire);
        let view = texture.texture.create_view(&Default::default());
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        // The panel draws in gamma space where it can, and the frame is copied through the
        // same plain view: a non-sRGB view of the window's texture.
        let gamma_view = texture.texture.create_view(&wgpu::TextureViewDescriptor {
            format: Some(self.surface.panel_format()),
            ..Default::default()
        });
        if direct {
            self.presenter.draw_overlay_over(
                &gpu.device,
                &gpu.queue,
                &mut encoder,
                &view,
                self.surface.format(),
            );
        } else {
            let frame_a = self.renderer.colour_texture().expect("just rendered");
            // The frame's bytes: a plain view of it where the adapter has views, else a copy.
            let plain = self.surface.plain_format();
            let plain_view = plain.map(|format| {
                texture.texture.create_view(&wgpu::TextureViewDescriptor {
                    format: Some(format),
                    ..Default::default()
                })
            });
            let frame_bytes = match self.renderer.colour_gamma_view() {
                Some(view) => Some(view),
                None if plain.is_some() && self.display.compare == Compare::Off => Some(
                    self.presenter
                        .copy_frame_bytes(&gpu.device, &mut encoder, frame_a),
                ),
                None => None,
            };
            let bytes = frame_bytes
                .as_ref()
                .zip(plain_view.as_ref().zip(plain))
                .map(|(frame, (target, format))| ByteCopy {
                    frame,
                    target,
                    format,
                });
            self.presenter.draw(
                &gpu.device,
                &gpu.queue,
                &mut encoder,
                &view,
                self.surface.format(),
                frame_a,
                self.display.compare,
                bytes,
            );
        }
        let commands = self.lab.draw(
            &self.surface.window,
            &gpu.device,
            &gpu.queue,
            &mut encoder,
            &gamma_view,
            size,
            document,
            self.inspector.readout(),
            &motion,
        );
        let submitted = gpu.queue.submit([encoder.finish()]);
        next(&mut split.compose);
        self.surface.present(&gpu.queue, texture);
        self.latency.submitted(&gpu.queue, frame);
        self.renderer.extend_frame(submitted);
        next(&mut split.present);
        self.measurements.record(&self.display.label(world), split);
        self.clock.frame += 1;
        Ok(Some(commands))
    }

    /// A new window size: the surface, the presenter's targets and the overlay follow it; a
    /// side of 0 hides the surface (see `window.rs`).
    fn resize(&mut self, events: &mut Events, width: u32, height: u32) {
        let device = &self.renderer.gpu.device;
        match self.surface.resize(device, width, height) {
            SurfaceSize::Hidden => events.record(Event::Hidden),
            SurfaceSize::Unchanged => {}
            SurfaceSize::Configured { size, asked } => {
                self.presenter.resize(device, size);
                self.inspector.resize(size);
                events.record(Event::Resized {
                    width: size.x,
                    height: size.y,
                    asked: asked.map(|a| a.to_array()),
                });
            }
        }
    }

    /// A block of headless frames of the same scene and mode (`--measure-frames`), after the
    /// frames in flight finished.
    fn measure_headless(&mut self, world: &mut World) -> Result<()> {
        self.renderer.finish_frames()?;
        let size = self.surface.size();
        let mut times = Vec::new();
        for _ in 0..super::measure::BLOCK {
            times.push(self.renderer.render_timed(world, size)?.total);
        }
        self.measurements
            .record_headless(&self.display.label(world), &times);
        Ok(())
    }

    /// Saves the screenshots asked for, of the frame just drawn, and records each.
    fn take_screenshots(&mut self, events: &mut Events) -> Result<()> {
        let size = self.surface.size();
        let lab_format = self.lab.shot_format();
        let lab = &mut self.lab;
        self.screenshots.take(|path, with_panel| {
            let mut paint = |device: &wgpu::Device,
                             queue: &wgpu::Queue,
                             encoder: &mut wgpu::CommandEncoder,
                             view: &wgpu::TextureView| {
                lab.paint_screenshot(device, queue, encoder, view)
            };
            let saved = screenshot::save(
                path,
                &self.renderer,
                &self.presenter,
                self.display.compare,
                size,
                with_panel.then_some((lab_format, &mut paint as screenshot::Paint)),
            );
            events.record(match &saved {
                Ok(()) => Event::ScreenshotSaved {
                    path: path.to_path_buf(),
                },
                Err(e) => Event::Refused {
                    command: "screenshot",
                    at: None,
                    error: format!("{e:#}"),
                },
            });
            saved
        })
    }
}

impl ApplicationHandler for App {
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
        // A script is the only input while it plays (the mouse still moves the cursor).
        let scripted = self.script.is_some();
        // What the lab panel takes (a click on it, typing into its fields) goes no further.
        if !scripted
            && !matches!(event, WindowEvent::RedrawRequested)
            && state.lab.on_event(&state.surface.window, &event)
        {
            return;
        }
        let commands: Vec<Command> = match event {
            WindowEvent::CloseRequested => vec![Command::Quit],
            WindowEvent::Resized(size) => {
                state.resize(&mut self.events, size.width, size.height);
                Vec::new()
            }
            WindowEvent::ScaleFactorChanged { .. } => {
                let size = state.surface.window.inner_size();
                state.resize(&mut self.events, size.width, size.height);
                Vec::new()
            }
            WindowEvent::KeyboardInput { event, .. } if !scripted => match event.physical_key {
                PhysicalKey::Code(code) if !event.repeat => {
                    keys::key_commands(code, event.state == ElementState::Pressed).collect()
                }
                _ => Vec::new(),
            },
            WindowEvent::CursorMoved { position, .. } => state
                .walk
                .pointer
                .moved(position.x, position.y)
                .into_iter()
                .collect(),
            WindowEvent::MouseInput {
                state: button,
                button: MouseButton::Left,
                ..
            } if !scripted => match button {
                ElementState::Pressed => {
                    state.walk.pointer.pressed();
                    Vec::new()
                }
                ElementState::Released => state.walk.pointer.released().into_iter().collect(),
            },
            WindowEvent::MouseWheel { delta, .. } => vec![Command::Wheel(match delta {
                MouseScrollDelta::LineDelta(_, y) => y as f64,
                MouseScrollDelta::PixelDelta(p) => p.y / 40.0,
            })],
            WindowEvent::RedrawRequested => {
                // The poll runs wgpu's callbacks, the device-lost one among them, also on a
                // frame that got no texture and so rendered nothing (GL after a loss).
                let lost = |app: &Self| {
                    app.state.as_ref().and_then(|s| {
                        let _ = s.renderer.gpu.device.poll(wgpu::PollType::Poll);
                        s.lost.lost()
                    })
                };
                if let Some(why) = lost(self) {
                    self.replace_device(event_loop, why);
                } else if let Err(e) = self.redraw() {
                    // A frame that failed on a lost device is the loss, not the scene's fault.
                    match lost(self) {
                        Some(why) => self.replace_device(event_loop, why),
                        None => {
                            self.error = Some(e);
                            self.quit = true;
                        }
                    }
                }
                Vec::new()
            }
            _ => Vec::new(),
        };
        for command in commands {
            self.apply(command);
        }
        if self.quit {
            event_loop.exit();
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        let Some(state) = &self.state else {
            return;
        };
        // A hidden window's frames draw nothing: a few a second keep the reload and the
        // clock going without spinning a core (a script's frames run as fast as they come).
        if self.script.is_none() && !state.surface.drawable() {
            let next = state.clock.last + HIDDEN_FRAME;
            if Instant::now() < next {
                event_loop.set_control_flow(ControlFlow::WaitUntil(next));
                return;
            }
        }
        event_loop.set_control_flow(ControlFlow::Wait);
        state.surface.window.request_redraw();
    }
}
