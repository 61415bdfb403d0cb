//! Checks a whole scene before it is rendered, so a bad value is an error that names the
//! entity at build time rather than a warning (or a wrong picture) at run time.

use bevy_ecs::prelude::*;

use super::{
    Camera, GlobalTransform, LightComponentVisitor, LightSource, Material, Name, Transform,
    for_each_light_component,
};
use crate::EngineError;

fn label(world: &World, entity: Entity) -> String {
    match world.get::<Name>(entity) {
        Some(name) => format!("entity {entity} ({:?})", name.0),
        None => format!("entity {entity}"),
    }
}

/// Every problem in the scene, one line each; `Err` when there is at least one.
pub fn validate_scene(world: &mut World) -> Result<(), EngineError> {
    let mut problems = Vec::new();
    let mut transforms = world.query::<(Entity, &Transform)>();
    for (e, t) in transforms.iter(world) {
        if !t.is_finite() {
            problems.push(format!(
                "{}: transform is not finite: {t:?}",
                label(world, e)
            ));
        }
    }
    let mut materials = world.query::<(Entity, &Material)>();
    for (e, m) in materials.iter(world) {
        if let Err(reason) = m.validate() {
            problems.push(format!("{}: {reason}", label(world, e)));
        }
    }
    let mut cameras = world.query::<(Entity, &Camera)>();
    for (e, c) in cameras.iter(world) {
        if let Err(reason) = c.projection.validate() {
            problems.push(format!("{}: {reason}", label(world, e)));
        }
    }
    // Light checks that need a direction use the entity's own rotation (the hierarchy is not
    // propagated yet at build time).
    struct CheckLights<'a> {
        world: &'a mut World,
        problems: &'a mut Vec<String>,
    }
    impl LightComponentVisitor for CheckLights<'_> {
        fn visit<L: LightSource>(&mut self) {
            let mut lights = self.world.query::<(Entity, &L, Option<&Transform>)>();
            for (e, light, t) in lights.iter(self.world) {
                let global = t.map_or(GlobalTransform::default(), |t| {
                    GlobalTransform::from_affine(t.to_affine())
                });
                if let Err(reason) = light.to_model(&global) {
                    let kind = L::KIND.name();
                    let entity = label(self.world, e);
                    self.problems
                        .push(format!("{entity}: {kind} light: {reason}"));
                }
            }
        }
    }
    for_each_light_component(&mut CheckLights {
        world,
        problems: &mut problems,
    });
    if problems.is_empty() {
        Ok(())
    } else {
        Err(EngineError::InvalidScene(problems.join("; ")))
    }
}
