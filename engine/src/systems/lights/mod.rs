//! The light stages: gathering (components → the frame's lights), the grid (which lights are
//! near a box) and assignment (per object, the lights that reach it).

mod assign;
pub mod clusters;
pub(crate) mod gather;
mod grid;

pub use assign::lights_assign_to_objects;
pub use gather::{INFLUENCE_THRESHOLD, gather_lights, influence_radius};
pub use grid::{LightGrid, light_reaches};
