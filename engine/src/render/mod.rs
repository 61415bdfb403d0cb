//! The GPU side: reads the World after the pipeline schedule ran and turns it into a picture.
//!
//! The frame, in order:
//! 1. run the pipeline schedule (transforms, bounds, projection, culling, lights, the draw
//!    list, the shadow views);
//! 2. turn the draw list and the shadow list into GPU structs ([`frame::extract_frame`]);
//! 3. upload meshes not yet on the GPU; fit the shadow atlas and decide which of its layers
//!    to redraw ([`shadow_maps::ShadowMaps::prepare`]);
//! 4. upload this frame's uniforms (view, lights, shadow views, objects) and new textures;
//! 5. record the frame's passes ([`recipe::record_frame`]): the shadow maps that changed, the
//!    opaque pass (depth + the three shading paths), the transparent pass (back to front,
//!    blended), then readback for headless frames (a window presents the colour target
//!    itself).

pub mod bindings;
pub mod calibrate;
pub mod clusters;
pub mod context;
pub mod frame;
pub mod gpu_types;
pub mod mesh_cache;
pub mod passes;
pub mod pipelines;
pub mod recipe;
pub mod shaders;
pub mod shadow_maps;
pub mod targets;

use bevy_ecs::prelude::*;
use glam::UVec2;

use crate::error::EngineError;
use crate::scene::{MeshStore, Msaa, RenderTargetSize, TextureStore};
use crate::systems::{ShadingCosts, run_pipeline};

pub use context::GpuContext;
pub use frame::FrameData;
pub use targets::OutputFormat;

/// Counts of the last frame, for logs, the viewer's overlay and the benchmark.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameStats {
    /// Draw calls: one per instanced batch (one per object with instancing off; a two-sided
    /// transparent object takes two).
    pub draws: usize,
    /// Objects drawn.
    pub objects: usize,
    /// Bytes of view, light and object data uploaded (unchanged data is not).
    pub uploaded_bytes: usize,
    /// Drawable entities the frustum culled.
    pub culled: usize,
    /// Lights in the frame.
    pub lights: usize,
    /// Lights evaluated, summed over the objects drawn (what light culling saves).
    pub lights_evaluated: usize,
    pub triangles: usize,
    /// The light kinds the shader variant was built for (spot and Warn code only if present).
    pub light_kinds: shaders::LightKinds,
    /// What the auto mode chose, when it was on.
    pub auto: Option<crate::scene::AutoSummary>,
    /// Shadow maps the frame's lookups read (those that draw something).
    pub shadow_maps: usize,
    /// Of those, the ones drawn this frame (the rest were kept from earlier frames).
    pub shadow_maps_drawn: usize,
    /// MSAA samples per pixel the frame was drawn with (1: none).
    pub samples: u32,
    /// Light clusters, when the frame used them: how many lights a cluster lists, mean and
    /// largest over the clusters (an upper bound on what a Phong fragment evaluates: it keeps
    /// only those also on its object's list); zero otherwise.
    pub cluster_lights_mean: f64,
    pub cluster_lights_max: u32,
    /// Whether this frame built its clusters (the camera, the size or a light changed).
    pub clusters_rebuilt: bool,
    /// Lights evaluated per shaded Phong fragment, mean and largest, counted exactly on the
    /// CPU when [`Renderer::count_fragment_lights`] is on (it costs a rasterisation of the
    /// frame, so it is off by default).
    pub fragment_lights: Option<crate::reference::overdraw::FragmentLights>,
}

/// Where a frame's time went (wall clock, and GPU time where the adapter has timestamps).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameTiming {
    /// The scene passes on the GPU, from timestamp queries (None where the adapter has none,
    /// and for frames read back to the CPU).
    pub gpu: Option<std::time::Duration>,
    /// The ECS systems of the pipeline schedule.
    pub systems: std::time::Duration,
    /// Systems, extraction, uploads and command recording: everything before the submit.
    pub cpu: std::time::Duration,
    /// The whole frame, from the schedule to the GPU going idle; for a frame left in flight
    /// ([`Renderer::render_submit`]), to the submit (including the wait for the frame before
    /// the last).
    pub total: std::time::Duration,
}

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
    /// Draws every object unlit in a constant colour: the benchmark's floor, the cost of the
    /// same geometry without lighting. Off by default.
    pub unlit: bool,
    /// Draws the shadow debug view instead of the shading paths: the first shadow-casting
    /// light's visibility as grey, a directional light's cascades tinted (red, green, blue,
    /// yellow from the nearest). Off by default.
    pub shadow_debug: bool,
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
    /// Count the lights each Phong fragment evaluates into [`FrameStats::fragment_lights`].
    pub count_fragment_lights: bool,
    /// Pipelines leave out what a draw's material does not use ([`shaders::MaterialVariant`]:
    /// the discard, the texture sample, the back faces' colours); off, every draw uses the
    /// variant with everything in. The picture is the same either way (a test holds it).
    pub material_variants: bool,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            instancing: true,
            unlit: false,
            shadow_debug: false,
            default_msaa: None,
            msaa_override: None,
            clusters: clusters::ClusterMode::default(),
            count_fragment_lights: false,
            material_variants: true,
        }
    }
}

/// Renders a World to an image, without a window.
pub struct Renderer {
    pub gpu: GpuContext,
    bindings: bindings::FrameBindings,
    pipelines: pipelines::ShadingPipelines,
    shadows: shadow_maps::ShadowMaps,
    meshes: mesh_cache::GpuMeshes,
    /// The targets of recent frames, the last frame's last (see [`KEPT_TARGETS`]).
    targets: Vec<targets::Targets>,
    pub stats: FrameStats,
    /// The last frame's draws, in the order recorded (the draw list's order).
    pub drawn: Vec<crate::scene::DrawnItem>,
    /// How it draws: every knob in one value ([`RenderSettings`]).
    pub settings: RenderSettings,
    /// What each shading path costs on this adapter, once [`Renderer::calibrate_auto_shading`]
    /// measured it.
    pub shading_costs: Option<ShadingCosts>,
    /// How long that measurement took.
    pub calibration_time: std::time::Duration,
    cluster_cache: clusters::ClusterCache,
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

/// How a frame ends: waiting for the GPU (headless frames, readback, timing), or submitted and
/// left running (the window's frames).
#[derive(Clone, Copy, PartialEq, Eq)]
enum Ending {
    Wait,
    InFlight,
}

/// Timestamp queries for the scene passes (two per pass) and the buffers that read them back.
struct Timestamps {
    set: wgpu::QuerySet,
    resolved: wgpu::Buffer,
    readback: wgpu::Buffer,
    /// Nanoseconds per timestamp tick.
    period: f64,
}

impl Timestamps {
    const COUNT: u32 = 2 * passes::MAX_TIMED_PASSES;

    fn new(gpu: &GpuContext) -> Option<Self> {
        if !gpu
            .device
            .features()
            .contains(wgpu::Features::TIMESTAMP_QUERY)
        {
            return None;
        }
        let size = Self::COUNT as u64 * 8;
        let buffer = |label, usage| {
            gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage,
                mapped_at_creation: false,
            })
        };
        Some(Self {
            set: gpu.device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("pass timestamps"),
                ty: wgpu::QueryType::Timestamp,
                count: Self::COUNT,
            }),
            resolved: buffer(
                "resolved timestamps",
                wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            ),
            readback: buffer(
                "timestamp readback",
                wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            ),
            period: gpu.queue.get_timestamp_period() as f64,
        })
    }

    /// The summed duration of the first `passes` passes, once the GPU has finished them.
    fn read(&self, device: &wgpu::Device, passes: u32) -> Result<std::time::Duration, EngineError> {
        let slice = self.readback.slice(..);
        slice.map_async(wgpu::MapMode::Read, |_| {});
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| EngineError::Gpu(format!("reading timestamps: {e}")))?;
        let ticks: Vec<u64> = {
            let data = slice
                .get_mapped_range()
                .map_err(|e| EngineError::Gpu(format!("reading timestamps: {e}")))?;
            bytemuck::cast_slice(&data).to_vec()
        };
        self.readback.unmap();
        let total: u64 = ticks
            .chunks_exact(2)
            .take(passes as usize)
            .map(|pair| pair[1].saturating_sub(pair[0]))
            .sum();
        Ok(std::time::Duration::from_nanos(
            (total as f64 * self.period) as u64,
        ))
    }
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

    /// The MSAA sample counts the adapter has for `format` (see [`GpuContext::msaa_counts`]).
    pub fn msaa_counts(&self, format: OutputFormat) -> Vec<u32> {
        self.gpu.msaa_counts(format.texture_format())
    }

    /// The samples per pixel a frame of `world` is drawn with: the override, else the scene's
    /// [`Msaa`], else the default.
    pub fn msaa_for(&self, world: &World) -> Msaa {
        self.asked_msaa(world)
            .or(self.settings.default_msaa)
            .unwrap_or_else(|| Self::adapter_msaa(&self.gpu.info))
    }

    /// The MSAA the override or the scene asks for, if either does.
    fn asked_msaa(&self, world: &World) -> Option<Msaa> {
        self.settings
            .msaa_override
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
        let (_, timing) = self.render_with(world, size, OutputFormat::Srgb8, false, false)?;
        Ok(timing)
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
        let (_, timing) = self.render_frame(
            world,
            size,
            OutputFormat::Srgb8,
            false,
            false,
            Ending::InFlight,
            None,
        )?;
        Ok(timing)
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
        let format = OutputFormat::Srgb8.texture_format();
        let fits = target.format() == format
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
        let (_, timing) = self.render_frame(
            world,
            size,
            OutputFormat::Srgb8,
            false,
            false,
            Ending::InFlight,
            Some(target),
        )?;
        Ok(timing)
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
        let (pixels, _) = self.render_with(world, size, OutputFormat::Linear32, true, true)?;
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
        let (pixels, _) = self.render_with(world, size, format, true, false)?;
        pixels.ok_or_else(|| EngineError::Gpu("the frame produced no image".into()))
    }

    fn render_with(
        &mut self,
        world: &mut World,
        size: UVec2,
        format: OutputFormat,
        read_back: bool,
        visibility: bool,
    ) -> Result<(Option<Vec<u8>>, FrameTiming), EngineError> {
        self.render_frame(
            world,
            size,
            format,
            read_back,
            visibility,
            Ending::Wait,
            None,
        )
    }

    #[expect(
        clippy::too_many_arguments,
        reason = "one private function behind the public entry points, each passing its own few"
    )]
    fn render_frame(
        &mut self,
        world: &mut World,
        size: UVec2,
        format: OutputFormat,
        read_back: bool,
        visibility: bool,
        ending: Ending,
        into: Option<&wgpu::Texture>,
    ) -> Result<(Option<Vec<u8>>, FrameTiming), EngineError> {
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
            _ if visibility => 1,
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
        let started = std::time::Instant::now();
        world.insert_resource(RenderTargetSize(size));
        run_pipeline(world);
        let systems = started.elapsed();
        let mut frame = frame::extract_frame(world)?;
        // The visibility output's entry point is in the shadowed variants only.
        frame.kinds.shadows |= visibility || self.settings.shadow_debug;
        let mut clustered = self.settings.clusters != clusters::ClusterMode::Off
            && !self.settings.unlit
            && !visibility
            && !self.settings.shadow_debug
            && !frame.lights.is_empty()
            // Only Phong fragments read them (per-vertex clusters measured no faster on
            // llvmpipe: docs/PERFORMANCE.md, "Gouraud's vertex cost").
            && (frame.opaque.iter().chain(&frame.transparent)).any(|d| d.mode == crate::lighting::ShadingMode::Phong);
        if clustered {
            let lights = &world.resource::<crate::scene::GatheredLights>().lights;
            let lists = self.cluster_cache.update(frame.cluster_view, lights);
            let object_mean = frame.lights_evaluated as f64 / frame.objects.len().max(1) as f64;
            clustered = self.settings.clusters.uses(lists, object_mean);
            if clustered {
                frame.clusters = lists.to_gpu();
                let grid = lists.grid.expect("built lists have a grid");
                (frame.view.cluster_dims, frame.view.cluster_depth) = clusters::shader_params(grid);
                frame.kinds.clusters = true;
            }
        }
        self.drawn.clear();
        self.drawn
            .extend((frame.opaque.iter().chain(&frame.transparent)).map(|d| {
                crate::scene::DrawnItem {
                    entity: d.entity,
                    mode: d.mode,
                    cull: d.cull,
                }
            }));
        let device = &self.gpu.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        self.meshes.sync(device, world.resource::<MeshStore>());
        self.shadows.prepare(device, &self.gpu.queue, &frame)?;
        self.bindings.upload(
            device,
            &self.gpu.queue,
            &frame,
            world.resource::<TextureStore>(),
            &self.shadows,
        );
        // The last few targets are kept: the benchmark alternates sample counts and formats
        // frame by frame, and allocating 30 MB of targets each time would be timed with them.
        match self
            .targets
            .iter()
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
                self.targets.push(targets::Targets::new(
                    device,
                    size,
                    format,
                    samples,
                    self.gamma_views,
                ));
            }
        }
        let store = world.resource::<MeshStore>();
        let triangles = |draws: &[frame::Draw]| -> usize {
            draws
                .iter()
                .filter_map(|d| store.get(d.mesh))
                .map(|m| m.triangle_count())
                .sum()
        };
        self.stats = FrameStats {
            draws: 0,
            objects: frame.objects.len(),
            uploaded_bytes: self.bindings.uploaded_bytes,
            culled: frame.culled,
            lights: frame.lights.len(),
            lights_evaluated: frame.lights_evaluated,
            triangles: triangles(&frame.opaque) + triangles(&frame.transparent),
            light_kinds: frame.kinds,
            auto: frame.auto,
            shadow_maps: frame.shadow_maps.len(),
            shadow_maps_drawn: 0,
            samples,
            cluster_lights_mean: 0.0,
            cluster_lights_max: 0,
            clusters_rebuilt: clustered && self.cluster_cache.rebuilt,
            fragment_lights: None,
        };
        if clustered {
            (
                self.stats.cluster_lights_mean,
                self.stats.cluster_lights_max,
            ) = self.cluster_cache.lists.mean_and_max();
        }
        if self.settings.count_fragment_lights {
            let lists = clustered.then_some(&self.cluster_cache.lists);
            self.stats.fragment_lights = Some(crate::reference::overdraw::count_fragment_lights(
                world, size, lists,
            )?);
        }

        let kept = self.targets.last().expect("created above");
        let given = into.map(|texture| kept.drawing_into(texture));
        self.last_into_given = given.is_some();
        let mut context = frame::FrameContext {
            device,
            queue: &self.gpu.queue,
            encoder: device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame"),
            }),
            frame: &frame,
            meshes: &self.meshes,
            targets: given.as_ref().unwrap_or(kept),
            bindings: &self.bindings,
            pipelines: &mut self.pipelines,
            instancing: self.settings.instancing,
            material_variants: self.settings.material_variants,
            unlit: self.settings.unlit,
            draw_calls: 0,
            // Timed frames only: reading the timestamps back costs a second wait.
            timestamps: self
                .timestamps
                .as_ref()
                .filter(|_| !read_back && ending == Ending::Wait)
                .map(|t| &t.set),
            timed_passes: 0,
            pixels: None,
            shadows: &self.shadows,
            visibility,
            shadow_debug: self.settings.shadow_debug && !visibility,
        };
        let output = if read_back {
            recipe::FrameOutput::Cpu
        } else {
            recipe::FrameOutput::Gpu
        };
        let result = recipe::record_frame(&mut context, output);
        let frame::FrameContext {
            mut encoder,
            pixels,
            draw_calls,
            timed_passes,
            ..
        } = context;
        self.stats.draws = draw_calls;
        if let Ok(drawn) = result {
            self.stats.shadow_maps_drawn = drawn;
        }
        let timestamps = self
            .timestamps
            .as_ref()
            .filter(|_| !read_back && timed_passes > 0 && ending == Ending::Wait);
        if let Some(t) = timestamps {
            encoder.resolve_query_set(&t.set, 0..2 * timed_passes, &t.resolved, 0);
            encoder.copy_buffer_to_buffer(&t.resolved, 0, &t.readback, 0, t.resolved.size());
        }
        let recorded = started.elapsed();
        match ending {
            Ending::Wait => {
                self.gpu.queue.submit([encoder.finish()]);
                self.in_flight.clear();
                device
                    .poll(wgpu::PollType::wait_indefinitely())
                    .map_err(|e| EngineError::Gpu(format!("waiting for the frame: {e}")))?;
            }
            Ending::InFlight => {
                while self.in_flight.len() > FRAMES_IN_FLIGHT {
                    let oldest = self.in_flight.pop_front().expect("not empty");
                    self.wait_for(oldest)?;
                }
                // Runs finished callbacks and frees what finished frames held, without waiting.
                let _ = device.poll(wgpu::PollType::Poll);
                let submitted = self.gpu.queue.submit([encoder.finish()]);
                self.in_flight.push_back(submitted);
            }
        }
        let finished = started.elapsed();
        if let Some(error) = pollster::block_on(scope.pop()) {
            self.shadows.invalidate();
            return Err(EngineError::Gpu(error.to_string()));
        }
        if result.is_err() {
            self.shadows.invalidate();
        }
        result?;
        let gpu = match timestamps {
            Some(t) => Some(t.read(device, timed_passes)?),
            None => None,
        };
        let timing = FrameTiming {
            gpu,
            systems,
            cpu: recorded,
            total: finished,
        };
        Ok((pixels, timing))
    }
}
