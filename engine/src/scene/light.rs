//! Light sources of the classical model.
//!
//! Light intensity is `colour × intensity` in linear RGB, a plain multiplier of the
//! reflection terms (no physical units). Lights point down their entity's local −Z.

use bevy_ecs::prelude::*;
use glam::{DVec3, Vec3};

use crate::lighting::LightKind;
use crate::lighting::f64::Light;
use crate::scene::GlobalTransform;
use crate::scene::values::written32;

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
    /// Casts shadows (a cube map around it).
    pub shadows: bool,
}

impl Default for PointLight {
    fn default() -> Self {
        Self {
            colour: Vec3::ONE,
            intensity: 1.0,
            attenuation: Attenuation::NONE,
            range: None,
            shadows: false,
        }
    }
}

/// Parallel light travelling along the entity's local −Z, as from the sun.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
#[require(crate::scene::Transform)]
pub struct DirectionalLight {
    pub colour: Vec3,
    pub intensity: f32,
    /// Casts shadows (cascaded maps over the view).
    pub shadows: bool,
}

impl Default for DirectionalLight {
    fn default() -> Self {
        Self {
            colour: Vec3::ONE,
            intensity: 1.0,
            shadows: false,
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
    /// Casts shadows (one perspective map over the cone).
    pub shadows: bool,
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
            shadows: false,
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
    /// Casts shadows (a map over its cone, or a cube where no cone limits it).
    pub shadows: bool,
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
            shadows: false,
        }
    }
}

/// A light with this component is switched off: gathered by nothing, evaluated by nothing.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LightDisabled;

/// Whether objects evaluate only the lights that reach them (the default) or every light.
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct LightCulling(pub bool);

impl Default for LightCulling {
    fn default() -> Self {
        Self(true)
    }
}

/// A light component of one kind: what the lighting model needs of it, checked.
pub trait LightSource: Component<Mutability = bevy_ecs::component::Mutable> {
    const KIND: LightKind;

    /// The light as the lighting model evaluates it, in world space, placed by `global`; an
    /// error naming the bad value when it cannot light anything sensibly.
    fn to_model(&self, global: &GlobalTransform) -> Result<Light, String>;

    /// Its colour and intensity, which every kind has (Ij = colour × intensity): for code
    /// that edits any light alike, such as demo timelines.
    fn emission_mut(&mut self) -> (&mut Vec3, &mut f32);

    /// Its attenuation; `None` for a kind that has none (directional lights).
    fn attenuation_mut(&mut self) -> Option<&mut Attenuation>;

    /// Its shadow switch, which every kind has.
    fn shadows_mut(&mut self) -> &mut bool;

    fn shadows(&self) -> bool;
}

/// Visits each light component type once: with [`for_each_light_component`], the one list
/// of them (a consumer that handles every kind implements this).
pub trait LightComponentVisitor {
    fn visit<L: LightSource>(&mut self);
}

/// Calls `visitor` for each light component type. The match is exhaustive over
/// [`LightKind`], so a new kind of light cannot be forgotten here.
pub fn for_each_light_component(visitor: &mut impl LightComponentVisitor) {
    for kind in LightKind::ALL {
        match kind {
            LightKind::Point => visitor.visit::<PointLight>(),
            LightKind::Directional => visitor.visit::<DirectionalLight>(),
            LightKind::Spot => visitor.visit::<SpotLight>(),
            LightKind::Warn => visitor.visit::<WarnLight>(),
        }
    }
}

impl LightSource for PointLight {
    const KIND: LightKind = LightKind::Point;

    fn emission_mut(&mut self) -> (&mut Vec3, &mut f32) {
        (&mut self.colour, &mut self.intensity)
    }

    fn shadows_mut(&mut self) -> &mut bool {
        &mut self.shadows
    }

    fn shadows(&self) -> bool {
        self.shadows
    }

    fn attenuation_mut(&mut self) -> Option<&mut Attenuation> {
        Some(&mut self.attenuation)
    }

    fn to_model(&self, global: &GlobalTransform) -> Result<Light, String> {
        check_common(self.colour, self.intensity)?;
        Ok(Light {
            kind: Self::KIND,
            position: global.translation(),
            direction: global.forward(),
            intensity: (self.colour * self.intensity).as_dvec3(),
            attenuation: attenuation_vector(&self.attenuation)?,
            range: check_range(self.range)?,
            ..Default::default()
        })
    }
}

impl LightSource for DirectionalLight {
    const KIND: LightKind = LightKind::Directional;

    fn emission_mut(&mut self) -> (&mut Vec3, &mut f32) {
        (&mut self.colour, &mut self.intensity)
    }

    fn shadows_mut(&mut self) -> &mut bool {
        &mut self.shadows
    }

    fn shadows(&self) -> bool {
        self.shadows
    }

    fn attenuation_mut(&mut self) -> Option<&mut Attenuation> {
        None
    }

    fn to_model(&self, global: &GlobalTransform) -> Result<Light, String> {
        check_common(self.colour, self.intensity)?;
        Ok(Light {
            kind: Self::KIND,
            // Nothing to the light itself; it anchors its cascades' texel grid
            // (systems/shadows.rs), so that the grid moves with the scene the light is in.
            position: global.translation(),
            direction: aim(global)?,
            intensity: (self.colour * self.intensity).as_dvec3(),
            ..Default::default()
        })
    }
}

impl LightSource for SpotLight {
    const KIND: LightKind = LightKind::Spot;

    fn emission_mut(&mut self) -> (&mut Vec3, &mut f32) {
        (&mut self.colour, &mut self.intensity)
    }

    fn shadows_mut(&mut self) -> &mut bool {
        &mut self.shadows
    }

    fn shadows(&self) -> bool {
        self.shadows
    }

    fn attenuation_mut(&mut self) -> Option<&mut Attenuation> {
        Some(&mut self.attenuation)
    }

    fn to_model(&self, global: &GlobalTransform) -> Result<Light, String> {
        check_common(self.colour, self.intensity)?;
        Ok(Light {
            kind: Self::KIND,
            position: global.translation(),
            direction: aim(global)?,
            intensity: (self.colour * self.intensity).as_dvec3(),
            attenuation: attenuation_vector(&self.attenuation)?,
            range: check_range(self.range)?,
            cos_cutoff: check_cone(self.cone_half_angle)?,
            exponent: check_exponent("exponent", self.exponent)?,
            ..Default::default()
        })
    }
}

impl LightSource for WarnLight {
    const KIND: LightKind = LightKind::Warn;

    fn emission_mut(&mut self) -> (&mut Vec3, &mut f32) {
        (&mut self.colour, &mut self.intensity)
    }

    fn shadows_mut(&mut self) -> &mut bool {
        &mut self.shadows
    }

    fn shadows(&self) -> bool {
        self.shadows
    }

    fn attenuation_mut(&mut self) -> Option<&mut Attenuation> {
        Some(&mut self.attenuation)
    }

    fn to_model(&self, global: &GlobalTransform) -> Result<Light, String> {
        check_common(self.colour, self.intensity)?;
        self.flaps.validate()?;
        let direction = aim(global)?;
        // Light-space x: the entity's local +X, made exactly perpendicular to the direction.
        let x = global.affine.matrix3.x_axis;
        let right = (x - direction * x.dot(direction)).normalize_or_zero();
        if right == DVec3::ZERO {
            return Err("light-space x axis is undefined (degenerate rotation or scale)".into());
        }
        let bound = |b: Option<f32>, none: f64| b.map_or(none, |v| v as f64);
        let flaps = &self.flaps;
        Ok(Light {
            kind: Self::KIND,
            position: global.translation(),
            direction,
            intensity: (self.colour * self.intensity).as_dvec3(),
            attenuation: attenuation_vector(&self.attenuation)?,
            range: check_range(self.range)?,
            cos_cutoff: self.cone_half_angle.map_or(Ok(-1.0), check_cone)?,
            exponent: check_exponent("concentration", self.concentration)?,
            right,
            flaps_min: DVec3::from_array(std::array::from_fn(|i| bound(flaps.min[i], -f64::MAX))),
            flaps_max: DVec3::from_array(std::array::from_fn(|i| bound(flaps.max[i], f64::MAX))),
        })
    }
}

fn check_common(colour: Vec3, intensity: f32) -> Result<(), String> {
    if !colour.is_finite() || colour.min_element() < 0.0 {
        return Err(format!("colour {colour} must be finite and ≥ 0"));
    }
    if !intensity.is_finite() || intensity < 0.0 {
        return Err(format!("intensity {intensity} must be finite and ≥ 0"));
    }
    // Ij is what the shaders use: both finite, their product may still overflow f32.
    check_light_power(colour, intensity)
}

fn check_range(range: Option<f32>) -> Result<f64, String> {
    match range {
        None => Ok(f64::MAX),
        Some(r) if r > 0.0 && r.is_finite() => Ok(r as f64),
        Some(r) => Err(format!("range {r} must be finite and > 0")),
    }
}

fn attenuation_vector(a: &Attenuation) -> Result<DVec3, String> {
    a.validate()?;
    Ok(DVec3::new(a.a0 as f64, a.a1 as f64, a.a2 as f64))
}

fn aim(global: &GlobalTransform) -> Result<DVec3, String> {
    match global.forward() {
        DVec3::ZERO => {
            Err("direction is undefined (its entity's rotation or scale is degenerate)".into())
        }
        d => Ok(d),
    }
}

fn check_cone(angle: f32) -> Result<f64, String> {
    if crate::limits::is_cone_half_angle(angle) {
        Ok((angle as f64).cos())
    } else {
        Err(format!(
            "{}° is not a cone half-angle in (0°, 90°]",
            angle.to_degrees()
        ))
    }
}

fn check_exponent(name: &str, value: f32) -> Result<f64, String> {
    if value.is_finite() && value >= 0.0 {
        Ok(value as f64)
    } else {
        Err(format!("{name} {value} must be finite and ≥ 0"))
    }
}

/// A light's RGB intensity, colour × intensity as the lighting computes it (in f32), must be
/// finite: past f32's range the product is ∞ and the lit surface goes black.
pub fn check_light_power(colour: Vec3, intensity: f32) -> Result<(), String> {
    let power = colour * intensity;
    if power.is_finite() {
        Ok(())
    } else {
        let c = colour.to_array().map(written32);
        Err(format!(
            "colour ({}) × intensity {} overflows a 32-bit float; lower the intensity",
            c.join(", "),
            written32(intensity)
        ))
    }
}
