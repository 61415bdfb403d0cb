//! The frame's planar mirror: Whitted's kr·I_r for a flat mirror, by drawing the scene again
//! reflected in the mirror's plane.
//!
//! The reflection pass draws the frame's opaque items (the mirror itself left out) through
//! the camera's own projection applied to the scene reflected in the plane, mirrored left to
//! right in clip space: the reflection turns every triangle's winding over and the mirroring
//! turns it back, so the scene's pipelines, culling included, draw it unchanged. The near
//! plane is made the mirror's plane (Lengyel's oblique near plane, for reverse Z), so nothing
//! behind the mirror shows in it. Lighting is the scene's, seen from the reflected eye (V at
//! each point towards the camera's image behind the mirror). The mirror then adds kr times
//! that picture at the mirrored pixel: exact up to rasterisation and the picture's 8 bits.
//!
//! Limits, stated: one mirror a frame (the first opaque item with kr > 0, kt = 0 and a flat
//! mesh, under a perspective camera, when it faces the camera or is two-sided), one bounce (a mirror seen in it shows its own terms),
//! opaque objects only, and the frame's draw list only: an object the camera does not see is
//! not in the mirror either.

use bevy_ecs::prelude::*;
use glam::{DMat4, DVec3, DVec4};

use crate::render::gpu_types::ViewRaw;
use crate::scene::{DrawItem, DrawList, MeshStore};

/// The frame's planar mirror: which object, and the view its reflection is drawn with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanarMirror {
    pub entity: Entity,
    /// kr, the weight of the reflection.
    pub kr: f32,
    pub view: ViewRaw,
}

/// The mirror's plane in camera-relative coordinates: unit normal `n` towards the camera and
/// `d` > 0, the camera's distance from it (points p with n·p + d = 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    pub normal: DVec3,
    pub d: f64,
}

/// The place in `list.items` of the frame's planar mirror ([`DrawList::planar_mirror`]).
pub fn find(list: &DrawList, store: &MeshStore) -> Option<usize> {
    list.planar_mirror(store)
}

/// The plane of the flat mirror `item` relative to the camera at `origin`, if it faces the
/// camera (or is two-sided): its entity, kr and plane.
pub fn plane_of(item: &DrawItem, store: &MeshStore, origin: DVec3) -> Option<(Entity, f32, Plane)> {
    let mesh = store.get(item.mesh)?;
    let n = (item.normal_matrix() * mesh.normals.first()?.as_dvec3()).normalize_or_zero();
    let p0 = DMat4::from(item.world_from_local)
        .transform_point3(mesh.positions.first()?.as_dvec3())
        - origin;
    // n·p + d = 0 on the plane; the camera (the origin) on its positive side.
    let (normal, d) = match -n.dot(p0) {
        d if d > 0.0 => (n, d),
        d if d < 0.0 && item.material.two_sided => (-n, -d),
        _ => return None,
    };
    Some((item.entity, item.material.kr, Plane { normal, d }))
}

/// The reflection pass's view: `main`'s, with `clip_from_relative` (the camera's, f64)
/// applied to the scene reflected in `plane`, mirrored in x, its near plane the mirror's;
/// the eye at the camera's image. None for a view the construction does not serve (an
/// orthographic camera).
pub fn reflected_view(
    main: &ViewRaw,
    clip_from_relative: DMat4,
    forward: DVec3,
    plane: Plane,
) -> Option<ViewRaw> {
    if main.orthographic != 0 {
        return None;
    }
    let Plane { normal: n, d } = plane;
    // p ↦ p − 2 (n·p + d) n.
    let linear = |e: DVec3| e - 2.0 * n.dot(e) * n;
    let reflect = DMat4::from_cols(
        linear(DVec3::X).extend(0.0),
        linear(DVec3::Y).extend(0.0),
        linear(DVec3::Z).extend(0.0),
        (-2.0 * d * n).extend(1.0),
    );
    let flip = DMat4::from_scale(DVec3::new(-1.0, 1.0, 1.0));
    let mut clip = flip * clip_from_relative * reflect;
    // Reverse Z keeps 0 ≤ z ≤ w with the near plane at z = w. With row z replaced by
    // row w − λ·(n, d), z ≤ w is n·p + d ≥ 0: what lies in front of the mirror. z ≥ 0 holds
    // for every point inside the frustum's sides when λ is at most the cosine of the widest
    // angle of the frustum from its axis (a reflected point's depth is at least its distance
    // from the plane times that cosine), so nothing is lost at the far end; and depth falls
    // with distance along every ray, as reverse Z needs.
    let inverse = clip_from_relative.inverse();
    let widest_cos = [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)]
        .into_iter()
        .map(|(x, y)| {
            let p = inverse * DVec4::new(x, y, 0.5, 1.0);
            (p.truncate() / p.w).normalize_or_zero().dot(forward)
        })
        .fold(1.0f64, f64::min);
    // A frustum as wide as a half-space, or a NaN from a broken matrix: no view.
    if widest_cos.is_nan() || widest_cos <= 0.0 {
        return None;
    }
    let lambda = widest_cos * (1.0 - 1e-6);
    let row_w = clip.row(3);
    let row_z = row_w - lambda * n.extend(d);
    clip.x_axis.z = row_z.x;
    clip.y_axis.z = row_z.y;
    clip.z_axis.z = row_z.z;
    clip.w_axis.z = row_z.w;
    if !clip.is_finite() {
        return None;
    }
    let eye = -2.0 * d * n;
    Some(ViewRaw {
        clip_from_camera_relative: clip.as_mat4().to_cols_array_2d(),
        // The camera's own forward: the shadow lookups pick a directional light's cascade by
        // depth along it (the cascades are cut along the camera's view), at the point's own
        // (unreflected) position.
        forward: main.forward,
        // One cluster, which sends every fragment to its object's own lights (the frame's
        // clusters are cut from the camera's view, not this one).
        cluster_dims: [1, 1, 1, 1],
        cluster_depth: [f32::MAX, 1.0, 0.0, 0.0],
        eye: [eye.x as f32, eye.y as f32, eye.z as f32, 0.0],
        ..*main
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A camera at the origin looking down −z (a plain perspective), a floor mirror 1 below.
    fn setup() -> (ViewRaw, DMat4, Plane) {
        let projection = crate::scene::Projection::Perspective {
            fov_y: 1.0,
            near: 0.1,
            far: None,
        }
        .clip_from_view(1.5);
        let main = ViewRaw {
            clip_from_camera_relative: projection.as_mat4().to_cols_array_2d(),
            ambient: [0.0; 4],
            forward: [0.0, 0.0, -1.0],
            orthographic: 0,
            light_count: 0,
            shadow_atlas_size: 1.0,
            _pad: [0; 2],
            shadow_lights: [0; 4],
            cluster_dims: [0; 4],
            cluster_depth: [0.0; 4],
            eye: [0.0; 4],
        };
        let plane = Plane {
            normal: DVec3::Y,
            d: 1.0,
        };
        (main, projection, plane)
    }

    #[test]
    fn a_point_and_its_image_land_on_mirrored_pixels_and_what_is_behind_the_mirror_is_clipped() {
        let (main, projection, plane) = setup();
        let view = reflected_view(&main, projection, DVec3::NEG_Z, plane).expect("a view");
        let clip =
            DMat4::from_cols_array_2d(&view.clip_from_camera_relative.map(|c| c.map(f64::from)));
        // A point above the floor, in front of the camera: its reflection (below the floor)
        // seen by the camera lands where this view puts the point, mirrored in x.
        let p = DVec3::new(0.3, -0.4, -3.0);
        let image = DVec3::new(p.x, -2.0 - p.y, p.z);
        let seen = projection * image.extend(1.0);
        let drawn = clip * p.extend(1.0);
        let (seen, drawn) = (seen.truncate() / seen.w, drawn.truncate() / drawn.w);
        assert!(
            (drawn.x + seen.x).abs() < 1e-6 && (drawn.y - seen.y).abs() < 1e-6,
            "{drawn} vs {seen}"
        );
        // In front of the mirror: inside the depth range; behind it (below the floor): not.
        assert!(drawn.z > 0.0 && drawn.z < 1.0, "{drawn}");
        let below = clip * DVec3::new(0.3, -1.5, -3.0).extend(1.0);
        assert!(below.z > below.w, "below the mirror is clipped: {below}");
        // Along one pixel's ray, what lies farther (its image twice as far) is less deep
        // (reverse Z): the point whose image is 2·image.
        let farther =
            clip * DVec3::new(2.0 * image.x, -2.0 - 2.0 * image.y, 2.0 * image.z).extend(1.0);
        let farther = farther.truncate() / farther.w;
        assert!((farther.x - drawn.x).abs() < 1e-6 && (farther.y - drawn.y).abs() < 1e-6);
        assert!(farther.z < drawn.z, "{farther} vs {drawn}");
        assert_eq!(view.eye, [0.0, -2.0, 0.0, 0.0]);
        // The shadow lookups pick a cascade by depth along the camera's forward, at the
        // point's own position: the reflected view keeps the camera's.
        assert_eq!(view.forward, main.forward);
    }
}
