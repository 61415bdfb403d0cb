//! Light assignment: per visible object, the list of lights that reach its bounds (the
//! coarse level of light culling), rebuilt only for what moved.

use std::collections::HashSet;
use std::sync::Mutex;

use bevy_ecs::prelude::*;

use super::grid::LightGrid;
use crate::lighting::{self, LightKind};
use crate::limits::MAX_LIGHTS_PER_OBJECT;
use crate::scene::{
    Aabb, FrameChanges, GatheredLights, LightCulling, LightListRegion, ObjectLights,
    ViewVisibility, WorldBounds,
};

/// What assigning lights to objects shares between them in a frame.
struct Assignment<'a> {
    grid: &'a LightGrid,
    gathered: &'a GatheredLights,
    /// Objects with more lights than they can take, noted for a warning (rare: a lock is
    /// fine).
    crowded: Mutex<Vec<(Entity, usize)>>,
}

impl Assignment<'_> {
    /// Rebuilds an object's list, and its region, from the grid. Kept out of the loop over
    /// objects, which mostly skips it.
    #[inline(never)]
    fn reassign(
        &self,
        scratch: &mut AssignScratch,
        entity: Entity,
        bounds: &WorldBounds,
        mut assigned: Mut<ObjectLights>,
        mut region: Mut<LightListRegion>,
    ) {
        let (grid, gathered) = (self.grid, self.gathered);
        let AssignScratch {
            candidates,
            reaching,
        } = scratch;
        let bounds = bounds.aabb();
        let cells = grid.candidates(&bounds, candidates);
        reaching.clear();
        reaching.extend(
            candidates
                .iter()
                .copied()
                .filter(|&i| grid.reaches(i, &gathered.lights, &gathered.reach, &bounds)),
        );
        // The region is internal bookkeeping: setting it is not a change to report. A
        // crowded object's list depends on the lights' strengths: it gets none.
        region.bypass_change_detection().0 = cells
            .filter(|_| reaching.len() <= MAX_LIGHTS_PER_OBJECT)
            .and_then(|cells| grid.list_region(cells, candidates, &bounds))
            .unwrap_or(WorldBounds::EMPTY);
        if reaching.len() > MAX_LIGHTS_PER_OBJECT {
            self.crowded
                .lock()
                .expect("no panics while held")
                .push((entity, reaching.len()));
            // Strengths only matter here, where some lights must be dropped.
            let strength = |i: u16| strength_at(&gathered.lights[i as usize], &bounds);
            reaching.sort_by(|&a, &b| strength(b).total_cmp(&strength(a)).then(a.cmp(&b)));
            reaching.truncate(MAX_LIGHTS_PER_OBJECT);
            reaching.sort_unstable();
        }
        let list = reaching.iter().copied();
        // Written only when different, so that unchanged lists do not look changed.
        let same = assigned
            .bypass_change_detection()
            .0
            .as_ref()
            .is_some_and(|existing| existing.iter().copied().eq(list.clone()));
        if !same {
            match &mut assigned.0 {
                Some(existing) => {
                    existing.clear();
                    existing.extend(list);
                }
                none => *none = Some(list.collect()),
            }
        }
    }
}

/// Buffers light assignment reuses from object to object (one per batch of objects).
#[derive(Default)]
struct AssignScratch {
    candidates: Vec<u16>,
    /// The lights that reach it, ascending.
    reaching: Vec<u16>,
}

/// What light assignment reads and writes of each object.
type Objects<'w, 's> = Query<
    'w,
    's,
    (
        Entity,
        Ref<'static, WorldBounds>,
        Ref<'static, ViewVisibility>,
        &'static mut ObjectLights,
        &'static mut LightListRegion,
    ),
>;

/// Gives each visible object the list of lights that reach its bounds, strongest first when
/// more than [`MAX_LIGHTS_PER_OBJECT`] do. The lists depend on world-space bounds and lights
/// only, so an object's list is rebuilt only when the lights or the setting changed, it moved
/// out of its [`LightListRegion`], or it just became visible (invisible objects keep a stale
/// list until then).
///
/// Skipped when none of those happened to any object: an unchanged frame costs a pass over
/// the change ticks.
#[allow(clippy::too_many_arguments, reason = "a system's parameters")]
pub fn lights_assign_to_objects(
    settings: Option<Res<LightCulling>>,
    gathered: Res<GatheredLights>,
    mut objects: Objects,
    changes: Option<Res<FrameChanges>>,
    mut warned: Local<HashSet<Entity>>,
    mut last_lights: Local<Option<Vec<lighting::f64::Light>>>,
    mut grid: Local<LightGrid>,
) {
    let setting_changed = settings.as_ref().is_some_and(|s| s.is_changed());
    let lights_changed = last_lights.as_ref() != Some(&gathered.lights);
    // Bounds and visibility change only when the earlier stages say so.
    let objects_changed = changes.is_none_or(|c| c.bounds_changed || c.culled);
    if !setting_changed && !lights_changed && !objects_changed {
        return;
    }
    if lights_changed {
        *grid = LightGrid::new(&gathered.lights, &gathered.reach);
        *last_lights = Some(gathered.lights.clone());
    }
    let everything = setting_changed || lights_changed;
    let culling = settings.is_none_or(|s| s.0);
    let assignment = Assignment {
        grid: &grid,
        gathered: &gathered,
        crowded: Mutex::new(Vec::new()),
    };
    crate::systems::for_each_item(
        &mut objects,
        AssignScratch::default,
        // Inlined into the loop: most objects end here, still in their region.
        #[inline(always)]
        |scratch: &mut AssignScratch, item| {
            let (entity, bounds, visibility, mut assigned, region) = item;
            if !visibility.0 || !(everything || bounds.is_changed() || visibility.is_changed()) {
                return;
            }
            if !culling {
                if assigned.0.is_some() {
                    assigned.0 = None;
                }
                return;
            }
            // Still in its region, under the same lights (an object that was out of view may
            // have missed a change of them): the list stands.
            if !everything && !visibility.is_changed() && region.0.contains(&bounds) {
                return;
            }
            assignment.reassign(scratch, entity, &bounds, assigned, region);
        },
    );
    let mut crowded = assignment
        .crowded
        .into_inner()
        .expect("no panics while held");
    crowded.sort();
    for (entity, reaching) in crowded {
        if warned.insert(entity) {
            tracing::warn!(
                ?entity,
                reaching,
                max = MAX_LIGHTS_PER_OBJECT,
                "more lights reach this object than it can evaluate: the strongest are kept"
            );
        }
    }
}

/// The most a light can give a point of `bounds`: its intensity attenuated to the box.
fn strength_at(light: &lighting::f64::Light, bounds: &Aabb) -> f64 {
    if light.kind == LightKind::Directional {
        return light.intensity.max_element();
    }
    let d = light
        .position
        .clamp(bounds.min, bounds.max)
        .distance(light.position);
    light.intensity.max_element() * lighting::f64::attenuation(light.attenuation, d)
}
