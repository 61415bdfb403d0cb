//! Environment probes: which curved mirrors and glass objects of the draw list the GPU gives
//! a cube map of their surroundings, and what those cube maps draw ([`EnvironmentProbes`]),
//! after the draw list.
//!
//! A probe is drawn from the centre of its object's bounds and sees all around it, so its
//! surroundings are every opaque drawable, the ones the camera culled too, each lit by every
//! light and shaded per fragment (an object's own shading override aside). They are built again only when something a probe may show changed (an object moved,
//! a material, mesh or light changed, the probes themselves changed); a camera that only
//! moves or turns keeps them, and the GPU keeps the cube maps drawn for their revision.

use bevy_ecs::prelude::*;

use crate::lighting::ShadingMode;
use crate::limits::MAX_PROBES;
use crate::scene::{
    Cull, DrawItem, DrawList, EnvironmentProbe, EnvironmentProbes, FrameChanges, GatheredLights,
    GlobalTransform, Material, MeshHandle, MeshStore, NotShadowReceiver, OpticsSettings, Pass,
    SHADOW_SLOTS, ShadingOverride, ViewSettings, WorldBounds,
};
use crate::systems::draw_list::{decide_shadows, next_revision, number_objects, sort_opaque};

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
    optics: Option<Res<OpticsSettings>>,
    view_settings: Option<Res<ViewSettings>>,
    mut probes: ResMut<EnvironmentProbes>,
    mut read_list: Local<u64>,
) {
    let scene_changed = changes.bounds_changed
        || changes.materials_changed
        || changes.meshes_changed
        || gathered.is_changed()
        || store.is_changed()
        || optics.as_ref().is_some_and(|o| o.is_changed())
        || view_settings.as_ref().is_some_and(|v| v.is_changed());
    if *read_list == list.revision && !scene_changed {
        return;
    }
    *read_list = list.revision;
    let chosen = choose(&list, &store, &drawables);
    if chosen == probes.probes && !(scene_changed && !chosen.is_empty()) {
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
    let settings = view_settings.as_deref().copied().unwrap_or_default();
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

/// The radius of `mesh` as `item` places it, when every vertex lies within a thousandth of
/// one distance from `centre`.
fn sphere_radius(item: &DrawItem, mesh: &crate::scene::Mesh, centre: glam::DVec3) -> Option<f64> {
    let matrix = glam::DMat4::from(item.world_from_local);
    let (mut near, mut far) = (f64::MAX, 0.0f64);
    for p in &mesh.positions {
        let r = (matrix.transform_point3(p.as_dvec3()) - centre).length();
        (near, far) = (near.min(r), far.max(r));
    }
    (far > 0.0 && far - near <= 1e-3 * far).then_some(far)
}

/// The draw list's mirrors and glass objects (kr or kt above 0), nearest first, at most
/// [`MAX_PROBES`]. The planar mirror is one too where there are others: the camera sees it
/// through its reflection pass, the other probes through its probe.
fn choose(list: &DrawList, store: &MeshStore, drawables: &Drawables) -> Vec<EnvironmentProbe> {
    let planar = list.planar_mirror(store).map(|i| list.items[i].entity);
    let mut candidates: Vec<(f64, EnvironmentProbe)> = Vec::new();
    for item in &list.items {
        if !item.material.shows_surroundings()
            || candidates.iter().any(|(_, p)| p.entity == item.entity)
        {
            continue;
        }
        let Ok((.., bounds, _, _)) = drawables.get(item.entity) else {
            continue;
        };
        let aabb = bounds.aabb();
        let half_diagonal = 0.5 * (aabb.max - aabb.min).length();
        let centre = aabb.center();
        candidates.push((
            item.view_depth,
            EnvironmentProbe {
                entity: item.entity,
                centre,
                near: (1e-3 * half_diagonal).max(1e-6),
                sphere_radius: store
                    .get(item.mesh)
                    .and_then(|m| sphere_radius(item, m, centre)),
            },
        ));
    }
    if candidates.iter().all(|(_, p)| Some(p.entity) == planar) {
        return Vec::new();
    }
    candidates.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.entity.cmp(&b.1.entity)));
    candidates.truncate(MAX_PROBES);
    candidates.into_iter().map(|(_, p)| p).collect()
}
