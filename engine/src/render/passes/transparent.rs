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
            instancing,
            floor,
            draw_calls,
            timestamps,
            timed_passes,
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
        let mut pass = super::begin_scene_pass(
            encoder,
            "transparent",
            targets,
            wgpu::LoadOp::Load,
            wgpu::LoadOp::Load,
            (*timestamps).map(|set| (set, 2)),
        );
        *timed_passes += 1;
        let inputs = super::DrawInputs {
            device,
            frame: data,
            meshes,
            bindings,
            format: targets.format,
            instancing: *instancing,
            floor: *floor,
        };
        *draw_calls += super::record_draws(&mut pass, pipelines, &inputs, &data.transparent, true);
        Ok(())
    }
}
