//! The depth + opaque pass: clears the targets and draws every visible opaque object with its
//! shading path (Phong, Gouraud or flat), reverse-Z depth-tested and written.

use crate::error::EngineError;
use crate::render::formats::OutputFormat;
use crate::render::passes::FrameContext;
use crate::scene::DrawList;

/// Records the pass into the frame's encoder; with `resolve` (no pass follows it) it resolves
/// MSAA at its end.
pub fn draw(frame: &mut FrameContext, resolve: bool) -> Result<(), EngineError> {
    let clear = frame.frame.clear.extend(1.0);
    let clear = match frame.targets.format {
        OutputFormat::Srgb8 => clear.as_dvec4(),
        // An integer target clears to the integers given: the clear colour's f32 bits.
        OutputFormat::Linear32 => clear.to_array().map(|c| c.to_bits() as f64).into(),
    };
    super::run_scene_pass(
        frame,
        "opaque",
        wgpu::LoadOp::Clear(wgpu::Color {
            r: clear.x,
            g: clear.y,
            b: clear.z,
            a: clear.w,
        }),
        wgpu::LoadOp::Clear(0.0),
        DrawList::opaque,
        false,
        resolve,
    )
}
