//! What a scene is made of: ECS components and resources, in meaningful CPU types.
//!
//! Positions, rotations and the world matrices are f64: the render side converts them to
//! camera-relative f32 only at the last step, so large coordinates keep their precision.
//! GPU layouts live apart, in [`crate::render::gpu_types`].

mod camera;
mod light;
mod mesh;
mod texture;
mod transform;
mod validate;

pub use camera::{Camera, CameraView, Projection, RenderTargetSize};
pub use light::{
    AmbientLight, Attenuation, DirectionalLight, Flaps, LightDisabled, PointLight, SpotLight,
    WarnLight,
};
pub use mesh::{Aabb, Mesh, MeshHandle, MeshStore};
pub use texture::{
    AddressMode, MAX_TEXTURE_PIXELS, MAX_TEXTURE_SIDE, Texture, TextureHandle, TextureStore,
    check_size as check_texture_size,
};
pub use transform::{GlobalTransform, Transform};
pub use validate::{
    check_light_power, check_projection, scene_problems, validate_scene, written, written32,
};

use bevy_ecs::prelude::*;
use glam::Vec3;

use crate::lighting::ShadingMode;

/// A Phong material: reflection coefficients in linear RGB, shininess and opacity.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Ambient reflection coefficient ka, each channel in [0, 1].
    pub ka: Vec3,
    /// Diffuse reflection coefficient kd, each channel in [0, 1].
    pub kd: Vec3,
    /// Specular reflection coefficient ks, each channel in [0, 1].
    pub ks: Vec3,
    /// Phong exponent n ≥ 0: larger is a smaller, sharper highlight.
    pub shininess: f32,
    /// 1 is opaque; below 1 the object is drawn in the transparent pass, blended over what is
    /// behind it.
    pub opacity: f32,
    /// Phong (R·V)^n, or Blinn–Phong (N·H)^n.
    pub specular: SpecularModel,
    /// Lit on both sides (back faces with the flipped normal); when false, back faces are
    /// culled.
    pub two_sided: bool,
    /// A colour texture (sRGB-encoded) whose linear value multiplies kd and ka; its alpha
    /// multiplies the opacity.
    pub texture: Option<TextureHandle>,
    /// Alpha testing (glTF's MASK): fragments whose alpha is below this are not drawn.
    pub alpha_cutoff: Option<f32>,
}

/// Which highlight term a material uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum SpecularModel {
    /// (R·V)^n, with R the reflection of L about N: the classical model.
    #[default]
    Phong,
    /// (N·H)^n, with H = normalize(L + V).
    BlinnPhong,
}

impl Default for Material {
    fn default() -> Self {
        Self::matte(Vec3::splat(0.8))
    }
}

impl Material {
    /// The fields every preset shares: opaque, Phong highlight, one-sided (back faces culled),
    /// untextured.
    pub const BASE: Self = Self {
        ka: Vec3::ZERO,
        kd: Vec3::ZERO,
        ks: Vec3::ZERO,
        shininess: 1.0,
        opacity: 1.0,
        specular: SpecularModel::Phong,
        two_sided: false,
        texture: None,
        alpha_cutoff: None,
    };

    /// A rough surface (chalk, unglazed clay): all diffuse, a faint broad sheen.
    pub fn matte(colour: Vec3) -> Self {
        Self {
            ka: colour,
            kd: colour,
            ks: Vec3::splat(0.04),
            shininess: 4.0,
            ..Self::BASE
        }
    }

    /// Painted plastic: a clear white highlight of medium width.
    pub fn glossy(colour: Vec3) -> Self {
        Self {
            ka: colour,
            kd: colour * 0.8,
            ks: Vec3::splat(0.5),
            shininess: 64.0,
            ..Self::BASE
        }
    }

    /// Polished metal-like: a small, very sharp highlight that Gouraud shading misses.
    pub fn mirror_like(colour: Vec3) -> Self {
        Self {
            ka: colour * 0.5,
            kd: colour * 0.3,
            ks: Vec3::splat(0.9),
            shininess: 1000.0,
            ..Self::BASE
        }
    }

    /// Glass or clear plastic: see-through, with a sharp highlight.
    pub fn transparent(colour: Vec3, opacity: f32) -> Self {
        Self {
            ka: colour * 0.3,
            kd: colour * 0.4,
            ks: Vec3::splat(0.8),
            shininess: 200.0,
            opacity,
            ..Self::BASE
        }
    }

    /// Whether it is drawn in the transparent pass.
    pub fn is_transparent(&self) -> bool {
        self.opacity < 1.0
    }

    /// Checks the ranges the lighting model assumes; the message names the bad field.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [("ka", self.ka), ("kd", self.kd), ("ks", self.ks)] {
            if !v.is_finite() || v.min_element() < 0.0 || v.max_element() > 1.0 {
                return Err(format!(
                    "material {name} = {v} must be finite and in [0, 1]"
                ));
            }
        }
        if !self.shininess.is_finite() || self.shininess < 0.0 {
            return Err(format!(
                "material shininess = {} must be finite and ≥ 0",
                self.shininess
            ));
        }
        if !(0.0..=1.0).contains(&self.opacity) {
            return Err(format!(
                "material opacity = {} must be in [0, 1]",
                self.opacity
            ));
        }
        Ok(())
    }
}

/// Draws this object with its own shading mode instead of the camera's.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq)]
pub struct ShadingOverride(pub ShadingMode);

/// A human-readable name, used in log messages and error reports.
#[derive(Component, Clone, Debug, PartialEq, Eq)]
pub struct Name(pub String);

/// Set by frustum culling on every drawable entity: false when no camera sees it.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ViewVisibility(pub bool);

/// The world-space bounds of a drawable entity, written with its world matrix.
///
/// Kept in f32, rounded outward so that they contain the f64 box they come from: bounds are
/// only ever used conservatively (culling, which lights reach an object) or as an estimate
/// (sorting, auto shading), and each per-entity stage after propagation reads them, so half
/// the bytes is half of those stages' memory traffic, which is what bounds their speed.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct WorldBounds {
    min: Vec3,
    max: Vec3,
}

impl WorldBounds {
    /// Bounds that contain nothing (and meet no frustum).
    pub const EMPTY: Self = Self {
        min: Vec3::INFINITY,
        max: Vec3::NEG_INFINITY,
    };

    /// The smallest f32 box that contains `aabb` (NaN stays NaN, and meets nothing).
    #[inline]
    pub fn new(aabb: &Aabb) -> Self {
        // Rounding up is rounding down of the negation, so all six go the same way, without a
        // branch (which way rounding to nearest went is a coin toss per coordinate).
        let v = [
            aabb.min.x,
            aabb.min.y,
            aabb.min.z,
            -aabb.max.x,
            -aabb.max.y,
            -aabb.max.z,
        ];
        let r = v.map(f32_at_or_below);
        Self {
            min: Vec3::new(r[0], r[1], r[2]),
            max: Vec3::new(-r[3], -r[4], -r[5]),
        }
    }

    /// The largest f32 box inside `aabb` (empty if there is none).
    #[inline]
    pub fn within(aabb: &Aabb) -> Self {
        let min = aabb.min.to_array().map(|v| -f32_at_or_below(-v));
        let max = aabb.max.to_array().map(f32_at_or_below);
        Self {
            min: Vec3::from_array(min),
            max: Vec3::from_array(max),
        }
    }

    /// The box both boxes cover (empty where they do not meet).
    #[inline]
    pub fn intersection(&self, other: &WorldBounds) -> Self {
        Self {
            min: self.min.max(other.min),
            max: self.max.min(other.max),
        }
    }

    /// The box from its corners, as they are.
    #[inline]
    pub fn from_f32(min: Vec3, max: Vec3) -> Self {
        Self { min, max }
    }

    /// Whether `inner` is a box (not empty, not NaN) that lies within this one.
    #[inline]
    pub fn contains(&self, inner: &WorldBounds) -> bool {
        inner.min.cmple(inner.max).all()
            && inner.min.cmpge(self.min).all()
            && inner.max.cmple(self.max).all()
    }

    /// The box, exactly (every f32 is an f64).
    #[inline]
    pub fn aabb(&self) -> Aabb {
        Aabb {
            min: self.min.as_dvec3(),
            max: self.max.as_dvec3(),
        }
    }
}

/// The largest f32 not above `v` (NaN stays NaN), without a branch.
#[inline(always)]
fn f32_at_or_below(v: f64) -> f32 {
    let nearest = v as f32;
    let bits = nearest.to_bits() as i32;
    // One step toward -inf: a positive float's bits go down, a negative one's (-0 included)
    // up. +0 never needs the step: only a negative `v` rounds to above itself, and it rounds
    // to -0 at most.
    let step_down = bits - ((bits >> 31) | 1);
    let above = i32::from(f64::from(nearest) > v).wrapping_neg();
    f32::from_bits(((step_down & above) | (bits & !above)) as u32)
}

impl Default for WorldBounds {
    fn default() -> Self {
        Self::EMPTY
    }
}

/// The colour the target is cleared to, linear RGB.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct ClearColour(pub Vec3);

impl Default for ClearColour {
    fn default() -> Self {
        Self(Vec3::new(0.02, 0.02, 0.03))
    }
}

/// A World with every resource the pipeline needs, ready for entities.
pub fn new_world() -> World {
    let mut world = World::new();
    world.init_resource::<MeshStore>();
    world.init_resource::<TextureStore>();
    world.init_resource::<AmbientLight>();
    world.init_resource::<ClearColour>();
    world.init_resource::<RenderTargetSize>();
    world.init_resource::<crate::systems::GatheredLights>();
    world.init_resource::<crate::systems::LightCulling>();
    world.init_resource::<crate::systems::FrameChanges>();
    world
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    /// Outward rounding: the f32 box contains the f64 one and is the smallest that does (one
    /// step of f32 less on any side would cut into it), for values small, large and exact.
    #[test]
    fn world_bounds_in_f32_contain_the_f64_box_and_no_more() {
        let mut random = crate::random::SplitMix64(3);
        for _ in 0..10_000 {
            let scale = 10f64.powf(random.range(-8.0, 12.0));
            let a = DVec3::new(random.range(-1.0, 1.0), random.range(-1.0, 1.0), 0.25) * scale;
            let b = a + DVec3::new(random.next_f64(), random.next_f64(), 0.0) * scale;
            let aabb = Aabb { min: a, max: b };
            let f32_box = WorldBounds::new(&aabb).aabb();
            assert!(f32_box.min.cmple(aabb.min).all() && f32_box.max.cmpge(aabb.max).all());
            for axis in 0..3 {
                let (lo, hi) = (f32_box.min[axis] as f32, f32_box.max[axis] as f32);
                assert!(
                    f64::from(lo.next_up()) > aabb.min[axis],
                    "min not tight: {aabb:?}"
                );
                assert!(
                    f64::from(hi.next_down()) < aabb.max[axis],
                    "max not tight: {aabb:?}"
                );
            }
        }
        // Beyond f32's range the box grows to infinity (still containing); empty stays empty.
        let huge = Aabb {
            min: DVec3::splat(-1e300),
            max: DVec3::splat(1e300),
        };
        assert_eq!(WorldBounds::new(&huge).aabb().max, DVec3::INFINITY);
        assert_eq!(WorldBounds::new(&Aabb::EMPTY), WorldBounds::EMPTY);
    }

    /// The branchless rounding agrees bit for bit with rounding to nearest and stepping by
    /// `f32::next_down`, on random bit patterns (every exponent, NaN and infinities among
    /// them) and on the edges: zeros, subnormals, f32's limits and just past them.
    #[test]
    fn rounding_down_to_f32_matches_next_down() {
        let reference = |v: f64| {
            let nearest = v as f32;
            if f64::from(nearest) > v {
                nearest.next_down()
            } else {
                nearest
            }
        };
        let tiny = f64::from(f32::from_bits(1));
        let edges = [
            0.0,
            -0.0,
            tiny,
            -tiny,
            tiny / 2.0,
            -tiny / 2.0,
            tiny / 3.0,
            -tiny / 3.0,
            f64::from(f32::MIN_POSITIVE) * 0.75,
            f64::from(f32::MAX),
            f64::from(f32::MAX) * (1.0 + 1e-9),
            -f64::from(f32::MAX) * (1.0 + 1e-9),
            1e300,
            -1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            1.0 + 1e-12,
            -1.0 - 1e-12,
        ];
        let mut random = crate::random::SplitMix64(11);
        let values = edges
            .into_iter()
            .chain((0..200_000).map(|_| f64::from_bits(random.next_u64())));
        for v in values {
            let (got, want) = (f32_at_or_below(v), reference(v));
            assert!(
                got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()),
                "{v:e}: {got:e}, want {want:e}"
            );
        }
    }
}
