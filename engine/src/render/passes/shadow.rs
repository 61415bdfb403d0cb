//! The shadow pass: depth only, one render pass per shadow map that must be drawn this frame
//! (see [`crate::render::shadow_maps`] for which), each caster from the light's view.

use crate::error::EngineError;
use crate::render::passes::FrameContext;
use crate::render::shadow_maps::ShadowMaps;

/// Records the pending shadow maps; returns how many it drew.
pub fn draw(frame: &mut FrameContext) -> Result<usize, EngineError> {
    let shadows = frame.shadows;
    for &i in &shadows.pending {
        let map = &frame.frame.shadow_maps[i];
        let key = &map.key;
        let pipeline = shadows
            .pipeline(key.depth_bias, key.slope_bias)
            .ok_or_else(|| EngineError::Gpu("shadow pipeline not prepared".into()))?;
        let mut pass = frame
            .encoder
            .begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("shadow map"),
                color_attachments: &[],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: shadows.layer_view(map.layer),
                    depth_ops: Some(wgpu::Operations {
                        // Reverse-Z: 0 is as far from the light as can be.
                        load: wgpu::LoadOp::Clear(0.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
        let size = key.map_size as f32;
        pass.set_viewport(0.0, 0.0, size, size, 0.0, 1.0);
        pass.set_scissor_rect(0, 0, key.map_size, key.map_size);
        pass.set_pipeline(pipeline);
        pass.set_bind_group(
            0,
            &shadows.pass_view_group,
            &[ShadowMaps::view_offset(map.layer)],
        );
        pass.set_bind_group(1, &shadows.caster_group, &[]);
        for (mesh, instances) in &map.batches {
            let Some(mesh) = frame.meshes.get(*mesh) else {
                continue;
            };
            if mesh.index_count > 0 {
                pass.set_vertex_buffer(0, mesh.vertices.slice(..));
                pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..mesh.index_count, 0, instances.clone());
                frame.draw_calls += 1;
            }
        }
    }
    Ok(shadows.pending.len())
}
