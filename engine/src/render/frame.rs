//! Extraction: what the GPU needs this frame, read from the World after the schedule ran.
//! The render side never owns scene state; it only reads it here.

use std::collections::HashSet;

use bevy_ecs::prelude::*;
use glam::{DMat4, UVec2, Vec3};

use crate::EngineError;
use crate::lighting::ShadingMode;
use crate::render::gpu_types::{LightRaw, ObjectRaw, ViewRaw};
use crate::render::mesh_cache::GpuMeshes;
use crate::render::targets::Targets;
use crate::scene::{
    AmbientLight, Camera, CameraView, ClearColour, GlobalTransform, Material, MeshHandle,
    RenderTargetSize, ShadingOverride,
};
use crate::systems::{GatheredLights, VisibleEntities, render_camera};

/// One object to draw.
#[derive(Clone, Copy, Debug)]
pub struct Draw {
    pub entity: Entity,
    pub mesh: MeshHandle,
    pub mode: ShadingMode,
    pub object: ObjectRaw,
}

/// Everything the render graph reads about the scene for one frame.
#[derive(Clone, Debug)]
pub struct FrameData {
    pub size: UVec2,
    pub camera: Entity,
    pub view: ViewRaw,
    pub lights: Vec<LightRaw>,
    /// Sorted by mode, then mesh, then entity: few pipeline switches, a stable order.
    pub draws: Vec<Draw>,
    /// Linear RGB.
    pub clear: Vec3,
    /// Entities the render camera's frustum culled.
    pub culled: usize,
}

/// Reads the render camera's view of the World. Objects with an invalid material are skipped
/// with a warning (once per entity, remembered in `warned`).
pub fn extract_frame(
    world: &mut World,
    warned: &mut HashSet<Entity>,
) -> Result<FrameData, EngineError> {
    let mut cameras = world.query::<(Entity, &Camera)>();
    let camera_entity = render_camera(cameras.iter(world)).ok_or(EngineError::NoCamera)?;
    let camera = *world.get::<Camera>(camera_entity).expect("queried above");
    let view = *world
        .get::<CameraView>(camera_entity)
        .expect("Camera requires CameraView");
    camera
        .projection
        .validate()
        .map_err(|e| EngineError::InvalidScene(format!("camera {camera_entity}: {e}")))?;
    let visible = world
        .get::<VisibleEntities>(camera_entity)
        .expect("Camera requires VisibleEntities")
        .0
        .clone();
    let size = world.resource::<RenderTargetSize>().0;
    let ambient = world.resource::<AmbientLight>().0;
    let clear = world.resource::<ClearColour>().0;
    let lights = world.resource::<GatheredLights>().raw.clone();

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
        .transform_vector3(glam::DVec3::NEG_Z);
    let view_raw = ViewRaw {
        clip_from_world: clip_from_relative.as_mat4().to_cols_array_2d(),
        ambient: ambient.extend(0.0).to_array(),
        forward: forward.normalize_or_zero().as_vec3().to_array(),
        orthographic: camera.projection.is_orthographic() as u32,
        light_count: lights.len() as u32,
        _pad: [0; 3],
    };

    let mut objects = world.query::<(
        &MeshHandle,
        &GlobalTransform,
        &Material,
        Option<&ShadingOverride>,
    )>();
    let total = objects.iter(world).count();
    let mut draws = Vec::with_capacity(visible.len());
    for entity in visible {
        let Ok((mesh, global, material, shading)) = objects.get(world, entity) else {
            continue;
        };
        if let Err(reason) = material.validate() {
            if warned.insert(entity) {
                tracing::warn!(?entity, "not drawn: {reason}");
            }
            continue;
        }
        draws.push(Draw {
            entity,
            mesh: *mesh,
            mode: shading.map_or(camera.shading, |s| s.0),
            object: ObjectRaw::new(
                DMat4::from(global.affine),
                global.normal_matrix,
                view.origin,
                material,
            ),
        });
    }
    draws.sort_by_key(|d| (d.mode, d.mesh, d.entity));
    Ok(FrameData {
        size,
        camera: camera_entity,
        view: view_raw,
        lights,
        culled: total.saturating_sub(draws.len()),
        draws,
        clear,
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
    /// Written by the readback node: tightly packed rows in the target's format.
    pub pixels: Option<Vec<u8>>,
}
