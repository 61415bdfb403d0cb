//! The library's error type. Binaries wrap it with `anyhow` and exit non-zero.

use std::path::PathBuf;

/// Everything the engine can refuse, with the values that caused it and what to do.
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    /// No wgpu adapter was found on any backend.
    #[error(
        "no GPU adapter found (backends tried: {backends}). Install Mesa's software \
         rasterisers: `apt-get install mesa-vulkan-drivers libvulkan1` for Vulkan (lavapipe); \
         GL through EGL (llvmpipe) needs `libegl1`. WGPU_BACKEND=vulkan|gl picks one."
    )]
    NoAdapter { backends: String },

    /// The device could not be created on the chosen adapter.
    #[error("could not open a device on adapter {adapter}: {reason}")]
    Device { adapter: String, reason: String },

    /// A render target size the adapter cannot hold.
    #[error(
        "render size {width}x{height} is not allowed: each side must be between 1 and \
         {max} on this adapter"
    )]
    InvalidSize { width: u32, height: u32, max: u32 },

    /// The scene has nothing to look through.
    #[error("the scene has no active camera: spawn an entity with a `Camera` component")]
    NoCamera,

    /// A value in the scene that the lighting model cannot use.
    #[error("invalid scene: {0}")]
    InvalidScene(String),

    /// Writing an output file failed.
    #[error("cannot write {path}: {reason}")]
    Write { path: PathBuf, reason: String },

    /// The adapter lacks something this request needs.
    #[error("not supported here: {0}")]
    Unsupported(String),

    /// The GPU reported an error while rendering (validation, out of memory, lost device).
    #[error("GPU error: {0}")]
    Gpu(String),

    /// A camera or object asks for auto shading, but the costs it chooses by were not
    /// measured on this adapter yet.
    #[error(
        "{objects} object(s) use auto shading, whose costs are not measured yet: call \
         `Renderer::calibrate_auto_shading(&mut world)` before rendering"
    )]
    AutoShadingNotCalibrated { objects: usize },
}
