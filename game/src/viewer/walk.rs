//! The walk: the fly camera, the input that moves it (held keys, drags, the wheel) and the
//! pointer that tells a click from a drag. Motion is per second, so it does not depend on
//! the frame rate. Which keys are bound is in `keys.rs`; which way each moves is here.

use std::collections::HashSet;

use bevy_ecs::prelude::{ChildOf, Entity, With, World};
use engine::scene::{Camera, GlobalTransform, Transform, WorldBounds};
use glam::{DQuat, DVec3};
use winit::keyboard::KeyCode;

use super::keys::Command;

const FORWARD: &[KeyCode] = &[KeyCode::KeyW, KeyCode::ArrowUp];
const BACK: &[KeyCode] = &[KeyCode::KeyS, KeyCode::ArrowDown];
const RIGHT: &[KeyCode] = &[KeyCode::KeyD, KeyCode::ArrowRight];
const LEFT: &[KeyCode] = &[KeyCode::KeyA, KeyCode::ArrowLeft];
const UP: &[KeyCode] = &[KeyCode::KeyE];
const DOWN: &[KeyCode] = &[KeyCode::KeyQ];
const FASTER: &[KeyCode] = &[KeyCode::ShiftLeft, KeyCode::ShiftRight];
/// Every key the walk reads (a test holds them all in the key table).
#[cfg(test)]
pub const KEYS: [&[KeyCode]; 7] = [FORWARD, BACK, RIGHT, LEFT, UP, DOWN, FASTER];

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
        let mut motion = forward * (held(FORWARD) - held(BACK))
            + right * (held(RIGHT) - held(LEFT))
            + DVec3::Y * (held(UP) - held(DOWN));
        if motion != DVec3::ZERO {
            motion = motion.normalize();
        }
        let boost = if held(FASTER) > 0.0 { 4.0 } else { 1.0 };
        self.position += motion * self.speed * boost * dt;
    }
}

/// The left button: a press and release that barely moved is a click, else a drag.
#[derive(Default)]
pub struct Pointer {
    /// Pressed where, moved how far since.
    press: Option<((f64, f64), f64)>,
    cursor: (f64, f64),
}

/// Moved less than this (pixels, |dx| + |dy| summed), a press and release is a click.
const CLICK_SLOP: f64 = 4.0;

impl Pointer {
    /// The cursor is at (x, y): a drag while the button is down.
    pub fn moved(&mut self, x: f64, y: f64) -> Option<Command> {
        let (dx, dy) = (x - self.cursor.0, y - self.cursor.1);
        self.cursor = (x, y);
        let (_, moved) = self.press.as_mut()?;
        *moved += dx.abs() + dy.abs();
        Some(Command::Drag(dx, dy))
    }

    pub fn pressed(&mut self) {
        self.press = Some((self.cursor, 0.0));
    }

    /// The button came up: a click where it went down, if it barely moved.
    pub fn released(&mut self) -> Option<Command> {
        let (at, moved) = self.press.take()?;
        (moved < CLICK_SLOP).then_some(Command::Click(at.0 as u32, at.1 as u32))
    }
}

/// The camera the person walks and what moves it.
pub struct Walk {
    pub camera: FlyCamera,
    pub input: Input,
    pub pointer: Pointer,
}

impl Walk {
    /// Starts at the scene's render camera, which it detaches from any parent (the walk
    /// moves it in world space).
    pub fn start(world: &mut World) -> Self {
        engine::systems::run_pipeline(world);
        let extent = scene_extent(world);
        let mut cameras = world.query::<(Entity, &Camera)>();
        let camera = match engine::systems::render_camera(cameras.iter(world)) {
            Some(camera) => {
                let global = *world
                    .get::<GlobalTransform>(camera)
                    .expect("cameras have transforms");
                world.entity_mut(camera).remove::<ChildOf>();
                let (_, rotation, position) = global.affine.to_scale_rotation_translation();
                FlyCamera::from_transform(position, rotation, extent)
            }
            None => FlyCamera::from_transform(DVec3::new(0.0, 2.0, 8.0), DQuat::IDENTITY, extent),
        };
        Self {
            camera,
            input: Input::default(),
            pointer: Pointer::default(),
        }
    }

    /// Puts the camera where the scene's camera is (a demo's camera path moved it).
    pub fn follow(&mut self, world: &mut World) {
        let mut cameras = world.query::<(Entity, &Camera)>();
        if let Some(camera) = engine::systems::render_camera(cameras.iter(world))
            && let Some(t) = world.get::<Transform>(camera)
        {
            let speed = self.camera.speed;
            self.camera = FlyCamera::from_transform(t.translation, t.rotation, 1.0);
            self.camera.speed = speed;
        }
    }

    /// Moves for `dt` seconds and puts every camera of the world where the walk is.
    pub fn step(&mut self, world: &mut World, dt: f64) {
        self.camera.update(&mut self.input, dt);
        let mut cameras = world.query_filtered::<&mut Transform, With<Camera>>();
        for mut t in cameras.iter_mut(world) {
            t.translation = self.camera.position;
            t.rotation = self.camera.rotation();
            t.scale = DVec3::ONE;
        }
    }
}

/// The diagonal of the scene's bounds, which sets the starting speed.
fn scene_extent(world: &mut World) -> f64 {
    let mut q = world.query::<&WorldBounds>();
    let (lo, hi) = q
        .iter(world)
        .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), b| {
            (lo.min(b.aabb().min), hi.max(b.aabb().max))
        });
    if lo.is_finite() {
        (hi - lo).length()
    } else {
        10.0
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

    #[test]
    fn a_press_that_barely_moves_is_a_click_and_a_longer_one_a_drag() {
        let mut pointer = Pointer::default();
        assert_eq!(
            pointer.moved(10.0, 20.0),
            None,
            "no drag without the button"
        );
        pointer.pressed();
        assert_eq!(pointer.moved(11.0, 21.0), Some(Command::Drag(1.0, 1.0)));
        assert_eq!(pointer.released(), Some(Command::Click(10, 20)));
        pointer.pressed();
        pointer.moved(31.0, 21.0);
        assert_eq!(pointer.released(), None);
    }
}
