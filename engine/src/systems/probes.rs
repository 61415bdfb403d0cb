//! Environment probes: which curved mirrors and glass objects of the draw list the GPU gives
//! a cube map of their surroundings, and what those cube maps draw ([`EnvironmentProbes`]),
//! after the draw list.
//!
//! A probe is drawn from the centre of its object's bounds and sees all around it, so its
//! surroundings are every opaque drawable, the ones the camera culled too, each lit by every
//! light and shaded per fragment (an object's own shading override aside). They are built again only when something a probe may show changed (an object moved,
//! a material, mesh or light changed, the probes themselves changed); a camera that only
//! moves or turns keeps them, and the GPU keeps the cube maps drawn for their revision.

use std::collections::HashSet;

use bevy_ecs::prelude::*;

use crate::lighting::ShadingMode;
use crate::limits::MAX_PROBES;
use crate::scene::{
    AmbientLight, ClearColour, Cull, DrawItem, DrawList, EnvironmentProbe, EnvironmentProbes,
    FrameChanges, GatheredLights, GlobalTransform, Material, MeshHandle, MeshStore,
    NotShadowReceiver, OpticsSettings, Pass, SHADOW_SLOTS, ShadingOverride, TextureStore,
    ViewSettings, WorldBounds,
};
use crate::systems::draw_list::{
    ChangedLooks, decide_shadows, next_revision, number_objects, sort_opaque,
};

/// What a probe reads of each drawable.
type Drawables<'w, 's> = Query<
    'w,
    's,
    (
        Entity,
        &'static MeshHandle,
        &'static GlobalTransform,
        &'static Material,
        &'static WorldBounds,
        Option<&'static ShadingOverride>,
        Has<NotShadowReceiver>,
    ),
>;

/// What else a probe's picture depends on: drawables that went or changed how they are
/// drawn, and the scene's ambient light and clear colour.
#[derive(bevy_ecs::system::SystemParam)]
pub struct ProbeInputs<'w, 's> {
    looks: ChangedLooks<'w, 's>,
    removed_meshes: RemovedComponents<'w, 's, MeshHandle>,
    removed_materials: RemovedComponents<'w, 's, Material>,
    removed_overrides: RemovedComponents<'w, 's, ShadingOverride>,
    removed_receivers: RemovedComponents<'w, 's, NotShadowReceiver>,
    ambient: Option<Res<'w, AmbientLight>>,
    clear: Option<Res<'w, ClearColour>>,
    textures: Option<Res<'w, TextureStore>>,
    optics: Option<Res<'w, OpticsSettings>>,
    view_settings: Option<Res<'w, ViewSettings>>,
}

impl ProbeInputs<'_, '_> {
    /// Whether any of them changed this frame (reads this frame's removals once).
    fn changed(&mut self) -> bool {
        let removed = self.removed_meshes.read().count()
            + self.removed_materials.read().count()
            + self.removed_overrides.read().count()
            + self.removed_receivers.read().count()
            > 0;
        let changed = |r: Option<bool>| r.unwrap_or(false);
        removed
            || crate::systems::any_match(&self.looks)
            || changed(self.ambient.as_ref().map(|r| r.is_changed()))
            || changed(self.clear.as_ref().map(|r| r.is_changed()))
            || changed(self.textures.as_ref().map(|r| r.is_changed()))
            || changed(self.optics.as_ref().map(|r| r.is_changed()))
            || changed(self.view_settings.as_ref().map(|r| r.is_changed()))
    }
}

/// Chooses the frame's probes from the draw list and builds what they draw, when anything
/// they show may have changed; otherwise leaves [`EnvironmentProbes`] (and its revision) as
/// it was.
#[allow(clippy::too_many_arguments, reason = "a system's parameters")]
pub fn probes_build(
    list: Res<DrawList>,
    drawables: Drawables,
    store: Res<MeshStore>,
    gathered: Res<GatheredLights>,
    changes: Res<FrameChanges>,
    mut inputs: ProbeInputs,
    mut probes: ResMut<EnvironmentProbes>,
    mut read_list: Local<u64>,
) {
    let scene_changed = inputs.changed()
        || changes.bounds_changed
        || changes.materials_changed
        || changes.meshes_changed
        || gathered.is_changed()
        || store.is_changed();
    if *read_list == list.revision && !scene_changed {
        return;
    }
    *read_list = list.revision;
    let chosen = choose(&list, &store, &drawables);
    // The same probes, and nothing they show changed (or there are none to show it).
    if chosen == probes.probes && (chosen.is_empty() || !scene_changed) {
        return;
    }
    let probes = &mut *probes;
    probes.probes = chosen;
    probes.revision = next_revision();
    let surroundings = &mut probes.surroundings;
    surroundings.items.clear();
    surroundings.light_indices.clear();
    surroundings.camera = list.camera;
    if probes.probes.is_empty() {
        number_objects(surroundings);
        surroundings.transparent_start = 0;
        return;
    }
    let settings = inputs.view_settings.as_deref().copied().unwrap_or_default();
    let first_centre = probes.probes[0].centre;
    for (entity, mesh, global, material, bounds, shading, _) in &drawables {
        if material.validate().is_err() || material.is_transparent() || store.get(*mesh).is_none() {
            continue;
        }
        // Per fragment, whatever the camera's path (an object's own override aside): the
        // probe is the scene around the object, not the camera's picture of it, and a
        // camera switching paths keeps it.
        let mode = shading.map_or(ShadingMode::Phong, |s| s.0);
        surroundings.items.push(DrawItem {
            entity,
            mesh: *mesh,
            mode,
            world_from_local: global.affine,
            material: settings.material_of(material),
            lights: None,
            view_depth: (bounds.aabb().center() - first_centre).length(),
            cull: if material.two_sided {
                Cull::None
            } else {
                Cull::Back
            },
            pass: Pass::Opaque,
            object: 0,
            predicted_error: None,
            receives_shadows: false,
            shadow_slots: [None; SHADOW_SLOTS],
        });
    }
    sort_opaque(&mut surroundings.items);
    surroundings.transparent_start = surroundings.items.len();
    number_objects(surroundings);
    decide_shadows(surroundings, &gathered, |entity| {
        drawables.get(entity).is_ok_and(|d| !d.6)
    });
}

/// The radius of `mesh` as `item` places it, when it is a sphere about `centre`: every
/// vertex within a thousandth of one distance from it, and its normal pointing away from it
/// (a box's corners are all as far from its centre too; its normals are not).
fn sphere_radius(item: &DrawItem, mesh: &crate::scene::Mesh, centre: glam::DVec3) -> Option<f64> {
    let matrix = glam::DMat4::from(item.world_from_local);
    let normal_matrix = item.normal_matrix();
    let (mut near, mut far) = (f64::MAX, 0.0f64);
    for (p, n) in mesh.positions.iter().zip(&mesh.normals) {
        let out = matrix.transform_point3(p.as_dvec3()) - centre;
        let r = out.length();
        let n = (normal_matrix * n.as_dvec3()).normalize_or_zero();
        if r == 0.0 || (out / r - n).length() > 1e-3 {
            return None;
        }
        (near, far) = (near.min(r), far.max(r));
    }
    (far > 0.0 && far - near <= 1e-3 * far).then_some(far)
}

/// The draw list's mirrors and glass objects (kr or kt above 0): the nearest
/// [`MAX_PROBES`] of them, the planar mirror last (the camera sees it through its reflection
/// pass, the other probes through its probe, so it takes a slot only where one is left), and
/// none where the planar mirror is the only one. Listed by entity, so that a camera whose
/// move reorders them by depth keeps them.
fn choose(list: &DrawList, store: &MeshStore, drawables: &Drawables) -> Vec<EnvironmentProbe> {
    let planar = list.planar_mirror(store).map(|i| list.items[i].entity);
    let mut seen = HashSet::new();
    let mut candidates: Vec<(bool, f64, &DrawItem)> = (list.items.iter())
        .filter(|item| item.material.shows_surroundings() && seen.insert(item.entity))
        .map(|item| (Some(item.entity) == planar, item.view_depth, item))
        .collect();
    if candidates.iter().all(|(is_planar, ..)| *is_planar) {
        return Vec::new();
    }
    let nearer = |a: &(bool, f64, &DrawItem), b: &(bool, f64, &DrawItem)| {
        (a.0.cmp(&b.0))
            .then(a.1.total_cmp(&b.1))
            .then(a.2.entity.cmp(&b.2.entity))
    };
    if candidates.len() > MAX_PROBES {
        candidates.select_nth_unstable_by(MAX_PROBES - 1, nearer);
        candidates.truncate(MAX_PROBES);
    }
    let mut chosen: Vec<EnvironmentProbe> = (candidates.into_iter())
        .filter_map(|(_, _, item)| {
            let (.., bounds, _, _) = drawables.get(item.entity).ok()?;
            let aabb = bounds.aabb();
            let centre = aabb.center();
            Some(EnvironmentProbe {
                entity: item.entity,
                centre,
                near: (1e-3 * 0.5 * (aabb.max - aabb.min).length()).max(1e-6),
                sphere_radius: store
                    .get(item.mesh)
                    .and_then(|m| sphere_radius(item, m, centre)),
                material: item.material,
                opaque: item.pass == Pass::Opaque,
            })
        })
        .collect();
    chosen.sort_by_key(|p| p.entity);
    chosen
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Mesh, Transform};

    fn item(transform: Transform) -> DrawItem {
        DrawItem {
            entity: Entity::PLACEHOLDER,
            mesh: MeshHandle(0),
            mode: ShadingMode::Phong,
            world_from_local: transform.to_affine(),
            material: Material::glass(1.5),
            lights: None,
            view_depth: 0.0,
            cull: Cull::Back,
            pass: Pass::Opaque,
            object: 0,
            predicted_error: None,
            receives_shadows: false,
            shadow_slots: [None; SHADOW_SLOTS],
        }
    }

    #[test]
    fn a_sphere_is_a_sphere_and_a_box_is_not_though_its_corners_are_equally_far() {
        let at = Transform::from_xyz(1.0, 2.0, 3.0);
        let centre = glam::DVec3::new(1.0, 2.0, 3.0);
        let r = sphere_radius(&item(at), &Mesh::uv_sphere(0.7, 32, 16), centre);
        assert!(r.is_some_and(|r| (r - 0.7).abs() < 1e-6), "{r:?}");
        assert_eq!(sphere_radius(&item(at), &Mesh::cube(1.0), centre), None);
        // Scaled unevenly, a sphere is an ellipsoid.
        let squashed = at.with_scale(glam::DVec3::new(1.0, 0.5, 1.0));
        assert_eq!(
            sphere_radius(&item(squashed), &Mesh::uv_sphere(0.7, 32, 16), centre),
            None
        );
    }
}
