//! Extraction: what the GPU needs this frame, read from the World after the schedule ran.
//! The render side never owns scene state; it only reads it here.

use std::collections::HashSet;

use bevy_ecs::prelude::*;
use glam::{DMat4, UVec2, Vec3};

use crate::EngineError;
use crate::lighting::ShadingMode;
use crate::render::auto::{self, AutoChooser, AutoShading};
use crate::render::bindings::FrameBindings;
use crate::render::gpu_types::{LightRaw, ObjectRaw, ViewRaw};
use crate::render::mesh_cache::GpuMeshes;
use crate::render::pipelines::{Cull, ShadingPipelines, back_to_front};
use crate::render::shaders::LightKinds;
use crate::render::targets::Targets;
use crate::scene::{
    AmbientLight, Camera, CameraView, ClearColour, GlobalTransform, Material, MeshHandle,
    MeshStore, RenderTargetSize, ShadingOverride, TextureHandle, WorldBounds,
};
use crate::systems::{GatheredLights, ObjectLights, VisibleEntities, render_camera};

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
    /// What must be equal for two draws to share one instanced draw call.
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

/// Everything the render graph reads about the scene for one frame.
#[derive(Clone, Debug)]
pub struct FrameData {
    pub size: UVec2,
    pub camera: Entity,
    pub view: ViewRaw,
    pub lights: Vec<LightRaw>,
    /// The kinds of light present: selects the shader variant.
    pub kinds: LightKinds,
    /// Per-object data, one entry per visible object, in draw order: the opaque draws' objects
    /// first, so that draws sharing a state have consecutive objects.
    pub objects: Vec<ObjectRaw>,
    /// Sorted by mode, culling, texture, mesh, then entity: few pipeline switches, long runs to
    /// instance, a stable order.
    pub opaque: Vec<Draw>,
    /// Back to front by view depth; a two-sided object twice, back faces first.
    pub transparent: Vec<Draw>,
    /// Linear RGB.
    pub clear: Vec3,
    /// Entities the render camera's frustum culled.
    pub culled: usize,
    /// Lights evaluated, summed over the drawn objects.
    pub lights_evaluated: usize,
    /// With [`AutoShading`]: how many objects it drew with Phong, Gouraud and flat
    /// (indexed by [`auto::mode_index`]), and the largest error it predicted.
    pub auto: Option<AutoSummary>,
}

/// What the auto mode chose this frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AutoSummary {
    pub objects: [usize; 3],
    pub max_predicted_error: f64,
}

/// The camera the renderer draws this frame, as the pipeline schedule left it.
#[derive(Clone, Debug)]
pub struct RenderView {
    pub entity: Entity,
    pub camera: Camera,
    pub view: CameraView,
    /// What culling kept, in a stable order.
    pub visible: Vec<Entity>,
}

/// The render camera (the active one with the lowest order) after the pipeline schedule ran;
/// an error when there is none or its projection is unusable.
pub fn render_view(world: &mut World) -> Result<RenderView, EngineError> {
    let mut cameras = world.query::<(Entity, &Camera)>();
    let entity = render_camera(cameras.iter(world)).ok_or(EngineError::NoCamera)?;
    let camera = *world.get::<Camera>(entity).expect("queried above");
    camera
        .projection
        .validate()
        .map_err(|e| EngineError::InvalidScene(format!("camera {entity}: {e}")))?;
    let view = *world
        .get::<CameraView>(entity)
        .expect("Camera requires CameraView");
    let visible = world
        .get::<VisibleEntities>(entity)
        .expect("Camera requires VisibleEntities")
        .0
        .clone();
    Ok(RenderView {
        entity,
        camera,
        view,
        visible,
    })
}

/// Reads the render camera's view of the World. Objects with an invalid material are skipped
/// with a warning (once per entity, remembered in `warned`). With the [`AutoShading`] setting
/// and a calibrated `chooser`, objects without an override get the path it chooses.
pub fn extract_frame(
    world: &mut World,
    warned: &mut HashSet<Entity>,
    mut chooser: Option<&mut AutoChooser>,
) -> Result<FrameData, EngineError> {
    let RenderView {
        entity: camera_entity,
        camera,
        view,
        visible,
    } = render_view(world)?;
    let size = world.resource::<RenderTargetSize>().0;
    let ambient = world.resource::<AmbientLight>().0;
    let clear = world.resource::<ClearColour>().0;
    let lights = world.resource::<GatheredLights>().raw.clone();
    let auto_budget = world.get_resource::<AutoShading>().map(|a| a.budget);
    let costs = chooser.as_ref().and_then(|c| c.costs);
    let mut auto_summary = auto_budget.map(|_| AutoSummary::default());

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
        clip_from_world: clip_from_relative.as_mat4().to_cols_array_2d(),
        ambient: ambient.extend(0.0).to_array(),
        forward: forward.as_vec3().to_array(),
        orthographic: camera.projection.is_orthographic() as u32,
        light_count: lights.len() as u32,
        _pad: [0; 3],
    };

    let mut objects_query = world.query::<(
        &MeshHandle,
        &GlobalTransform,
        &Material,
        &WorldBounds,
        &ObjectLights,
        Option<&ShadingOverride>,
    )>();
    let total = objects_query.iter(world).count();
    let world: &World = world;
    let (store, gathered) = (
        world.resource::<MeshStore>(),
        world.resource::<GatheredLights>(),
    );
    // Objects in the order culling kept them, renumbered into draw order below.
    let mut unordered = Vec::with_capacity(visible.len());
    let (mut opaque, mut transparent) = (Vec::new(), Vec::new());
    let mut lights_evaluated = 0;
    for entity in visible {
        let Ok((mesh, global, material, bounds, object_lights, shading)) =
            objects_query.get(world, entity)
        else {
            continue;
        };
        if let Err(reason) = material.validate() {
            if warned.insert(entity) {
                tracing::warn!(?entity, "not drawn: {reason}");
            }
            continue;
        }
        let light_list = object_lights.0.as_deref();
        lights_evaluated += light_list.map_or(lights.len(), |l| l.len());
        let object = unordered.len() as u32;
        unordered.push(ObjectRaw::new(
            DMat4::from(global.affine),
            global.normal_matrix(),
            view.origin,
            material,
            light_list,
        ));
        let mode = match (shading, auto_budget, costs, chooser.as_deref_mut()) {
            (Some(shading), ..) => shading.0,
            (None, Some(budget), Some(costs), Some(chooser)) => {
                let Some(shape) = chooser.shape(store, *mesh) else {
                    continue;
                };
                let situation = auto::ObjectSituation::new(
                    shape, material, global, bounds, light_list, gathered, &view, size,
                );
                let choice = AutoChooser::choose(&costs, &situation, budget);
                if let Some(summary) = auto_summary.as_mut() {
                    summary.objects[auto::mode_index(choice.mode)] += 1;
                    summary.max_predicted_error =
                        summary.max_predicted_error.max(choice.predicted_error);
                }
                choice.mode
            }
            _ => camera.shading,
        };
        let draw = Draw {
            entity,
            mesh: *mesh,
            mode,
            object,
            texture: material.texture,
            cull: if material.two_sided {
                Cull::None
            } else {
                Cull::Back
            },
            view_depth: -view
                .view_from_world
                .transform_point3(bounds.aabb().center())
                .z,
        };
        if material.is_transparent() {
            if material.two_sided {
                transparent.push(Draw {
                    cull: Cull::Front,
                    ..draw
                });
                transparent.push(Draw {
                    cull: Cull::Back,
                    ..draw
                });
            } else {
                transparent.push(draw);
            }
        } else {
            opaque.push(draw);
        }
    }
    opaque.sort_by_key(|d| (d.state(), d.entity));
    // Farthest first; a two-sided object's back faces (Front culled) before its front faces.
    transparent.sort_by(|a, b| {
        back_to_front(
            (a.view_depth, a.entity, a.cull),
            (b.view_depth, b.entity, b.cull),
        )
    });
    // Renumber the objects in draw order; a two-sided transparent object's two draws share one.
    let mut renumbered = vec![u32::MAX; unordered.len()];
    let mut objects = Vec::with_capacity(unordered.len());
    for draw in opaque.iter_mut().chain(transparent.iter_mut()) {
        let old = draw.object as usize;
        if renumbered[old] == u32::MAX {
            renumbered[old] = objects.len() as u32;
            objects.push(unordered[old]);
        }
        draw.object = renumbered[old];
    }
    Ok(FrameData {
        size,
        camera: camera_entity,
        view: view_raw,
        kinds: LightKinds::of(&lights),
        lights,
        culled: total.saturating_sub(objects.len()),
        objects,
        opaque,
        transparent,
        clear,
        lights_evaluated,
        auto: auto_summary,
    })
}

/// What a node sees while it runs.
pub struct FrameContext<'a> {
    pub device: &'a wgpu::Device,
    pub queue: &'a wgpu::Queue,
    /// Commands recorded so far; a node that must wait for the GPU submits it and starts anew.
    pub encoder: wgpu::CommandEncoder,
    pub frame: &'a FrameData,
    pub meshes: &'a GpuMeshes,
    pub targets: &'a Targets,
    pub bindings: &'a FrameBindings,
    pub pipelines: &'a mut ShadingPipelines,
    /// Merge draws that share a state into instanced draw calls.
    pub instancing: bool,
    /// Draw the benchmark's floor (unlit) instead of the shading paths.
    pub floor: bool,
    /// Draw calls recorded so far, counted by the passes.
    pub draw_calls: usize,
    /// Where the scene passes write their start and end times (two queries each, the opaque
    /// pass first), when the frame is timed on a GPU with timestamp queries.
    pub timestamps: Option<&'a wgpu::QuerySet>,
    /// Scene passes that began, so far (how many timestamp pairs were written).
    pub timed_passes: u32,
    /// Written by the readback node: tightly packed rows in the target's format.
    pub pixels: Option<Vec<u8>>,
}
