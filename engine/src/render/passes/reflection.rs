//! The planar reflection pass: the frame's opaque items but its mirror, drawn into the
//! reflection's picture through the mirror's view ([`crate::render::mirror`]), before the
//! opaque pass that samples it. Single-sampled, 8-bit sRGB, whatever the frame's target.

use crate::error::EngineError;
use crate::render::formats::OutputFormat;
use crate::render::passes::{DrawInputs, FrameContext, record_draws};
use crate::scene::DrawItem;

/// Records the pass when the frame has a mirror and shows the lit picture; nothing otherwise.
pub fn draw(frame: &mut FrameContext) -> Result<(), EngineError> {
    let (Some(mirror), Some(targets), Some((view_group, object_group))) = (
        frame.frame.mirror,
        frame.bindings.reflection(),
        frame.bindings.reflection_groups.as_ref(),
    ) else {
        return Ok(());
    };
    if !frame.content.is_lit() || frame.content.needs_shadow_variants() {
        return Ok(());
    }
    let items: Vec<DrawItem> = (frame.list.opaque().iter())
        .filter(|item| item.entity != mirror.entity)
        .cloned()
        .collect();
    let clear = frame.frame.clear.as_dvec3();
    let mut pass = frame
        .encoder
        .begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("reflection"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &targets.targets.colour_view,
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
                view: &targets.targets.depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(0.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
    let inputs = DrawInputs {
        device: frame.device,
        frame: frame.frame,
        meshes: frame.meshes,
        bindings: frame.bindings,
        format: OutputFormat::Srgb8,
        samples: 1,
        instancing: frame.instancing,
        material_variants: frame.material_variants,
        content: frame.content,
    };
    // Not the frame's drawn list: that records what the picture's passes draw.
    let mut drawn = Vec::new();
    frame.draw_calls += record_draws(
        &mut pass,
        frame.pipelines,
        &inputs,
        [view_group, object_group],
        &items,
        false,
        &mut drawn,
    )?;
    Ok(())
}
