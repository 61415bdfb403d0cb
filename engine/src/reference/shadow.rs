//! Exact shadows: a ray from the shaded point to each shadow-casting light, against every
//! caster triangle of the scene (through a [`TriangleBvh`]), in f64. The same casters as the
//! shadow maps (opaque, not [`NotShadowCaster`], both faces), the same receivers, the same
//! shading points as the GPU's paths: S is 1 or 0, the truth a shadow map approximates.

use bevy_ecs::prelude::*;
use glam::DVec3;

use crate::lighting::LightKind;
use crate::lighting::f64::Light;
use crate::reference::bvh::TriangleBvh;
use crate::scene::{
    DrawList, GatheredLights, GlobalTransform, Material, MeshHandle, MeshStore, NotShadowCaster,
    WorldBounds, is_shadow_caster,
};

/// The shading normal's N·L below which a pixel's visibility is left out of the shadow
/// figures: there a faceted mesh shadows itself (the terminator), the light adds less than a
/// tenth of its head-on value, and neither a map nor a ray is wrong to disagree.
pub const MIN_COMPARED_N_DOT_L: f64 = 0.1;

/// What tracing shadow rays needs: the casters' triangles and which lights cast.
pub struct ShadowRays {
    bvh: TriangleBvh,
    /// Per gathered light: whether it casts shadows.
    casts: Vec<bool>,
    /// The first four shadow-casting lights (the visibility output's channels).
    pub slots: Vec<usize>,
}

impl ShadowRays {
    /// The scene's casters, when some light casts shadows.
    pub fn of(world: &mut World) -> Option<Self> {
        let gathered = world.resource::<GatheredLights>();
        let casts: Vec<bool> = gathered.shadows.iter().map(Option::is_some).collect();
        if !casts.iter().any(|&c| c) {
            return None;
        }
        let slots = (world.resource::<DrawList>().shadow_lights.iter())
            .flatten()
            .map(|&light| light as usize)
            .collect();
        let mut query = world.query_filtered::<
            (&MeshHandle, &GlobalTransform, &Material, &WorldBounds),
            Without<NotShadowCaster>,
        >();
        let store = world.resource::<MeshStore>();
        let mut triangles = Vec::new();
        for (mesh, global, material, bounds) in query.iter(world) {
            if !is_shadow_caster(global, material, bounds) {
                continue;
            }
            let Some(mesh) = store.get(*mesh) else {
                continue;
            };
            let world_positions: Vec<DVec3> = mesh
                .positions
                .iter()
                .map(|p| global.affine.transform_point3(p.as_dvec3()))
                .collect();
            triangles.extend(
                mesh.indices
                    .chunks_exact(3)
                    .map(|t| [0, 1, 2].map(|k| world_positions[t[k] as usize])),
            );
        }
        Some(Self {
            bvh: TriangleBvh::new(triangles),
            casts,
            slots,
        })
    }

    pub fn casts(&self, light: usize) -> bool {
        self.casts.get(light).copied().unwrap_or(false)
    }

    /// How many caster triangles the rays are traced against.
    pub fn triangles(&self) -> usize {
        self.bvh.len()
    }

    /// S of `light` at `p`: 1 when nothing stands between, 0 when a caster does. The ray
    /// starts a little off the surface along `geometric_normal` (the triangle's own normal,
    /// on the side of the light), so that it does not hit the triangle it leaves.
    pub fn visibility(&self, light: &Light, p: DVec3, geometric_normal: DVec3, eye: DVec3) -> f64 {
        let (direction, t_max) = match light.kind {
            LightKind::Directional => (-light.direction, f64::INFINITY),
            LightKind::Point | LightKind::Spot | LightKind::Warn => (light.position - p, 1.0),
        };
        let n = if geometric_normal.dot(direction) < 0.0 {
            -geometric_normal
        } else {
            geometric_normal
        };
        // Relative to the scene's size where it is seen: the distance to the eye.
        let offset = 1e-7 * (p - eye).length().max(1e-6);
        let origin = p + n.normalize_or_zero() * offset;
        if self.bvh.occluded(origin, direction, 0.0, t_max) {
            0.0
        } else {
            1.0
        }
    }
}
