//! `game view`: walk through a scene in a window.
//!
//! Keys: W/A/S/D or the arrows move, Q/E down and up, Shift faster, the wheel sets the speed,
//! drag with the left button to look; 1/2/3/4 Phong/Gouraud/flat/auto, B Blinn–Phong, L cycles the
//! lights (all, then each alone), C the comparison view (split Phong | Gouraud, then a heat map
//! of |Phong − Gouraud|), F12 a screenshot, R reloads the scene, F1 the help, Esc quits. Click
//! a pixel to see the illumination equation there.

mod controls;
mod overlay;
mod present;
pub mod script;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime};

use anyhow::{Context, Result, bail};
use bevy_ecs::prelude::{ChildOf, Component, Entity, With, World};
use engine::inspect::{Inspection, inspect_pixel};
use engine::lighting::ShadingMode;
use engine::render::{GpuContext, Renderer};
use engine::scene::Shading;
use engine::scene::{
    Camera, CameraView, DirectionalLight, GlobalTransform, LightDisabled, Material, PointLight,
    SpecularModel, SpotLight, Transform, WarnLight,
};
use glam::{DVec3, DVec4, UVec2};
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{KeyCode, PhysicalKey};
use winit::window::{Window, WindowId};

use controls::{FlyCamera, Input};
use overlay::Canvas;
use present::{Compare, Presenter};
use script::{Action, KeyState, Script};

pub struct ViewerOptions {
    pub scene: Option<String>,
    /// A demo timeline to play (Space pauses, Left/Right scrub) instead of a still scene.
    pub demo: Option<PathBuf>,
    pub vsync: bool,
    pub script: Option<PathBuf>,
    pub size: UVec2,
}

/// Opens the window and runs until it is closed (or the script quits).
pub fn run(options: ViewerOptions) -> Result<()> {
    if cfg!(target_os = "linux")
        && std::env::var_os("DISPLAY").is_none()
        && std::env::var_os("WAYLAND_DISPLAY").is_none()
    {
        bail!(
            "no display to open a window on (DISPLAY and WAYLAND_DISPLAY are unset); render headless with `game render` instead, or run under Xvfb"
        );
    }
    let event_loop = EventLoop::new()
        .context("cannot open a window: no display; render headless with `game render` instead")?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let script = options.script.as_deref().map(Script::load).transpose()?;
    let (world, timeline) = match &options.demo {
        Some(demo) => {
            let (world, timeline) = engine::assets::timeline::load(demo)?;
            (world, Some(timeline))
        }
        None => (load(options.scene.as_deref())?, None),
    };
    let mut app = App {
        options,
        script,
        world,
        timeline,
        demo_time: 0.0,
        paused: false,
        state: None,
        error: None,
        started: Instant::now(),
    };
    event_loop
        .run_app(&mut app)
        .context("the event loop failed")?;
    if let Some(state) = &app.state {
        for (mode, (frames, total)) in &state.per_mode {
            let ms = total.as_secs_f64() * 1e3 / *frames as f64;
            tracing::info!(
                "{mode}: {frames} frames, {ms:.2} ms per frame, {:.1} fps ({}x{})",
                1e3 / ms,
                state.config.width,
                state.config.height
            );
        }
    }
    match app.error {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

fn load(scene: Option<&str>) -> Result<World> {
    crate::load_scene(scene.unwrap_or("default"))
}

/// What lives only while there is a window.
struct State {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    renderer: Renderer,
    presenter: Presenter,
    canvas: Canvas,
    camera: FlyCamera,
    input: Input,
    mode: Shading,
    blinn: bool,
    /// None: all lights; Some(i): only light i.
    solo: Option<usize>,
    compare: Compare,
    help: bool,
    inspection: Option<(u32, u32, Inspection)>,
    /// Pressed where, moved how far: a click is a press and release that barely moved.
    press: Option<((f64, f64), f64)>,
    cursor: (f64, f64),
    frame: u64,
    last: Instant,
    frame_times: Vec<Duration>,
    watched: Vec<(PathBuf, Option<SystemTime>)>,
    reload_error: Option<String>,
    screenshots: u32,
    /// Space was pressed: the demo pauses or resumes.
    toggle_pause: bool,
    /// Wall time between presented frames, per shading mode, for the summary at exit.
    per_mode: std::collections::BTreeMap<String, (u32, Duration)>,
}

struct App {
    options: ViewerOptions,
    script: Option<Script>,
    world: World,
    timeline: Option<engine::assets::timeline::Timeline>,
    /// Seconds into the demo.
    demo_time: f64,
    paused: bool,
    state: Option<State>,
    error: Option<anyhow::Error>,
    started: Instant,
}

fn modified(path: &Path) -> Option<SystemTime> {
    std::fs::metadata(path).and_then(|m| m.modified()).ok()
}

/// The scene file and everything it refers to, with their modification times.
fn watch_list(scene: Option<&str>) -> Vec<(PathBuf, Option<SystemTime>)> {
    let Some(scene) = scene.map(PathBuf::from).filter(|p| p.is_file()) else {
        return Vec::new();
    };
    let mut files = vec![scene.clone()];
    if scene.extension().is_some_and(|e| e == "ron") {
        files.extend(engine::assets::scene_file::referenced_files(&scene).unwrap_or_default());
    }
    files
        .into_iter()
        .map(|f| {
            let t = modified(&f);
            (f, t)
        })
        .collect()
}

fn scene_extent(world: &mut World) -> f64 {
    let mut q = world.query::<&engine::scene::WorldBounds>();
    let (lo, hi) = q
        .iter(world)
        .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), b| {
            (lo.min(b.aabb().min), hi.max(b.aabb().max))
        });
    if lo.is_finite() {
        (hi - lo).length()
    } else {
        10.0
    }
}

impl App {
    fn start(&mut self, event_loop: &ActiveEventLoop) -> Result<()> {
        let attributes = Window::default_attributes()
            .with_title("scene engine")
            .with_inner_size(winit::dpi::PhysicalSize::new(
                self.options.size.x,
                self.options.size.y,
            ));
        let window = Arc::new(
            event_loop
                .create_window(attributes)
                .context("cannot create the window")?,
        );
        let display = Box::new(event_loop.owned_display_handle());
        let instance = wgpu::Instance::new(
            wgpu::InstanceDescriptor::new_with_display_handle_from_env(display),
        );
        let surface = instance
            .create_surface(window.clone())
            .context("cannot create a surface for the window")?;
        let gpu = GpuContext::for_surface(instance, &surface)?;
        let caps = surface.get_capabilities(&gpu.adapter);
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| f.is_srgb())
            .or(caps.formats.first().copied())
            .context("the surface offers no format")?;
        let present_mode = if self.options.vsync {
            wgpu::PresentMode::Fifo
        } else if caps.present_modes.contains(&wgpu::PresentMode::Immediate) {
            wgpu::PresentMode::Immediate
        } else if caps.present_modes.contains(&wgpu::PresentMode::Mailbox) {
            wgpu::PresentMode::Mailbox
        } else {
            wgpu::PresentMode::Fifo
        };
        let size = window.inner_size();
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            width: size.width.max(1),
            height: size.height.max(1),
            present_mode,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps.alpha_modes[0],
            view_formats: vec![],
            color_space: Default::default(),
        };
        surface.configure(&gpu.device, &config);
        let presenter =
            Presenter::new(&gpu.device, format, UVec2::new(config.width, config.height));
        let renderer = Renderer::with_context(gpu);
        let camera = self.fly_camera();
        let mode = render_camera_mode(&mut self.world);
        let watched = watch_list(
            self.options
                .demo
                .as_ref()
                .map(|d| d.to_string_lossy().into_owned())
                .as_deref()
                .or(self.options.scene.as_deref()),
        );
        self.state = Some(State {
            window,
            surface,
            config: config.clone(),
            renderer,
            presenter,
            canvas: Canvas::new(config.width, config.height),
            camera,
            input: Input::default(),
            mode,
            blinn: false,
            solo: None,
            compare: Compare::Off,
            help: false,
            inspection: None,
            press: None,
            cursor: (0.0, 0.0),
            frame: 0,
            last: Instant::now(),
            frame_times: Vec::new(),
            watched,
            reload_error: None,
            screenshots: 0,
            per_mode: Default::default(),
            toggle_pause: false,
        });
        tracing::info!(
            "viewer open in {:.0} ms",
            self.started.elapsed().as_secs_f64() * 1e3
        );
        Ok(())
    }

    /// The fly camera starts at the scene's camera (detached from any parent).
    fn fly_camera(&mut self) -> FlyCamera {
        engine::systems::run_pipeline(&mut self.world);
        let extent = scene_extent(&mut self.world);
        let mut cameras = self.world.query::<(Entity, &Camera)>();
        let Some(camera) = engine::systems::render_camera(cameras.iter(&self.world)) else {
            return FlyCamera::from_transform(
                DVec3::new(0.0, 2.0, 8.0),
                glam::DQuat::IDENTITY,
                extent,
            );
        };
        let global = *self
            .world
            .get::<GlobalTransform>(camera)
            .expect("cameras have transforms");
        self.world.entity_mut(camera).remove::<ChildOf>();
        let (_, rotation, position) = global.affine.to_scale_rotation_translation();
        FlyCamera::from_transform(position, rotation, extent)
    }
}

/// The scene's own shading: the render camera's.
fn render_camera_mode(world: &mut World) -> Shading {
    let mut cameras = world.query::<(Entity, &Camera)>();
    engine::systems::render_camera(cameras.iter(world))
        .and_then(|e| world.get::<Camera>(e))
        .map_or(Shading::default(), |c| c.shading)
}

/// Sets every camera's shading; auto's costs are measured (once per adapter) before its
/// first frame.
fn set_mode(renderer: &mut Renderer, world: &mut World, shading: Shading) -> Result<()> {
    crate::apply_shading(world, shading);
    crate::calibrate_if_auto(renderer, world)
}

fn light_entities(world: &mut World) -> Vec<Entity> {
    let mut out: Vec<Entity> = world
        .query_filtered::<Entity, With<PointLight>>()
        .iter(world)
        .collect();
    out.extend(
        world
            .query_filtered::<Entity, With<DirectionalLight>>()
            .iter(world),
    );
    out.extend(
        world
            .query_filtered::<Entity, With<SpotLight>>()
            .iter(world),
    );
    out.extend(
        world
            .query_filtered::<Entity, With<WarnLight>>()
            .iter(world),
    );
    out.sort();
    out
}

impl State {
    fn size(&self) -> UVec2 {
        UVec2::new(self.config.width, self.config.height)
    }

    /// Puts the fly camera where the scene's camera is (a demo's camera path moved it).
    fn follow_camera(&mut self, world: &mut World) {
        let mut cameras = world.query::<(Entity, &Camera)>();
        if let Some(camera) = engine::systems::render_camera(cameras.iter(world))
            && let Some(t) = world.get::<Transform>(camera)
        {
            let speed = self.camera.speed;
            self.camera = FlyCamera::from_transform(t.translation, t.rotation, 1.0);
            self.camera.speed = speed;
        }
    }

    fn resize(&mut self, width: u32, height: u32) {
        if width == 0 || height == 0 {
            return; // minimised: keep the old configuration and draw nothing
        }
        self.config.width = width;
        self.config.height = height;
        self.surface
            .configure(&self.renderer.gpu.device, &self.config);
        self.presenter
            .resize(&self.renderer.gpu.device, self.size());
        self.canvas = Canvas::new(width, height);
        self.inspection = None;
    }

    /// Applies a key press (the held set is kept for motion).
    fn key(
        &mut self,
        world: &mut World,
        code: KeyCode,
        pressed: bool,
        reload: &mut bool,
        quit: &mut bool,
    ) {
        if pressed {
            self.input.held.insert(code);
        } else {
            self.input.held.remove(&code);
            return;
        }
        match code {
            KeyCode::Digit1 => self.mode = Shading::Fixed(ShadingMode::Phong),
            KeyCode::Digit2 => self.mode = Shading::Fixed(ShadingMode::Gouraud),
            KeyCode::Digit3 => self.mode = Shading::Fixed(ShadingMode::Flat),
            KeyCode::Digit4 => self.mode = Shading::AUTO,
            KeyCode::KeyB => {
                self.blinn = !self.blinn;
                apply_blinn(world, self.blinn);
            }
            KeyCode::KeyL => {
                let lights = light_entities(world);
                self.solo = match self.solo {
                    None if !lights.is_empty() => Some(0),
                    Some(i) if i + 1 < lights.len() => Some(i + 1),
                    _ => None,
                };
                apply_solo(world, self.solo);
            }
            KeyCode::KeyC => {
                self.compare = match self.compare {
                    Compare::Off => Compare::Split,
                    Compare::Split => Compare::HeatMap,
                    Compare::HeatMap => Compare::Off,
                }
            }
            KeyCode::F1 => self.help = !self.help,
            KeyCode::F12 => {
                self.screenshots += 1;
                let path = PathBuf::from(format!("screenshot-{:03}.png", self.screenshots));
                if let Err(e) = self.screenshot(&path) {
                    tracing::error!("screenshot failed: {e:#}");
                }
            }
            KeyCode::KeyR => *reload = true,
            KeyCode::Space => self.toggle_pause = true,
            KeyCode::Escape => *quit = true,
            _ => {}
        }
    }

    fn click(&mut self, world: &mut World, x: u32, y: u32) {
        let size = self.size();
        self.inspection =
            inspect_pixel(world, size, x.min(size.x - 1), y.min(size.y - 1)).map(|i| (x, y, i));
    }

    /// One frame: move, render (twice when comparing), draw the overlay, present.
    fn frame(&mut self, world: &mut World, dt: f64) -> Result<()> {
        self.camera.update(&mut self.input, dt);
        let mut cameras = world.query_filtered::<&mut Transform, With<Camera>>();
        for mut t in cameras.iter_mut(world) {
            t.translation = self.camera.position;
            t.rotation = self.camera.rotation();
            t.scale = DVec3::ONE;
        }
        let size = self.size();
        let (first, second) = match self.compare {
            Compare::Off => (self.mode, None),
            _ => (
                Shading::Fixed(ShadingMode::Phong),
                Some(Shading::Fixed(ShadingMode::Gouraud)),
            ),
        };
        if let Some(second) = second {
            set_mode(&mut self.renderer, world, second)?;
            self.renderer.render_timed(world, size)?;
            let mut encoder = self
                .renderer
                .gpu
                .device
                .create_command_encoder(&Default::default());
            let source = self.renderer.color_texture().expect("just rendered");
            encoder.copy_texture_to_texture(
                source.as_image_copy(),
                self.presenter.frame_b.as_image_copy(),
                source.size(),
            );
            self.renderer.gpu.queue.submit([encoder.finish()]);
        }
        set_mode(&mut self.renderer, world, first)?;
        let timing = self.renderer.render_timed(world, size)?;
        self.frame_times.push(timing.total);
        if self.frame_times.len() > 60 {
            self.frame_times.remove(0);
        }
        self.draw_overlay(world, timing.total);
        self.presenter
            .upload_overlay(&self.renderer.gpu.queue, &self.canvas.pixels);

        let texture = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t)
            | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.surface
                    .configure(&self.renderer.gpu.device, &self.config);
                return Ok(());
            }
            other => {
                tracing::warn!("no surface texture this frame: {other:?}");
                return Ok(());
            }
        };
        let view = texture.texture.create_view(&Default::default());
        let gpu = &self.renderer.gpu;
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        let frame_a = self.renderer.color_texture().expect("just rendered");
        self.presenter.draw(
            &gpu.device,
            &gpu.queue,
            &mut encoder,
            &view,
            frame_a,
            self.compare,
        );
        gpu.queue.submit([encoder.finish()]);
        self.window.pre_present_notify();
        gpu.queue.present(texture);
        self.frame += 1;
        Ok(())
    }

    /// The window's picture (frame and overlay) to a PNG, composed off-screen.
    fn screenshot(&mut self, path: &Path) -> Result<()> {
        let gpu = &self.renderer.gpu;
        let size = self.size();
        let format = wgpu::TextureFormat::Rgba8UnormSrgb;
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
            view_formats: &[],
        });
        let presenter = Presenter::new(&gpu.device, format, size);
        presenter.upload_overlay(&gpu.queue, &self.canvas.pixels);
        let frame_a = self
            .renderer
            .color_texture()
            .context("nothing rendered yet")?;
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        if self.compare != Compare::Off {
            encoder.copy_texture_to_texture(
                self.presenter.frame_b.as_image_copy(),
                presenter.frame_b.as_image_copy(),
                frame_a.size(),
            );
        }
        presenter.draw(
            &gpu.device,
            &gpu.queue,
            &mut encoder,
            &target.create_view(&Default::default()),
            frame_a,
            self.compare,
        );
        let padded = (size.x * 4).div_ceil(256) * 256;
        let buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("screenshot readback"),
            size: (padded * size.y) as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        encoder.copy_texture_to_buffer(
            target.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded),
                    rows_per_image: Some(size.y),
                },
            },
            target.size(),
        );
        gpu.queue.submit([encoder.finish()]);
        buffer.slice(..).map_async(wgpu::MapMode::Read, |_| {});
        gpu.device
            .poll(wgpu::PollType::wait_indefinitely())
            .context("waiting for the screenshot")?;
        let data = buffer
            .slice(..)
            .get_mapped_range()
            .context("mapping the screenshot")?;
        let mut pixels = Vec::with_capacity((size.x * size.y * 4) as usize);
        for row in data.chunks_exact(padded as usize) {
            pixels.extend_from_slice(&row[..(size.x * 4) as usize]);
        }
        drop(data);
        let image =
            image::RgbaImage::from_raw(size.x, size.y, pixels).context("screenshot size")?;
        image
            .save(path)
            .with_context(|| format!("cannot write {}", path.display()))?;
        tracing::info!("screenshot saved to {}", path.display());
        Ok(())
    }

    fn draw_overlay(&mut self, world: &mut World, frame_time: Duration) {
        self.canvas.clear();
        let stats = self.renderer.stats;
        let mean = self.frame_times.iter().sum::<Duration>().as_secs_f64()
            / self.frame_times.len().max(1) as f64;
        let mode = match self.compare {
            Compare::Off => match (self.mode, stats.auto) {
                (Shading::Auto { .. }, Some(a)) => format!(
                    "auto: {} phong, {} gouraud, {} flat",
                    a.objects[0], a.objects[1], a.objects[2]
                ),
                (mode, _) => mode.name().to_string(),
            },
            Compare::Split => "split: phong | gouraud".into(),
            Compare::HeatMap => "heat map |phong - gouraud| x8".into(),
        };
        let lights = match self.solo {
            None => "all".to_string(),
            Some(i) => format!("only #{i}"),
        };
        let mut lines = vec![
            (
                format!(
                    "{:.1} ms  {:.0} fps",
                    frame_time.as_secs_f64() * 1e3,
                    1.0 / mean.max(1e-6)
                ),
                overlay::WHITE,
            ),
            (
                format!(
                    "mode {mode}{}",
                    if self.blinn { ", blinn-phong" } else { "" }
                ),
                overlay::WHITE,
            ),
            (
                format!(
                    "objects {} drawn in {} draw calls, {} culled",
                    stats.objects, stats.draws, stats.culled
                ),
                overlay::GREY,
            ),
            (
                format!(
                    "lights {} ({lights}), {} evaluated",
                    stats.lights, stats.lights_evaluated
                ),
                overlay::GREY,
            ),
            ("F1 help".to_string(), overlay::GREY),
        ];
        if let Some(error) = &self.reload_error {
            lines.push(("reload failed, last good scene kept:".into(), overlay::RED));
            for chunk in error.as_bytes().chunks(70) {
                lines.push((String::from_utf8_lossy(chunk).into_owned(), overlay::RED));
            }
        }
        self.canvas.text_block(8, 8, &lines);
        if self.help {
            let help = [
                "W A S D / arrows  move      Q E  down, up",
                "Shift  faster     wheel  speed   drag  look",
                "1 2 3 4  phong, gouraud, flat, auto",
                "B  blinn-phong",
                "L  lights: all, each alone    C  compare",
                "click  inspect a pixel        F12  screenshot",
                "R  reload                     Esc  quit",
            ];
            let lines: Vec<_> = help
                .iter()
                .map(|l| (l.to_string(), overlay::WHITE))
                .collect();
            let y = self
                .canvas
                .height
                .saturating_sub(lines.len() as u32 * overlay::LINE_HEIGHT + 20);
            self.canvas.text_block(8, y, &lines);
        }
        if let Some((x, y, inspection)) = self.inspection.clone() {
            self.draw_inspection(world, x, y, &inspection);
        }
    }

    fn draw_inspection(&mut self, world: &mut World, x: u32, y: u32, i: &Inspection) {
        let v3 = |v: DVec3| format!("({:.2}, {:.2}, {:.2})", v.x, v.y, v.z);
        let m = &i.material;
        let mut lines = vec![
            (
                format!(
                    "{} at {}",
                    i.name.clone().unwrap_or_else(|| format!("{}", i.entity)),
                    v3(i.position)
                ),
                overlay::WHITE,
            ),
            (
                format!("N {}  V {}", v3(i.normal), v3(i.to_viewer)),
                overlay::GREY,
            ),
            (
                format!("ka {}  kd {}", v3(m.ka.as_dvec3()), v3(m.kd.as_dvec3())),
                overlay::GREY,
            ),
            (
                format!("ks {}  n {}", v3(m.ks.as_dvec3()), m.shininess),
                overlay::GREY,
            ),
            (format!("ka.Ia = {}", v3(i.ambient)), overlay::GREY),
        ];
        for (k, t) in i.lights.iter().enumerate() {
            let kind = t.light.kind.name();
            let b = &t.breakdown;
            lines.push((
                format!(
                    "#{k} {kind}: f_att {:.3}  f_dir {:.3}  share {:.0}%",
                    b.f_att,
                    b.f_dir,
                    t.share * 100.0
                ),
                overlay::YELLOW,
            ));
            lines.push((
                format!("   kd(N.L) {}  ks(R.V)^n {}", v3(b.diffuse), v3(b.specular)),
                overlay::YELLOW,
            ));
        }
        lines.push((format!("I = {}", v3(i.total)), overlay::WHITE));
        // Keep the panel clear of the inspected point: above it if there is room below the
        // stats, else below it, else at the bottom.
        let panel = lines.len() as u32 * overlay::LINE_HEIGHT + 8;
        let height = self.canvas.height;
        let top = if y >= 130 + panel + 24 {
            y - panel - 24
        } else if y + 24 + panel <= height {
            y + 24
        } else {
            height.saturating_sub(panel)
        };
        self.canvas.text_block(8, top, &lines);
        // N, V, and per light L and R, as short lines from the point.
        let Some(project) = projector(world, self.size()) else {
            return;
        };
        let scale = (self.camera.position - i.position).length() * 0.08;
        let origin = (x as f64 + 0.5, y as f64 + 0.5);
        let mut arrow = |dir: DVec3, colour| {
            if let Some(end) = project(i.position + dir * scale) {
                self.canvas.line(origin, end, colour);
            }
        };
        arrow(i.normal, overlay::GREEN);
        arrow(i.to_viewer, overlay::CYAN);
        for t in i.lights.iter().take(4) {
            arrow(t.breakdown.to_light, overlay::YELLOW);
            arrow(t.breakdown.reflected, overlay::MAGENTA);
        }
    }
}

/// World point → window pixel for the render camera, if it is in front.
fn projector(world: &mut World, size: UVec2) -> Option<impl Fn(DVec3) -> Option<(f64, f64)>> {
    let mut q = world.query::<(&Camera, &CameraView)>();
    let view = q.iter(world).find(|(c, _)| c.active).map(|(_, v)| *v)?;
    Some(move |p: DVec3| {
        let c = view.clip_from_world * DVec4::new(p.x, p.y, p.z, 1.0);
        (c.w > 1e-9).then(|| {
            (
                ((c.x / c.w) + 1.0) * 0.5 * size.x as f64,
                (1.0 - c.y / c.w) * 0.5 * size.y as f64,
            )
        })
    })
}

fn apply_blinn(world: &mut World, on: bool) {
    #[derive(Component)]
    struct OriginalSpecular(SpecularModel);
    let entities: Vec<(Entity, Material, Option<SpecularModel>)> = world
        .query::<(Entity, &Material, Option<&OriginalSpecular>)>()
        .iter(world)
        .map(|(e, m, o)| (e, *m, o.map(|o| o.0)))
        .collect();
    for (e, mut m, original) in entities {
        let original = original.unwrap_or(m.specular);
        m.specular = if on {
            SpecularModel::BlinnPhong
        } else {
            original
        };
        world.entity_mut(e).insert((m, OriginalSpecular(original)));
    }
}

fn apply_solo(world: &mut World, solo: Option<usize>) {
    for (i, e) in light_entities(world).into_iter().enumerate() {
        if solo.is_none_or(|s| s == i) {
            world.entity_mut(e).remove::<LightDisabled>();
        } else {
            world.entity_mut(e).insert(LightDisabled);
        }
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
        let (mut reload, mut quit) = (false, false);
        match event {
            WindowEvent::CloseRequested => quit = true,
            WindowEvent::Resized(size) => state.resize(size.width, size.height),
            WindowEvent::ScaleFactorChanged { .. } => {
                let size = state.window.inner_size();
                state.resize(size.width, size.height);
            }
            WindowEvent::KeyboardInput { event, .. } if self.script.is_none() => {
                if let PhysicalKey::Code(code) = event.physical_key
                    && !event.repeat
                {
                    state.key(
                        &mut self.world,
                        code,
                        event.state == ElementState::Pressed,
                        &mut reload,
                        &mut quit,
                    );
                }
            }
            WindowEvent::CursorMoved { position, .. } => {
                let (dx, dy) = (position.x - state.cursor.0, position.y - state.cursor.1);
                state.cursor = (position.x, position.y);
                if let Some((_, moved)) = state.press.as_mut() {
                    *moved += dx.abs() + dy.abs();
                    state.input.look.0 += dx;
                    state.input.look.1 += dy;
                }
            }
            WindowEvent::MouseInput {
                state: button_state,
                button: MouseButton::Left,
                ..
            } if self.script.is_none() => match button_state {
                ElementState::Pressed => state.press = Some((state.cursor, 0.0)),
                ElementState::Released => {
                    if let Some((at, moved)) = state.press.take()
                        && moved < 4.0
                    {
                        state.click(&mut self.world, at.0 as u32, at.1 as u32);
                    }
                }
            },
            WindowEvent::MouseWheel { delta, .. } => {
                state.input.wheel += match delta {
                    MouseScrollDelta::LineDelta(_, y) => y as f64,
                    MouseScrollDelta::PixelDelta(p) => p.y / 40.0,
                };
            }
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.redraw(&mut reload, &mut quit) {
                    self.error = Some(e);
                    quit = true;
                }
            }
            _ => {}
        }
        if reload {
            self.reload();
        }
        if quit {
            event_loop.exit();
        }
    }

    fn about_to_wait(&mut self, _event_loop: &ActiveEventLoop) {
        if let Some(state) = &self.state {
            state.window.request_redraw();
        }
    }
}

impl App {
    fn redraw(&mut self, reload: &mut bool, quit: &mut bool) -> Result<()> {
        let state = self.state.as_mut().expect("a window exists");
        if state.config.width == 0
            || state.config.height == 0
            || state.window.is_minimized() == Some(true)
        {
            return Ok(());
        }
        let now = Instant::now();
        let dt = match &self.script {
            Some(_) => 1.0 / 60.0,
            None => now.duration_since(state.last).as_secs_f64().min(0.1),
        };
        let since = now.duration_since(state.last);
        state.last = now;
        if state.frame > 2 {
            let key = match state.compare {
                Compare::Off => state.mode.name().to_string(),
                Compare::Split => "split".into(),
                Compare::HeatMap => "heat map".into(),
            };
            let entry = state.per_mode.entry(key).or_default();
            entry.0 += 1;
            entry.1 += since;
        }
        let mut screenshots = Vec::new();
        if let Some(script) = &self.script {
            for action in script.at(state.frame) {
                match action {
                    Action::Key(code, key_state) => {
                        let presses: &[bool] = match key_state {
                            KeyState::Down => &[true],
                            KeyState::Up => &[false],
                            KeyState::Press => &[true, false],
                        };
                        for &pressed in presses {
                            state.key(&mut self.world, *code, pressed, reload, quit);
                        }
                    }
                    Action::Drag(dx, dy) => {
                        state.input.look.0 += dx;
                        state.input.look.1 += dy;
                    }
                    Action::Click(x, y) => state.click(&mut self.world, *x, *y),
                    Action::Screenshot(path) => screenshots.push(path.clone()),
                    Action::Quit => *quit = true,
                }
            }
            if state.frame > script.last_frame() {
                *quit = true;
            }
        }
        if let Some(timeline) = &self.timeline {
            let held = &state.input.held;
            let scrub = (held.contains(&KeyCode::ArrowRight) as i32
                - held.contains(&KeyCode::ArrowLeft) as i32) as f64;
            if std::mem::take(&mut state.toggle_pause) {
                self.paused = !self.paused;
            }
            let step = if scrub != 0.0 {
                scrub * 2.0 * dt
            } else if self.paused {
                0.0
            } else {
                dt
            };
            self.demo_time = (self.demo_time + step).rem_euclid(timeline.duration);
            timeline.apply(&mut self.world, self.demo_time);
            if timeline.drives_camera() {
                state.follow_camera(&mut self.world);
            }
        }
        // Hot reload: poll the files twice a second.
        if state.frame.is_multiple_of(30) && state.watched.iter().any(|(f, t)| modified(f) != *t) {
            *reload = true;
        }
        state.frame(&mut self.world, dt)?;
        for path in screenshots {
            state.screenshot(&path)?;
        }
        Ok(())
    }

    /// Reloads the scene; a broken file keeps the last good scene and shows its error.
    fn reload(&mut self) {
        let state = self.state.as_mut().expect("a window exists");
        let demo = self
            .options
            .demo
            .as_ref()
            .map(|d| d.to_string_lossy().into_owned());
        state.watched = watch_list(demo.as_deref().or(self.options.scene.as_deref()));
        let loaded = match &self.options.demo {
            Some(path) => engine::assets::timeline::load(path)
                .map(|(w, t)| (w, Some(t)))
                .map_err(anyhow::Error::from),
            None => load(self.options.scene.as_deref()).map(|w| (w, None)),
        };
        match loaded {
            Ok((world, timeline)) => {
                self.world = world;
                if timeline.is_some() {
                    self.timeline = timeline;
                }
                if let Err(error) = set_mode(&mut state.renderer, &mut self.world, state.mode) {
                    tracing::warn!("reload: keeping the scene's own shading: {error:#}");
                }
                apply_blinn(&mut self.world, state.blinn);
                state.solo = None;
                state.inspection = None;
                state.reload_error = None;
                // Keep walking from where we are.
                tracing::info!("scene reloaded");
            }
            Err(e) => {
                let message = format!("{e:#}");
                tracing::error!("reload failed, keeping the last good scene: {message}");
                state.reload_error = Some(message);
            }
        }
    }
}
