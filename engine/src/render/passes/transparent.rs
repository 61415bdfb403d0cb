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
        if frame.frame.transparent.is_empty() {
            return Ok(());
        }
        if frame.targets.format == OutputFormat::Linear32 {
            // Integer targets cannot blend.
            return Err(EngineError::Unsupported(
                "the linear measurement target cannot show transparent objects; render to sRGB"
                    .into(),
            ));
        }
        super::run_scene_pass(
            frame,
            "transparent",
            wgpu::LoadOp::Load,
            wgpu::LoadOp::Load,
            |data| &data.transparent,
            true,
        );
        Ok(())
    }
}
