//! The GPU side: reads the World after the pipeline schedule ran and turns it into a picture.
//!
//! The frame, in order:
//! 1. run the pipeline schedule (transforms, bounds, projection, culling, lights, the draw
//!    list, the shadow views);
//! 2. turn the draw list and the shadow list into GPU structs ([`extract::extract_frame`]);
//! 3. upload meshes not yet on the GPU; fit the shadow atlas and decide which of its layers
//!    to redraw ([`shadow_maps::ShadowMaps::prepare`]);
//! 4. upload this frame's uniforms (view, lights, shadow views, objects) and new textures;
//! 5. record the frame's passes ([`recipe::record_frame`]): the shadow maps that changed, the
//!    opaque pass (depth + the three shading paths), the transparent pass (back to front,
//!    blended), then readback for headless frames (a window presents the colour target
//!    itself).

pub mod bindings;
pub mod calibrate;
pub mod context;
pub mod extract;
pub mod formats;
pub mod gpu_types;
pub mod mesh_cache;
pub mod mirror;
pub mod passes;
pub mod pipelines;
pub mod probes;
pub mod recipe;
pub mod request;
pub mod shaders;
pub mod shadow_maps;
pub mod stats;
pub mod targets;
pub mod timestamps;

use bevy_ecs::prelude::*;
use glam::UVec2;

use crate::error::EngineError;
use crate::scene::{DrawList, MeshStore, Msaa, RenderTargetSize, TextureStore};
use crate::systems::{ShadingCosts, run_pipeline};
use timestamps::Timestamps;

pub use crate::systems::clusters::{self, ClusterMode};
pub use context::GpuContext;
pub use extract::FrameData;
pub use formats::OutputFormat;
pub use request::{FrameContent, FrameEnd, FrameRequest};
pub use stats::{FrameResult, FrameStats, FrameTiming};

/// Frames a window may have submitted and unfinished when it submits the next
/// ([`Renderer::render_submit`]): one, so that the CPU's work on frame n+1 overlaps the GPU's
/// frame n while the queue never holds more than two frames (latency and memory stay bounded).
pub const FRAMES_IN_FLIGHT: usize = 1;

/// How many sets of targets (size, format, samples) the renderer keeps.
const KEPT_TARGETS: usize = 4;

/// How the renderer draws, apart from what the World holds: every knob in one value, so that
/// a caller (the benchmark, a test harness) sets or restores all of them at once, and a frame
/// never depends on which knob an earlier caller left turned. `Default` is a new renderer's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    /// Objects sharing a mesh, material texture, shading mode and culling are drawn instanced
    /// (on by default; off draws each object with its own call, for comparison).
    pub instancing: bool,
    /// MSAA for scenes that do not set it (no [`Msaa`] resource); None: the adapter's own
    /// ([`Renderer::adapter_msaa`]).
    pub default_msaa: Option<Msaa>,
    /// MSAA for every scene, over what the scene sets (the command line's `--msaa`, the
    /// viewer's key).
    pub msaa_override: Option<Msaa>,
    /// Whether Phong fragments evaluate only their light cluster's lights
    /// (render/clusters.rs): by default where that cuts the lists enough to pay; the
    /// benchmark measures off, on and the default.
    pub clusters: clusters::ClusterMode,
    /// Pipelines leave out what a draw's material does not use ([`shaders::MaterialVariant`]:
    /// the discard, the texture sample, the back faces' colours); off, every draw uses the
    /// variant with everything in. The picture is the same either way (a test holds it).
    pub material_variants: bool,
    /// Draw the environment probes' cube maps on every frame, not only when what they show
    /// changed (off by default): what a probe costs when it is never kept, for the benchmark.
    pub probes_every_frame: bool,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            instancing: true,
            default_msaa: None,
            msaa_override: None,
            clusters: clusters::ClusterMode::default(),
            material_variants: true,
            probes_every_frame: false,
        }
    }
}

/// Renders a World to an image, without a window. Open one and keep it: a device and its
/// pipelines cost seconds on a CPU rasteriser, and one renderer serves many worlds.
///
/// ```no_run
/// use engine::render::Renderer;
///
/// let mut renderer = Renderer::new_headless()?; // WGPU_BACKEND=vulkan|gl picks the backend
/// let mut world = engine::scenes::default_scene();
/// let image = renderer.render(&mut world, glam::UVec2::new(640, 360))?;
/// image.save("default.png")?;
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct Renderer {
    pub gpu: GpuContext,
    bindings: bindings::FrameBindings,
    pipelines: pipelines::ShadingPipelines,
    shadows: shadow_maps::ShadowMaps,
    meshes: mesh_cache::GpuMeshes,
    /// The targets of recent frames, the last frame's last (see [`KEPT_TARGETS`]).
    targets: Vec<targets::Targets>,
    pub stats: FrameStats,
    /// The last frame's items, recorded as the passes recorded their draw calls.
    pub drawn: Vec<crate::scene::DrawRecord>,
    /// How it draws: every knob in one value ([`RenderSettings`]).
    pub settings: RenderSettings,
    /// What each shading path costs on this adapter, once [`Renderer::calibrate_auto_shading`]
    /// measured it.
    pub shading_costs: Option<ShadingCosts>,
    /// How long that measurement took.
    pub calibration_time: std::time::Duration,
    cluster_cache: clusters::ClusterCache,
    /// The last frame's objects, so that the next makes only the changed ones anew.
    object_cache: extract::ObjectCache,
    /// Whether the adapter can view the sRGB target as plain bytes ([`Renderer::colour_gamma_view`]).
    gamma_views: bool,
    /// The last frame was drawn into a texture the caller gave
    /// ([`Renderer::render_submit_into`]), not into the renderer's own target.
    last_into_given: bool,
    timestamps: Option<Timestamps>,
    /// The submissions of frames left in flight, the last one last (at most
    /// [`FRAMES_IN_FLIGHT`]).
    in_flight: std::collections::VecDeque<wgpu::SubmissionIndex>,
}

impl Renderer {
    /// Opens the best adapter (see [`GpuContext::new_headless`]).
    pub fn new_headless() -> Result<Self, EngineError> {
        Ok(Self::with_context(GpuContext::new_headless()?))
    }

    /// The headless frame: the opaque pass, the transparent pass, then readback.
    pub fn with_context(gpu: GpuContext) -> Self {
        let shadows = shadow_maps::ShadowMaps::new(&gpu.device);
        Self {
            timestamps: Timestamps::new(&gpu),
            bindings: bindings::FrameBindings::new(&gpu.device, &gpu.queue, &shadows),
            shadows,
            pipelines: Default::default(),
            meshes: Default::default(),
            targets: Vec::new(),
            stats: FrameStats::default(),
            drawn: Vec::new(),
            settings: RenderSettings::default(),
            shading_costs: None,
            calibration_time: std::time::Duration::ZERO,
            cluster_cache: Default::default(),
            object_cache: Default::default(),
            gamma_views: gpu
                .adapter
                .get_downlevel_capabilities()
                .flags
                .contains(wgpu::DownlevelFlags::VIEW_FORMATS),
            last_into_given: false,
            in_flight: Default::default(),
            gpu,
        }
    }

    /// The MSAA a scene gets when it asks for none: 4× on a hardware GPU, where the samples
    /// are tested and resolved by fixed-function units for a few per cent of a frame, and
    /// off on a CPU rasteriser (llvmpipe, lavapipe), where each sample is tested in software:
    /// measured on the spheres scene at 1280×720 (docs/PERFORMANCE.md "MSAA"), 4× costs
    /// there far more than a frame of headroom.
    pub fn adapter_msaa(info: &wgpu::AdapterInfo) -> Msaa {
        match info.device_type {
            wgpu::DeviceType::Cpu => Msaa::OFF,
            _ => Msaa::new(4).expect("a known count"),
        }
    }

    /// The light clusters the last frame's Phong fragments read, when it used them (what
    /// `reference::overdraw::count_fragment_lights` needs to count the lights they evaluate).
    pub fn cluster_lists(&self) -> Option<&clusters::ClusterLists> {
        self.stats.clustered.then_some(&self.cluster_cache.lists)
    }

    /// The MSAA sample counts the adapter has for `format` (see [`GpuContext::msaa_counts`]).
    pub fn msaa_counts(&self, format: OutputFormat) -> Vec<u32> {
        self.gpu.msaa_counts(format.texture_format())
    }

    /// The samples per pixel a frame of `world` is drawn with: the override, else the view's
    /// (`ViewSettings::msaa`), else the scene's [`Msaa`], else the default.
    pub fn msaa_for(&self, world: &World) -> Msaa {
        self.asked_msaa(world)
            .or(self.settings.default_msaa)
            .unwrap_or_else(|| Self::adapter_msaa(&self.gpu.info))
    }

    /// The MSAA the override or the scene asks for, if either does.
    fn asked_msaa(&self, world: &World) -> Option<Msaa> {
        let view = world.get_resource::<crate::scene::ViewSettings>();
        (self.settings.msaa_override)
            .or_else(|| view.and_then(|v| v.msaa))
            .or_else(|| world.get_resource::<Msaa>().copied())
    }

    /// The colour target of the last frame (Rgba8UnormSrgb after [`Renderer::render_timed`]),
    /// for a window to present. None when the last frame was drawn into a texture the caller
    /// gave ([`Renderer::render_submit_into`]): the frame is there.
    pub fn colour_texture(&self) -> Option<&wgpu::Texture> {
        self.targets
            .last()
            .filter(|_| !self.last_into_given)
            .map(|t| &t.colour)
    }

    /// The last frame's sRGB picture viewed as plain `Rgba8Unorm`: its bytes as they are, for
    /// a window to copy without decoding and encoding each pixel. None where the adapter cannot
    /// reinterpret views (GL) or the last frame was not sRGB.
    pub fn colour_gamma_view(&self) -> Option<wgpu::TextureView> {
        let target = self.targets.last().filter(|_| !self.last_into_given)?;
        (self.gamma_views && target.format == OutputFormat::Srgb8).then(|| {
            target.colour.create_view(&wgpu::TextureViewDescriptor {
                format: Some(wgpu::TextureFormat::Rgba8Unorm),
                ..Default::default()
            })
        })
    }

    /// How many pipeline variants the scenes rendered so far needed.
    pub fn pipelines_compiled(&self) -> usize {
        self.pipelines.compiled()
    }

    /// Checks a target size against the adapter's limits.
    pub fn check_size(&self, size: UVec2) -> Result<(), EngineError> {
        let max = self.gpu.device.limits().max_texture_dimension_2d;
        if size.x == 0 || size.y == 0 || size.x > max || size.y > max {
            return Err(EngineError::InvalidSize {
                width: size.x,
                height: size.y,
                max,
            });
        }
        Ok(())
    }

    /// Runs the pipeline schedule on `world` and renders its active camera at `size`, as the
    /// 8-bit sRGB picture a screen or PNG shows.
    pub fn render(
        &mut self,
        world: &mut World,
        size: UVec2,
    ) -> Result<image::RgbaImage, EngineError> {
        let pixels = self.render_pixels(world, size, OutputFormat::Srgb8)?;
        Ok(image::RgbaImage::from_raw(size.x, size.y, pixels)
            .expect("readback has the target's size"))
    }

    /// Like [`Renderer::render`], but returns the linear colour as the shaders computed it
    /// (f32, before 8-bit quantisation): what accuracy measurements compare. Transparent
    /// objects cannot be shown this way (an integer target does not blend): an error.
    pub fn render_linear(
        &mut self,
        world: &mut World,
        size: UVec2,
    ) -> Result<Vec<glam::Vec4>, EngineError> {
        let pixels = self.render_pixels(world, size, OutputFormat::Linear32)?;
        Ok(bytemuck::cast_slice::<u8, f32>(&pixels)
            .chunks_exact(4)
            .map(glam::Vec4::from_slice)
            .collect())
    }

    /// Renders a frame and leaves it on the GPU, waiting until the GPU is done: for timing.
    /// The returned figures split the frame into its CPU and GPU parts.
    pub fn render_timed(
        &mut self,
        world: &mut World,
        size: UVec2,
    ) -> Result<FrameTiming, EngineError> {
        let request = FrameRequest::new(size, OutputFormat::Srgb8, FrameEnd::Waited);
        Ok(self.render_request(world, &request)?.timing)
    }

    /// Renders a frame and submits it without waiting for the GPU: the window's frame, whose
    /// present pass and the CPU's next frame then overlap it. Before it submits, it waits
    /// until at most [`FRAMES_IN_FLIGHT`] earlier frames are unfinished. Validation errors are
    /// still reported (wgpu validates as commands are recorded and submitted, so the error
    /// scope is popped at the submit); GPU timestamps are not read (that would wait).
    /// Anything submitted afterwards on the same queue (a screenshot's copy, a readback)
    /// sees this frame's finished picture.
    ///
    /// Rejected: waiting for the previous frame at the start of this one (what "one in
    /// flight" first suggests): the CPU part of this frame would then never overlap anything.
    pub fn render_submit(
        &mut self,
        world: &mut World,
        size: UVec2,
    ) -> Result<FrameTiming, EngineError> {
        let request = FrameRequest::new(size, OutputFormat::Srgb8, FrameEnd::InFlight);
        Ok(self.render_request(world, &request)?.timing)
    }

    /// [`Renderer::render_submit`] drawn straight into `target` (a window's texture, say)
    /// instead of the renderer's own colour target: what a window whose texture has the
    /// frame's own format (`Rgba8UnormSrgb`) and size shows without copying the frame, which
    /// costs a copy and a full-window draw on a CPU rasteriser. The pixels are those
    /// [`Renderer::render`] reads back: the same passes into a texture of the same format.
    /// Afterwards [`Renderer::colour_texture`] is None until a frame is drawn into the
    /// renderer's own target again.
    pub fn render_submit_into(
        &mut self,
        world: &mut World,
        size: UVec2,
        target: &wgpu::Texture,
    ) -> Result<FrameTiming, EngineError> {
        let request = FrameRequest::new(size, OutputFormat::Srgb8, FrameEnd::InFlightInto(target));
        Ok(self.render_request(world, &request)?.timing)
    }

    /// Waits until every frame left in flight has finished (e.g. before timing something
    /// else).
    pub fn finish_frames(&mut self) -> Result<(), EngineError> {
        if let Some(last) = self.in_flight.pop_back() {
            self.in_flight.clear();
            self.wait_for(last)?;
        }
        Ok(())
    }

    /// Counts `submission` (the window's present, say) as part of the last frame left in
    /// flight, so that waiting for that frame waits for it too.
    pub fn extend_frame(&mut self, submission: wgpu::SubmissionIndex) {
        if let Some(last) = self.in_flight.back_mut() {
            *last = submission;
        }
    }

    fn wait_for(&self, submission: wgpu::SubmissionIndex) -> Result<(), EngineError> {
        self.gpu
            .device
            .poll(wgpu::PollType::Wait {
                submission_index: Some(submission),
                timeout: None,
            })
            .map(|_| ())
            .map_err(|e| EngineError::Gpu(format!("waiting for an earlier frame: {e}")))
    }

    /// The visibility S of the frame's first four shadow-casting lights (in the order of the
    /// gathered lights) at each pixel's opaque surface, as the Phong path computes it: one
    /// per channel, 1 where a light has no shadow or nothing is drawn. What
    /// [`crate::metrics::shadow_figures`] compares with the reference's exact visibility.
    pub fn render_visibility(
        &mut self,
        world: &mut World,
        size: UVec2,
    ) -> Result<Vec<glam::Vec4>, EngineError> {
        let request = FrameRequest::new(size, OutputFormat::Linear32, FrameEnd::ReadBack)
            .showing(FrameContent::Visibility);
        let pixels = self.render_request(world, &request)?.pixels;
        let pixels =
            pixels.ok_or_else(|| EngineError::Gpu("the frame produced no image".into()))?;
        Ok(bytemuck::cast_slice::<u8, f32>(&pixels)
            .chunks_exact(4)
            .map(glam::Vec4::from_slice)
            .collect())
    }

    fn render_pixels(
        &mut self,
        world: &mut World,
        size: UVec2,
        format: OutputFormat,
    ) -> Result<Vec<u8>, EngineError> {
        let request = FrameRequest::new(size, format, FrameEnd::ReadBack);
        let pixels = self.render_request(world, &request)?.pixels;
        pixels.ok_or_else(|| EngineError::Gpu("the frame produced no image".into()))
    }

    /// Runs the pipeline schedule on `world` and draws the frame `request` asks for: every
    /// entry point above is one request.
    pub fn render_request(
        &mut self,
        world: &mut World,
        request: &FrameRequest<'_>,
    ) -> Result<FrameResult, EngineError> {
        let samples = self.check_request(world, request)?;
        let started = std::time::Instant::now();
        world.insert_resource(RenderTargetSize(request.size));
        run_pipeline(world);
        let systems = started.elapsed();
        if self.settings.probes_every_frame {
            self.object_cache.probes_drawn = None;
        }
        let mut frame = extract::extract_frame_with(world, &mut self.object_cache)?;
        let world = &*world;
        let list = world.resource::<DrawList>();
        // The visibility output's entry point is in the shadowed variants only.
        frame.kinds.shadows |= request.content.needs_shadow_variants();
        let clustered = self.cluster(&mut frame, world, list, request.content);
        let scope = self
            .gpu
            .device
            .push_error_scope(wgpu::ErrorFilter::Validation);
        let uploaded = self.upload(world, &frame);
        if uploaded.is_ok() {
            self.keep_targets(request.size, request.format, samples);
            self.stats = FrameStats::of(&frame, list, world.resource::<MeshStore>(), samples);
            self.stats.uploaded_bytes = self.bindings.uploaded_bytes;
            self.stats.uploaded_object_bytes = self.bindings.uploaded_object_bytes;
            self.stats.clusters_rebuilt = clustered && self.cluster_cache.rebuilt;
            self.stats.clustered = clustered;
            if clustered {
                (
                    self.stats.cluster_lights_mean,
                    self.stats.cluster_lights_max,
                ) = self.cluster_cache.lists.mean_and_max();
            }
        }
        let surroundings = &world
            .resource::<crate::scene::EnvironmentProbes>()
            .surroundings;
        let recorded =
            uploaded.and_then(|()| self.record_and_submit(&frame, list, surroundings, request));
        // Probes extracted to be drawn but not drawn (a frame that is not the lit picture, or
        // one that failed) are drawn on the next frame that is.
        if frame.probes.redraw.is_some() && self.stats.probe_faces_drawn == 0 {
            self.object_cache.probes_drawn = None;
        }
        self.object_cache.keep(&mut frame);
        let finished = started.elapsed();
        if let Some(error) = pollster::block_on(scope.pop()) {
            self.shadows.invalidate();
            self.object_cache.probes_drawn = None;
            return Err(EngineError::Gpu(error.to_string()));
        }
        let (pixels, timed_passes, cpu) = recorded.inspect_err(|_| {
            self.shadows.invalidate();
            self.object_cache.probes_drawn = None;
        })?;
        let timing = FrameTiming {
            gpu: self.read_timestamps(request.end, timed_passes)?,
            systems,
            cpu: cpu - started,
            total: finished,
        };
        Ok(FrameResult { pixels, timing })
    }

    /// The refusals made before any work: a texture to draw into that does not fit, a size
    /// or format the adapter cannot draw, MSAA past the memory limit or the adapter's counts.
    /// Returns the samples per pixel the frame is drawn with.
    fn check_request(&self, world: &World, request: &FrameRequest<'_>) -> Result<u32, EngineError> {
        let FrameRequest {
            size,
            format,
            content,
            end,
        } = *request;
        if let FrameEnd::InFlightInto(target) = end {
            let wanted = format.texture_format();
            let fits = target.format() == wanted
                && target.width() == size.x
                && target.height() == size.y
                && target.sample_count() == 1
                && target
                    .usage()
                    .contains(wgpu::TextureUsages::RENDER_ATTACHMENT);
            if !fits {
                return Err(EngineError::Unsupported(format!(
                    "a frame of {}×{} cannot be drawn into a {:?} texture of {}×{} with {:?}",
                    size.x,
                    size.y,
                    target.format(),
                    target.width(),
                    target.height(),
                    target.usage()
                )));
            }
        }
        self.check_size(size)?;
        if !self.gpu.can_render_to(format.texture_format()) {
            return Err(EngineError::Unsupported(format!(
                "{} cannot render to {:?}",
                self.gpu.describe(),
                format.texture_format()
            )));
        }
        // The visibility output compares each pixel's centre with exact rays: one sample. The
        // linear measurement target takes MSAA only when asked (the override or the scene),
        // never from the adapter's default, so that a measurement means the same everywhere.
        let samples = match format {
            _ if content == FrameContent::Visibility => 1,
            OutputFormat::Linear32 => self.asked_msaa(world).unwrap_or(Msaa::OFF).samples(),
            OutputFormat::Srgb8 => self.msaa_for(world).samples(),
        };
        if samples > 1 {
            // The multisampled colour and depth, checked before they are allocated.
            let bytes = size.x as u64
                * size.y as u64
                * samples as u64
                * (format.bytes_per_pixel() as u64 + 4);
            let limit = crate::limits::MAX_FRAME_BYTES;
            if bytes >= limit {
                return Err(EngineError::Unsupported(format!(
                    "{samples}× MSAA at {}x{} needs {} MiB of multisampled targets; the limit is {} MiB",
                    size.x,
                    size.y,
                    bytes >> 20,
                    limit >> 20
                )));
            }
            let counts = self.msaa_counts(format);
            if !counts.contains(&samples) {
                return Err(EngineError::Unsupported(format!(
                    "{} cannot draw {samples}× MSAA into {:?}: it has {counts:?} samples per pixel",
                    self.gpu.describe(),
                    format.texture_format()
                )));
            }
        }
        Ok(samples)
    }

    /// Cuts the frame's light clusters when the settings and the frame call for them (and
    /// they cut the lists enough, for the default mode); returns whether the frame uses them.
    fn cluster(
        &mut self,
        frame: &mut FrameData,
        world: &World,
        list: &DrawList,
        content: FrameContent,
    ) -> bool {
        let wanted = self.settings.clusters != clusters::ClusterMode::Off
            && content.is_lit()
            && !frame.lights.is_empty()
            // Only Phong fragments read them (per-vertex clusters measured no faster:
            // docs/PERFORMANCE.md, "Gouraud's vertex cost").
            && list.items.iter().any(|item| item.mode == crate::lighting::ShadingMode::Phong);
        if !wanted {
            return false;
        }
        let lights = &world.resource::<crate::scene::GatheredLights>().lights;
        let lists = self.cluster_cache.update(frame.cluster_view, lights);
        let object_mean = frame.lights_evaluated as f64 / frame.objects.len().max(1) as f64;
        if !self.settings.clusters.uses(lists, object_mean) {
            return false;
        }
        frame.clusters = lists.to_gpu();
        let grid = lists.grid.expect("built lists have a grid");
        (frame.view.cluster_dims, frame.view.cluster_depth) = clusters::shader_params(grid);
        frame.kinds.clusters = true;
        true
    }

    /// The frame's meshes, shadow maps, buffers and textures onto the GPU.
    fn upload(&mut self, world: &World, frame: &FrameData) -> Result<(), EngineError> {
        let (device, queue) = (&self.gpu.device, &self.gpu.queue);
        self.meshes
            .sync(device, queue, world.resource::<MeshStore>());
        self.shadows.prepare(device, queue, frame)?;
        let textures = world.resource::<TextureStore>();
        self.bindings
            .upload(device, queue, frame, textures, &self.shadows);
        Ok(())
    }

    /// Makes the targets of `size`, `format` and `samples` the last of the kept ones (the
    /// benchmark alternates sample counts and formats frame by frame, and allocating 30 MB of
    /// targets each time would be timed with them).
    fn keep_targets(&mut self, size: UVec2, format: OutputFormat, samples: u32) {
        match (self.targets.iter())
            .position(|t| t.size == size && t.format == format && t.samples == samples)
        {
            Some(i) => {
                let kept = self.targets.remove(i);
                self.targets.push(kept);
            }
            None => {
                if self.targets.len() >= KEPT_TARGETS {
                    self.targets.remove(0);
                }
                let device = &self.gpu.device;
                let targets =
                    targets::Targets::new(device, size, format, samples, self.gamma_views);
                self.targets.push(targets);
            }
        }
    }

    /// Records the frame's passes and submits them, waiting or leaving the frame in flight as
    /// the request ends. Returns the pixels read back, the passes timed and when recording
    /// ended.
    fn record_and_submit(
        &mut self,
        frame: &FrameData,
        list: &DrawList,
        surroundings: &DrawList,
        request: &FrameRequest<'_>,
    ) -> Result<(Option<Vec<u8>>, u32, std::time::Instant), EngineError> {
        let device = &self.gpu.device;
        let kept = self.targets.last().expect("kept before recording");
        let into = match request.end {
            FrameEnd::InFlightInto(texture) => Some(kept.drawing_into(texture)),
            _ => None,
        };
        self.last_into_given = into.is_some();
        // Timed frames only: reading the timestamps back costs a second wait.
        let timed = matches!(request.end, FrameEnd::Waited);
        let mut context = passes::FrameContext {
            device,
            queue: &self.gpu.queue,
            encoder: device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame"),
            }),
            frame,
            list,
            surroundings,
            meshes: &self.meshes,
            targets: into.as_ref().unwrap_or(kept),
            bindings: &self.bindings,
            pipelines: &mut self.pipelines,
            instancing: self.settings.instancing,
            material_variants: self.settings.material_variants,
            content: request.content,
            draw_calls: 0,
            drawn: Vec::new(),
            timestamps: self.timestamps.as_ref().filter(|_| timed).map(|t| &t.set),
            timed_passes: 0,
            pixels: None,
            shadows: &self.shadows,
            probe_faces_drawn: 0,
        };
        let output = match request.end.reads_back() {
            true => recipe::FrameOutput::Cpu,
            false => recipe::FrameOutput::Gpu,
        };
        let result = recipe::record_frame(&mut context, output);
        let passes::FrameContext {
            mut encoder,
            pixels,
            draw_calls,
            drawn,
            timed_passes,
            probe_faces_drawn,
            ..
        } = context;
        self.stats.draws = draw_calls;
        self.stats.probe_faces_drawn = probe_faces_drawn;
        self.drawn = drawn;
        self.stats.shadow_maps_drawn = result?;
        if let Some(t) = self
            .timestamps
            .as_ref()
            .filter(|_| timed && timed_passes > 0)
        {
            encoder.resolve_query_set(&t.set, 0..2 * timed_passes, &t.resolved, 0);
            encoder.copy_buffer_to_buffer(&t.resolved, 0, &t.readback, 0, t.resolved.size());
        }
        let recorded = std::time::Instant::now();
        if request.end.waits() {
            self.gpu.queue.submit([encoder.finish()]);
            self.in_flight.clear();
            device
                .poll(wgpu::PollType::wait_indefinitely())
                .map_err(|e| EngineError::Gpu(format!("waiting for the frame: {e}")))?;
        } else {
            while self.in_flight.len() > FRAMES_IN_FLIGHT {
                let oldest = self.in_flight.pop_front().expect("not empty");
                self.wait_for(oldest)?;
            }
            // Runs finished callbacks and frees what finished frames held, without waiting.
            let _ = device.poll(wgpu::PollType::Poll);
            let submitted = self.gpu.queue.submit([encoder.finish()]);
            self.in_flight.push_back(submitted);
        }
        Ok((pixels, timed_passes, recorded))
    }

    /// The GPU time of a timed frame's scene passes, where the adapter has timestamps.
    fn read_timestamps(
        &self,
        end: FrameEnd<'_>,
        timed_passes: u32,
    ) -> Result<Option<std::time::Duration>, EngineError> {
        match self.timestamps.as_ref() {
            Some(t) if matches!(end, FrameEnd::Waited) && timed_passes > 0 => {
                t.read(&self.gpu.device, timed_passes).map(Some)
            }
            _ => Ok(None),
        }
    }
}
