//! A real-time scene engine for the classical lighting model and visualization pipeline.
//!
//! The pipeline, one module per stage:
//!
//! - [`scene`]: what a scene is made of, as ECS components and resources (transforms, meshes,
//!   materials, cameras, lights), and what the stages compute from it (`scene::computed`);
//! - [`systems`]: the CPU stages as bevy_ecs systems in one ordered schedule (propagate
//!   transforms, world bounds, projection, frustum culling, light gathering and assignment,
//!   the draw list every consumer reads, the shadow maps each shadow-casting light needs);
//! - [`lighting`]: the Phong illumination model, the one specification, in f32 and f64;
//! - [`render`]: the wgpu side: adapters, extraction of the draw list, the frame's passes
//!   (shadow maps, opaque, transparent), readback; [`reference`]: the f64 oracle over the same
//!   draw list, with exact shadow rays;
//! - [`assets`]: scene files, glTF, demo timelines;
//! - [`limits`]: every limit on what a scene, a file or a render may ask for, with its reason;
//! - [`scenes`]: built-in scenes shared by the CLI, the tests and the docs;
//! - [`snapshot`]: a rendered picture held to a golden PNG, for the project's tests and a
//!   user's.
//!
//! World space is f64 on the CPU. The GPU receives f32 positions relative to the camera
//! ("camera-relative rendering"), so an object a million units from the origin keeps its
//! sub-millimetre detail.
//!
//! [`reference`]: mod@reference

pub mod assets;
pub mod colour;
pub mod error;
pub mod inspect;
pub mod lighting;
pub mod limits;
pub mod memory;
pub mod metrics;
pub mod palette;
pub mod random;
pub mod reference;
pub mod render;
pub mod scene;
pub mod scenes;
pub mod snapshot;
pub mod systems;

pub use error::EngineError;

/// The types most users need, in one import.
pub mod prelude {
    pub use crate::error::EngineError;
    pub use crate::lighting::ShadingMode;
    pub use crate::scene::{
        AmbientLight, Camera, DirectionalLight, GlobalTransform, Material, MeshHandle, MeshStore,
        NotShadowCaster, NotShadowReceiver, PointLight, Projection, RenderTargetSize, Shading,
        ShadingOverride, ShadowSettings, SpotLight, Transform, WarnLight,
    };
    pub use crate::systems::{PipelineSet, pipeline_schedule, run_pipeline};
    pub use bevy_ecs::prelude::*;
    pub use glam::{DQuat, DVec3, Vec3};
}
