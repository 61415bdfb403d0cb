//! Frustum culling: each camera keeps the entities whose world bounds touch its frustum.

use bevy_ecs::prelude::*;
use glam::{DMat4, DVec3, DVec4};

use crate::scene::{Aabb, Camera, CameraView, GlobalTransform, ViewVisibility, WorldBounds};

/// The entities a camera may see this frame, in a stable order.
#[derive(Component, Clone, Debug, Default, PartialEq)]
pub struct VisibleEntities(pub Vec<Entity>);

/// Six planes `n·p + d ≥ 0` bounding what a camera sees, in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frustum {
    pub planes: [DVec4; 6],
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
        Self { planes }
    }

    /// False only when the box lies wholly outside one plane: conservative, it never drops a
    /// box that touches the frustum (it may keep some near the frustum's corners).
    pub fn intersects_aabb(&self, aabb: &Aabb) -> bool {
        if !(aabb.min.cmple(aabb.max).all()) {
            return false; // empty or NaN bounds
        }
        self.planes.iter().all(|plane| {
            let n = plane.truncate();
            // The corner farthest along the plane normal.
            let p = DVec3::select(n.cmpge(DVec3::ZERO), aabb.max, aabb.min);
            n.dot(p) + plane.w >= 0.0
        })
    }
}

/// Marks every drawable entity visible or not, and lists each active camera's visible ones.
pub fn cull_frustum(
    mut cameras: Query<(Entity, &Camera, &CameraView, &mut VisibleEntities)>,
    mut drawables: Query<(Entity, &WorldBounds, &GlobalTransform, &mut ViewVisibility)>,
) {
    let mut views: Vec<(Entity, Frustum, Vec<Entity>)> = cameras
        .iter()
        .filter(|(_, camera, _, _)| camera.active)
        .map(|(e, _, view, _)| (e, Frustum::from_clip_from_world(&view.clip_from_world), Vec::new()))
        .collect();
    for (entity, bounds, global, mut visibility) in &mut drawables {
        let mut seen = false;
        for (_, frustum, list) in &mut views {
            if global.valid && frustum.intersects_aabb(&bounds.0) {
                list.push(entity);
                seen = true;
            }
        }
        visibility.set_if_neq(ViewVisibility(seen));
    }
    for (_, _, _, mut visible) in &mut cameras {
        visible.0.clear();
    }
    for (camera, _, list) in views {
        if let Ok((_, _, _, mut visible)) = cameras.get_mut(camera) {
            visible.0 = list;
        }
    }
}
