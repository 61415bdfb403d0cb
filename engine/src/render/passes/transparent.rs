//! The transparent pass: after every opaque object, the transparent ones back to front,
//! alpha-blended over the colour target, depth-tested against the opaque depth but not
//! writing it.

use crate::EngineError;
use crate::render::frame::FrameContext;
use crate::render::graph::{RenderNode, Slot};
use crate::render::targets::OutputFormat;

#[derive(Default)]
pub struct TransparentPass;

impl RenderNode for TransparentPass {
    fn name(&self) -> &'static str {
        "transparent"
    }

    fn reads(&self) -> &'static [Slot] {
        &[Slot::Color, Slot::Depth]
    }

    fn writes(&self) -> &'static [Slot] {
        &[Slot::Color]
    }

    fn run(&mut self, frame: &mut FrameContext) -> Result<(), EngineError> {
        let FrameContext {
            device,
            encoder,
            frame: data,
            meshes,
            targets,
            bindings,
            pipelines,
            ..
        } = frame;
        if data.transparent.is_empty() {
            return Ok(());
        }
        if targets.format == OutputFormat::Linear32 {
            // Integer targets cannot blend.
            return Err(EngineError::Unsupported(
                "the linear measurement target cannot show transparent objects; render to sRGB"
                    .into(),
            ));
        }
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("transparent"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &targets.color_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Load,
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &targets.depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Load,
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        let inputs = super::DrawInputs {
            device,
            frame: data,
            meshes,
            bindings,
            format: targets.format,
        };
        super::record_draws(&mut pass, pipelines, &inputs, &data.transparent, true);
        Ok(())
    }
}
