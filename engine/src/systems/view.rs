//! The render camera and running the schedule: what every consumer of a frame (the GPU, the
//! reference, the inspector, the viewer) asks first.

use bevy_ecs::prelude::*;

use crate::error::EngineError;
use crate::scene::{Camera, CameraView, FrameChanges, VisibleEntities};
use crate::systems::{PipelineSchedule, pipeline_schedule};

/// The camera the renderer draws: the active one with the lowest order (then the oldest).
pub fn render_camera<'a>(cameras: impl Iterator<Item = (Entity, &'a Camera)>) -> Option<Entity> {
    cameras
        .filter(|(_, c)| c.active)
        .min_by_key(|(e, c)| (c.order, *e))
        .map(|(e, _)| e)
}

/// The camera the renderer draws this frame, as the pipeline schedule left it.
#[derive(Clone, Debug)]
pub struct RenderView {
    pub entity: Entity,
    pub camera: Camera,
    pub view: CameraView,
    /// What culling kept, in a stable order.
    pub visible: Vec<Entity>,
}

/// The render camera ([`render_camera`]) after the pipeline schedule ran; an error when
/// there is none or its projection is unusable.
pub fn render_view(world: &mut World) -> Result<RenderView, EngineError> {
    let mut cameras = world.query::<(Entity, &Camera)>();
    let entity = render_camera(cameras.iter(world)).ok_or(EngineError::NoCamera)?;
    let camera = *world.get::<Camera>(entity).expect("queried above");
    camera
        .projection
        .validate()
        .map_err(|e| EngineError::InvalidScene(format!("camera {entity}: {e}")))?;
    let view = *world
        .get::<CameraView>(entity)
        .expect("Camera requires CameraView");
    let visible = world
        .get::<VisibleEntities>(entity)
        .expect("Camera requires VisibleEntities")
        .0
        .clone();
    Ok(RenderView {
        entity,
        camera,
        view,
        visible,
    })
}

/// Runs the pipeline schedule on `world`, adding it first if the world lacks it. The schedule
/// lives in the World (its systems keep per-world change ticks), not in the renderer.
pub fn run_pipeline(world: &mut World) {
    if !world
        .get_resource_or_init::<Schedules>()
        .contains(PipelineSchedule)
    {
        world.add_schedule(pipeline_schedule());
        world.init_resource::<FrameChanges>();
        world.init_resource::<crate::scene::DrawList>();
        world.init_resource::<crate::scene::ShadowList>();
    }
    world.run_schedule(PipelineSchedule);
}
