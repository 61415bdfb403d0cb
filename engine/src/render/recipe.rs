//! The frame as one short recipe: the passes in order, a line of comment each.
//!
//! Rejected: a render graph of nodes declaring slots, ordered by dependency. The frame was a
//! fixed chain whose only variation was leaving out the readback, so the graph's ordering
//! and pruning did nothing a list of calls does not do more plainly (Bevy removed its slot
//! graph for the same reason). A pass that runs only sometimes (shadow maps whose light or
//! casters moved, an MSAA resolve) is a condition here, next to its line.

use crate::error::EngineError;
use crate::render::passes;
use crate::render::passes::FrameContext;

/// Where the finished frame goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameOutput {
    /// It stays in the colour target: a window presents it, the benchmark times it.
    Gpu,
    /// It is copied to the CPU (`FrameContext::pixels`): headless rendering.
    Cpu,
}

/// Records (and, for a CPU output, submits and reads back) one frame; returns the shadow maps
/// it drew.
pub fn record_frame(frame: &mut FrameContext, output: FrameOutput) -> Result<usize, EngineError> {
    // The shadow maps whose light, casters or (cascades) camera moved; none on a still frame.
    let shadow_maps = passes::shadow::draw(frame)?;
    // The environment probes' cube faces, which the passes after read; only when what they
    // show changed.
    frame.probe_faces_drawn = passes::probes::draw(frame)?;
    // The planar mirror's reflection, which the opaque pass samples; none without one.
    passes::reflection::draw(frame)?;
    // The transparent items, back to front, blended over the opaque picture (not in the
    // visibility output, which shows the opaque surfaces' shadows).
    let transparent =
        !frame.content.needs_shadow_variants() && !frame.list.transparent().is_empty();
    // Depth and the opaque items in their shading paths; clears both targets first. Under
    // MSAA the last scene pass resolves the samples into the picture.
    passes::opaque::draw(frame, !transparent)?;
    if transparent {
        passes::transparent::draw(frame)?;
    }
    // Under MSAA on the integer linear target: the samples averaged by hand (the hardware
    // resolves only float and normalised formats).
    passes::resolve::resolve_by_hand(frame)?;
    // Headless: the picture to the CPU, rows unpadded.
    if output == FrameOutput::Cpu {
        passes::readback::read(frame)?;
    }
    Ok(shadow_maps)
}
