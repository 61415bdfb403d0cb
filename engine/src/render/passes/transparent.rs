//! The transparent pass: after every opaque object, the transparent ones back to front,
//! alpha-blended over the colour target, depth-tested against the opaque depth but not
//! writing it.

use crate::error::EngineError;
use crate::render::formats::OutputFormat;
use crate::render::passes::FrameContext;
use crate::scene::DrawList;

/// Records the pass into the frame's encoder (nothing when no object is transparent); the
/// frame's last scene pass, it resolves MSAA at its end.
pub fn draw(frame: &mut FrameContext) -> Result<(), EngineError> {
    if frame.list.transparent().is_empty() {
        return Ok(());
    }
    if frame.targets.format == OutputFormat::Linear32 {
        // Integer targets cannot blend.
        return Err(EngineError::Unsupported(
            "the linear measurement target cannot show transparent objects; render to sRGB".into(),
        ));
    }
    super::run_scene_pass(
        frame,
        "transparent",
        wgpu::LoadOp::Load,
        wgpu::LoadOp::Load,
        DrawList::transparent,
        true,
        true,
    )
}
