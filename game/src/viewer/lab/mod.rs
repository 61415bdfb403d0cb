//! The lighting lab: a side panel (egui) that edits the scene live and saves it. This file is
//! the egui plumbing (input, layout, painting, the screenshot's copy); what the panel shows
//! and which commands its widgets give is `panel`.
//!
//! It is drawn after the present pass into the window's texture, on the right, so the
//! overlay's statistics (on the left) stay in view; the inspector's readout, whose long
//! lines would run under the panel, moves into it while it is open (its vectors stay drawn
//! at the point). A screenshot leaves
//! it out unless asked (`screenshot FILE with-panel`): the picture is the scene's. For that
//! the panel keeps its last frame's triangles and a second renderer for the screenshot's
//! format (every texture update goes to both). egui blends in gamma space, so it draws into a
//! non-sRGB view of the sRGB targets (its colours are sRGB-encoded already).

mod panel;

use std::path::PathBuf;

use engine::assets::scene_file::SceneFile;
use winit::window::Window;

use super::keys::Command;
pub use panel::Panel;

/// What the file said (kept equal to the World by the edits) and where it is.
pub struct Document {
    pub scene: SceneFile,
    /// None: the embedded default scene, which is saved only to a new path.
    pub path: Option<PathBuf>,
}

/// The width the panel opens at, in points.
const PANEL_WIDTH: f32 = 320.0;

pub struct Lab {
    pub open: bool,
    ctx: egui::Context,
    input: egui_winit::State,
    renderer: egui_wgpu::Renderer,
    /// For screenshots, when their view format is not the window's.
    shot_renderer: Option<egui_wgpu::Renderer>,
    shot_format: wgpu::TextureFormat,
    /// The last frame's panel, for a screenshot that includes it.
    painted: Option<(Vec<egui::ClippedPrimitive>, egui_wgpu::ScreenDescriptor)>,
    /// What the panel shows and remembers between frames (the selection, the last message).
    pub panel: Panel,
    /// Frames drawn with the panel and the CPU time they took in [`Lab::draw`] (layout,
    /// tessellation, uploads, recording), for the summary at exit.
    pub cost: (u32, std::time::Duration),
}

impl Lab {
    /// `format`, `shot_format`: the view formats the panel draws in, in the window and in
    /// screenshots (non-sRGB where the adapter allows: egui blends in gamma space).
    pub fn new(
        window: &Window,
        device: &wgpu::Device,
        format: wgpu::TextureFormat,
        shot_format: wgpu::TextureFormat,
    ) -> Self {
        let ctx = egui::Context::default();
        let input = egui_winit::State::new(
            ctx.clone(),
            egui::ViewportId::ROOT,
            window,
            Some(window.scale_factor() as f32),
            None,
            Some(device.limits().max_texture_dimension_2d as usize),
        );
        let options = egui_wgpu::RendererOptions::default;
        Self {
            open: false,
            renderer: egui_wgpu::Renderer::new(device, format, options()),
            shot_renderer: (format != shot_format)
                .then(|| egui_wgpu::Renderer::new(device, shot_format, options())),
            shot_format,
            ctx,
            input,
            painted: None,
            panel: Panel::default(),
            cost: (0, std::time::Duration::ZERO),
        }
    }

    /// Hands a window event to the panel; whether the panel took it (a click on the panel is
    /// not a click in the scene, a key typed into its text field moves nothing).
    pub fn on_event(&mut self, window: &Window, event: &winit::event::WindowEvent) -> bool {
        if !self.open {
            return false;
        }
        let response = self.input.on_window_event(window, event);
        response.consumed
            || (matches!(event, winit::event::WindowEvent::MouseInput { .. })
                && self.ctx.egui_wants_pointer_input())
    }

    /// Lays the panel out for this frame and draws it over `target`; the commands its widgets
    /// gave. Does nothing while the panel is closed.
    #[expect(
        clippy::too_many_arguments,
        reason = "the frame's parts, each borrowed apart"
    )]
    pub fn draw(
        &mut self,
        window: &Window,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        size: glam::UVec2,
        document: Option<&Document>,
        readout: Option<Vec<(String, [u8; 4])>>,
        motion: &[ModelMotion],
    ) -> Vec<Command> {
        if !self.open {
            self.painted = None;
            return Vec::new();
        }
        let started = std::time::Instant::now();
        let mut commands = Vec::new();
        let raw = self.input.take_egui_input(window);
        let ctx = self.ctx.clone();
        let output = ctx.run_ui(raw, |ui| {
            egui::Panel::right("lighting lab")
                .exact_size(PANEL_WIDTH)
                .show(ui, |ui| {
                    egui::ScrollArea::vertical().show(ui, |ui| {
                        self.panel.contents(
                            ui,
                            document,
                            readout.as_deref(),
                            motion,
                            &mut commands,
                        );
                    });
                });
        });
        self.input
            .handle_platform_output(window, output.platform_output);
        let primitives = self.ctx.tessellate(output.shapes, output.pixels_per_point);
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [size.x, size.y],
            pixels_per_point: output.pixels_per_point,
        };
        let mut textures = output.textures_delta;
        for (id, deltas) in &textures.set {
            for delta in deltas {
                self.renderer.update_texture(device, queue, *id, delta);
                if let Some(r) = self.shot_renderer.as_mut() {
                    r.update_texture(device, queue, *id, delta);
                }
            }
        }
        paint(
            &mut self.renderer,
            device,
            queue,
            encoder,
            target,
            &primitives,
            &screen,
        );
        for id in &textures.free {
            self.renderer.free_texture(id);
            if let Some(r) = self.shot_renderer.as_mut() {
                r.free_texture(id);
            }
        }
        // Applied above (epaint insists that every delta is handled before it is dropped).
        textures.clear();
        self.painted = Some((primitives, screen));
        self.cost.0 += 1;
        self.cost.1 += started.elapsed();
        commands
    }

    /// The view format [`Lab::paint_screenshot`] draws in.
    pub fn shot_format(&self) -> wgpu::TextureFormat {
        self.shot_format
    }

    /// Draws the last frame's panel over a screenshot's `target` (a view in
    /// [`Lab::shot_format`]).
    pub fn paint_screenshot(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
    ) {
        let Some((primitives, screen)) = &self.painted else {
            return;
        };
        let renderer = self.shot_renderer.as_mut().unwrap_or(&mut self.renderer);
        paint(renderer, device, queue, encoder, target, primitives, screen);
    }
}

fn paint(
    renderer: &mut egui_wgpu::Renderer,
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    encoder: &mut wgpu::CommandEncoder,
    target: &wgpu::TextureView,
    primitives: &[egui::ClippedPrimitive],
    screen: &egui_wgpu::ScreenDescriptor,
) {
    let extra = renderer.update_buffers(device, queue, encoder, primitives, screen);
    queue.submit(extra);
    let mut pass = encoder
        .begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("lab panel"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Load,
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        })
        .forget_lifetime();
    renderer.render(&mut pass, primitives, screen);
}

/// What a model of the file plays, for the panel's animation widgets.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelMotion {
    /// The file entity the model is placed under.
    pub name: String,
    /// Each clip's name and duration.
    pub clips: Vec<(String, f64)>,
    pub clip: usize,
    /// The clip's time now, folded by its loop mode.
    pub time: f64,
    pub speed: f64,
    pub playing: bool,
}

/// Every file entity's model that has clips.
pub fn model_motion(world: &mut bevy_ecs::world::World) -> Vec<ModelMotion> {
    use engine::scene::{AnimationClips, AnimationPlayer};
    let Some(file) = world
        .get_resource::<engine::assets::scene_file::FileEntities>()
        .cloned()
    else {
        return Vec::new();
    };
    let mut out: Vec<ModelMotion> = file
        .0
        .iter()
        .filter_map(|(name, &e)| {
            let (clips, player) = (
                world.get::<AnimationClips>(e)?,
                world.get::<AnimationPlayer>(e)?,
            );
            let duration = clips.clips.get(player.clip).map_or(0.0, |c| c.duration);
            Some(ModelMotion {
                name: name.clone(),
                clips: clips
                    .clips
                    .iter()
                    .map(|c| (c.name.clone(), c.duration))
                    .collect(),
                clip: player.clip,
                time: player.mode.clip_time(player.time(), duration),
                speed: player.speed,
                playing: player.playing,
            })
        })
        .collect();
    out.sort_by(|a, b| a.name.cmp(&b.name));
    out
}
