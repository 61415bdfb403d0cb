//! The planar reflection pass: the frame's opaque items but its mirror, drawn into the
//! reflection's picture through the mirror's view ([`crate::render::mirror`]), before the
//! opaque pass that samples it. Single-sampled, 8-bit sRGB, whatever the frame's target.

use crate::error::EngineError;
use crate::render::passes::{FrameContext, begin_picture_pass, picture_inputs, record_draws};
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
    let inputs = picture_inputs(frame);
    let mut pass = begin_picture_pass(
        &mut frame.encoder,
        "reflection",
        &targets.targets.colour_view,
        &targets.targets.depth_view,
        clear,
    );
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
