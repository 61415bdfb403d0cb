//! Extraction: what the GPU needs this frame, read from the World after the schedule ran:
//! the draw list turned into GPU structs. The render side never owns scene state, and it
//! decides nothing about what is drawn: the draw-list stage did.

use bevy_ecs::prelude::*;
use glam::{DMat4, UVec2, Vec3};

use crate::EngineError;
use crate::lighting::ShadingMode;
use crate::render::bindings::FrameBindings;
use crate::render::gpu_types::{LightRaw, ObjectRaw, ViewRaw};
use crate::render::mesh_cache::GpuMeshes;
use crate::render::pipelines::ShadingPipelines;
use crate::render::shaders::LightKinds;
use crate::render::targets::Targets;
use crate::scene::{
    AmbientLight, AutoSummary, ClearColour, Cull, DrawItem, DrawList, GatheredLights, MeshHandle,
    RenderTargetSize, TextureHandle,
};
use crate::systems::{RenderView, render_view};

/// One object to draw (drawing merges runs of them into instanced [`Batch`]es).
#[derive(Clone, Copy, Debug)]
pub struct Draw {
    pub entity: Entity,
    pub mesh: MeshHandle,
    pub mode: ShadingMode,
    /// Index into [`FrameData::objects`].
    pub object: u32,
    pub texture: Option<TextureHandle>,
    pub cull: Cull,
    /// Distance along the view axis to the object's bounds centre (transparent ordering).
    pub view_depth: f64,
}

impl Draw {
    /// What must be equal for two draws to share one instanced draw call (the same as
    /// [`DrawItem::state`]).
    fn state(&self) -> (ShadingMode, Cull, Option<TextureHandle>, MeshHandle) {
        (self.mode, self.cull, self.texture, self.mesh)
    }
}

/// One draw call: `instances` are consecutive indices into [`FrameData::objects`], all with
/// the same mesh, shading mode, texture and face culling.
#[derive(Clone, Debug, PartialEq)]
pub struct Batch {
    pub mesh: MeshHandle,
    pub mode: ShadingMode,
    pub texture: Option<TextureHandle>,
    pub cull: Cull,
    pub instances: std::ops::Range<u32>,
}

/// Merges runs of draws that share their state and have consecutive objects into instanced
/// batches, keeping the draws' order (within an instanced draw, instances are drawn in
/// order, so blending order survives). `instancing: false` gives one batch per draw.
pub fn batches(draws: &[Draw], instancing: bool) -> Vec<Batch> {
    let mut out: Vec<Batch> = Vec::new();
    for draw in draws {
        if let Some(last) = out.last_mut()
            && instancing
            && (last.mode, last.cull, last.texture, last.mesh) == draw.state()
            && last.instances.end == draw.object
        {
            last.instances.end += 1;
            continue;
        }
        out.push(Batch {
            mesh: draw.mesh,
            mode: draw.mode,
            texture: draw.texture,
            cull: draw.cull,
            instances: draw.object..draw.object + 1,
        });
    }
    out
}

/// Everything the passes read about the scene for one frame: the [`DrawList`] turned
/// into camera-relative GPU structs.
#[derive(Clone, Debug)]
pub struct FrameData {
    pub size: UVec2,
    pub camera: Entity,
    pub view: ViewRaw,
    pub lights: Vec<LightRaw>,
    /// The kinds of light present: selects the shader variant.
    pub kinds: LightKinds,
    /// Per-object data in draw order (the draw list's object numbers): the opaque objects
    /// first, so that draws sharing a state have consecutive objects.
    pub objects: Vec<ObjectRaw>,
    /// The draw list's opaque items: sorted by mode, culling, texture, mesh, then entity.
    pub opaque: Vec<Draw>,
    /// The draw list's transparent items: back to front; a two-sided object twice.
    pub transparent: Vec<Draw>,
    /// Linear RGB.
    pub clear: Vec3,
    /// Entities the render camera's frustum culled.
    pub culled: usize,
    /// Lights evaluated, summed over the drawn objects.
    pub lights_evaluated: usize,
    /// What auto shading chose, when some object used it.
    pub auto: Option<AutoSummary>,
}

impl Draw {
    fn of(item: &DrawItem) -> Self {
        Self {
            entity: item.entity,
            mesh: item.mesh,
            mode: item.mode,
            object: item.object,
            texture: item.material.texture,
            cull: item.cull,
            view_depth: item.view_depth,
        }
    }
}

/// Reads the frame from the World after the pipeline schedule ran: the render camera and its
/// draw list, made camera-relative (positions have the camera's position subtracted in f64
/// before they become f32). An error when the frame asks for auto shading uncalibrated.
pub fn extract_frame(world: &mut World) -> Result<FrameData, EngineError> {
    let RenderView {
        entity: camera_entity,
        camera,
        view,
        ..
    } = render_view(world)?;
    let list = world.resource::<DrawList>();
    if list.auto_uncalibrated > 0 {
        return Err(EngineError::AutoShadingNotCalibrated {
            objects: list.auto_uncalibrated,
        });
    }
    let size = world.resource::<RenderTargetSize>().0;
    let ambient = world.resource::<AmbientLight>().0;
    let clear = world.resource::<ClearColour>().0;
    let gathered = world.resource::<GatheredLights>();
    let lights: Vec<LightRaw> = gathered
        .lights
        .iter()
        .map(|l| LightRaw::from_light(l, view.origin))
        .collect();

    // Camera-relative: the view keeps only the camera's rotation.
    let rotation_only = {
        let mut m = view.view_from_world;
        m.w_axis = glam::DVec4::W;
        m
    };
    let clip_from_relative = view.clip_from_view * rotation_only;
    let forward = view
        .view_from_world
        .inverse()
        .transform_vector3(glam::DVec3::NEG_Z)
        .normalize_or_zero();
    let view_raw = ViewRaw {
        clip_from_camera_relative: clip_from_relative.as_mat4().to_cols_array_2d(),
        ambient: ambient.extend(0.0).to_array(),
        forward: forward.as_vec3().to_array(),
        orthographic: camera.projection.is_orthographic() as u32,
        light_count: lights.len() as u32,
        _pad: [0; 3],
    };

    let mut objects = Vec::with_capacity(list.objects);
    for item in &list.items {
        if item.object as usize == objects.len() {
            objects.push(ObjectRaw::new(
                DMat4::from(item.world_from_local),
                item.normal_matrix(),
                view.origin,
                &item.material,
                list.lights_of(item),
            ));
        }
    }
    Ok(FrameData {
        size,
        camera: camera_entity,
        view: view_raw,
        kinds: LightKinds::of(&gathered.lights),
        lights,
        objects,
        opaque: list.opaque().iter().map(Draw::of).collect(),
        transparent: list.transparent().iter().map(Draw::of).collect(),
        clear,
        culled: list.culled,
        lights_evaluated: list.lights_evaluated,
        auto: list.auto,
    })
}

/// What a pass sees while it records.
pub struct FrameContext<'a> {
    pub device: &'a wgpu::Device,
    pub queue: &'a wgpu::Queue,
    /// Commands recorded so far; a pass that must wait for the GPU submits it and starts anew.
    pub encoder: wgpu::CommandEncoder,
    pub frame: &'a FrameData,
    pub meshes: &'a GpuMeshes,
    pub targets: &'a Targets,
    pub bindings: &'a FrameBindings,
    pub pipelines: &'a mut ShadingPipelines,
    /// Merge draws that share a state into instanced draw calls.
    pub instancing: bool,
    /// Draw every object unlit in a constant colour (the benchmark's unlit baseline) instead
    /// of the shading paths.
    pub unlit: bool,
    /// Draw calls recorded so far, counted by the passes.
    pub draw_calls: usize,
    /// Where the scene passes write their start and end times (two queries each, the opaque
    /// pass first), when the frame is timed on a GPU with timestamp queries.
    pub timestamps: Option<&'a wgpu::QuerySet>,
    /// Scene passes that began, so far (how many timestamp pairs were written).
    pub timed_passes: u32,
    /// Written by readback: tightly packed rows in the target's format.
    pub pixels: Option<Vec<u8>>,
}
