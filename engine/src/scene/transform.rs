//! Local transforms (the world matrices they give are `GlobalTransform`, in `computed`).

use bevy_ecs::prelude::*;
use glam::{DAffine3, DMat3, DQuat, DVec3};

/// Position, rotation and scale of an entity relative to its parent (or the world).
#[derive(Component, Clone, Copy, Debug, PartialEq)]
#[require(crate::scene::GlobalTransform)]
pub struct Transform {
    pub translation: DVec3,
    pub rotation: DQuat,
    pub scale: DVec3,
}

impl Default for Transform {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Transform {
    pub const IDENTITY: Self = Self {
        translation: DVec3::ZERO,
        rotation: DQuat::IDENTITY,
        scale: DVec3::ONE,
    };

    pub fn from_xyz(x: f64, y: f64, z: f64) -> Self {
        Self::from_translation(DVec3::new(x, y, z))
    }

    pub fn from_translation(translation: DVec3) -> Self {
        Self {
            translation,
            ..Self::IDENTITY
        }
    }

    pub fn with_rotation(mut self, rotation: DQuat) -> Self {
        self.rotation = rotation;
        self
    }

    pub fn with_scale(mut self, scale: DVec3) -> Self {
        self.scale = scale;
        self
    }

    /// Turns the entity so that its local −Z axis points at `target` (cameras and lights look
    /// down −Z), with `up` as close to local +Y as possible.
    pub fn looking_at(mut self, target: DVec3, up: DVec3) -> Self {
        let forward = (target - self.translation).normalize_or_zero();
        if forward == DVec3::ZERO {
            return self;
        }
        let up = if forward.cross(up).length_squared() < 1e-12 {
            // Looking straight along `up`: any perpendicular will do.
            forward.any_orthonormal_vector()
        } else {
            up
        };
        let right = forward.cross(up).normalize();
        let true_up = right.cross(forward);
        self.rotation = DQuat::from_mat3(&DMat3::from_cols(right, true_up, -forward));
        self
    }

    /// The matrix that takes this entity's local coordinates to its parent's.
    #[inline]
    pub fn to_affine(&self) -> DAffine3 {
        DAffine3::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }

    /// False when any component is NaN or infinite; such a transform is never propagated.
    #[inline]
    #[allow(clippy::eq_op, reason = "x − x is the test: 0, or NaN for NaN and ±∞")]
    pub fn is_finite(&self) -> bool {
        // x − x is 0 for a finite x and NaN for NaN or ±∞, and a NaN anywhere makes the sum
        // NaN: one comparison and no branch for all ten numbers (propagation asks this of
        // every entity it visits).
        let (t, r, s) = (self.translation, self.rotation, self.scale);
        let zero = |v: DVec3| (v - v).element_sum();
        let q = r - r;
        zero(t) + zero(s) + ((q.x + q.y) + (q.z + q.w)) == 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Any one of the ten numbers NaN or infinite makes the transform not finite; the
    /// largest, smallest and signed-zero finite values do not.
    #[test]
    fn a_transform_is_finite_only_when_all_ten_numbers_are() {
        let set = |t: &mut Transform, k: usize, value: f64| match k {
            0..3 => t.translation[k] = value,
            3 => t.rotation.x = value,
            4 => t.rotation.y = value,
            5 => t.rotation.z = value,
            6 => t.rotation.w = value,
            _ => t.scale[k - 7] = value,
        };
        for k in 0..10 {
            for (value, finite) in [
                (f64::NAN, false),
                (f64::INFINITY, false),
                (f64::NEG_INFINITY, false),
                (f64::MAX, true),
                (f64::MIN, true),
                (f64::MIN_POSITIVE / 4.0, true),
                (-0.0, true),
            ] {
                let mut t = Transform::from_xyz(1.0, -2.0, 3.0);
                set(&mut t, k, value);
                assert_eq!(t.is_finite(), finite, "number {k} = {value}");
            }
        }
    }
}
