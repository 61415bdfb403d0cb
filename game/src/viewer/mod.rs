//! `game view`: walk through a scene in a window.
//!
//! The keys and what they do are one table, [`keys::BINDINGS`]; the README's viewer table and
//! the help overlay are made from it.
//!
//! The viewer is parts, one file each: the window and its surface (`window`), the walk
//! (`walk`: camera and input), the view keys (`settings`: they change the World's
//! `engine::scene::ViewSettings`, never the scene), the overlay's content (`inspector`, drawn
//! by `overlay`), the present pass (`present`), the lighting lab panel (`lab`: egui, drawn
//! after the present pass; its edits are the engine's `scene_file::edit`), screenshots
//! (`screenshot`), reloading (`reload`) and the event record (`events`, for tests and
//! scripts); and the snapshot review (`review`: `game snapshot --review`, a small
//! application of its own over the same window, present pass, overlay and scripts).
//! Keyboard, mouse and script lines (`script`) all become a [`keys::Command`], which
//! `app` applies to the parts. Rejected: one `State` with a field per concern and a `match` on
//! key codes inside it (24 fields, and the key map written four times).

mod app;
mod events;
mod gpu_parts;
mod inspector;
mod keys;
mod lab;
mod latency;
mod measure;
mod overlay;
mod present;
mod recovery;
mod reload;
pub mod review;
mod screenshot;
mod script;
mod settings;
mod walk;
mod window;

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use glam::UVec2;
use winit::event_loop::{ControlFlow, EventLoop};

use app::App;
use events::{Event, Events};
use reload::Reload;
use script::Script;

pub struct ViewerOptions {
    pub scene: Option<String>,
    /// A demo timeline to play (Space pauses, Left/Right scrub) instead of a still scene.
    pub demo: Option<PathBuf>,
    pub vsync: bool,
    pub script: Option<PathBuf>,
    pub size: UVec2,
    /// `--measure-frames N`: play each shading mode for N frames, without vsync, and print
    /// the frame figures at exit (see `measure`).
    pub measure_frames: Option<u32>,
    /// `--events FILE`: the event record as JSON lines (see `events`).
    pub events: Option<PathBuf>,
}

/// Opens the window and runs until it is closed (or the script quits). The error that ends
/// it, also one before the window opens, goes into the event record too.
pub fn run(options: ViewerOptions) -> Result<()> {
    let mut events = Events::create(options.events.as_deref())?;
    let Prepared {
        event_loop,
        script,
        reload,
        loaded,
    } = match prepare(&options) {
        Ok(prepared) => prepared,
        Err(e) => {
            events.record(Event::Error {
                message: format!("{e:#}"),
            });
            return Err(e);
        }
    };
    let vsync = options.vsync && options.measure_frames.is_none();
    let mut app = App::new(
        options.size,
        vsync,
        script,
        reload,
        loaded,
        options.measure_frames,
        events,
    );
    let ran = event_loop
        .run_app(&mut app)
        .context("the event loop failed");
    app.finish(ran.err())
}

/// What the viewer needs before its window.
struct Prepared {
    event_loop: EventLoop<()>,
    script: Option<Script>,
    reload: Reload,
    loaded: reload::Loaded,
}

/// The event loop of a window on the display; `instead` says what to do without one.
fn event_loop(instead: &str) -> Result<EventLoop<()>> {
    if cfg!(target_os = "linux")
        && std::env::var_os("DISPLAY").is_none()
        && std::env::var_os("WAYLAND_DISPLAY").is_none()
    {
        bail!(
            "no display to open a window on (DISPLAY and WAYLAND_DISPLAY are unset); {instead}, or run under Xvfb"
        );
    }
    let event_loop =
        EventLoop::new().with_context(|| format!("cannot open a window: no display; {instead}"))?;
    event_loop.set_control_flow(ControlFlow::Poll);
    Ok(event_loop)
}

/// A display, the script and the scene.
fn prepare(options: &ViewerOptions) -> Result<Prepared> {
    let event_loop = event_loop("render headless with `game render` instead")?;
    let script = match options.measure_frames {
        Some(frames) => Some(Script::parse(
            &measure::script(frames),
            std::path::Path::new("--measure-frames"),
        )?),
        None => options.script.as_deref().map(Script::load).transpose()?,
    };
    let reload = Reload::new(options.scene.clone(), options.demo.clone());
    let loaded = reload.load()?;
    Ok(Prepared {
        event_loop,
        script,
        reload,
        loaded,
    })
}
