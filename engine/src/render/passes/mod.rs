//! The passes of the frame, one file each, named after what they draw; shaders beside them.
//! [`crate::render::recipe`] calls them in order. [`FrameContext`] is what recording a pass
//! borrows: the frame's data and the GPU resources.

pub mod opaque;
pub mod probes;
pub mod readback;
pub mod reflection;
pub mod resolve;
pub mod shadow;
pub mod transparent;

use crate::error::EngineError;
use crate::lighting::ShadingMode;
use crate::render::bindings::FrameBindings;
use crate::render::extract::FrameData;
use crate::render::formats::OutputFormat;
use crate::render::mesh_cache::GpuMeshes;
use crate::render::pipelines::{PipelineKey, ShadingPipelines};
use crate::render::request::FrameContent;
use crate::render::shadow_maps::ShadowMaps;
use crate::render::targets::Targets;
use crate::render::timestamps::MAX_TIMED_PASSES;
use crate::scene::{Cull, DrawItem, DrawList, DrawRecord, MeshHandle, TextureHandle};

/// What a pass sees while it records.
pub struct FrameContext<'a> {
    pub device: &'a wgpu::Device,
    pub queue: &'a wgpu::Queue,
    /// Commands recorded so far; a pass that must wait for the GPU submits it and starts anew.
    pub encoder: wgpu::CommandEncoder,
    pub frame: &'a FrameData,
    /// The frame's draw list: the items the scene passes draw, in its order.
    pub list: &'a DrawList,
    /// What the environment probes draw ([`crate::scene::EnvironmentProbes::surroundings`]).
    pub surroundings: &'a DrawList,
    pub meshes: &'a GpuMeshes,
    pub targets: &'a Targets,
    pub bindings: &'a FrameBindings,
    pub pipelines: &'a mut ShadingPipelines,
    /// Merge draws that share a state into instanced draw calls.
    pub instancing: bool,
    /// Pipelines per material variant (see `Renderer::material_variants`).
    pub material_variants: bool,
    /// What the frame shows.
    pub content: FrameContent,
    /// Draw calls recorded so far, counted by the passes.
    pub draw_calls: usize,
    /// The items drawn so far, recorded as their draw calls are (instanced ones expanded).
    pub drawn: Vec<DrawRecord>,
    /// Where the scene passes write their start and end times (two queries each, the opaque
    /// pass first), when the frame is timed on a GPU with timestamp queries.
    pub timestamps: Option<&'a wgpu::QuerySet>,
    /// Scene passes that began, so far (how many timestamp pairs were written).
    pub timed_passes: u32,
    /// Written by readback: tightly packed rows in the target's format.
    pub pixels: Option<Vec<u8>>,
    /// The shadow maps, with which layers to draw this frame.
    pub shadows: &'a ShadowMaps,
    /// Environment probe faces drawn this frame (0 on a frame that keeps them).
    pub probe_faces_drawn: usize,
}

/// Begins a pass over the frame's colour and depth targets with the given load operations
/// (clear for the opaque pass, load for the passes after it); both are stored. Under MSAA it
/// draws into the multisampled colour, and with `resolve` (the frame's last scene pass)
/// resolves it into the picture at its end, where the format can be resolved (the integer
/// target is resolved by hand after it, [`resolve`]). With `timestamps`, the pass writes its
/// start and end time at `(set, first)` and `first + 1`.
fn begin_scene_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    label: &str,
    targets: &Targets,
    colour: wgpu::LoadOp<wgpu::Color>,
    depth: wgpu::LoadOp<f32>,
    resolve: bool,
    timestamps: Option<(&'e wgpu::QuerySet, u32)>,
) -> wgpu::RenderPass<'e> {
    let (view, resolve_target) = match &targets.multisampled_view {
        Some(multisampled) => (
            multisampled,
            (resolve && targets.format != OutputFormat::Linear32).then_some(&targets.colour_view),
        ),
        None => (&targets.colour_view, None),
    };
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view,
            depth_slice: None,
            resolve_target,
            ops: wgpu::Operations {
                load: colour,
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
            view: &targets.depth_view,
            depth_ops: Some(wgpu::Operations {
                load: depth,
                store: wgpu::StoreOp::Store,
            }),
            stencil_ops: None,
        }),
        timestamp_writes: timestamps.map(|(query_set, first)| wgpu::RenderPassTimestampWrites {
            query_set,
            beginning_of_pass_write_index: Some(first),
            end_of_pass_write_index: Some(first + 1),
        }),
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

/// Begins a pass that draws a picture the frame's passes read (the planar reflection, a probe
/// face): single-sampled, cleared to `clear` and to the farthest depth, depth discarded after.
pub(crate) fn begin_picture_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    label: &str,
    colour: &wgpu::TextureView,
    depth: &wgpu::TextureView,
    clear: glam::DVec3,
) -> wgpu::RenderPass<'e> {
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: colour,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: wgpu::LoadOp::Clear(wgpu::Color {
                    r: clear.x,
                    g: clear.y,
                    b: clear.z,
                    a: 1.0,
                }),
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
            view: depth,
            depth_ops: Some(wgpu::Operations {
                load: wgpu::LoadOp::Clear(0.0),
                store: wgpu::StoreOp::Discard,
            }),
            stencil_ops: None,
        }),
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

/// What drawing into such a picture reads: the frame's inputs, into 8-bit sRGB, one sample.
pub(crate) fn picture_inputs<'a>(frame: &FrameContext<'a>) -> DrawInputs<'a> {
    DrawInputs {
        device: frame.device,
        frame: frame.frame,
        meshes: frame.meshes,
        bindings: frame.bindings,
        format: OutputFormat::Srgb8,
        samples: 1,
        instancing: frame.instancing,
        material_variants: frame.material_variants,
        content: frame.content,
    }
}

/// Begins a scene pass over the frame's targets with the given load operations, and records
/// `draws` into it (blended when `transparent`; resolving MSAA at its end when `resolve`).
/// Counts the pass, for its timestamps, and its draw calls in `frame`.
pub(crate) fn run_scene_pass(
    frame: &mut FrameContext<'_>,
    label: &str,
    colour: wgpu::LoadOp<wgpu::Color>,
    depth: wgpu::LoadOp<f32>,
    draws: fn(&DrawList) -> &[DrawItem],
    transparent: bool,
    resolve: bool,
) -> Result<(), EngineError> {
    let FrameContext {
        device,
        encoder,
        frame: data,
        list,
        meshes,
        targets,
        bindings,
        pipelines,
        instancing,
        material_variants,
        content,
        draw_calls,
        drawn,
        timestamps,
        timed_passes,
        ..
    } = frame;
    let timestamps = timestamps
        .filter(|_| *timed_passes < MAX_TIMED_PASSES)
        .map(|set| (set, 2 * *timed_passes));
    if timestamps.is_some() {
        *timed_passes += 1;
    }
    let mut pass = begin_scene_pass(encoder, label, targets, colour, depth, resolve, timestamps);
    let inputs = DrawInputs {
        device,
        frame: data,
        meshes,
        bindings,
        format: targets.format,
        samples: targets.samples,
        instancing: *instancing,
        material_variants: *material_variants,
        content: *content,
    };
    let groups = [&bindings.view_bind_group, &bindings.object_bind_group];
    *draw_calls += record_draws(
        &mut pass,
        pipelines,
        &inputs,
        groups,
        draws(list),
        transparent,
        drawn,
    )?;
    Ok(())
}

/// What recording draws reads, borrowed apart from the encoder the pass records into.
pub(crate) struct DrawInputs<'a> {
    pub device: &'a wgpu::Device,
    pub frame: &'a FrameData,
    pub meshes: &'a GpuMeshes,
    pub bindings: &'a FrameBindings,
    pub format: OutputFormat,
    /// Samples per pixel of the targets.
    pub samples: u32,
    /// Merge draws that share a state into instanced draw calls.
    pub instancing: bool,
    /// Pipelines per material variant (see `Renderer::material_variants`).
    pub material_variants: bool,
    pub content: FrameContent,
}

/// Records `items` into `pass` with the frame's bindings (`groups`: 0 and 1, the view's and
/// the objects'), merged into instanced draw calls
/// unless `instancing` is off, switching pipelines as needed, and each item into `drawn` as
/// its call is recorded. Returns the draw calls made; an item whose mesh is not on the GPU
/// is an error (the mesh cache is synced with the store before the passes).
pub(crate) fn record_draws(
    pass: &mut wgpu::RenderPass<'_>,
    pipelines: &mut ShadingPipelines,
    inputs: &DrawInputs<'_>,
    groups: [&wgpu::BindGroup; 2],
    items: &[DrawItem],
    transparent: bool,
    drawn: &mut Vec<DrawRecord>,
) -> Result<usize, EngineError> {
    let bindings = inputs.bindings;
    pass.set_bind_group(0, groups[0], &[]);
    pass.set_bind_group(1, groups[1], &[]);
    let mut current: Option<PipelineKey> = None;
    let mut calls = 0;
    for batch in draw_calls(items, inputs.instancing) {
        let Some(mesh) = inputs.meshes.get(batch.mesh) else {
            let item = &items[batch.items.start];
            return Err(EngineError::Gpu(format!(
                "entity {:?}: its mesh {:?} is not on the GPU",
                item.entity, item.mesh
            )));
        };
        // Unlit, visibility and debug draw every mode's geometry with the smooth paths' vertices.
        let mode = if !inputs.content.is_lit() {
            ShadingMode::Phong
        } else {
            batch.mode
        };
        let key = PipelineKey {
            mode,
            output: inputs.format,
            kinds: inputs.frame.kinds,
            cull: batch.cull,
            // Without material variants every draw gets the variant with every feature.
            cutout: batch.cutout || !inputs.material_variants,
            textured: batch.texture.is_some() || !inputs.material_variants,
            back_faces: batch.cull != Cull::Back || !inputs.material_variants,
            planar_mirror: inputs.frame.mirror.is_some_and(|m| {
                items[batch.items.clone()]
                    .iter()
                    .any(|i| i.entity == m.entity)
            }) || !inputs.material_variants,
            probed: (!inputs.frame.probes.entities.is_empty()
                && items[batch.items.clone()]
                    .iter()
                    .any(|i| inputs.frame.probes.entities.contains(&i.entity)))
                || !inputs.material_variants,
            transparent,
            content: inputs.content,
            samples: inputs.samples,
        };
        if current != Some(key) {
            pass.set_pipeline(pipelines.get(inputs.device, bindings, key));
            current = Some(key);
        }
        pass.set_bind_group(2, bindings.texture(batch.texture), &[]);
        let instances = batch.instances.clone();
        match mode {
            ShadingMode::Flat => {
                if mesh.flat_vertex_count > 0 {
                    pass.set_vertex_buffer(0, mesh.flat_vertices.slice(..));
                    pass.draw(0..mesh.flat_vertex_count, instances);
                    calls += 1;
                }
            }
            ShadingMode::Phong | ShadingMode::Gouraud => {
                if mesh.index_count > 0 {
                    pass.set_vertex_buffer(0, mesh.vertices.slice(..));
                    pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
                    pass.draw_indexed(0..mesh.index_count, 0, instances);
                    calls += 1;
                }
            }
        }
        drawn.extend(items[batch.items].iter().map(DrawRecord::from));
    }
    Ok(calls)
}

/// One draw call: consecutive draw-list items with the same mesh, shading mode, texture,
/// cut-out and face culling, whose objects are consecutive, drawn as one instanced call.
#[derive(Clone, Debug, PartialEq)]
pub struct DrawCall {
    pub mesh: MeshHandle,
    pub mode: crate::lighting::ShadingMode,
    pub texture: Option<TextureHandle>,
    pub cutout: bool,
    pub cull: Cull,
    /// The items it draws: a range of the slice it was cut from.
    pub items: std::ops::Range<usize>,
    /// Their objects: instance indices into [`FrameData::objects`].
    pub instances: std::ops::Range<u32>,
}

/// Merges runs of items that share their state and have consecutive objects into instanced
/// draw calls, keeping the items' order (within an instanced draw, instances are drawn in
/// order, so blending order survives). `instancing: false` gives one call per item.
pub fn draw_calls(items: &[DrawItem], instancing: bool) -> Vec<DrawCall> {
    let mut out: Vec<DrawCall> = Vec::new();
    for (k, item) in items.iter().enumerate() {
        let texture = item.material.texture;
        let cutout = item.material.alpha_cutoff.is_some();
        if let Some(last) = out.last_mut()
            && instancing
            && (last.mode, last.cull, last.texture, last.cutout, last.mesh)
                == (item.mode, item.cull, texture, cutout, item.mesh)
            && last.instances.end == item.object
        {
            last.instances.end += 1;
            last.items.end += 1;
            continue;
        }
        out.push(DrawCall {
            mesh: item.mesh,
            mode: item.mode,
            texture,
            cutout,
            cull: item.cull,
            items: k..k + 1,
            instances: item.object..item.object + 1,
        });
    }
    out
}
