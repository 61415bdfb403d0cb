//! Camera matrices for this frame.

use bevy_ecs::prelude::*;
use glam::{DMat4, DVec3};

use crate::scene::{Camera, CameraView, GlobalTransform, RenderTargetSize};

/// Fills each camera's [`CameraView`] from its transform, projection and the target's aspect.
/// Scale on the camera's entity is ignored: a view matrix is rigid.
pub fn project_cameras(
    size: Res<RenderTargetSize>,
    mut cameras: Query<(&Camera, &GlobalTransform, &mut CameraView)>,
) {
    let aspect = size.0.x.max(1) as f64 / size.0.y.max(1) as f64;
    for (camera, global, mut view) in &mut cameras {
        let (_, rotation, origin) = global.affine.to_scale_rotation_translation();
        let view_from_world =
            DMat4::from_quat(rotation.inverse()) * DMat4::from_translation(-origin);
        let clip_from_view = camera.projection.clip_from_view(aspect);
        // Written only when it differs, so that culling can tell an unchanged view.
        view.set_if_neq(CameraView {
            origin: if origin.is_finite() {
                origin
            } else {
                DVec3::ZERO
            },
            view_from_world,
            clip_from_view,
            clip_from_world: clip_from_view * view_from_world,
        });
    }
}

#[cfg(test)]
mod tests {
    //! NDC convention (wgpu): x, y in [−1, 1] with +Y up; depth in [0, 1], reversed: near → 1.
    use super::*;
    use crate::scene::{Projection, Transform};
    use glam::DVec4;

    fn ndc(clip_from_world: DMat4, p: DVec3) -> DVec3 {
        let c = clip_from_world * DVec4::new(p.x, p.y, p.z, 1.0);
        c.truncate() / c.w
    }

    fn view_of(camera: Camera, transform: Transform, width: u32, height: u32) -> CameraView {
        let mut world = World::new();
        world.insert_resource(RenderTargetSize(glam::UVec2::new(width, height)));
        let e = world
            .spawn((
                camera,
                transform,
                GlobalTransform::from_affine(transform.to_affine()),
            ))
            .id();
        let mut schedule = Schedule::default();
        schedule.add_systems(project_cameras);
        schedule.run(&mut world);
        *world.get::<CameraView>(e).unwrap()
    }

    #[test]
    fn perspective_infinite_maps_near_to_one_and_far_towards_zero() {
        let camera = Camera {
            projection: Projection::Perspective {
                fov_y: 1.0,
                near: 0.5,
                far: None,
            },
            ..Default::default()
        };
        let v = view_of(camera, Transform::IDENTITY, 100, 100);
        assert!((ndc(v.clip_from_world, DVec3::new(0.0, 0.0, -0.5)).z - 1.0).abs() < 1e-15);
        let far = ndc(v.clip_from_world, DVec3::new(0.0, 0.0, -1e12)).z;
        assert!(far > 0.0 && far < 1e-12);
        // Depth falls monotonically with distance.
        let d1 = ndc(v.clip_from_world, DVec3::new(0.0, 0.0, -10.0)).z;
        let d2 = ndc(v.clip_from_world, DVec3::new(0.0, 0.0, -11.0)).z;
        assert!(d1 > d2);
    }

    #[test]
    fn perspective_with_far_maps_far_to_zero() {
        let camera = Camera {
            projection: Projection::Perspective {
                fov_y: 1.0,
                near: 0.1,
                far: Some(50.0),
            },
            ..Default::default()
        };
        let v = view_of(camera, Transform::IDENTITY, 100, 100);
        assert!((ndc(v.clip_from_world, DVec3::new(0.0, 0.0, -0.1)).z - 1.0).abs() < 1e-12);
        assert!(ndc(v.clip_from_world, DVec3::new(0.0, 0.0, -50.0)).z.abs() < 1e-12);
    }

    #[test]
    fn point_in_front_of_a_moved_camera_lands_where_expected() {
        // Camera at (0, 0, 10) looking at the origin, 90° vertical field of view, 2:1 aspect.
        let camera = Camera {
            projection: Projection::Perspective {
                fov_y: std::f64::consts::FRAC_PI_2,
                near: 0.1,
                far: None,
            },
            ..Default::default()
        };
        let t = Transform::from_xyz(0.0, 0.0, 10.0).looking_at(DVec3::ZERO, DVec3::Y);
        let v = view_of(camera, t, 200, 100);
        // At distance 10 the half-height is 10 and the half-width 20.
        let p = ndc(v.clip_from_world, DVec3::new(5.0, 5.0, 0.0));
        assert!(
            (p.x - 0.25).abs() < 1e-12 && (p.y - 0.5).abs() < 1e-12,
            "{p}"
        );
        assert!((p.z - 0.01).abs() < 1e-12);
    }

    #[test]
    fn orthographic_maps_box_to_ndc_with_reversed_depth() {
        let camera = Camera {
            projection: Projection::Orthographic {
                height: 4.0,
                near: 1.0,
                far: 11.0,
            },
            ..Default::default()
        };
        let v = view_of(camera, Transform::IDENTITY, 100, 50);
        let near = ndc(v.clip_from_world, DVec3::new(4.0, 2.0, -1.0));
        assert!(
            (near - DVec3::new(1.0, 1.0, 1.0)).abs().max_element() < 1e-12,
            "{near}"
        );
        let far = ndc(v.clip_from_world, DVec3::new(-4.0, -2.0, -11.0));
        assert!(
            (far - DVec3::new(-1.0, -1.0, 0.0)).abs().max_element() < 1e-12,
            "{far}"
        );
        let mid = ndc(v.clip_from_world, DVec3::new(0.0, 0.0, -6.0));
        assert!((mid.z - 0.5).abs() < 1e-12);
    }
}
