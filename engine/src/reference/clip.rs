//! Clipping of polygons against the six planes of the clip volume, in homogeneous
//! coordinates before the perspective divide (Sutherland–Hodgman).
//!
//! Clipping before the divide is what makes triangles that cross the camera plane (w ≤ 0)
//! come out right: after the divide such a vertex lands on the wrong side of the screen.
//! The clip volume is wgpu's: −w ≤ x ≤ w, −w ≤ y ≤ w, 0 ≤ z ≤ w (z reversed: the near plane is
//! z = w). Together the planes imply w ≥ 0, and w ≥ near under the engine's projections.

use glam::DVec4;

/// A vertex that can be clipped: it has a clip-space position and interpolates linearly.
pub trait ClipVertex: Clone {
    fn clip_position(&self) -> DVec4;
    /// The vertex at `t` of the way from `self` to `other`.
    fn lerp(&self, other: &Self, t: f64) -> Self;
}

impl ClipVertex for DVec4 {
    fn clip_position(&self) -> DVec4 {
        *self
    }
    fn lerp(&self, other: &Self, t: f64) -> Self {
        *self + (*other - *self) * t
    }
}

/// The six planes as coefficient vectors: a point p is inside when `plane · p ≥ 0`.
pub const CLIP_PLANES: [DVec4; 6] = [
    DVec4::new(1.0, 0.0, 0.0, 1.0),  // left: x ≥ −w
    DVec4::new(-1.0, 0.0, 0.0, 1.0), // right: x ≤ w
    DVec4::new(0.0, 1.0, 0.0, 1.0),  // bottom: y ≥ −w
    DVec4::new(0.0, -1.0, 0.0, 1.0), // top: y ≤ w
    DVec4::new(0.0, 0.0, -1.0, 1.0), // near: z ≤ w
    DVec4::new(0.0, 0.0, 1.0, 0.0),  // far: z ≥ 0
];

/// Clips a convex polygon to the clip volume. Returns an empty list when nothing is left.
pub fn clip_polygon<V: ClipVertex>(polygon: &[V]) -> Vec<V> {
    let mut current: Vec<V> = polygon.to_vec();
    let mut next = Vec::with_capacity(polygon.len() + 6);
    for plane in CLIP_PLANES {
        if current.is_empty() {
            break;
        }
        next.clear();
        for i in 0..current.len() {
            let a = &current[i];
            let b = &current[(i + 1) % current.len()];
            let da = plane.dot(a.clip_position());
            let db = plane.dot(b.clip_position());
            if da >= 0.0 {
                next.push(a.clone());
            }
            // The edge crosses the plane strictly: add the crossing point. Computing t from
            // the inside vertex keeps the result on the plane up to one rounding.
            if (da >= 0.0) != (db >= 0.0) {
                let t = da / (da - db);
                next.push(a.lerp(b, t));
            }
        }
        std::mem::swap(&mut current, &mut next);
    }
    current
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triangle_inside_is_unchanged() {
        let tri = [
            DVec4::new(0.0, 0.0, 0.5, 1.0),
            DVec4::new(0.5, 0.0, 0.5, 1.0),
            DVec4::new(0.0, 0.5, 0.5, 1.0),
        ];
        assert_eq!(clip_polygon(&tri), tri.to_vec());
    }

    #[test]
    fn triangle_crossing_the_camera_plane_is_cut_at_the_near_plane() {
        // One vertex behind the camera (w < 0): the result must keep z ≤ w everywhere.
        let tri = [
            DVec4::new(0.0, 0.0, 0.1, 1.0),
            DVec4::new(0.2, 0.0, 0.1, 1.0),
            DVec4::new(0.0, 0.0, 0.1, -1.0),
        ];
        let out = clip_polygon(&tri);
        assert!(out.len() >= 3);
        for v in &out {
            assert!(v.w > 0.0 && v.z <= v.w + 1e-12 && v.z >= -1e-12 && v.x.abs() <= v.w + 1e-12);
        }
    }

    #[test]
    fn triangle_outside_one_plane_vanishes() {
        let tri = [
            DVec4::new(2.0, 0.0, 0.5, 1.0),
            DVec4::new(3.0, 0.0, 0.5, 1.0),
            DVec4::new(2.0, 0.5, 0.5, 1.0),
        ];
        assert!(clip_polygon(&tri).is_empty());
    }
}
