//! What the GPU's approximations of kr·I_r and kt·I_t read at a mirror or glass pixel,
//! emulated in f64: the object the pixel shows by the exact rays, and the one the GPU's
//! planar reflection or environment probe shows there, so that the figures can count the
//! pixels that show the wrong object apart from those that only differ in shade.
//!
//! - The planar mirror's pass is the exact reflection, up to rasterisation, of the camera's
//!   draw list: an object the list does not hold is not in it.
//! - A probe is read from its centre along the direction its shading reads (corrected against
//!   the room's box where the scene gives one; out through a glass sphere's far side), and
//!   leaves its own object out: this is what `probed_terms` in opaque.wgsl does.
//! - A mirror or glass object without either shows nothing of its surroundings.
//!
//! The emulation follows the stronger branch only (as the inspector's drawn path does) and
//! compares objects, not texels: a pixel on an object's outline where the GPU rasterises it
//! one way and the exact ray meets it the other is counted as the planar pass's.

use std::collections::{HashMap, HashSet};

use bevy_ecs::prelude::*;
use glam::DVec3;

use crate::reference::trace::{SceneRays, Seen, SurfacePoint};
use crate::scene::{DrawList, EnvironmentProbe, EnvironmentProbes, Material, MeshStore};
use crate::scene::{OpticsSettings, RoomBox};

/// What the GPU's approximations read, from the World after the pipeline schedule ran.
pub(crate) struct GpuOptics {
    planar: Option<Entity>,
    /// The draw list's opaque items: what the planar reflection pass draws.
    listed: HashSet<Entity>,
    probes: HashMap<Entity, EnvironmentProbe>,
    room: Option<RoomBox>,
}

impl GpuOptics {
    pub(crate) fn of(world: &World) -> Self {
        let list = world.resource::<DrawList>();
        let store = world.resource::<MeshStore>();
        let probes = world
            .get_resource::<EnvironmentProbes>()
            .map(|p| p.probes.iter().map(|p| (p.entity, *p)).collect())
            .unwrap_or_default();
        Self {
            planar: list.planar_mirror(store).map(|i| list.items[i].entity),
            listed: list.opaque().iter().map(|item| item.entity).collect(),
            probes,
            room: world.get_resource::<OpticsSettings>().and_then(|o| o.room),
        }
    }

    /// What the mirror or glass point `point` of `entity`, seen along `to_viewer`, shows
    /// along its stronger branch: by the exact rays, and by the GPU's approximation.
    pub(crate) fn seen(
        &self,
        rays: &SceneRays,
        point: &SurfacePoint,
        to_viewer: DVec3,
        material: &Material,
        entity: Entity,
    ) -> [Seen; 2] {
        let b = material.bounce(point.bounce_normal(to_viewer), to_viewer);
        let refracts = b.refracted != DVec3::ZERO && b.refract_weight >= b.reflect_weight;
        let direction = if refracts { b.refracted } else { b.reflected };
        let exact = rays.seen_leaving(point.position, point.surface, direction, entity);
        let gpu = if Some(entity) == self.planar {
            match exact {
                Seen::Object(e) if !self.listed.contains(&e) => Seen::Background,
                seen => seen,
            }
        } else if let Some(probe) = self.probes.get(&entity) {
            let (mut origin, mut direction) = (point.position, direction);
            if let Some(radius) = probe.sphere_radius.filter(|_| refracts && b.entering) {
                // Out through the sphere's far side, as the shading takes it.
                let t = -2.0 * (origin - probe.centre).dot(direction);
                if t > 0.0 && radius > 0.0 {
                    origin += t * direction;
                    let out = material.bounce(origin - probe.centre, -direction);
                    direction = out.refracted;
                }
            }
            match direction == DVec3::ZERO {
                true => Seen::Nothing,
                false => {
                    let d = probe_direction(probe.centre, self.room, origin, direction);
                    rays.seen_from(probe.centre, d, entity)
                }
            }
        } else {
            Seen::Nothing
        };
        [exact, gpu]
    }
}

/// The direction from a probe at `centre` towards what the ray from `origin` along
/// `direction` meets, as `probe_direction` in opaque.wgsl reads it: the direction itself, or
/// towards the point where the ray leaves the room's box.
fn probe_direction(centre: DVec3, room: Option<RoomBox>, origin: DVec3, direction: DVec3) -> DVec3 {
    let Some(room) = room else {
        return direction;
    };
    let tiny = 1e-12;
    let d = DVec3::select(
        direction.abs().cmplt(DVec3::splat(tiny)),
        DVec3::splat(tiny),
        direction,
    );
    let ahead = ((room.min - origin) / d).max((room.max - origin) / d);
    let t = ahead.min_element();
    // Outside the box (or a NaN from a broken one): no correction, as the shading does.
    if t.is_nan() || t <= 0.0 {
        return direction;
    }
    origin + t * direction - centre
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_room_corrects_the_direction_towards_where_the_ray_leaves_it() {
        let room = RoomBox {
            min: DVec3::splat(-2.0),
            max: DVec3::splat(2.0),
        };
        // From (1, 0, 0) along +y the ray leaves at (1, 2, 0): seen from the centre, up
        // and to the side.
        let d = probe_direction(DVec3::ZERO, Some(room), DVec3::X, DVec3::Y);
        assert!((d - DVec3::new(1.0, 2.0, 0.0)).length() < 1e-12, "{d}");
        assert_eq!(
            probe_direction(DVec3::ZERO, None, DVec3::X, DVec3::Y),
            DVec3::Y
        );
        // Outside the box: no correction.
        let d = probe_direction(DVec3::ZERO, Some(room), DVec3::splat(5.0), DVec3::X);
        assert_eq!(d, DVec3::X);
    }
}
