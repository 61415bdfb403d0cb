//! The walkthrough camera: fly with W/A/S/D or the arrows, Q/E down and up, Shift faster, the
//! wheel sets the speed, the mouse (dragged) looks. Motion is per second, so it does not
//! depend on the frame rate.

use std::collections::HashSet;

use glam::{DQuat, DVec3};
use winit::keyboard::KeyCode;

/// Keys held and mouse motion gathered since the last frame.
#[derive(Default)]
pub struct Input {
    pub held: HashSet<KeyCode>,
    /// Accumulated drag in pixels.
    pub look: (f64, f64),
    /// Accumulated wheel notches.
    pub wheel: f64,
}

pub struct FlyCamera {
    pub position: DVec3,
    /// Radians about +Y; 0 looks down −Z.
    pub yaw: f64,
    /// Radians above the horizon.
    pub pitch: f64,
    /// Units per second.
    pub speed: f64,
}

const LOOK_RADIANS_PER_PIXEL: f64 = 0.003;

impl FlyCamera {
    /// Starts where a camera transform is, looking where it looks.
    pub fn from_transform(position: DVec3, rotation: DQuat, scene_size: f64) -> Self {
        let forward = rotation * DVec3::NEG_Z;
        Self {
            position,
            yaw: (-forward.x).atan2(-forward.z),
            pitch: forward.y.clamp(-1.0, 1.0).asin(),
            speed: (scene_size * 0.25).clamp(0.5, 1e4),
        }
    }

    pub fn rotation(&self) -> DQuat {
        DQuat::from_euler(glam::EulerRot::YXZ, self.yaw, self.pitch, 0.0)
    }

    /// Moves and turns for `dt` seconds of `input`, consuming its mouse motion.
    pub fn update(&mut self, input: &mut Input, dt: f64) {
        let limit = 89f64.to_radians();
        self.yaw -= input.look.0 * LOOK_RADIANS_PER_PIXEL;
        self.pitch = (self.pitch - input.look.1 * LOOK_RADIANS_PER_PIXEL).clamp(-limit, limit);
        input.look = (0.0, 0.0);
        self.speed = (self.speed * 1.2f64.powf(input.wheel)).clamp(0.01, 1e5);
        input.wheel = 0.0;
        let rotation = self.rotation();
        let (forward, right) = (rotation * DVec3::NEG_Z, rotation * DVec3::X);
        let held = |keys: &[KeyCode]| keys.iter().any(|k| input.held.contains(k)) as i32 as f64;
        let mut motion = forward
            * (held(&[KeyCode::KeyW, KeyCode::ArrowUp])
                - held(&[KeyCode::KeyS, KeyCode::ArrowDown]))
            + right
                * (held(&[KeyCode::KeyD, KeyCode::ArrowRight])
                    - held(&[KeyCode::KeyA, KeyCode::ArrowLeft]))
            + DVec3::Y * (held(&[KeyCode::KeyE]) - held(&[KeyCode::KeyQ]));
        if motion != DVec3::ZERO {
            motion = motion.normalize();
        }
        let boost = if held(&[KeyCode::ShiftLeft, KeyCode::ShiftRight]) > 0.0 {
            4.0
        } else {
            1.0
        };
        self.position += motion * self.speed * boost * dt;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn starting_from_a_transform_keeps_its_view_direction() {
        let rotation = DQuat::from_euler(glam::EulerRot::YXZ, 0.7, -0.3, 0.0);
        let camera = FlyCamera::from_transform(DVec3::ZERO, rotation, 10.0);
        let (a, b) = (camera.rotation() * DVec3::NEG_Z, rotation * DVec3::NEG_Z);
        assert!((a - b).length() < 1e-12);
    }

    #[test]
    fn motion_is_per_second_not_per_frame() {
        let mut input = Input::default();
        input.held.insert(KeyCode::KeyW);
        let mut once = FlyCamera::from_transform(DVec3::ZERO, DQuat::IDENTITY, 8.0);
        let mut many = FlyCamera::from_transform(DVec3::ZERO, DQuat::IDENTITY, 8.0);
        once.update(&mut input, 1.0);
        for _ in 0..60 {
            many.update(&mut input, 1.0 / 60.0);
        }
        assert!((once.position - many.position).length() < 1e-9);
        assert!(
            (once.position - DVec3::new(0.0, 0.0, -2.0)).length() < 1e-12,
            "{}",
            once.position
        );
    }
}
