//! Frustum culling: each camera keeps the entities whose world bounds touch its frustum.

use std::sync::atomic::{AtomicBool, Ordering};

use bevy_ecs::prelude::*;
use glam::{DMat4, DVec3, DVec4};

use crate::scene::{
    Aabb, Camera, CameraView, FrameChanges, ViewVisibility, VisibleEntities, WorldBounds,
};

/// Six planes `n·p + d ≥ 0` bounding what a camera sees, in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frustum {
    /// The ones that can exclude something first: `planes[..bounding]`.
    pub planes: [DVec4; 6],
    /// How many planes the test needs: an infinite far plane, (0, 0, 0, d ≥ 0), holds
    /// everything and is left out.
    pub bounding: usize,
}

impl Frustum {
    /// The planes of a clip_from_world matrix with wgpu's clip volume −w ≤ x, y ≤ w, 0 ≤ z ≤ w
    /// (Gribb–Hartmann). An infinite far plane comes out as (0, 0, 0, near): always inside.
    pub fn from_clip_from_world(m: &DMat4) -> Self {
        let rows = [m.row(0), m.row(1), m.row(2), m.row(3)];
        let planes = [
            rows[3] + rows[0], // left
            rows[3] - rows[0], // right
            rows[3] + rows[1], // bottom
            rows[3] - rows[1], // top
            rows[3] - rows[2], // near (reverse-Z: z ≤ w)
            rows[2],           // far (z ≥ 0)
        ];
        let holds_everything = |p: &DVec4| p.truncate() == DVec3::ZERO && p.w >= 0.0;
        let mut frustum = Self {
            planes,
            bounding: 0,
        };
        for plane in planes.iter().filter(|p| !holds_everything(p)) {
            frustum.planes[frustum.bounding] = *plane;
            frustum.bounding += 1;
        }
        frustum.planes[frustum.bounding..].fill(DVec4::new(0.0, 0.0, 0.0, 1.0));
        frustum
    }

    /// False only when the box lies wholly outside one plane: conservative, it never drops a
    /// box that touches the frustum (it may keep some near the frustum's corners).
    #[inline]
    pub fn intersects_aabb(&self, aabb: &Aabb) -> bool {
        if !(aabb.min.cmple(aabb.max).all()) {
            return false; // empty or NaN bounds
        }
        self.planes[..self.bounding].iter().all(|plane| {
            let n = plane.truncate();
            // The corner farthest along the plane normal.
            let p = DVec3::select(n.cmpge(DVec3::ZERO), aabb.max, aabb.min);
            n.dot(p) + plane.w >= 0.0
        })
    }
}

/// Marks every drawable entity visible or not, and lists each active camera's visible ones.
///
/// The test against the frusta runs in parallel; the lists are then collected in the order of
/// the query, so they come out the same on every run (and are left alone when no entity's
/// visibility changed).
///
/// Skipped when nothing it depends on changed (no camera or view changed, no bounds were
/// recomputed, no drawable removed): an unchanged frame does not visit the entities.
pub fn cull_frustum(
    mut cameras: Query<(Entity, Ref<Camera>, Ref<CameraView>, &mut VisibleEntities)>,
    mut drawables: Query<(Entity, &WorldBounds, &mut ViewVisibility)>,
    mut changes: ResMut<FrameChanges>,
    mut removed: RemovedComponents<WorldBounds>,
    mut removed_visibility: RemovedComponents<ViewVisibility>,
    mut ran_once: Local<bool>,
    mut listed_for: Local<Vec<Entity>>,
) {
    let views_changed = cameras
        .iter()
        .any(|(_, camera, view, _)| camera.is_changed() || view.is_changed());
    let removed_any = removed.read().count() + removed_visibility.read().count() > 0;
    changes.culled = !*ran_once || views_changed || removed_any || changes.bounds_changed;
    if !changes.culled {
        return;
    }
    *ran_once = true;
    let views: Vec<(Entity, Frustum)> = cameras
        .iter()
        .filter(|(_, camera, _, _)| camera.active)
        .map(|(e, _, view, _)| (e, Frustum::from_clip_from_world(&view.clip_from_world)))
        .collect();
    // An invalid transform leaves empty bounds (see bounds_compute_world), which meet no
    // frustum: the GlobalTransform need not be read here.
    let flipped = AtomicBool::new(false);
    super::for_each_item(
        &mut drawables,
        || (),
        |_, (_, bounds, mut visibility)| {
            let bounds = bounds.aabb();
            let seen = views.iter().any(|(_, f)| f.intersects_aabb(&bounds));
            if visibility.set_if_neq(ViewVisibility(seen)) && !flipped.load(Ordering::Relaxed) {
                flipped.store(true, Ordering::Relaxed);
            }
        },
    );
    // With one camera its list is the visible entities: when none came or went (and none
    // was removed), the list it has is still right.
    let active: Vec<Entity> = views.iter().map(|(e, _)| *e).collect();
    if active.len() == 1 && *listed_for == active && !flipped.into_inner() && !removed_any {
        return;
    }
    *listed_for = active;
    let mut lists: Vec<Vec<Entity>> = cameras
        .iter()
        .filter(|(_, camera, _, _)| camera.active)
        .map(|(.., previous)| Vec::with_capacity(previous.0.len()))
        .collect();
    drawables.iter().for_each(|(entity, bounds, visibility)| {
        if !visibility.0 {
            return;
        }
        if let [list] = lists.as_mut_slice() {
            list.push(entity); // the one view saw it
        } else {
            for ((_, frustum), list) in views.iter().zip(&mut lists) {
                if frustum.intersects_aabb(&bounds.aabb()) {
                    list.push(entity);
                }
            }
        }
    });
    for (_, _, _, mut visible) in &mut cameras {
        visible.0.clear();
    }
    for ((camera, _), list) in views.into_iter().zip(lists) {
        if let Ok((_, _, _, mut visible)) = cameras.get_mut(camera) {
            visible.0 = list;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::random::SplitMix64;
    use crate::reference::clip::clip_polygon;
    use crate::scene::Projection;

    /// Exact: the box meets the frustum iff one of its faces, clipped in homogeneous space,
    /// keeps something, or the frustum lies inside the box (then a point of it does).
    fn exact_intersects(clip_from_world: &DMat4, aabb: &Aabb, inside_point: DVec3) -> bool {
        let c = aabb.corners();
        let faces = [
            [0, 1, 3, 2],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 3, 7, 6],
            [0, 2, 6, 4],
            [1, 3, 7, 5],
        ];
        let any_face = faces.iter().any(|face| {
            let polygon: Vec<DVec4> = face
                .iter()
                .map(|&i| *clip_from_world * c[i].extend(1.0))
                .collect();
            !clip_polygon(&polygon).is_empty()
        });
        any_face || (inside_point.cmpge(aabb.min).all() && inside_point.cmple(aabb.max).all())
    }

    fn camera_matrix(far: Option<f64>) -> (DMat4, DVec3) {
        let eye = DVec3::new(1.0, 2.0, 3.0);
        let target = DVec3::new(4.0, 1.0, -6.0);
        let t = crate::scene::Transform::from_translation(eye).looking_at(target, DVec3::Y);
        let view = DMat4::from(t.to_affine().inverse());
        let proj = Projection::Perspective {
            fov_y: 1.0,
            near: 0.5,
            far,
        }
        .clip_from_view(16.0 / 9.0);
        // A point just past the near plane on the axis is inside the frustum.
        (proj * view, eye + (target - eye).normalize() * 0.6)
    }

    #[test]
    fn culling_never_drops_a_visible_box_among_10000_random_ones() {
        for far in [Some(40.0), None] {
            let (m, inside) = camera_matrix(far);
            let frustum = Frustum::from_clip_from_world(&m);
            let mut rng = SplitMix64(7);
            let (mut visible, mut kept_invisible) = (0, 0);
            for _ in 0..10_000 {
                let center = DVec3::new(
                    rng.range(-40.0, 40.0),
                    rng.range(-20.0, 20.0),
                    rng.range(-60.0, 30.0),
                );
                let half = DVec3::new(
                    rng.range(0.05, 4.0),
                    rng.range(0.05, 4.0),
                    rng.range(0.05, 4.0),
                );
                let aabb = Aabb {
                    min: center - half,
                    max: center + half,
                };
                let exact = exact_intersects(&m, &aabb, inside);
                let kept = frustum.intersects_aabb(&aabb);
                assert!(
                    kept || !exact,
                    "visible box {aabb:?} was culled (far {far:?})"
                );
                visible += exact as u32;
                kept_invisible += (kept && !exact) as u32;
            }
            // The random boxes must exercise both outcomes, and the plane test should keep
            // only a small share of invisible boxes (those near the frustum's edges).
            assert!(visible > 500 && visible < 9_500, "visible = {visible}");
            assert!(
                kept_invisible < 1_000,
                "kept {kept_invisible} invisible boxes"
            );
        }
    }

    /// The lists after each change equal a brute-force cull of every object by every camera,
    /// in the query's order: with one camera (whose list is kept while nothing flips) and with
    /// two, objects leaving and coming back into view.
    #[test]
    fn each_camera_lists_exactly_the_objects_in_its_frustum() {
        use crate::scene::{Mesh, MeshHandle, MeshStore, Transform, new_world};
        use crate::systems::run_pipeline;
        let mut world = new_world();
        let cube = world.resource_mut::<MeshStore>().add(Mesh::cube(1.0));
        let objects: Vec<Entity> = (0..200)
            .map(|i| {
                let angle = i as f64 / 200.0 * std::f64::consts::TAU;
                let at = DVec3::new(angle.cos(), 0.0, angle.sin()) * 20.0;
                world.spawn((cube, Transform::from_translation(at))).id()
            })
            .collect();
        let camera = |world: &mut World, towards: DVec3| {
            world
                .spawn((
                    Camera::default(),
                    Transform::IDENTITY.looking_at(towards, DVec3::Y),
                ))
                .id()
        };
        let east = camera(&mut world, DVec3::X);
        let expect = |world: &mut World, round: &str| {
            run_pipeline(world);
            let mut cameras = world.query::<(Entity, &Camera, &CameraView, &VisibleEntities)>();
            let mut drawables = world.query_filtered::<(Entity, &WorldBounds), With<MeshHandle>>();
            for (camera, settings, view, visible) in cameras.iter(world) {
                let frustum = Frustum::from_clip_from_world(&view.clip_from_world);
                let expected: Vec<Entity> = drawables
                    .iter(world)
                    .filter(|(_, b)| settings.active && frustum.intersects_aabb(&b.aabb()))
                    .map(|(e, _)| e)
                    .collect();
                assert!(
                    !settings.active || !expected.is_empty(),
                    "{round}: sees nothing"
                );
                assert_eq!(visible.0, expected, "{round}: camera {camera:?}");
            }
        };
        expect(&mut world, "one camera");
        // Nothing flips: the kept list must still be right.
        world
            .get_mut::<Transform>(objects[0])
            .unwrap()
            .translation
            .y += 0.01;
        expect(&mut world, "a small move");
        // One leaves the view, then comes back.
        let first = world.get::<Transform>(objects[0]).unwrap().translation;
        world.get_mut::<Transform>(objects[0]).unwrap().translation = -first;
        expect(&mut world, "left the view");
        world.get_mut::<Transform>(objects[0]).unwrap().translation = first;
        expect(&mut world, "came back");
        let west = camera(&mut world, DVec3::NEG_X);
        expect(&mut world, "two cameras");
        world.get_mut::<Transform>(objects[0]).unwrap().translation = -first;
        expect(&mut world, "two cameras, one object across");
        world.get_mut::<Camera>(east).unwrap().active = false;
        expect(&mut world, "one of two active");
        world.entity_mut(west).despawn();
        world.get_mut::<Camera>(east).unwrap().active = true;
        expect(&mut world, "back to one");
        world.entity_mut(objects[0]).despawn();
        expect(&mut world, "an object despawned");
    }

    #[test]
    fn culling_drops_boxes_behind_the_camera_or_beyond_a_side_plane() {
        let (m, _) = camera_matrix(None);
        let frustum = Frustum::from_clip_from_world(&m);
        let unit = |c: DVec3| Aabb {
            min: c - 0.5,
            max: c + 0.5,
        };
        let eye = DVec3::new(1.0, 2.0, 3.0);
        let forward = (DVec3::new(4.0, 1.0, -6.0) - eye).normalize();
        let right = forward.cross(DVec3::Y).normalize();
        assert!(frustum.intersects_aabb(&unit(eye + forward * 10.0)));
        assert!(
            !frustum.intersects_aabb(&unit(eye - forward * 5.0)),
            "behind the camera"
        );
        assert!(
            !frustum.intersects_aabb(&unit(eye + forward * 10.0 + right * 40.0)),
            "beyond the right plane"
        );
        assert!(
            !frustum.intersects_aabb(&unit(eye + forward * 10.0 + DVec3::Y * 30.0)),
            "above the top plane"
        );
        assert!(!frustum.intersects_aabb(&Aabb::EMPTY));
    }
}
