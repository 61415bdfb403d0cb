//! Light sources of the classical model.
//!
//! Light intensity is `colour × intensity` in linear RGB, a plain multiplier of the
//! reflection terms (no physical units). Lights point down their entity's local −Z.

use bevy_ecs::prelude::*;
use glam::Vec3;

/// `f_att(d) = 1 / (a0 + a1·d + a2·d²)`. The classic `1/(d + k)` is `a0 = k, a1 = 1, a2 = 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Attenuation {
    pub a0: f32,
    pub a1: f32,
    pub a2: f32,
}

impl Attenuation {
    /// No fall-off with distance.
    pub const NONE: Self = Self {
        a0: 1.0,
        a1: 0.0,
        a2: 0.0,
    };

    pub fn validate(&self) -> Result<(), String> {
        let c = [self.a0, self.a1, self.a2];
        if c.iter().any(|x| !x.is_finite() || *x < 0.0) {
            return Err(format!(
                "attenuation ({}, {}, {}) must be finite and ≥ 0",
                self.a0, self.a1, self.a2
            ));
        }
        if c.iter().all(|x| *x == 0.0) {
            return Err("attenuation a0 = a1 = a2 = 0 gives infinite light: set a0 > 0".into());
        }
        Ok(())
    }
}

/// A light at the entity's position shining in all directions.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
#[require(crate::scene::Transform)]
pub struct PointLight {
    pub colour: Vec3,
    pub intensity: f32,
    pub attenuation: Attenuation,
    /// Past this distance the light contributes nothing.
    pub range: Option<f32>,
}

impl Default for PointLight {
    fn default() -> Self {
        Self {
            colour: Vec3::ONE,
            intensity: 1.0,
            attenuation: Attenuation::NONE,
            range: None,
        }
    }
}

/// Parallel light travelling along the entity's local −Z, as from the sun.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
#[require(crate::scene::Transform)]
pub struct DirectionalLight {
    pub colour: Vec3,
    pub intensity: f32,
}

impl Default for DirectionalLight {
    fn default() -> Self {
        Self {
            colour: Vec3::ONE,
            intensity: 1.0,
        }
    }
}

/// A point light limited to a cone around the entity's local −Z, with `f_dir = (−L·D)^αc`
/// inside the cone of half-angle θc and 0 outside.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
#[require(crate::scene::Transform)]
pub struct SpotLight {
    pub colour: Vec3,
    pub intensity: f32,
    pub attenuation: Attenuation,
    pub range: Option<f32>,
    /// θc in radians, in (0, π/2].
    pub cone_half_angle: f32,
    /// αc ≥ 0: how fast the light falls off from the axis.
    pub exponent: f32,
}

impl Default for SpotLight {
    fn default() -> Self {
        Self {
            colour: Vec3::ONE,
            intensity: 1.0,
            attenuation: Attenuation::NONE,
            range: None,
            cone_half_angle: 30f32.to_radians(),
            exponent: 8.0,
        }
    }
}

/// The ambient intensity Ia, lighting every surface by `Ia·ka`.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct AmbientLight(pub Vec3);

impl Default for AmbientLight {
    fn default() -> Self {
        Self(Vec3::splat(0.1))
    }
}

/// Bounds on the light-space x, y and z of the points a [`WarnLight`] reaches, like the barn
/// doors of a studio light. Light space: origin at the light, z along its direction, x its
/// entity's local +X, y = x × z. Each bound is optional.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Flaps {
    pub min: [Option<f32>; 3],
    pub max: [Option<f32>; 3],
}

impl Flaps {
    pub fn validate(&self) -> Result<(), String> {
        for axis in 0..3 {
            let name = ["x", "y", "z"][axis];
            for bound in [self.min[axis], self.max[axis]].into_iter().flatten() {
                if !bound.is_finite() {
                    return Err(format!("flap bound on {name} = {bound} must be finite"));
                }
            }
            if let (Some(lo), Some(hi)) = (self.min[axis], self.max[axis])
                && lo >= hi
            {
                return Err(format!("flaps on {name}: min {lo} must be below max {hi}"));
            }
        }
        Ok(())
    }
}

/// Warn's directed light: a point light aimed down the entity's local −Z whose intensity falls
/// off as `(−L·D)^p` with the concentration p, limited by optional flaps and an optional cone.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
#[require(crate::scene::Transform)]
pub struct WarnLight {
    pub colour: Vec3,
    pub intensity: f32,
    pub attenuation: Attenuation,
    pub range: Option<f32>,
    /// p ≥ 0: larger is a tighter beam.
    pub concentration: f32,
    pub flaps: Flaps,
    /// A cone of this half-angle (radians, in (0, π/2]) further limits the light.
    pub cone_half_angle: Option<f32>,
}

impl Default for WarnLight {
    fn default() -> Self {
        Self {
            colour: Vec3::ONE,
            intensity: 1.0,
            attenuation: Attenuation::NONE,
            range: None,
            concentration: 4.0,
            flaps: Flaps::default(),
            cone_half_angle: None,
        }
    }
}

/// A light with this component is switched off: gathered by nothing, evaluated by nothing.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LightDisabled;
