//! The render nodes, one file each, named after what they draw; shaders beside them.

pub mod opaque;
pub mod readback;
pub mod transparent;

use crate::lighting::ShadingMode;
use crate::render::bindings::FrameBindings;
use crate::render::frame::{Draw, FrameData, batches};
use crate::render::mesh_cache::GpuMeshes;
use crate::render::pipelines::{PipelineKey, ShadingPipelines};
use crate::render::targets::OutputFormat;

/// Begins a pass over the frame's colour and depth targets with the given load operations
/// (clear for the opaque pass, load for the passes after it); both are stored.
pub(crate) fn begin_scene_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    label: &str,
    targets: &crate::render::targets::Targets,
    colour: wgpu::LoadOp<wgpu::Color>,
    depth: wgpu::LoadOp<f32>,
) -> wgpu::RenderPass<'e> {
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: &targets.color_view,
            depth_slice: None,
            resolve_target: None,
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
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

/// What recording draws reads, borrowed apart from the encoder the pass records into.
pub(crate) struct DrawInputs<'a> {
    pub device: &'a wgpu::Device,
    pub frame: &'a FrameData,
    pub meshes: &'a GpuMeshes,
    pub bindings: &'a FrameBindings,
    pub format: OutputFormat,
    /// Merge draws that share a state into instanced draw calls.
    pub instancing: bool,
}

/// Records `draws` into `pass` with the frame's bindings, merged into instanced batches
/// unless `instancing` is off, switching pipelines as needed. Returns the draw calls made.
pub(crate) fn record_draws(
    pass: &mut wgpu::RenderPass<'_>,
    pipelines: &mut ShadingPipelines,
    inputs: &DrawInputs<'_>,
    draws: &[Draw],
    transparent: bool,
) -> usize {
    let bindings = inputs.bindings;
    pass.set_bind_group(0, &bindings.view_bind_group, &[]);
    pass.set_bind_group(1, &bindings.object_bind_group, &[]);
    let mut current: Option<PipelineKey> = None;
    let mut calls = 0;
    for batch in batches(draws, inputs.instancing) {
        let Some(mesh) = inputs.meshes.get(batch.mesh) else {
            continue;
        };
        let key = PipelineKey {
            mode: batch.mode,
            output: inputs.format,
            kinds: inputs.frame.kinds,
            cull: batch.cull,
            transparent,
        };
        if current != Some(key) {
            pass.set_pipeline(pipelines.get(inputs.device, bindings, key));
            current = Some(key);
        }
        pass.set_bind_group(2, bindings.texture(batch.texture), &[]);
        let instances = batch.instances.clone();
        match batch.mode {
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
    }
    calls
}
