//! The environment probe pass: each probe's six cube faces, drawn from its centre with the
//! scene's opaque objects but its own ([`crate::render::probes`]), before the passes that
//! read them; only on a frame whose probes changed. Single-sampled, 8-bit sRGB.

use bevy_ecs::entity::Entity;

use crate::error::EngineError;
use crate::render::bindings::{ProbeGroups, ProbeTargets};
use crate::render::passes::{
    DrawInputs, FrameContext, begin_picture_pass, picture_inputs, record_draws,
};
use crate::scene::DrawItem;

/// Records the faces when the frame draws its probes and shows the lit picture; returns how
/// many faces it recorded (0 otherwise).
pub fn draw(frame: &mut FrameContext) -> Result<usize, EngineError> {
    let (Some(redraw), Some(targets), Some(groups)) = (
        frame.frame.probes.redraw.as_ref(),
        frame.bindings.probes.as_ref(),
        frame.bindings.probe_groups.as_ref(),
    ) else {
        return Ok(0);
    };
    if !frame.content.is_lit() || frame.content.needs_shadow_variants() {
        return Ok(0);
    }
    let clear = frame.frame.clear.as_dvec3();
    let inputs = picture_inputs(frame);
    let mut faces = 0;
    // The drawings alternate between the two textures, the last into the one the frame
    // reads (1); each reads the one before (the first: nothing).
    let texture_of = |pass: usize| 1 - (redraw.passes - 1 - pass) % 2;
    for pass in 0..redraw.passes {
        let texture = texture_of(pass);
        let read = if pass == 0 {
            0
        } else {
            1 + texture_of(pass - 1)
        };
        for (probe, entity) in redraw.entities.iter().enumerate() {
            faces += draw_probe(
                frame, &inputs, groups, targets, texture, read, probe, *entity, clear,
            )?;
        }
    }
    Ok(faces)
}

/// Draws probe `probe`'s six faces into `texture` (0 or 1) with the groups that read the
/// probes from `read` (0: nothing, 1: texture 0, 2: texture 1); returns the faces drawn.
#[allow(clippy::too_many_arguments, reason = "one pass's inputs")]
fn draw_probe(
    frame: &mut FrameContext,
    inputs: &DrawInputs,
    groups: &ProbeGroups,
    targets: &ProbeTargets,
    texture: usize,
    read: usize,
    probe: usize,
    entity: Entity,
    clear: glam::DVec3,
) -> Result<usize, EngineError> {
    {
        // A probe does not see its own object (it stands inside it).
        let items: Vec<DrawItem> = (frame.surroundings.opaque().iter())
            .filter(|item| item.entity != entity)
            .cloned()
            .collect();
        for face in 0..6 {
            let layer = 6 * probe + face;
            let mut pass = begin_picture_pass(
                &mut frame.encoder,
                "probe face",
                &targets.layer_views[texture][layer],
                &targets.depth_view,
                clear,
            );
            // Not the frame's drawn list: that records what the picture's passes draw.
            let mut drawn = Vec::new();
            frame.draw_calls += record_draws(
                &mut pass,
                frame.pipelines,
                inputs,
                [&groups.faces[read][layer], &groups.objects],
                &items,
                false,
                &mut drawn,
            )?;
        }
    }
    Ok(6)
}
