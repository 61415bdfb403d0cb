//! The render nodes, one file each, named after what they draw; shaders beside them.

pub mod opaque;
pub mod readback;
