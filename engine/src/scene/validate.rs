//! Checks a whole scene before it is rendered, so a bad value is an error that names the
//! entity at build time rather than a warning (or a wrong picture) at run time.

use bevy_ecs::prelude::*;

use super::{
    Camera, DirectionalLight, GlobalTransform, Material, Name, PointLight, SpotLight, Transform,
    WarnLight,
};
use crate::EngineError;
use crate::systems::lights::{directional_light, point_light, spot_light, warn_light};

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
    let global = |t: Option<&Transform>| {
        t.map_or(GlobalTransform::default(), |t| {
            GlobalTransform::from_affine(t.to_affine())
        })
    };
    let mut points = world.query::<(Entity, &PointLight, Option<&Transform>)>();
    for (e, l, t) in points.iter(world) {
        if let Err(reason) = point_light(l, &global(t)) {
            problems.push(format!("{}: point light: {reason}", label(world, e)));
        }
    }
    let mut directionals = world.query::<(Entity, &DirectionalLight, Option<&Transform>)>();
    for (e, l, t) in directionals.iter(world) {
        if let Err(reason) = directional_light(l, &global(t)) {
            problems.push(format!("{}: directional light: {reason}", label(world, e)));
        }
    }
    let mut spots = world.query::<(Entity, &SpotLight, Option<&Transform>)>();
    for (e, l, t) in spots.iter(world) {
        if let Err(reason) = spot_light(l, &global(t)) {
            problems.push(format!("{}: spot light: {reason}", label(world, e)));
        }
    }
    let mut warns = world.query::<(Entity, &WarnLight, Option<&Transform>)>();
    for (e, l, t) in warns.iter(world) {
        if let Err(reason) = warn_light(l, &global(t)) {
            problems.push(format!("{}: Warn light: {reason}", label(world, e)));
        }
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(EngineError::InvalidScene(problems.join("; ")))
    }
}
