//! The built-in scenes' camera.

use glam::DVec3;

use crate::lighting::ShadingMode;
use crate::scene::{Camera, Projection, Shading, Transform};

/// A Phong camera at `position` looking at `target` with a vertical field of view of
/// `fov_degrees` (the built-in scenes', and tests that build their own).
pub fn camera_looking(position: DVec3, target: DVec3, fov_degrees: f64) -> (Camera, Transform) {
    (
        Camera {
            projection: Projection::Perspective {
                fov_y: fov_degrees.to_radians(),
                near: 0.1,
                far: None,
            },
            shading: Shading::Fixed(ShadingMode::Phong),
            active: true,
            order: 0,
        },
        Transform::from_translation(position).looking_at(target, DVec3::Y),
    )
}
