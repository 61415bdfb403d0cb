//! The draw list: per frame, what the render camera draws, in the order it is drawn. The
//! GPU extraction, the f64 reference, the inspector and the benchmark all read this one list
//! ([`DrawList`]), so the oracle cannot drift from what it measures.
//!
//! Per visible object it resolves the shading path (the object's override, else the camera's
//! setting; for auto, [`auto_shading::choose`] on the measured costs), the face culling and
//! the pass, and gives two-sided transparent objects two items (back faces first). Opaque
//! items are sorted by state (mode, culling, texture, alpha test, mesh) so that runs sharing one can be
//! instanced, front to back within a run and the runs nearest first (see [`sort_opaque`]);
//! transparent ones back to front.
//!
//! Three speeds: a frame where nothing it reads changed keeps the list; a frame where only
//! positions, bounds, light lists or the view changed (the same visible objects, looks and
//! shading, no auto) updates the items of the objects that changed where they stand and
//! repairs the order around them (see [`repair_order`]), so that its cost follows what
//! moved, not the scene; anything else builds the list anew. A test holds the second equal
//! to the third.

use std::cmp::Ordering;
use std::collections::{HashMap, HashSet};

use bevy_ecs::prelude::*;

use crate::lighting::ShadingMode;
use crate::scene::{
    AutoSummary, Camera, CameraView, Cull, DrawItem, DrawList, FrameChanges, GatheredLights,
    GlobalTransform, LightCulling, Material, MeshHandle, MeshStore, NotShadowReceiver,
    ObjectLights, Pass, RenderTargetSize, SHADOW_SLOTS, Shading, ShadingOverride,
    VISIBILITY_LIGHTS, ViewSettings, ViewVisibility, VisibleEntities, WorldBounds,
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

/// The opaque draw order: items of one state (what an instanced draw shares) together, front
/// to back by view depth, then by entity; the runs nearest first, by their nearest item.
/// Front to back, a fragment behind one already drawn fails the early depth test and is
/// never shaded (the pipelines without a discard let that test run first); a depth pre-pass
/// would shade as little but draw the whole geometry again (docs/PERFORMANCE.md, "Overdraw").
pub(crate) fn sort_opaque(items: &mut Vec<DrawItem>) {
    let by_state = |a: &DrawItem, b: &DrawItem| {
        (a.state().cmp(&b.state()))
            .then(a.view_depth.total_cmp(&b.view_depth))
            .then(a.entity.cmp(&b.entity))
    };
    // The keys are unique (entities are), so the unstable sort is deterministic; on a list
    // already in order (a still camera) it is one pass.
    items.sort_unstable_by(by_state);
    let mut runs: Vec<(f64, std::ops::Range<usize>)> = runs_of(items)
        .into_iter()
        .map(|run| (items[run.start].view_depth, run))
        .collect();
    let nearer =
        |a: &(f64, std::ops::Range<usize>), b: &(f64, std::ops::Range<usize>)| a.0.total_cmp(&b.0);
    if !runs.is_sorted_by(|a, b| nearer(a, b).is_le()) {
        // Runs at equal depths keep the state order: the sort is stable.
        runs.sort_by(nearer);
        let mut sorted = Vec::with_capacity(items.len());
        for (_, run) in &runs {
            sorted.extend_from_slice(&items[run.clone()]);
        }
        *items = sorted;
    }
}

/// The runs of consecutive opaque items sharing a state (one instanced draw each, at most).
fn runs_of(items: &[DrawItem]) -> Vec<std::ops::Range<usize>> {
    let mut runs: Vec<std::ops::Range<usize>> = Vec::new();
    for (i, item) in items.iter().enumerate() {
        match runs.last_mut() {
            Some(run) if items[run.start].state() == item.state() => run.end = i + 1,
            _ => runs.push(i..i + 1),
        }
    }
    runs
}

/// Whether the opaque runs are in the order [`sort_opaque`] gives them: nearest first by
/// their nearest item, runs at equal depths in state order.
fn runs_in_order(items: &[DrawItem], runs: &[std::ops::Range<usize>]) -> bool {
    runs.windows(2).all(|pair| {
        let (a, b) = (&items[pair[0].start], &items[pair[1].start]);
        match a.view_depth.total_cmp(&b.view_depth) {
            Ordering::Less => true,
            Ordering::Equal => a.state() < b.state(),
            Ordering::Greater => false,
        }
    })
}

/// The order of two opaque items of one run: front to back, then by entity.
fn opaque_before(a: &DrawItem, b: &DrawItem) -> bool {
    a.view_depth
        .total_cmp(&b.view_depth)
        .then(a.entity.cmp(&b.entity))
        .is_lt()
}

/// How far a changed item may stand from its place, as far as its neighbours tell, for the
/// insertion ([`repair_order`]) to be the cheaper repair: past it, [`merge_pending`].
const NEAR: usize = 16;

/// Puts the `pending` items back in the order `before` (see [`repair_order`]): by insertion
/// when each changed item's place is near (so that the cost is the changed items and the
/// places they pass), by a merge when some item is farther than [`NEAR`] places from its
/// place (moving an item of some 200 bytes across many places costs more than one pass over
/// all of them: objects of equal view depth, a row of them facing the camera, are thousands
/// of places wide).
fn reorder(
    items: &mut [DrawItem],
    pending: &mut [bool],
    before: impl Fn(&DrawItem, &DrawItem) -> bool + Copy,
    budget: &mut usize,
    moved: &mut Vec<std::ops::Range<usize>>,
    offset: usize,
) -> bool {
    // Only an item going left moves far in the insertion: one going right is passed by the
    // items after it, each moving one place. With many changed items the look is not taken
    // (it would read the list once more): the insertion's budget falls back to a sort.
    let far = |q: usize| {
        let x = &items[q];
        let left = (1..=NEAR.min(q))
            .take_while(|&d| before(x, &items[q - d]))
            .count();
        left == NEAR
    };
    let changed = pending.iter().filter(|&&p| p).count();
    let mut q = 0;
    while let Some(k) = (changed <= items.len() / 8)
        .then(|| pending[q..].iter().position(|&p| p))
        .flatten()
    {
        q += k;
        if far(q) {
            merge_pending(items, pending, before, moved, offset);
            return true;
        }
        q += 1;
    }
    repair_order(items, pending, before, budget, moved, offset)
}

/// Puts the `pending` items back in the order `before`, where the others are in that order:
/// the others closed up, the pending ones sorted apart and merged in from the back. Every
/// item moves at most twice.
fn merge_pending(
    items: &mut [DrawItem],
    pending: &mut [bool],
    before: impl Fn(&DrawItem, &DrawItem) -> bool,
    moved: &mut Vec<std::ops::Range<usize>>,
    offset: usize,
) {
    let mut taken: Vec<DrawItem> = Vec::new();
    let mut kept = 0;
    for r in 0..items.len() {
        if pending[r] {
            taken.push(items[r].clone());
        } else {
            // What `kept` held is taken already, or is a kept item moved down before.
            items.swap(kept, r);
            kept += 1;
        }
    }
    pending.fill(false);
    taken.sort_unstable_by(|a, b| {
        if before(a, b) {
            Ordering::Less
        } else if before(b, a) {
            Ordering::Greater
        } else {
            Ordering::Equal
        }
    });
    let (mut i, mut j) = (kept, taken.len());
    let mut out = items.len();
    while j > 0 {
        out -= 1;
        if i > 0 && before(&taken[j - 1], &items[i - 1]) {
            items.swap(out, i - 1);
            i -= 1;
        } else {
            j -= 1;
            std::mem::swap(&mut items[out], &mut taken[j]);
        }
    }
    moved.push(offset..offset + items.len());
}

/// Puts the `pending` items of `items` (those whose key changed) back in the order `before`,
/// where every other item is already in that order among the others: an insertion sort that
/// visits only the pending items and the items they pass. Items go left only: the items
/// before the one being placed are in order, and a pending item that belongs further right
/// is passed by the ones that come after it. A stretch of items that did not change, once its
/// first is in order after the placed ones, is in order up to the next pending item (its items
/// were in order among themselves), so it is skipped. The cost is the pending items plus the
/// places moved, in the worst case all of them (then a sort is cheaper: false once more than
/// `budget` places have been moved, leaving `items` a permutation to be sorted). `moved` gets
/// the ranges whose items changed places.
fn repair_order(
    items: &mut [DrawItem],
    pending: &mut [bool],
    before: impl Fn(&DrawItem, &DrawItem) -> bool,
    budget: &mut usize,
    moved: &mut Vec<std::ops::Range<usize>>,
    offset: usize,
) -> bool {
    let next_pending =
        |pending: &[bool], from: usize| pending[from..].iter().position(|&p| p).map(|k| from + k);
    let Some(mut q) = next_pending(pending, 0) else {
        return true;
    };
    loop {
        pending[q] = false;
        let mut j = q;
        while j > 0 && before(&items[q], &items[j - 1]) {
            j -= 1;
        }
        if j < q {
            if q - j > *budget {
                pending.fill(false);
                return false;
            }
            *budget -= q - j;
            items[j..=q].rotate_right(1);
            moved.push(offset + j..offset + q + 1);
        }
        // `items[..=q]` is in order, its last the greatest.
        let following = q + 1;
        if following == items.len() {
            return true;
        }
        if !pending[following] && !before(&items[following], &items[q]) {
            match next_pending(pending, following) {
                Some(p) => q = p,
                None => return true,
            }
        } else {
            q = following;
        }
    }
}

/// What the draw list reads of each object.
type ObjectData = (
    Entity,
    &'static MeshHandle,
    &'static GlobalTransform,
    &'static Material,
    &'static WorldBounds,
    &'static ObjectLights,
    Option<&'static ShadingOverride>,
    &'static ViewVisibility,
    Has<NotShadowReceiver>,
);
type Objects<'w, 's> = Query<'w, 's, ObjectData>;
type ObjectItem<'a> = bevy_ecs::query::QueryItem<'a, 'a, ObjectData>;

/// Drawables whose shading override changed or that stopped receiving shadows this frame:
/// with a changed material or mesh, what decides an item's path, culling, pass and place in
/// the order. (Only entities with those components are scanned: few.)
pub(crate) type ChangedLooks<'w, 's> =
    Query<'w, 's, (), Or<(Changed<ShadingOverride>, Added<NotShadowReceiver>)>>;

/// The cameras, with whether each, its view and its visible list changed.
type Cameras<'w, 's> = Query<
    'w,
    's,
    (
        Entity,
        Ref<'static, Camera>,
        Ref<'static, CameraView>,
        Ref<'static, VisibleEntities>,
    ),
>;

/// What can change a draw list besides the earlier stages' outputs.
#[derive(bevy_ecs::system::SystemParam)]
pub struct DrawListInputs<'w, 's> {
    changed: ChangedLooks<'w, 's>,
    /// Materials that changed (or came): a scan of every drawable, published in
    /// [`FrameChanges`] for the shadow views. (Mesh changes come from the bounds stage's.)
    materials: Query<'w, 's, (), Changed<Material>>,
    removed_materials: RemovedComponents<'w, 's, Material>,
    removed_overrides: RemovedComponents<'w, 's, ShadingOverride>,
    removed_cameras: RemovedComponents<'w, 's, Camera>,
    removed_receivers: RemovedComponents<'w, 's, NotShadowReceiver>,
    changes: ResMut<'w, FrameChanges>,
    culling: Res<'w, LightCulling>,
    size: Res<'w, RenderTargetSize>,
    costs: Option<Res<'w, ShadingCosts>>,
    view_settings: Option<Res<'w, ViewSettings>>,
    /// The view settings the list was last built with.
    built_with: Local<'s, ViewSettings>,
}

impl DrawListInputs<'_, '_> {
    /// Whether an item's looks (material, override, mesh) or the cameras may have changed: the
    /// list must then be built anew. Reads this frame's removals (once).
    fn looks_changed(&mut self) -> bool {
        let removed = self.removed_materials.read().count()
            + self.removed_overrides.read().count()
            + self.removed_cameras.read().count()
            + self.removed_receivers.read().count()
            > 0;
        // Compared by value: a removed resource is a change too.
        let settings = self.view_settings();
        let view_changed = *self.built_with != settings;
        *self.built_with = settings;
        let materials = crate::systems::any_match(&self.materials);
        self.changes.materials_changed = materials;
        removed
            || view_changed
            || materials
            || self.changes.meshes_changed
            || crate::systems::any_match(&self.changed)
    }

    /// The view's shading and highlight overrides (none when the resource is absent).
    fn view_settings(&self) -> ViewSettings {
        self.view_settings.as_deref().copied().unwrap_or_default()
    }

    /// Whether anything else the list depends on may have changed; `cameras` tells whether a
    /// camera or its view did.
    fn others_changed(&self, cameras: bool, gathered: &Res<GatheredLights>) -> bool {
        cameras
            || self.changes.bounds_changed
            || self.changes.culled
            || gathered.is_changed()
            || self.culling.is_changed()
            || self.size.is_changed()
            || self.costs.as_ref().is_some_and(|c| c.is_changed())
    }
}

/// What every item of the frame is built from.
struct ItemContext<'a> {
    gathered: &'a GatheredLights,
    store: &'a MeshStore,
    shapes: &'a HashMap<(u64, MeshHandle), MeshShape>,
    camera: &'a Camera,
    settings: ViewSettings,
    view: &'a CameraView,
    size: glam::UVec2,
    costs: Option<&'a ShadingCosts>,
}

impl ItemContext<'_> {
    /// Appends the items of `objects` to `out` (opaque ones) and `transparent`, straight into
    /// buffers kept from frame to frame: at 100 000 objects the stage's time is mostly memory
    /// traffic, and each extra copy or fresh allocation of the items showed in it.
    fn add_items<'a>(
        &self,
        objects: impl Iterator<Item = ObjectItem<'a>>,
        out: &mut DrawList,
        transparent: &mut Vec<DrawItem>,
        invalid: &mut Vec<(Entity, String)>,
    ) {
        for (entity, mesh, global, material, bounds, object_lights, shading, ..) in objects {
            if let Err(reason) = material.validate() {
                invalid.push((entity, reason));
                continue;
            }
            if self.store.get(*mesh).is_none() {
                invalid.push((
                    entity,
                    format!("its mesh {mesh:?} is not in the mesh store"),
                ));
                continue;
            }
            let material = &self.settings.material_of(material);
            let light_list = object_lights.0.as_deref();
            out.lights_evaluated += light_list.map_or(self.gathered.lights.len(), <[u16]>::len);
            let lights = light_list.map(|l| {
                let start = out.light_indices.len() as u32;
                out.light_indices.extend_from_slice(l);
                start..out.light_indices.len() as u32
            });
            let camera_shading = self.settings.shading_of(self.camera.shading);
            let setting = shading.map_or(camera_shading, |s| Shading::Fixed(s.0));
            let (mode, predicted_error) = match (setting, self.costs) {
                (Shading::Fixed(mode), _) => (mode, None),
                (Shading::Auto { .. }, None) => {
                    out.auto_uncalibrated += 1;
                    (ShadingMode::Phong, None)
                }
                (Shading::Auto { budget }, Some(costs)) => {
                    let Some(shape) = self.shapes.get(&(self.store.id(), *mesh)) else {
                        continue; // no such mesh: nothing to draw
                    };
                    let situation = ObjectSituation::new(
                        *shape,
                        material,
                        global,
                        bounds,
                        self.gathered.resolve(light_list).copied().collect(),
                        self.view,
                        self.size,
                    );
                    let choice = auto_shading::choose(costs, &situation, budget);
                    let summary = out.auto.get_or_insert_with(AutoSummary::default);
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
                material: *material,
                lights,
                view_depth: -self
                    .view
                    .view_from_world
                    .transform_point3(bounds.aabb().center())
                    .z,
                cull: if material.two_sided {
                    Cull::None
                } else {
                    Cull::Back
                },
                pass: Pass::Opaque,
                object: 0,
                predicted_error,
                receives_shadows: false,
                shadow_slots: [None; SHADOW_SLOTS],
            };
            match (material.is_transparent(), material.two_sided) {
                (false, _) => out.items.push(item),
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
    }
}

/// Drawables whose world matrix, bounds or light list changed this frame.
type Moved<'w, 's> = Query<
    'w,
    's,
    (
        Entity,
        &'static GlobalTransform,
        &'static WorldBounds,
        Ref<'static, ObjectLights>,
    ),
    (
        With<MeshHandle>,
        Or<(
            Changed<GlobalTransform>,
            Changed<WorldBounds>,
            Changed<ObjectLights>,
        )>,
    ),
>;

/// A revision no list had before ([`DrawList::revision`]).
pub(crate) fn next_revision() -> u64 {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

/// Builds the frame's [`DrawList`] for the render camera. Objects with an invalid material
/// are left out with a warning (once per entity). Skipped when nothing it reads changed: an
/// unchanged frame keeps its list.
#[allow(clippy::too_many_arguments, reason = "a system's parameters")]
pub fn draw_list_build(
    cameras: Cameras,
    objects: Objects,
    moved: Moved,
    gathered: Res<GatheredLights>,
    store: Res<MeshStore>,
    mut inputs: DrawListInputs,
    mut list: ResMut<DrawList>,
    mut warned: Local<HashSet<Entity>>,
    mut shapes: Local<HashMap<(u64, MeshHandle), MeshShape>>,
    mut built: Local<bool>,
    mut transparent: Local<Vec<DrawItem>>,
    mut index: Local<ListIndex>,
) {
    let cameras_changed = cameras
        .iter()
        .any(|(_, camera, view, _)| camera.is_changed() || view.is_changed());
    let looks_changed = inputs.looks_changed();
    if *built && !looks_changed && !inputs.others_changed(cameras_changed, &gathered) {
        return;
    }
    // The same items as last frame (same camera and shading, same visible objects, same
    // looks, no auto): only what moves changes, and the list is updated where it stands.
    // The lights' lists and shadow slots stand too: only the objects that changed are
    // visited (every one when the view moved: their view depths all changed).
    if *built && !looks_changed && !inputs.culling.is_changed() && !gathered.is_changed() {
        let render = render_camera(cameras.iter().map(|(e, c, ..)| (e, c.into_inner())));
        if let Some((entity, camera, view, visible)) = render.and_then(|e| cameras.get(e).ok())
            && list.camera == Some(entity)
            && !camera.is_changed()
            && !visible.is_changed()
            && !inputs.view_settings().shading_of(camera.shading).is_auto()
        {
            let updated = if view.is_changed() {
                let all = objects.iter().map(|o| ObjectUpdate {
                    entity: o.0,
                    global: o.2,
                    bounds: o.4,
                    lights: Some(o.5.0.as_deref()),
                });
                update_in_place(&mut list, &mut index, all, &gathered, &view)
            } else {
                let changed = moved.iter().map(|(entity, global, bounds, lights)| {
                    let changed = lights.is_changed();
                    ObjectUpdate {
                        entity,
                        global,
                        bounds,
                        lights: changed.then(|| lights.into_inner().0.as_deref()),
                    }
                });
                update_in_place(&mut list, &mut index, changed, &gathered, &view)
            };
            if updated {
                list.culled = objects.iter().len().saturating_sub(list.objects);
                list.updated_in_place = true;
                list.revision = next_revision();
                return;
            }
        }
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
    list.updated_in_place = false;
    list.revision = next_revision();
    list.changed_items = None;
    let Some((camera_entity, camera, view, visible)) =
        render_camera(cameras.iter().map(|(e, c, ..)| (e, c.into_inner())))
            .and_then(|e| cameras.get(e).ok())
    else {
        return;
    };
    let (view, visible) = (view.into_inner(), visible.into_inner());
    list.camera = Some(camera_entity);
    // Auto shading reads each mesh's shape: measured here, once per mesh, before the loop.
    let settings = inputs.view_settings();
    let auto = settings.shading_of(camera.shading).is_auto() && costs.is_some();
    if auto {
        for &entity in &visible.0 {
            if let Ok((_, mesh, ..)) = objects.get(entity)
                && let Some(m) = store.get(*mesh)
            {
                shapes
                    .entry((store.id(), *mesh))
                    .or_insert_with(|| MeshShape::of(m));
            }
        }
    }
    let context = ItemContext {
        gathered: &gathered,
        store: &store,
        shapes: &shapes,
        camera: &camera,
        settings,
        view,
        size,
        costs,
    };
    // With one active camera its visible objects are those marked visible: read in table
    // order, which is several times faster than looking each one up (a lookup per object was
    // most of the stage's time at 100 000 objects). The order does not matter: the list is
    // sorted into a total order below.
    let active = cameras.iter().filter(|(_, c, ..)| c.active).count();
    let mut invalid = Vec::new();
    if active == 1 {
        let visible = objects.iter().filter(|item| item.7.0);
        context.add_items(visible, list, &mut transparent, &mut invalid);
    } else {
        let visible = visible.0.iter().filter_map(|&e| objects.get(e).ok());
        context.add_items(visible, list, &mut transparent, &mut invalid);
    }
    for (entity, reason) in invalid {
        if warned.insert(entity) {
            tracing::warn!(?entity, "not drawn: {reason}");
        }
    }
    sort_opaque(&mut list.items);
    transparent.sort_by(back_to_front);
    list.transparent_start = list.items.len();
    list.items.append(&mut transparent);
    number_objects(list);
    decide_shadows(list, &gathered, |entity| {
        objects.get(entity).is_ok_and(|o| !o.8)
    });
    list.culled = objects.iter().len().saturating_sub(list.objects);
    index.rebuild(list);
}

/// Which lights' shadows each item takes, decided here once for every consumer: whether it
/// receives shadows, its shadow slots, and the frame's visibility lights.
pub(crate) fn decide_shadows(
    list: &mut DrawList,
    gathered: &GatheredLights,
    receiver: impl Fn(Entity) -> bool,
) {
    let casts = |light: u16| {
        gathered
            .shadows
            .get(light as usize)
            .is_some_and(Option::is_some)
    };
    let casting: Vec<u16> = (0..gathered.lights.len() as u16)
        .filter(|&i| casts(i))
        .collect();
    list.shadow_lights = std::array::from_fn(|k| casting.get(k).copied());
    for k in 0..list.items.len() {
        let item = &list.items[k];
        let receives = !casting.is_empty() && receiver(item.entity);
        let slots = if receives {
            shadow_slots_of(list.lights_of(item), casts, &list.shadow_lights)
        } else {
            [None; SHADOW_SLOTS]
        };
        let item = &mut list.items[k];
        item.receives_shadows = receives;
        item.shadow_slots = slots;
    }
}

/// A receiver's shadow slots: the first shadow-casting lights of its list, or of the frame
/// (`shadow_lights`, in the gathered order) when it takes every light.
fn shadow_slots_of(
    listed: Option<&[u16]>,
    casts: impl Fn(u16) -> bool,
    shadow_lights: &[Option<u16>; VISIBILITY_LIGHTS],
) -> [Option<u16>; SHADOW_SLOTS] {
    match listed {
        None => std::array::from_fn(|k| shadow_lights[k]),
        Some(lights) => {
            let mut taken = lights.iter().copied().filter(|&i| casts(i));
            std::array::from_fn(|_| taken.next())
        }
    }
}

/// Numbers the objects in draw order; a two-sided transparent object's items share one.
pub(crate) fn number_objects(list: &mut DrawList) {
    number_objects_from(list, 0);
}

/// Numbers the objects of the items from `first` on, where the items before are numbered
/// (the opaque ones by their place: `first` is 0 or the first transparent item).
fn number_objects_from(list: &mut DrawList, first: usize) {
    list.objects = first;
    let mut last: Option<Entity> = None;
    for item in &mut list.items[first..] {
        if last != Some(item.entity) || item.pass == Pass::Opaque {
            list.objects += 1;
        }
        item.object = list.objects as u32 - 1;
        last = Some(item.entity);
    }
}

/// What the stage keeps from frame to frame to bring its list up to date where it stands,
/// touching only the items of the objects that changed.
#[derive(Default)]
pub struct ListIndex {
    /// Per entity index, the place of the entity's first item (`u32::MAX`: none).
    slots: Vec<u32>,
    /// The opaque runs (items sharing a state), in order: their places do not change while
    /// the list is updated in place (no item changes its state).
    runs: Vec<std::ops::Range<usize>>,
    /// Per item, whether its key changed this frame (all false between frames).
    pending: Vec<bool>,
    /// Entries of the list's `light_indices` that no item points to any more.
    stale_lights: usize,
}

impl ListIndex {
    /// Indexes a list just built (or sorted) anew.
    fn rebuild(&mut self, list: &DrawList) {
        self.slots.clear();
        self.place(list, 0..list.items.len());
        self.runs = runs_of(list.opaque());
        self.pending.clear();
        self.pending.resize(list.items.len(), false);
        self.stale_lights = 0;
    }

    /// Notes the places of the items in `range`: an entity's first item (the second of a
    /// two-sided transparent object follows its first).
    fn place(&mut self, list: &DrawList, range: std::ops::Range<usize>) {
        for k in range {
            let entity = list.items[k].entity;
            if k > 0 && list.items[k - 1].entity == entity {
                continue;
            }
            let i = entity.index_u32() as usize;
            if i >= self.slots.len() {
                self.slots.resize(i + 1, u32::MAX);
            }
            self.slots[i] = k as u32;
        }
    }

    /// The place of `entity`'s first item, if it has one.
    /// Where `entity`'s first item was placed, if anywhere (the item there may be another
    /// entity's now: check).
    fn slot(&self, entity: Entity) -> Option<usize> {
        let slot = *self.slots.get(entity.index_u32() as usize)?;
        (slot != u32::MAX).then_some(slot as usize)
    }
}

/// Asks for the cache lines of `item` before they are needed (a hint: no effect elsewhere).
#[inline(always)]
fn prefetch(item: &DrawItem) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        let at = (item as *const DrawItem).cast::<i8>();
        // SAFETY: a prefetch reads nothing and faults on no address; SSE is part of every
        // x86-64. The item's first bytes (its entity) and its world matrix.
        unsafe {
            _mm_prefetch::<_MM_HINT_T0>(at);
            _mm_prefetch::<_MM_HINT_T0>(at.wrapping_add(64));
            _mm_prefetch::<_MM_HINT_T0>(at.wrapping_add(128));
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = item;
}

/// What changed about one object since its items were last written.
struct ObjectUpdate<'a> {
    entity: Entity,
    global: &'a GlobalTransform,
    bounds: &'a WorldBounds,
    /// The object's new light list, where it changed.
    lights: Option<Option<&'a [u16]>>,
}

/// Brings last frame's items up to date where only positions, bounds, light lists or the
/// view changed (the same objects drawn the same way, the same lights): the items of the
/// objects in `updates` get their world matrix, view depth and light list anew, and the
/// order is repaired around them ([`repair_order`]); a list whose order needs more than that
/// is sorted again. The other items keep their place and their data. False when an updated
/// object has no item it should have (the list must be built anew).
fn update_in_place<'a>(
    list: &mut DrawList,
    index: &mut ListIndex,
    updates: impl Iterator<Item = ObjectUpdate<'a>>,
    gathered: &GatheredLights,
    view: &CameraView,
) -> bool {
    let list = &mut *list;
    if index.pending.len() != list.items.len() {
        return false;
    }
    let evaluated = |l: Option<&[u16]>| l.map_or(gathered.lights.len(), <[u16]>::len);
    let casts = |light: u16| {
        gathered
            .shadows
            .get(light as usize)
            .is_some_and(Option::is_some)
    };
    let mut changed: Vec<std::ops::Range<usize>> = Vec::new();
    // The items are read in the order the objects come (table order), not in their own: each
    // is a cache miss, so the ones a few updates ahead are asked for early.
    let updates: Vec<(usize, ObjectUpdate)> = updates
        .filter_map(|u| index.slot(u.entity).map(|slot| (slot, u)))
        .filter(|&(slot, _)| slot < list.items.len())
        .collect();
    const AHEAD: usize = 12;
    for k in 0..updates.len() {
        if let Some(&(ahead, _)) = updates.get(k + AHEAD) {
            prefetch(&list.items[ahead]);
        }
        let (slot, ref update) = updates[k];
        if list.items[slot].entity != update.entity {
            continue; // not drawn (out of view)
        }
        // A two-sided transparent object's two items are neighbours (equal keys but for the
        // side): both follow the object.
        let count = 1 + list
            .items
            .get(slot + 1)
            .is_some_and(|i| i.entity == update.entity) as usize;
        let view_depth = -view
            .view_from_world
            .transform_point3(update.bounds.aabb().center())
            .z;
        let lights = update.lights.map(|new| {
            let old = list.items[slot].lights.clone();
            let old_list = list.lights_of(&list.items[slot]);
            list.lights_evaluated =
                (list.lights_evaluated + evaluated(new)).saturating_sub(evaluated(old_list));
            match (old, new) {
                (Some(old), Some(new)) if old.len() == new.len() => {
                    list.light_indices[old.start as usize..old.end as usize].copy_from_slice(new);
                    Some(old)
                }
                (old, new) => {
                    index.stale_lights += old.map_or(0, |o| o.len());
                    new.map(|l| {
                        let start = list.light_indices.len() as u32;
                        list.light_indices.extend_from_slice(l);
                        start..list.light_indices.len() as u32
                    })
                }
            }
        });
        let slots = lights.as_ref().map(|lights| {
            let listed = lights
                .as_ref()
                .map(|r| &list.light_indices[r.start as usize..r.end as usize]);
            shadow_slots_of(listed, casts, &list.shadow_lights)
        });
        for (item, pending) in list.items[slot..slot + count]
            .iter_mut()
            .zip(&mut index.pending[slot..slot + count])
        {
            item.world_from_local = update.global.affine;
            item.view_depth = view_depth;
            if let (Some(lights), Some(slots)) = (&lights, slots) {
                item.lights = lights.clone();
                if item.receives_shadows {
                    item.shadow_slots = slots;
                }
            }
            *pending = true;
        }
        changed.push(slot..slot + count);
    }
    if index.stale_lights > 4096 && index.stale_lights > list.light_indices.len() / 2 {
        compact_lights(list);
        index.stale_lights = 0;
        changed.push(0..list.items.len()); // every item's light range moved
    }
    if changed.is_empty() {
        list.changed_items = Some((list.revision, Vec::new()));
        return true;
    }
    // Items move within their run only: the runs keep their places.
    let mut budget = list.items.len().max(1024);
    let mut moved = Vec::new();
    let start = list.transparent_start;
    let mut repaired = true;
    for run in &index.runs {
        repaired &= reorder(
            &mut list.items[run.clone()],
            &mut index.pending[run.clone()],
            opaque_before,
            &mut budget,
            &mut moved,
            run.start,
        );
    }
    let transparent_moved = moved.len();
    repaired &= reorder(
        &mut list.items[start..],
        &mut index.pending[start..],
        |a, b| back_to_front(a, b).is_lt(),
        &mut budget,
        &mut moved,
        start,
    );
    if !repaired || !runs_in_order(&list.items, &index.runs) {
        // Far from sorted, or the runs changed order: sort as a new list is sorted.
        let mut transparent = list.items.split_off(start);
        sort_opaque(&mut list.items);
        transparent.sort_by(back_to_front);
        list.items.append(&mut transparent);
        number_objects(list);
        index.rebuild(list);
        list.changed_items = None;
        return true;
    }
    // Opaque items are numbered by their place; a two-sided transparent object's two share.
    for range in &moved[..transparent_moved] {
        for k in range.clone() {
            list.items[k].object = k as u32;
        }
    }
    if moved.len() > transparent_moved {
        number_objects_from(list, start);
        changed.push(start..list.items.len());
    }
    for range in moved {
        index.place(list, range.clone());
        changed.push(range);
    }
    list.changed_items = Some((list.revision, merge_ranges(changed)));
    true
}

/// The places `ranges` cover, as few sorted ranges.
fn merge_ranges(mut ranges: Vec<std::ops::Range<usize>>) -> Vec<std::ops::Range<u32>> {
    ranges.sort_unstable_by_key(|r| r.start);
    let mut merged: Vec<std::ops::Range<u32>> = Vec::new();
    for r in ranges {
        let r = r.start as u32..r.end as u32;
        match merged.last_mut() {
            Some(last) if r.start <= last.end => last.end = last.end.max(r.end),
            _ => merged.push(r),
        }
    }
    merged
}

/// Writes `light_indices` anew with only the lists items point to.
fn compact_lights(list: &mut DrawList) {
    let old = std::mem::take(&mut list.light_indices);
    let mut previous: Option<(u32, Option<std::ops::Range<u32>>)> = None;
    for item in &mut list.items {
        let lights = match &previous {
            Some((object, lights)) if *object == item.object => lights.clone(),
            _ => item.lights.as_ref().map(|r| {
                let start = list.light_indices.len() as u32;
                list.light_indices
                    .extend_from_slice(&old[r.start as usize..r.end as usize]);
                start..list.light_indices.len() as u32
            }),
        };
        item.lights = lights.clone();
        previous = Some((item.object, lights));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Mesh, PointLight, Transform, new_world};
    use crate::systems::run_pipeline;

    /// A large list (past the stages' parallel size): every visible object is an item (two
    /// for two-sided transparent ones), with its own light list and material, in the
    /// documented order.
    #[test]
    fn a_large_list_holds_every_visible_object_with_its_own_lights() {
        use crate::systems::PARALLEL_MIN_ITEMS;
        let mut random = crate::random::SplitMix64(9);
        let mut world = new_world();
        let cube = world.resource_mut::<MeshStore>().add(Mesh::cube(0.2));
        for _ in 0..3 * PARALLEL_MIN_ITEMS {
            let mut material = Material::matte(glam::Vec3::splat(random.next_f64() as f32));
            material.opacity = if random.next_f64() < 0.2 { 0.5 } else { 1.0 };
            material.two_sided = random.next_f64() < 0.3;
            let (x, z) = (random.range(-30.0, 30.0), random.range(-30.0, 30.0));
            world.spawn((cube, material, Transform::from_xyz(x, 0.0, z)));
        }
        for _ in 0..20 {
            let (x, z) = (random.range(-30.0, 30.0), random.range(-30.0, 30.0));
            let light = PointLight {
                range: Some(6.0),
                ..Default::default()
            };
            world.spawn((light, Transform::from_xyz(x, 1.0, z)));
        }
        world.spawn((
            Camera::default(),
            Transform::from_xyz(0.0, 60.0, 0.1).looking_at(glam::DVec3::ZERO, glam::DVec3::Y),
        ));
        run_pipeline(&mut world);
        let visible = world
            .query::<&VisibleEntities>()
            .single(&world)
            .unwrap()
            .0
            .clone();
        let list = world.resource::<DrawList>();
        let mut seen = HashMap::new();
        for (k, item) in list.items.iter().enumerate() {
            *seen.entry(item.entity).or_insert(0) += 1;
            let entity = world.entity(item.entity);
            assert_eq!(&item.material, entity.get::<Material>().unwrap());
            let lights = entity.get::<ObjectLights>().unwrap().0.as_deref();
            assert_eq!(
                list.lights_of(item),
                lights,
                "item {k}: another object's lights"
            );
            assert_eq!(
                item.pass == Pass::Transparent,
                item.material.is_transparent()
            );
        }
        assert!(
            visible.len() > 2 * PARALLEL_MIN_ITEMS,
            "{} visible",
            visible.len()
        );
        for entity in visible {
            let m = world.get::<Material>(entity).unwrap();
            let expected = if m.is_transparent() && m.two_sided {
                2
            } else {
                1
            };
            assert_eq!(seen.get(&entity), Some(&expected), "{entity}");
        }
        let opaque = list.opaque();
        let mut runs_nearest: Vec<f64> = opaque.first().map(|i| i.view_depth).into_iter().collect();
        for (k, pair) in opaque.windows(2).enumerate() {
            if pair[0].state() == pair[1].state() {
                assert!(
                    (pair[0].view_depth, pair[0].entity) < (pair[1].view_depth, pair[1].entity)
                );
            } else {
                runs_nearest.push(opaque[k + 1].view_depth);
            }
        }
        assert!(runs_nearest.is_sorted(), "runs nearest first");
        for pair in list.transparent().windows(2) {
            assert!(back_to_front(&pair[0], &pair[1]).is_lt());
        }
    }

    /// Brought up to date in place, frame after frame of moving objects and a moving camera,
    /// the list equals one built anew (in a twin world where a touched material forces that).
    #[test]
    fn a_list_updated_in_place_equals_one_built_anew() {
        in_place_equals_built_anew(true);
    }

    /// The same with the camera still: only the moved objects' items are visited, and the
    /// order is repaired around them (steps, and jumps across the list).
    #[test]
    fn a_list_repaired_around_the_moved_items_equals_one_built_anew() {
        in_place_equals_built_anew(false);
    }

    fn in_place_equals_built_anew(camera_moves: bool) {
        let twin = |seed: u64| {
            let mut random = crate::random::SplitMix64(seed);
            let mut world = new_world();
            let cube = world.resource_mut::<MeshStore>().add(Mesh::cube(0.3));
            let objects: Vec<Entity> = (0..400)
                .map(|k| {
                    let mut material = Material::matte(glam::Vec3::splat(0.5));
                    material.opacity = if k % 5 == 0 { 0.5 } else { 1.0 };
                    material.two_sided = k % 3 == 0;
                    let (x, z) = (random.range(-10.0, 10.0), random.range(-10.0, 10.0));
                    world
                        .spawn((cube, material, Transform::from_xyz(x, 0.0, z)))
                        .id()
                })
                .collect();
            for k in 0..6 {
                let light = PointLight {
                    range: Some(5.0),
                    ..Default::default()
                };
                world.spawn((light, Transform::from_xyz(k as f64 * 3.0 - 8.0, 1.0, 0.0)));
            }
            let camera = world
                .spawn((
                    Camera::default(),
                    Transform::from_xyz(0.0, 30.0, 0.1)
                        .looking_at(glam::DVec3::ZERO, glam::DVec3::Y),
                ))
                .id();
            (world, objects, camera)
        };
        let (mut a, objects, camera) = twin(4);
        let (mut b, _, _) = twin(4);
        let mut random = crate::random::SplitMix64(8);
        let mut in_place = 0;
        let mut previous: Vec<DrawItem> = Vec::new();
        let mut previous_revision = 0;
        let mut kept = 0;
        for frame in 0..30 {
            let moves: Vec<(usize, glam::DVec3)> = (0..40)
                .map(|_| {
                    let k = (random.next_u64() % objects.len() as u64) as usize;
                    let step = if k.is_multiple_of(10) { 8.0 } else { 0.3 };
                    let d =
                        glam::DVec3::new(random.range(-step, step), 0.0, random.range(-step, step));
                    (k, d)
                })
                .collect();
            for world in [&mut a, &mut b] {
                for &(k, d) in &moves {
                    world.get_mut::<Transform>(objects[k]).unwrap().translation += d;
                }
                if camera_moves {
                    world.get_mut::<Transform>(camera).unwrap().translation.x += 0.01;
                }
            }
            // In the twin, a touched material: its list is built anew.
            b.get_mut::<Material>(objects[frame % objects.len()])
                .unwrap()
                .set_changed();
            run_pipeline(&mut a);
            run_pipeline(&mut b);
            let (la, lb) = (a.resource::<DrawList>(), b.resource::<DrawList>());
            assert!(!lb.updated_in_place);
            in_place += la.updated_in_place as usize;
            // Outside the changed ranges, the items of the frame before, in their places.
            if let Some((from, changed)) = &la.changed_items {
                assert_eq!(*from, previous_revision, "frame {frame}");
                let changed = |k: usize| changed.iter().any(|r| r.contains(&(k as u32)));
                assert_eq!(la.items.len(), previous.len(), "frame {frame}");
                for (k, (now, before)) in la.items.iter().zip(&previous).enumerate() {
                    if !changed(k) {
                        assert_eq!(now, before, "frame {frame}, item {k}");
                        kept += 1;
                    }
                }
            }
            previous.clone_from(&la.items);
            previous_revision = la.revision;
            assert_eq!(la.items.len(), lb.items.len(), "frame {frame}");
            assert_eq!(
                (
                    la.objects,
                    la.culled,
                    la.lights_evaluated,
                    la.transparent_start
                ),
                (
                    lb.objects,
                    lb.culled,
                    lb.lights_evaluated,
                    lb.transparent_start
                ),
                "frame {frame}"
            );
            for (x, y) in la.items.iter().zip(&lb.items) {
                let facts = |l: &DrawList, i: &DrawItem| {
                    (
                        i.entity,
                        i.mode,
                        i.cull,
                        i.pass,
                        i.object,
                        i.world_from_local,
                        i.view_depth,
                        i.material,
                        l.lights_of(i).map(<[u16]>::to_vec),
                    )
                };
                assert_eq!(facts(la, x), facts(lb, y), "frame {frame}");
            }
        }
        assert!(in_place > 10, "updated in place only {in_place} times");
        assert!(
            camera_moves || kept > 1000,
            "only {kept} items were left as they were"
        );
    }
}
