//! Checks a whole scene before it is rendered, so a bad value is an error that names the
//! entity at build time rather than a warning (or a wrong picture) at run time.
//!
//! Values are checked in the precision they are used in: a light's colour × intensity is
//! multiplied in f32, and the GPU gets the projection and the camera's matrices in f32, so a
//! value that is fine in f64 but overflows, or rounds to 0, in f32 is an error here (the GPU
//! would draw nothing, or a black band, while the f64 reference shows the scene).

use bevy_ecs::prelude::*;

use glam::DAffine3;

use super::{
    Camera, GlobalTransform, LightComponentVisitor, LightSource, Material, Name, OpticsSettings,
    Projection, Transform, for_each_light_component,
};
use crate::error::EngineError;
use crate::scene::values::written;

fn label(world: &World, entity: Entity) -> String {
    if entity == Entity::PLACEHOLDER {
        return "the scene's settings".to_string();
    }
    match world.get::<Name>(entity) {
        Some(name) => format!("entity {entity} ({:?})", name.0),
        None => format!("entity {entity}"),
    }
}

/// The projection must be usable as the GPU uses it: its clip-from-view matrix in f32 (at an
/// aspect ratio of 1) finite, with a determinant that is a normal f32 and a finite inverse. A
/// near plane of 1e-300 or an orthographic height of 1e-300 passes the f64 checks and fails
/// this one.
pub fn check_projection(projection: &Projection) -> Result<(), String> {
    projection.validate()?;
    let m = projection.clip_from_view(1.0).as_mat4();
    let det = m.determinant();
    let inverse_finite = det.is_normal() && m.inverse().is_finite();
    if m.is_finite() && inverse_finite {
        return Ok(());
    }
    let what = match *projection {
        Projection::Perspective { fov_y, near, far } => format!(
            "near = {}, vertical field of view = {}°{}",
            written(near),
            written(fov_y.to_degrees()),
            far.map_or(String::new(), |f| format!(", far = {}", written(f)))
        ),
        Projection::Orthographic { height, near, far } => format!(
            "height = {}, near = {}, far = {}",
            written(height),
            written(near),
            written(far)
        ),
    };
    Err(format!(
        "the projection ({what}) is not usable in 32-bit floats: its matrix or its inverse \
         overflows or is singular"
    ))
}

/// The camera's world matrix (its own transform and its parents'), which the view matrix
/// inverts, must be invertible in f32: a camera scaled by 0 (or by 1e-30) sees nothing.
fn check_camera_world(world: &World, entity: Entity) -> Result<(), String> {
    let mut affine = DAffine3::IDENTITY;
    let mut current = Some(entity);
    // A hierarchy deeper than this is refused by the loaders; a cycle stops here too.
    for _ in 0..100_000 {
        let Some(e) = current else { break };
        if let Some(t) = world.get::<Transform>(e) {
            affine = t.to_affine() * affine;
        }
        current = world.get::<ChildOf>(e).map(|c| c.parent());
    }
    let m = affine.matrix3.as_mat3();
    let det = m.determinant();
    if det.is_normal() && m.inverse().is_finite() && affine.translation.is_finite() {
        Ok(())
    } else {
        Err(format!(
            "the camera's world transform is singular in 32-bit floats (scale {}, determinant \
             {:e}): a camera scaled by 0, or by nearly 0, sees nothing",
            affine.matrix3.x_axis.length(),
            affine.matrix3.determinant()
        ))
    }
}

/// Every problem in the scene, one line each; `Err` when there is at least one.
pub fn validate_scene(world: &mut World) -> Result<(), EngineError> {
    let problems: Vec<String> = scene_problems(world)
        .into_iter()
        .map(|(e, p)| format!("{}: {p}", label(world, e)))
        .collect();
    if problems.is_empty() {
        Ok(())
    } else {
        Err(EngineError::InvalidScene(problems.join("; ")))
    }
}

/// Every problem in the scene with the entity it belongs to, so a loader can say where in its
/// file that entity is written.
pub fn scene_problems(world: &mut World) -> Vec<(Entity, String)> {
    let mut problems = Vec::new();
    let mut transforms = world.query::<(Entity, &Transform)>();
    for (e, t) in transforms.iter(world) {
        if !t.is_finite() {
            problems.push((e, format!("transform is not finite: {t:?}")));
        }
    }
    // A resource's problem belongs to no entity: Entity::PLACEHOLDER, labelled as the
    // scene's settings.
    let optics = world.get_resource::<OpticsSettings>().copied();
    if let Some(Err(reason)) = optics.map(|o| o.validate()) {
        problems.push((Entity::PLACEHOLDER, reason));
    }
    let energy_conservation = optics.is_some_and(|o| o.energy_conservation);
    let mut materials = world.query::<(Entity, &Material)>();
    for (e, m) in materials.iter(world) {
        let checked = m.validate().and_then(|()| match energy_conservation {
            true => m.check_energy(),
            false => Ok(()),
        });
        if let Err(reason) = checked {
            problems.push((e, reason));
        }
    }
    let mut cameras = world.query::<(Entity, &Camera)>();
    for (e, c) in cameras.iter(world) {
        if let Err(reason) =
            check_projection(&c.projection).and_then(|()| check_camera_world(world, e))
        {
            problems.push((e, reason));
        }
    }
    // Light checks that need a direction use the entity's own rotation (the hierarchy is not
    // propagated yet at build time).
    struct CheckLights<'a> {
        world: &'a mut World,
        problems: &'a mut Vec<(Entity, String)>,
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
                    self.problems.push((e, format!("{kind} light: {reason}")));
                }
            }
        }
    }
    for_each_light_component(&mut CheckLights {
        world,
        problems: &mut problems,
    });
    problems
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::check_light_power;
    use glam::Vec3;

    #[test]
    fn projections_must_be_usable_in_f32() {
        let perspective = |fov_y: f64, near: f64| Projection::Perspective {
            fov_y,
            near,
            far: None,
        };
        assert!(check_projection(&perspective(1.0, 0.1)).is_ok());
        assert!(check_projection(&perspective(1.0, 1e-30)).is_ok());
        let e = check_projection(&perspective(1.0, 1e-300)).unwrap_err();
        assert!(e.contains("near = 1e-300"), "{e}");
        let ortho = |height: f64| Projection::Orthographic {
            height,
            near: 0.1,
            far: 100.0,
        };
        assert!(check_projection(&ortho(2.0)).is_ok());
        let e = check_projection(&ortho(1e-300)).unwrap_err();
        assert!(e.contains("height = 1e-300"), "{e}");
    }

    #[test]
    fn light_power_must_be_finite_in_f32() {
        assert!(check_light_power(Vec3::ONE, 1e30).is_ok());
        let e = check_light_power(Vec3::new(3e38, 1.0, 1.0), 10.0).unwrap_err();
        assert!(e.contains("colour (3e38, 1, 1) × intensity 10"), "{e}");
    }

    #[test]
    fn a_camera_scaled_by_zero_is_a_problem() {
        let mut world = crate::scene::new_world();
        let camera = world
            .spawn((
                Camera::default(),
                Transform::IDENTITY.with_scale(glam::DVec3::new(0.0, 1.0, 1.0)),
            ))
            .id();
        let problems = scene_problems(&mut world);
        assert!(
            problems
                .iter()
                .any(|(e, p)| *e == camera && p.contains("singular")),
            "{problems:?}"
        );
    }

    #[test]
    fn an_optics_depth_past_its_limit_and_a_material_past_energy_conservation_are_problems() {
        let mut world = crate::scene::new_world();
        world.insert_resource(OpticsSettings {
            depth: crate::limits::MAX_RAY_DEPTH + 1,
            energy_conservation: true,
            ..OpticsSettings::default()
        });
        let shiny = world
            .spawn(Material {
                kr: 0.5,
                ..Material::glossy(glam::Vec3::ONE)
            })
            .id();
        let e = validate_scene(&mut world).unwrap_err().to_string();
        assert!(
            e.contains("the scene's settings: optics depth = 17 is past the limit of 16"),
            "{e}"
        );
        let problems = scene_problems(&mut world);
        assert!(
            problems
                .iter()
                .any(|(e, p)| *e == shiny && p.contains("exceeds 1")),
            "{problems:?}"
        );
        world.resource_mut::<OpticsSettings>().depth = 16;
        world.resource_mut::<OpticsSettings>().energy_conservation = false;
        assert!(validate_scene(&mut world).is_ok());
        // A probe size past its limit, and a room that is not a box, name their fields.
        world.resource_mut::<OpticsSettings>().probe_size = 4096;
        let e = validate_scene(&mut world).unwrap_err().to_string();
        assert!(e.contains("optics probe_size = 4096 is outside"), "{e}");
        world.resource_mut::<OpticsSettings>().probe_size = 128;
        world.resource_mut::<OpticsSettings>().room = Some(crate::scene::RoomBox {
            min: glam::DVec3::new(0.0, f64::NAN, 0.0),
            max: glam::DVec3::ONE,
        });
        let e = validate_scene(&mut world).unwrap_err().to_string();
        assert!(e.contains("optics room = "), "{e}");
        world.resource_mut::<OpticsSettings>().room = Some(crate::scene::RoomBox {
            min: glam::DVec3::ONE,
            max: glam::DVec3::ZERO,
        });
        assert!(validate_scene(&mut world).is_err());
    }
}
