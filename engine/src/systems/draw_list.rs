//! The draw list: per frame, what the render camera draws, in the order it is drawn. The
//! GPU extraction, the f64 reference, the inspector and the benchmark all read this one list
//! ([`DrawList`]), so the oracle cannot drift from what it measures.
//!
//! Per visible object it resolves the shading path (the object's override, else the camera's
//! setting; for auto, [`auto_shading::choose`] on the measured costs), the face culling and
//! the pass, and gives two-sided transparent objects two items (back faces first). Opaque
//! items are sorted by state (mode, culling, texture, mesh) so that runs sharing one can be
//! instanced, then by entity; transparent ones back to front.

use std::cmp::Ordering;
use std::collections::{HashMap, HashSet};

use bevy_ecs::prelude::*;

use crate::scene::{
    AutoSummary, Camera, CameraView, Cull, DrawItem, DrawList, FrameChanges, GatheredLights,
    GlobalTransform, LightCulling, Material, MeshHandle, MeshStore, ObjectLights, Pass,
    RenderTargetSize, Shading, ShadingOverride, VisibleEntities, WorldBounds,
};
use crate::systems::auto_shading::{self, MeshShape, ObjectSituation, ShadingCosts};
use crate::systems::render_camera;

/// The transparent draw order: farthest first (by the view depth of the bounds' centre), then
/// by entity; a two-sided object's back faces (`Cull::Front`) before its front faces.
pub fn back_to_front(a: &DrawItem, b: &DrawItem) -> Ordering {
    b.view_depth
        .total_cmp(&a.view_depth)
        .then(a.entity.cmp(&b.entity))
        .then(b.cull.cmp(&a.cull))
}

/// What the draw list reads of each object.
type Objects<'w, 's> = Query<
    'w,
    's,
    (
        &'static MeshHandle,
        &'static GlobalTransform,
        &'static Material,
        &'static WorldBounds,
        &'static ObjectLights,
        Option<&'static ShadingOverride>,
    ),
>;

/// Drawables whose material or shading override changed (or came) this frame.
type ChangedLooks<'w, 's> = Query<'w, 's, (), Or<(Changed<Material>, Changed<ShadingOverride>)>>;

/// What can change a draw list besides the earlier stages' outputs.
#[derive(bevy_ecs::system::SystemParam)]
pub struct DrawListInputs<'w, 's> {
    changed: ChangedLooks<'w, 's>,
    removed_materials: RemovedComponents<'w, 's, Material>,
    removed_overrides: RemovedComponents<'w, 's, ShadingOverride>,
    removed_cameras: RemovedComponents<'w, 's, Camera>,
    changes: Res<'w, FrameChanges>,
    culling: Res<'w, LightCulling>,
    size: Res<'w, RenderTargetSize>,
    costs: Option<Res<'w, ShadingCosts>>,
}

impl DrawListInputs<'_, '_> {
    /// Whether anything the list depends on may have changed since it was built; `cameras`
    /// tells whether a camera or its view did.
    fn changed(&mut self, cameras: bool, gathered: &Res<GatheredLights>) -> bool {
        let removed = self.removed_materials.read().count()
            + self.removed_overrides.read().count()
            + self.removed_cameras.read().count()
            > 0;
        cameras
            || removed
            || self.changes.bounds_changed
            || self.changes.culled
            || gathered.is_changed()
            || self.culling.is_changed()
            || self.size.is_changed()
            || self.costs.as_ref().is_some_and(|c| c.is_changed())
            || !self.changed.is_empty()
    }
}

/// Builds the frame's [`DrawList`] for the render camera. Objects with an invalid material
/// are left out with a warning (once per entity). Skipped when nothing it reads changed: an
/// unchanged frame keeps its list.
#[allow(clippy::too_many_arguments, reason = "a system's parameters")]
pub fn draw_list_build(
    cameras: Query<(Entity, Ref<Camera>, Ref<CameraView>, &VisibleEntities)>,
    objects: Objects,
    gathered: Res<GatheredLights>,
    store: Res<MeshStore>,
    mut inputs: DrawListInputs,
    mut list: ResMut<DrawList>,
    mut warned: Local<HashSet<Entity>>,
    mut shapes: Local<HashMap<(u64, MeshHandle), MeshShape>>,
    mut built: Local<bool>,
) {
    let cameras_changed = cameras
        .iter()
        .any(|(_, camera, view, _)| camera.is_changed() || view.is_changed());
    if *built && !inputs.changed(cameras_changed, &gathered) {
        return;
    }
    *built = true;
    let (size, costs) = (inputs.size.0, inputs.costs.as_deref());
    let list = &mut *list;
    list.items.clear();
    list.light_indices.clear();
    list.camera = None;
    list.transparent_start = 0;
    list.objects = 0;
    list.culled = 0;
    list.lights_evaluated = 0;
    list.auto = None;
    list.auto_uncalibrated = 0;
    let Some((camera_entity, camera, view, visible)) =
        render_camera(cameras.iter().map(|(e, c, ..)| (e, c.into_inner())))
            .and_then(|e| cameras.get(e).ok())
    else {
        return;
    };
    let view = view.into_inner();
    list.camera = Some(camera_entity);
    let forward_depth = |bounds: &WorldBounds| -> f64 {
        -view
            .view_from_world
            .transform_point3(bounds.aabb().center())
            .z
    };

    let mut transparent = Vec::new();
    for &entity in &visible.0 {
        let Ok((mesh, global, material, bounds, object_lights, shading)) = objects.get(entity)
        else {
            continue;
        };
        if let Err(reason) = material.validate() {
            if warned.insert(entity) {
                tracing::warn!(?entity, "not drawn: {reason}");
            }
            continue;
        }
        let light_list = object_lights.0.as_deref();
        list.lights_evaluated += light_list.map_or(gathered.lights.len(), <[u16]>::len);
        let lights = light_list.map(|l| {
            let start = list.light_indices.len() as u32;
            list.light_indices.extend_from_slice(l);
            start..list.light_indices.len() as u32
        });
        let setting = shading.map_or(camera.shading, |s| Shading::Fixed(s.0));
        let (mode, predicted_error) = match (setting, costs) {
            (Shading::Fixed(mode), _) => (mode, None),
            (Shading::Auto { .. }, None) => {
                list.auto_uncalibrated += 1;
                (crate::lighting::ShadingMode::Phong, None)
            }
            (Shading::Auto { budget }, Some(costs)) => {
                let key = (store.id(), *mesh);
                let shape = match shapes.get(&key) {
                    Some(shape) => *shape,
                    None => {
                        let Some(m) = store.get(*mesh) else {
                            continue;
                        };
                        *shapes.entry(key).or_insert_with(|| MeshShape::of(m))
                    }
                };
                let situation = ObjectSituation::new(
                    shape,
                    material,
                    global,
                    bounds,
                    gathered.resolve(light_list).copied().collect(),
                    view,
                    size,
                );
                let choice = auto_shading::choose(costs, &situation, budget);
                let summary = list.auto.get_or_insert_with(AutoSummary::default);
                summary.objects[choice.mode.index()] += 1;
                summary.max_predicted_error =
                    summary.max_predicted_error.max(choice.predicted_error);
                (choice.mode, Some(choice.predicted_error))
            }
        };
        let item = DrawItem {
            entity,
            mesh: *mesh,
            mode,
            world_from_local: global.affine,
            normal_matrix: global.normal_matrix(),
            material: *material,
            lights,
            view_depth: forward_depth(bounds),
            cull: if material.two_sided {
                Cull::None
            } else {
                Cull::Back
            },
            pass: Pass::Opaque,
            object: 0,
            predicted_error,
        };
        match (material.is_transparent(), material.two_sided) {
            (false, _) => list.items.push(item),
            (true, false) => transparent.push(DrawItem {
                pass: Pass::Transparent,
                ..item
            }),
            (true, true) => {
                transparent.push(DrawItem {
                    pass: Pass::Transparent,
                    cull: Cull::Front,
                    ..item.clone()
                });
                transparent.push(DrawItem {
                    pass: Pass::Transparent,
                    cull: Cull::Back,
                    ..item
                });
            }
        }
    }
    list.items
        .sort_by(|a, b| a.state().cmp(&b.state()).then(a.entity.cmp(&b.entity)));
    transparent.sort_by(back_to_front);
    list.transparent_start = list.items.len();
    list.items.append(&mut transparent);
    // Number the objects in draw order; a two-sided transparent object's items share one.
    let mut last: Option<Entity> = None;
    for item in &mut list.items {
        if last != Some(item.entity) || item.pass == Pass::Opaque {
            list.objects += 1;
        }
        item.object = list.objects as u32 - 1;
        last = Some(item.entity);
    }
    let drawables = objects.iter().count();
    list.culled = drawables.saturating_sub(list.objects);
}
