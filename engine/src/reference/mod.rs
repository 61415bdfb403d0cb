//! The CPU reference renderer in f64: the oracle the GPU paths are measured against.

pub mod clip;
