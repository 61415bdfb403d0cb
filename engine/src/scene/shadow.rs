//! Shadows: who casts, who receives, and how finely each light's shadow map is drawn.
//!
//! In the model each light's term gains a visibility factor S_j ∈ [0, 1] (1: the point sees
//! the light); ambient is never shadowed. Lights opt in (`shadows: true` on a light
//! component), objects opt out ([`NotShadowCaster`], [`NotShadowReceiver`]). Transparent
//! objects cast no shadow: a shadow map holds one depth per texel, with no room for how much
//! light passed through. Alpha-tested (MASK) materials cast as if opaque, in the maps and in
//! the reference alike.

use bevy_ecs::prelude::*;

use crate::limits::{MAX_CASCADES, MAX_SHADOW_MAP_SIZE, MIN_SHADOW_MAP_SIZE};

/// How the shadow map is filtered at a lookup.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Deserialize, serde::Serialize,
)]
pub enum ShadowFilter {
    /// One hardware comparison with bilinear filtering: a 2×2 percentage-closer filter.
    #[default]
    Hardware,
    /// 3×3 bilinear comparisons one texel apart (a 4×4-texel footprint).
    Pcf3,
    /// 5×5 bilinear comparisons (a 6×6-texel footprint): the softest edge, 25 taps.
    Pcf5,
}

impl ShadowFilter {
    pub const ALL: [ShadowFilter; 3] = [
        ShadowFilter::Hardware,
        ShadowFilter::Pcf3,
        ShadowFilter::Pcf5,
    ];

    /// How many texels from the centre a percentage-closer filter's outermost comparisons
    /// sit (each a bilinear 2×2 comparison, so its footprint reaches one texel further).
    pub const fn tap_radius(self) -> u32 {
        match self {
            ShadowFilter::Hardware => 0,
            ShadowFilter::Pcf3 => 1,
            ShadowFilter::Pcf5 => 2,
        }
    }

    /// The code the WGSL reads (`ShadowView.info.y`).
    pub const fn code(self) -> u32 {
        match self {
            ShadowFilter::Hardware => 0,
            ShadowFilter::Pcf3 => 1,
            ShadowFilter::Pcf5 => 2,
        }
    }

    pub const fn name(self) -> &'static str {
        match self {
            ShadowFilter::Hardware => "hardware",
            ShadowFilter::Pcf3 => "pcf3",
            ShadowFilter::Pcf5 => "pcf5",
        }
    }
}

impl std::str::FromStr for ShadowFilter {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|f| f.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| format!("unknown shadow filter {s:?}: expected hardware, pcf3 or pcf5"))
    }
}

/// Whether an object casts shadows: the one rule the shadow maps and the reference's shadow
/// rays share. Valid and opaque (a transparent object casts none), a valid transform, finite
/// bounds; [`NotShadowCaster`] is the caller's filter.
pub fn is_shadow_caster(
    global: &crate::scene::GlobalTransform,
    material: &crate::scene::Material,
    bounds: &crate::scene::WorldBounds,
) -> bool {
    let aabb = bounds.aabb();
    global.valid
        && !material.is_transparent()
        && material.validate().is_ok()
        && aabb.min.is_finite()
        && aabb.max.is_finite()
        && aabb.min.cmple(aabb.max).all()
}

/// The share of a cascade's depth range, at its near end, over which the lookup blends it
/// with the cascade before it (so the change of texel size leaves no seam); the cascade's
/// casters must cover that band too.
pub const CASCADE_BLEND: f64 = 0.1;

/// How a light's shadow map is drawn and read. Every bias is in units that follow the map,
/// not the scene, so a scene scaled by any factor needs no retuning: depth biases in the
/// depth format's steps and per unit of depth slope (the rasteriser's own units), the normal
/// offset in texels of the map at the point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadowQuality {
    /// Side of the square map (each cascade, each cube face), a power of two.
    pub map_size: u32,
    /// Directional lights: how many slices of the view frustum get a map each (1 ..= 4).
    pub cascades: u32,
    /// Directional lights: the split between uniform (0) and logarithmic (1) slices.
    pub cascade_split: f32,
    pub filter: ShadowFilter,
    /// Constant depth bias, in steps of the depth format, pushing casters away from the light
    /// (the rasteriser takes whole steps: a fraction is rounded to the nearest).
    pub depth_bias: f32,
    /// Depth bias per unit of the caster's depth slope.
    pub slope_bias: f32,
    /// How far a lookup moves off the surface along its normal, in texels of the map there.
    pub normal_bias: f32,
}

impl Default for ShadowQuality {
    /// The defaults `game bench`'s shadow rows chose (see docs/ACCURACY.md, "Shadows").
    fn default() -> Self {
        Self {
            map_size: 2048,
            cascades: 3,
            cascade_split: 0.5,
            filter: ShadowFilter::Hardware,
            depth_bias: 2.0,
            slope_bias: 2.0,
            normal_bias: 1.5,
        }
    }
}

impl ShadowQuality {
    /// Checks every setting; the message names the bad one.
    pub fn validate(&self) -> Result<(), String> {
        if !self.map_size.is_power_of_two()
            || !(MIN_SHADOW_MAP_SIZE..=MAX_SHADOW_MAP_SIZE).contains(&self.map_size)
        {
            return Err(format!(
                "shadow map size {} must be a power of two from {MIN_SHADOW_MAP_SIZE} to \
                 {MAX_SHADOW_MAP_SIZE}",
                self.map_size
            ));
        }
        if !(1..=MAX_CASCADES).contains(&self.cascades) {
            return Err(format!(
                "shadow cascades {} must be from 1 to {MAX_CASCADES}",
                self.cascades
            ));
        }
        if !(0.0..=1.0).contains(&self.cascade_split) {
            return Err(format!(
                "shadow cascade split {} must be in [0, 1]",
                self.cascade_split
            ));
        }
        for (name, value) in [
            ("depth bias", self.depth_bias),
            ("slope bias", self.slope_bias),
            ("normal bias", self.normal_bias),
        ] {
            if !(0.0..=1e4).contains(&value) {
                return Err(format!("shadow {name} {value} must be in [0, 10000]"));
            }
        }
        Ok(())
    }
}

/// The scene's shadow settings: the quality every shadow-casting light uses unless it has its
/// own [`LightShadowQuality`], and an override of every light's switch (`--shadows on|off`,
/// the viewer's key).
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq)]
pub struct ShadowSettings {
    pub quality: ShadowQuality,
    /// `Some(on)`: every light casts (`true`) or none does (`false`), whatever its own switch.
    pub force: Option<bool>,
}

/// A light's own shadow quality, in place of the scene's.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct LightShadowQuality(pub ShadowQuality);

/// This object casts no shadow.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NotShadowCaster;

/// No shadow falls on this object: every light reaches it as if nothing stood between.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NotShadowReceiver;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_quality_is_refused_by_name() {
        assert!(ShadowQuality::default().validate().is_ok());
        let refuse = |q: ShadowQuality, what: &str| {
            let e = q.validate().unwrap_err();
            assert!(e.contains(what), "{e}");
        };
        let d = ShadowQuality::default();
        refuse(ShadowQuality { map_size: 0, ..d }, "map size");
        refuse(
            ShadowQuality {
                map_size: 1000,
                ..d
            },
            "power of two",
        );
        refuse(
            ShadowQuality {
                map_size: 16384,
                ..d
            },
            "map size",
        );
        refuse(ShadowQuality { cascades: 0, ..d }, "cascades");
        refuse(ShadowQuality { cascades: 5, ..d }, "cascades");
        refuse(
            ShadowQuality {
                depth_bias: -1.0,
                ..d
            },
            "depth bias",
        );
        refuse(
            ShadowQuality {
                normal_bias: f32::NAN,
                ..d
            },
            "normal bias",
        );
        refuse(
            ShadowQuality {
                cascade_split: 2.0,
                ..d
            },
            "split",
        );
    }

    #[test]
    fn filters_parse_by_name() {
        assert_eq!("PCF5".parse::<ShadowFilter>(), Ok(ShadowFilter::Pcf5));
        assert!("soft".parse::<ShadowFilter>().is_err());
    }
}
