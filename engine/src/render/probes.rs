//! Environment probes: Whitted's kr·I_r and kt·I_t for curved mirrors and glass, read from a
//! cube map of the scene drawn from the object's centre.
//!
//! Each probe ([`crate::scene::EnvironmentProbes`]) is six 90°-and-a-texel views from the
//! centre of its object's bounds, one per layer of a texture array (the faces of
//! [`PROBE_FACES`]), drawn with the scene's own pipelines and lighting, V towards the centre.
//! A probed fragment bounces the view ray at its own point ([`crate::lighting`]'s `bounce`)
//! and reads the cube along the reflected and the refracted directions: exact for what lies
//! far away, and wrong by the parallax between the point and the centre for what lies near
//! (docs/ACCURACY.md, "Mirrors and glass"). Given a room's box, the direction is corrected
//! first: the ray is followed from the point to the box's wall and the cube read towards
//! that point, exact for what lies on the walls.
//!
//! A glass sphere's second refraction is followed through the sphere itself (the ray leaves
//! it at the far side, bent again, and the probe is read from there); any other glass solid
//! is taken as a thin surface (the ray's way out of it is not followed).
//!
//! Probes that see one another are drawn `settings.optics.probe_bounces` times, each
//! drawing reading the last: a mirror seen in a probe shows what its own probe's drawing
//! before held (black in the first drawing).
//!
//! Stated limits: no internal reflection inside glass,
//! opaque objects only, the nearest [`crate::limits::MAX_PROBES`] such objects, and the
//! probe is drawn again only when something in the scene changed (a moving camera keeps it,
//! except where the sun casts shadows: its cascades follow the camera).

use glam::{DMat4, DVec3, DVec4, Vec3};

use crate::render::gpu_types::{PROBE_FACES, ProbeRaw, ViewRaw};
use crate::scene::{EnvironmentProbe, Material, RoomBox};

/// Texels of guard band on each side of a face: the face is drawn over a little more than
/// 90°, so that the bilinear filter at its edge reads the scene beyond it, not a clamped edge.
const GUARD_TEXELS: f64 = 1.0;

/// The tangent of the half-angle a face of `size` texels is drawn over: the inner
/// `size − 2·guard` texels span exactly the 90° of the cube's face.
pub fn half_width(size: u32) -> f64 {
    let size = size as f64;
    size / (size - 2.0 * GUARD_TEXELS)
}

/// The six face views of a probe at `centre` (camera-relative), drawn over `half_width`,
/// near plane at `near`: `main`'s view (its lights, shadows, ambient) from the centre, with
/// one light cluster (the frame's clusters are cut from the camera).
pub fn face_views(main: &ViewRaw, centre: DVec3, near: f64, size: u32) -> [ViewRaw; 6] {
    let f = 1.0 / half_width(size);
    // Infinite reverse Z, as the cameras': depth = near / distance along the face's axis.
    let projection = DMat4::from_cols(
        DVec4::new(f, 0.0, 0.0, 0.0),
        DVec4::new(0.0, f, 0.0, 0.0),
        DVec4::new(0.0, 0.0, 0.0, -1.0),
        DVec4::new(0.0, 0.0, near, 0.0),
    );
    PROBE_FACES.map(|[forward, right, up]| {
        let (forward, right, up) = (
            Vec3::from(forward).as_dvec3(),
            Vec3::from(right).as_dvec3(),
            Vec3::from(up).as_dvec3(),
        );
        // Rows right, up and −forward: the camera looks down its −z.
        let view = DMat4::from_cols(
            DVec4::new(right.x, up.x, -forward.x, 0.0),
            DVec4::new(right.y, up.y, -forward.y, 0.0),
            DVec4::new(right.z, up.z, -forward.z, 0.0),
            DVec4::W,
        ) * DMat4::from_translation(-centre);
        ViewRaw {
            clip_from_camera_relative: (projection * view).as_mat4().to_cols_array_2d(),
            cluster_dims: [1, 1, 1, 1],
            cluster_depth: [f32::MAX, 1.0, 0.0, 0.0],
            eye: [centre.x as f32, centre.y as f32, centre.z as f32, 0.0],
            orthographic: 0,
            ..*main
        }
    })
}

/// The probe as the shading reads it: its centre and room relative to the camera at
/// `origin`, and its object's optics.
pub fn probe_raw(
    probe: &EnvironmentProbe,
    origin: DVec3,
    room: Option<RoomBox>,
    material: &Material,
    size: u32,
) -> ProbeRaw {
    let centre = probe.centre;
    let relative = |p: DVec3| (p - origin).as_vec3();
    let c = relative(centre);
    let (min, max) = room.map_or((Vec3::ZERO, Vec3::ZERO), |r| {
        (relative(r.min), relative(r.max))
    });
    ProbeRaw {
        centre: [c.x, c.y, c.z, room.is_some() as u32 as f32],
        room_min: [min.x, min.y, min.z, half_width(size) as f32],
        room_max: [
            max.x,
            max.y,
            max.z,
            probe.sphere_radius.unwrap_or(0.0) as f32,
        ],
        optics: [
            material.kr,
            material.kt,
            material.ior,
            material.fresnel as u32 as f32,
        ],
    }
}

/// Where the shading reads direction `d` (from the centre): the face (layer) of its major
/// axis and the texture coordinates there, as `probe_sample` in opaque.wgsl does.
pub fn lookup(d: DVec3, size: u32) -> (usize, glam::DVec2) {
    let a = d.abs();
    let mut face = if a.y >= a.x && a.y >= a.z {
        2
    } else if a.z >= a.x && a.z >= a.y {
        4
    } else {
        0
    };
    if d[face / 2] < 0.0 {
        face += 1;
    }
    let [forward, right, up] = PROBE_FACES[face].map(|v| Vec3::from(v).as_dvec3());
    let along = d.dot(forward) * half_width(size);
    let (x, y) = (d.dot(right) / along, d.dot(up) / along);
    (face, glam::DVec2::new(0.5 + 0.5 * x, 0.5 - 0.5 * y))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_direction_is_read_where_its_face_view_draws_it() {
        let main = ViewRaw {
            clip_from_camera_relative: [[0.0; 4]; 4],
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
        let centre = DVec3::new(0.5, -2.0, 3.0);
        let size = 64;
        let views = face_views(&main, centre, 1e-3, size);
        let mut random = crate::random::SplitMix64(7);
        let mut faces_seen = [0usize; 6];
        for _ in 0..2000 {
            let d = random.unit_vector();
            let (face, uv) = lookup(d, size);
            faces_seen[face] += 1;
            let clip = DMat4::from_cols_array_2d(
                &views[face]
                    .clip_from_camera_relative
                    .map(|c| c.map(f64::from)),
            ) * (centre + 3.0 * d).extend(1.0);
            let ndc = clip.truncate() / clip.w;
            // In front of the face, inside its guard-banded square, depth in (0, 1).
            assert!(
                clip.w > 0.0 && ndc.z > 0.0 && ndc.z < 1.0,
                "{d} face {face}: {ndc}"
            );
            let drawn = glam::DVec2::new(0.5 + 0.5 * ndc.x, 0.5 - 0.5 * ndc.y);
            assert!(
                (drawn - uv).abs().max_element() < 1e-6,
                "{d}: {drawn} vs {uv}"
            );
            // The 90° of the face lie within the guard band: one texel from each edge.
            let margin = 1.0 / size as f64 - 1e-6;
            assert!(uv.min_element() >= margin && uv.max_element() <= 1.0 - margin);
        }
        assert!(faces_seen.iter().all(|&n| n > 200), "{faces_seen:?}");
        assert_eq!(views[0].eye, [0.5, -2.0, 3.0, 0.0]);
    }
}
