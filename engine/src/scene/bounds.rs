//! Axis-aligned boxes in f64: a mesh's own ([`Aabb`], in local space) and a drawable's in the
//! world ([`WorldBounds`], computed with its world matrix).

use bevy_ecs::prelude::*;
use glam::{DAffine3, DVec3};

/// An axis-aligned box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub min: DVec3,
    pub max: DVec3,
}

impl Aabb {
    /// Contains nothing; culling drops it.
    pub const EMPTY: Aabb = Aabb {
        min: DVec3::INFINITY,
        max: DVec3::NEG_INFINITY,
    };

    pub fn from_points(points: impl IntoIterator<Item = DVec3>) -> Self {
        let mut aabb = Aabb {
            min: DVec3::INFINITY,
            max: DVec3::NEG_INFINITY,
        };
        for p in points {
            aabb.min = aabb.min.min(p);
            aabb.max = aabb.max.max(p);
        }
        aabb
    }

    #[inline]
    pub fn center(&self) -> DVec3 {
        0.5 * (self.min + self.max)
    }

    #[inline]
    pub fn half_extents(&self) -> DVec3 {
        0.5 * (self.max - self.min)
    }

    /// The tight axis-aligned box around this box after `affine` (Arvo's method: the centre
    /// moves with the matrix, the half-extents with its absolute value).
    #[inline]
    pub fn transformed(&self, affine: &DAffine3) -> Aabb {
        let center = affine.transform_point3(self.center());
        let m = affine.matrix3;
        let h = self.half_extents();
        let half = DVec3::new(
            m.x_axis.x.abs() * h.x + m.y_axis.x.abs() * h.y + m.z_axis.x.abs() * h.z,
            m.x_axis.y.abs() * h.x + m.y_axis.y.abs() * h.y + m.z_axis.y.abs() * h.z,
            m.x_axis.z.abs() * h.x + m.y_axis.z.abs() * h.y + m.z_axis.z.abs() * h.z,
        );
        Aabb {
            min: center - half,
            max: center + half,
        }
    }

    /// The eight corners, in the order of the bits of their index (x = bit 0, y = 1, z = 2).
    pub fn corners(&self) -> [DVec3; 8] {
        std::array::from_fn(|i| {
            DVec3::new(
                if i & 1 == 0 { self.min.x } else { self.max.x },
                if i & 2 == 0 { self.min.y } else { self.max.y },
                if i & 4 == 0 { self.min.z } else { self.max.z },
            )
        })
    }
}

/// The world-space bounds of a drawable entity, written with its world matrix, in f64 like
/// the world matrix itself.
///
/// Rejected: f32 bounds rounded outward (half the bytes, which the per-entity stages after
/// propagation stream through). Their rounding grows with the distance from the world's
/// origin, 64 units at 10⁹, and what they decide shows in the picture: which lights reach an
/// object, which 32 a crowded one keeps, auto shading's estimates, the transparent order
/// (measured in ARCHITECTURE.md; `tests/clusters.rs` holds the far case).
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct WorldBounds {
    min: DVec3,
    max: DVec3,
}

impl WorldBounds {
    /// Bounds that contain nothing (and meet no frustum).
    pub const EMPTY: Self = Self {
        min: DVec3::INFINITY,
        max: DVec3::NEG_INFINITY,
    };

    /// The bounds of `aabb` (NaN stays NaN, and meets nothing).
    #[inline]
    pub fn new(aabb: &Aabb) -> Self {
        Self {
            min: aabb.min,
            max: aabb.max,
        }
    }

    /// The box from its corners, as they are.
    #[inline]
    pub fn from_corners(min: DVec3, max: DVec3) -> Self {
        Self { min, max }
    }

    /// The box both boxes cover (empty where they do not meet).
    #[inline]
    pub fn intersection(&self, other: &WorldBounds) -> Self {
        Self {
            min: self.min.max(other.min),
            max: self.max.min(other.max),
        }
    }

    /// Whether `inner` is a box (not empty, not NaN) that lies within this one.
    #[inline]
    pub fn contains(&self, inner: &WorldBounds) -> bool {
        inner.min.cmple(inner.max).all()
            && inner.min.cmpge(self.min).all()
            && inner.max.cmple(self.max).all()
    }

    /// The box.
    #[inline]
    pub fn aabb(&self) -> Aabb {
        Aabb {
            min: self.min,
            max: self.max,
        }
    }
}

impl Default for WorldBounds {
    fn default() -> Self {
        Self::EMPTY
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// World bounds keep the f64 box as it is, far from the origin too (where f32 corners
    /// would have been 64 apart at 10⁹); empty stays empty and meets nothing.
    #[test]
    fn world_bounds_keep_the_f64_box_exactly() {
        let mut random = crate::random::SplitMix64(3);
        for _ in 0..10_000 {
            let scale = 10f64.powf(random.range(-8.0, 12.0));
            let a = DVec3::new(random.range(-1.0, 1.0), random.range(-1.0, 1.0), 0.25) * scale;
            let b = a + DVec3::new(random.next_f64(), random.next_f64(), 0.0) * scale;
            let aabb = Aabb { min: a, max: b };
            assert_eq!(WorldBounds::new(&aabb).aabb(), aabb);
        }
        let huge = Aabb {
            min: DVec3::splat(-1e300),
            max: DVec3::splat(1e300),
        };
        assert_eq!(WorldBounds::new(&huge).aabb(), huge);
        assert_eq!(WorldBounds::new(&Aabb::EMPTY), WorldBounds::EMPTY);
        assert!(!WorldBounds::EMPTY.contains(&WorldBounds::EMPTY));
    }

    #[test]
    fn transformed_bounds_contain_transformed_corners() {
        let aabb = Aabb {
            min: DVec3::new(-1.0, -2.0, -0.5),
            max: DVec3::new(2.0, 1.0, 0.5),
        };
        let m = DAffine3::from_scale_rotation_translation(
            DVec3::new(2.0, 0.5, 3.0),
            glam::DQuat::from_euler(glam::EulerRot::XYZ, 0.3, 1.1, -0.7),
            DVec3::new(5.0, -1.0, 2.0),
        );
        let world = aabb.transformed(&m);
        for c in aabb.corners() {
            let p = m.transform_point3(c);
            assert!(p.cmpge(world.min - 1e-9).all() && p.cmple(world.max + 1e-9).all());
        }
    }
}
