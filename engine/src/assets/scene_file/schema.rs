//! The scene file's schema: what may be written, with each value checked as it is read (so
//! RON's position names the place), in the precision it is used in. docs/SCENE_FORMAT.md
//! documents every field.
//!
//! One convention for optional values: every one is an `Option` field with
//! `#[serde(default, skip_serializing_if = "Option::is_none")]`. The reader takes `Some(v)` or
//! the plain `v` alike (RON's `implicit_some`, [`crate::assets::ron_options`]), so the files
//! that wrote `msaa: 4` and those that wrote `range: Some(10)` both read as written; the writer
//! writes `Some(v)`.
//!
//! Where the file's spelling and the structure the code reads differ (a light's fields common
//! to every kind, a Phong material's fields as one struct), the spelling is a private
//! `*Syntax` enum that only serde sees, converted once each way (`#[serde(from, into)]`).
//! Rejected: `#[serde(flatten)]`, which serde does not combine with `deny_unknown_fields` (the
//! "did you mean" hints), and newtype variants, which RON reads as `Phong((...))` unless
//! `unwrap_variant_newtypes` is on, which breaks `Matte((r, g, b))`.

use std::collections::BTreeMap;

use bevy_ecs::prelude::*;
use glam::{DQuat, DVec3, Vec3};
use serde::de::Error as _;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::lighting::ShadingMode;
use crate::limits::{self, MAX_SEGMENTS, MIN_FOV_DEGREES};
use crate::scene::{AddressMode, Attenuation, Flaps, Material, SpecularModel, Transform, written};

macro_rules! checked_number {
    ($(#[$doc:meta])* $name:ident, $ty:ty, $check:expr, $what:literal) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, PartialOrd)]
        pub struct $name(pub $ty);

        impl $name {
            /// The value as the scene file reads it, or the message the file would get: the
            /// one check, shared by the loader and by edits (the viewer's panel, scripts).
            pub fn new(v: f64) -> Result<Self, String> {
                // Checked in f64 whatever the field's precision, so a value past f32 is
                // reported as written rather than as "inf".
                let check: fn(f64) -> bool = $check;
                if !check(v) {
                    return Err(format!("{} {}", written(v), $what));
                }
                let used = v as $ty;
                if !(used as f64).is_finite() {
                    return Err(format!(
                        "{} is too large: it is used as a 32-bit float, whose largest value is {:e}",
                        written(v),
                        f32::MAX
                    ));
                }
                if v != 0.0 && used as f64 == 0.0 {
                    return Err(format!(
                        "{} is too small: it is used as a 32-bit float, where it becomes 0 (the smallest is {:e})",
                        written(v),
                        f32::from_bits(1)
                    ));
                }
                Ok($name(used))
            }
        }

        impl<'de> Deserialize<'de> for $name {
            fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                Self::new(f64::deserialize(d)?).map_err(D::Error::custom)
            }
        }

        impl Serialize for $name {
            fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_f64(ExactF64::exact_f64(self.0))
            }
        }
    };
}

/// The f64 to write for a value so that reading it back (in f64, then cast to the field's
/// precision) gives the same bits, in the fewest digits that do.
pub trait ExactF64 {
    fn exact_f64(self) -> f64;
}

impl ExactF64 for f64 {
    /// RON writes an f64 in its shortest round-trip digits (`{:?}`).
    fn exact_f64(self) -> f64 {
        self
    }
}

impl ExactF64 for f32 {
    /// The f32's own shortest digits (`0.1`, not `0.10000000149011612`) when the double
    /// rounding of reading them (decimal → f64 → f32) comes back to the same f32; else the
    /// f32's exact value as an f64, which always does.
    fn exact_f64(self) -> f64 {
        let short: f64 = format!("{self:?}").parse().unwrap_or(self as f64);
        if (short as f32).to_bits() == self.to_bits() {
            short
        } else {
            self as f64
        }
    }
}

checked_number!(
    /// A finite number (NaN and infinities are refused).
    Finite, f64, |v| v.is_finite(), "is not a finite number"
);
checked_number!(
    /// A number in [0, 1]: reflection coefficients, opacity.
    Unit, f32, |v| (0.0..=1.0).contains(&v), "must be a number in [0, 1]"
);
checked_number!(
    /// A finite number ≥ 0: intensities, exponents, shininess (used in f32).
    NonNegative, f32, |v| v.is_finite() && v >= 0.0, "must be a finite number ≥ 0"
);
checked_number!(
    /// A finite number > 0: distances and camera sizes (used in f64).
    Positive, f64, |v| v.is_finite() && v > 0.0, "must be a finite number > 0"
);
checked_number!(
    /// A finite number > 0 used in f32: mesh sizes, light ranges. Finite and non-zero in f32.
    Positive32, f32, |v| v.is_finite() && v > 0.0, "must be a finite number > 0"
);
checked_number!(
    /// A cone half-angle in degrees, in (0, 90]: the light's own check
    /// ([`limits::is_cone_half_angle`]) on the radians it will hold.
    ConeDegrees, f32, |v| limits::is_cone_half_angle((v as f32).to_radians()),
    "is not a cone half-angle in (0°, 90°]"
);
checked_number!(
    /// A vertical field of view in degrees, in [0.01, 180): narrower than a hundredth of a
    /// degree, the projection's scale (1/tan) passes 10⁴ and f32 clip coordinates lose the
    /// picture.
    FovDegrees, f64, |v| (MIN_FOV_DEGREES..180.0).contains(&v), "is not a field of view in [0.01°, 180°)"
);

/// A count of segments of at least `MIN` and at most [`MAX_SEGMENTS`], refused where written
/// rather than clamped (a clamped count builds a mesh other than the one written).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Segments<const MIN: u32>(pub u32);

impl<'de, const MIN: u32> Deserialize<'de> for Segments<MIN> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = u64::deserialize(d)?;
        if v < MIN as u64 || v > MAX_SEGMENTS as u64 {
            return Err(D::Error::custom(format!(
                "{v} segments: must be {MIN} to {MAX_SEGMENTS}"
            )));
        }
        Ok(Self(v as u32))
    }
}

impl<const MIN: u32> Serialize for Segments<MIN> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u32(self.0)
    }
}

checked_number!(
    /// A scale factor: finite, non-zero, its magnitude in [1e-9, 1e9]. A zero or nearly zero
    /// scale makes the normal matrix (the inverse) overflow f32, and an entity scaled by
    /// (1e-30, 1, 1e30) drew nothing on the GPU while the reference showed it.
    ScaleFactor, f64, limits::is_scale_factor,
    "is not a scale factor: its magnitude must be in [1e-9, 1e9] (0 is refused; scale a \
     camera or a light by 1)"
);

/// Three finite numbers.
pub type Vector = (Finite, Finite, Finite);
/// A reflection coefficient per channel, each in [0, 1].
pub type Coefficients = (Unit, Unit, Unit);
/// A light colour per channel, each ≥ 0 (linear RGB).
pub type LightColour = (NonNegative, NonNegative, NonNegative);

pub(crate) fn vector(v: Vector) -> DVec3 {
    DVec3::new(v.0.0, v.1.0, v.2.0)
}

pub(crate) fn coefficients(c: Coefficients) -> Vec3 {
    Vec3::new(c.0.0, c.1.0, c.2.0)
}

pub(crate) fn light_colour(c: LightColour) -> Vec3 {
    Vec3::new(c.0.0, c.1.0, c.2.0)
}

fn white() -> LightColour {
    (NonNegative(1.0), NonNegative(1.0), NonNegative(1.0))
}

fn one() -> NonNegative {
    NonNegative(1.0)
}

/// A whole scene file.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    #[serde(default)]
    pub settings: Settings,
    /// Ia, the ambient intensity (linear RGB).
    #[serde(default = "default_ambient")]
    pub ambient: LightColour,
    #[serde(default)]
    pub textures: BTreeMap<String, TextureDef>,
    #[serde(default)]
    pub materials: BTreeMap<String, MaterialDef>,
    #[serde(default)]
    pub meshes: BTreeMap<String, MeshDef>,
    pub entities: Vec<EntityDef>,
}

fn default_ambient() -> LightColour {
    (NonNegative(0.1), NonNegative(0.1), NonNegative(0.1))
}

/// Render settings.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Settings {
    /// The shading path for cameras that do not name one.
    #[serde(default)]
    pub shading: ShadingMode,
    /// When set, every material uses this highlight model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub specular: Option<SpecularModel>,
    #[serde(default = "default_clear")]
    pub clear_colour: Coefficients,
    /// Objects evaluate only the lights that reach them.
    #[serde(default = "yes")]
    pub light_culling: bool,
    /// When set, objects without their own shading get the cheapest path whose predicted
    /// interior error against Phong is within this budget (linear colour, 0–1); cameras'
    /// modes are then not used for them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub auto_shading: Option<Unit>,
    /// How shadow maps are drawn, for every light that casts shadows and names no quality of
    /// its own.
    #[serde(default)]
    pub shadows: ShadowQualityDef,
    /// Whether lights from glTF models cast shadows (glTF has no such switch).
    #[serde(default)]
    pub gltf_light_shadows: bool,
    /// MSAA samples per pixel (1, 2, 4 or 8; `msaa: 4`); the renderer's default for its
    /// adapter when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub msaa: Option<u32>,
    /// How far mirror and glass rays are followed, and whether materials must conserve
    /// energy.
    #[serde(default, skip_serializing_if = "OpticsSettingsDef::is_default")]
    pub optics: OpticsSettingsDef,
}

/// The scene's `optics: (depth: 5, energy_conservation: false, probe_size: 256,
/// probe_bounces: 2, room: Some(((-4, 0, -4), (4, 3, 4))))`, every field optional.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct OpticsSettingsDef {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub depth: Option<RayDepth>,
    #[serde(default, skip_serializing_if = "is_no")]
    pub energy_conservation: bool,
    /// The side of each environment probe face, in texels.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub probe_size: Option<ProbeSize>,
    /// How many times probes that see one another are drawn, 1 ..= 4.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub probe_bounces: Option<ProbeBounces>,
    /// The room's box (min corner, max corner) the probes are parallax-corrected against.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub room: Option<(Vector, Vector)>,
}

impl OpticsSettingsDef {
    fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// The resource these settings give.
    pub fn settings(&self) -> crate::scene::OpticsSettings {
        let base = crate::scene::OpticsSettings::default();
        crate::scene::OpticsSettings {
            depth: self.depth.map_or(base.depth, |d| d.0),
            energy_conservation: self.energy_conservation,
            probe_size: self.probe_size.map_or(base.probe_size, |s| s.0),
            probe_bounces: self.probe_bounces.map_or(base.probe_bounces, |b| b.0),
            room: self.room.map(|(min, max)| crate::scene::RoomBox {
                min: vector(min),
                max: vector(max),
            }),
        }
    }
}

/// How many times probes are drawn, 1 ..= [`limits::MAX_PROBE_BOUNCES`], refused where
/// written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ProbeBounces(pub u32);

impl<'de> Deserialize<'de> for ProbeBounces {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = u64::deserialize(d)?;
        if !(1..=limits::MAX_PROBE_BOUNCES as u64).contains(&v) {
            return Err(D::Error::custom(format!(
                "{v} probe bounces is outside 1 ..= {}",
                limits::MAX_PROBE_BOUNCES
            )));
        }
        Ok(Self(v as u32))
    }
}

impl Serialize for ProbeBounces {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u32(self.0)
    }
}

/// A probe face's side in texels, 8 ..= [`limits::MAX_PROBE_SIZE`], refused where written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ProbeSize(pub u32);

impl<'de> Deserialize<'de> for ProbeSize {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = u64::deserialize(d)?;
        if !(8..=limits::MAX_PROBE_SIZE as u64).contains(&v) {
            return Err(D::Error::custom(format!(
                "a probe size of {v} texels is outside 8 ..= {}",
                limits::MAX_PROBE_SIZE
            )));
        }
        Ok(Self(v as u32))
    }
}

impl Serialize for ProbeSize {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u32(self.0)
    }
}

/// A recursion depth for reflected and refracted rays, at most [`limits::MAX_RAY_DEPTH`],
/// refused where written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RayDepth(pub u32);

impl<'de> Deserialize<'de> for RayDepth {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = u64::deserialize(d)?;
        if v > limits::MAX_RAY_DEPTH as u64 {
            return Err(D::Error::custom(format!(
                "a depth of {v} bounces is past the limit of {}",
                limits::MAX_RAY_DEPTH
            )));
        }
        Ok(Self(v as u32))
    }
}

impl Serialize for RayDepth {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u32(self.0)
    }
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            shading: ShadingMode::Phong,
            specular: None,
            clear_colour: default_clear(),
            light_culling: true,
            auto_shading: None,
            shadows: ShadowQualityDef::default(),
            gltf_light_shadows: false,
            msaa: None,
            optics: OpticsSettingsDef::default(),
        }
    }
}

/// Shadow map quality, any field left out keeping its default (or, on a light, the scene's
/// setting). Checked when the scene is built (sizes powers of two, biases ≥ 0, ...).
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ShadowQualityDef {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub map_size: Option<u32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cascades: Option<u32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cascade_split: Option<Finite>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub filter: Option<crate::scene::ShadowFilter>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub depth_bias: Option<Finite>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slope_bias: Option<Finite>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normal_bias: Option<Finite>,
}

impl ShadowQualityDef {
    /// `base` with the fields given here replaced, checked.
    pub(crate) fn over(
        &self,
        base: crate::scene::ShadowQuality,
    ) -> Result<crate::scene::ShadowQuality, String> {
        let f = |v: Option<Finite>, d: f32| v.map_or(d, |v| v.0 as f32);
        let quality = crate::scene::ShadowQuality {
            map_size: self.map_size.unwrap_or(base.map_size),
            cascades: self.cascades.unwrap_or(base.cascades),
            cascade_split: f(self.cascade_split, base.cascade_split),
            filter: self.filter.unwrap_or(base.filter),
            depth_bias: f(self.depth_bias, base.depth_bias),
            slope_bias: f(self.slope_bias, base.slope_bias),
            normal_bias: f(self.normal_bias, base.normal_bias),
        };
        quality.validate()?;
        Ok(quality)
    }
}

fn default_clear() -> Coefficients {
    (Unit(0.02), Unit(0.02), Unit(0.03))
}

fn yes() -> bool {
    true
}

fn is_yes(v: &bool) -> bool {
    *v
}

/// A colour texture file (PNG or JPEG, sRGB-encoded), relative to the scene file.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TextureDef {
    pub path: String,
    #[serde(default)]
    pub address: AddressMode,
}

/// A material: one of the presets, or every coefficient.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(from = "MaterialSyntax", into = "MaterialSyntax")]
pub enum MaterialDef {
    Matte(Coefficients),
    Glossy(Coefficients),
    MirrorLike(Coefficients),
    Transparent { colour: Coefficients, opacity: Unit },
    Phong(PhongDef),
}

/// Every coefficient of a Phong material, as the file gives them.
#[derive(Clone, Debug, PartialEq)]
pub struct PhongDef {
    pub ka: Coefficients,
    pub kd: Coefficients,
    pub ks: Coefficients,
    pub shininess: NonNegative,
    pub opacity: Unit,
    pub specular: SpecularModel,
    pub two_sided: bool,
    pub texture: Option<String>,
    /// The mirror and transmission coefficients, the index of refraction and the Fresnel
    /// switch (Whitted's kr·I_r + kt·I_t).
    pub optics: OpticsDef,
}

/// A material's mirror and glass terms as the file gives them; all absent is kr = kt = 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OpticsDef {
    pub kr: Unit,
    pub kt: Unit,
    pub ior: Positive32,
    pub fresnel: bool,
}

impl Default for OpticsDef {
    fn default() -> Self {
        Self {
            kr: Unit(Material::BASE.kr),
            kt: Unit(Material::BASE.kt),
            ior: Positive32(Material::BASE.ior),
            fresnel: Material::BASE.fresnel,
        }
    }
}

impl OpticsDef {
    /// The file's terms of `material`.
    pub(crate) fn of(material: &Material) -> Self {
        Self {
            kr: Unit(material.kr),
            kt: Unit(material.kt),
            ior: Positive32(material.ior),
            fresnel: material.fresnel,
        }
    }
}

impl PhongDef {
    /// Sets `material`'s coefficients, shininess, opacity, highlight model and sidedness to
    /// these: what the loader builds and an edit changes (the texture is a name here and a
    /// handle there, so it is the caller's).
    pub(crate) fn set_coefficients(&self, material: &mut Material) {
        material.ka = coefficients(self.ka);
        material.kd = coefficients(self.kd);
        material.ks = coefficients(self.ks);
        material.shininess = self.shininess.0;
        material.opacity = self.opacity.0;
        material.specular = self.specular;
        material.two_sided = self.two_sided;
        material.kr = self.optics.kr.0;
        material.kt = self.optics.kt.0;
        material.ior = self.optics.ior.0;
        material.fresnel = self.optics.fresnel;
    }
}

/// A material as the file spells it: `Phong(ka: ..., ...)` with the fields in the variant.
#[derive(Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename = "MaterialDef")]
enum MaterialSyntax {
    Matte(Coefficients),
    Glossy(Coefficients),
    MirrorLike(Coefficients),
    Transparent {
        colour: Coefficients,
        opacity: Unit,
    },
    Phong {
        ka: Coefficients,
        kd: Coefficients,
        ks: Coefficients,
        shininess: NonNegative,
        #[serde(default = "opaque")]
        opacity: Unit,
        #[serde(default)]
        specular: SpecularModel,
        #[serde(default)]
        two_sided: bool,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        texture: Option<String>,
        #[serde(default = "zero", skip_serializing_if = "is_zero")]
        kr: Unit,
        #[serde(default = "zero", skip_serializing_if = "is_zero")]
        kt: Unit,
        #[serde(default = "base_ior", skip_serializing_if = "is_base_ior")]
        ior: Positive32,
        #[serde(default, skip_serializing_if = "is_no")]
        fresnel: bool,
    },
}

fn zero() -> Unit {
    Unit(0.0)
}

fn is_zero(v: &Unit) -> bool {
    v.0 == 0.0
}

fn base_ior() -> Positive32 {
    Positive32(Material::BASE.ior)
}

fn is_base_ior(v: &Positive32) -> bool {
    v.0 == Material::BASE.ior
}

fn is_no(v: &bool) -> bool {
    !*v
}

impl From<MaterialSyntax> for MaterialDef {
    fn from(m: MaterialSyntax) -> Self {
        match m {
            MaterialSyntax::Matte(c) => MaterialDef::Matte(c),
            MaterialSyntax::Glossy(c) => MaterialDef::Glossy(c),
            MaterialSyntax::MirrorLike(c) => MaterialDef::MirrorLike(c),
            MaterialSyntax::Transparent { colour, opacity } => {
                MaterialDef::Transparent { colour, opacity }
            }
            MaterialSyntax::Phong {
                ka,
                kd,
                ks,
                shininess,
                opacity,
                specular,
                two_sided,
                texture,
                kr,
                kt,
                ior,
                fresnel,
            } => MaterialDef::Phong(PhongDef {
                ka,
                kd,
                ks,
                shininess,
                opacity,
                specular,
                two_sided,
                texture,
                optics: OpticsDef {
                    kr,
                    kt,
                    ior,
                    fresnel,
                },
            }),
        }
    }
}

impl From<MaterialDef> for MaterialSyntax {
    fn from(m: MaterialDef) -> Self {
        match m {
            MaterialDef::Matte(c) => MaterialSyntax::Matte(c),
            MaterialDef::Glossy(c) => MaterialSyntax::Glossy(c),
            MaterialDef::MirrorLike(c) => MaterialSyntax::MirrorLike(c),
            MaterialDef::Transparent { colour, opacity } => {
                MaterialSyntax::Transparent { colour, opacity }
            }
            MaterialDef::Phong(PhongDef {
                ka,
                kd,
                ks,
                shininess,
                opacity,
                specular,
                two_sided,
                texture,
                optics:
                    OpticsDef {
                        kr,
                        kt,
                        ior,
                        fresnel,
                    },
            }) => MaterialSyntax::Phong {
                ka,
                kd,
                ks,
                shininess,
                opacity,
                specular,
                two_sided,
                texture,
                kr,
                kt,
                ior,
                fresnel,
            },
        }
    }
}

fn opaque() -> Unit {
    Unit(1.0)
}

/// A mesh: a built-in primitive, or a mesh of a glTF file (the first when `mesh` is absent).
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub enum MeshDef {
    Plane {
        size: Positive32,
        #[serde(default = "one_segment")]
        subdivisions: Segments<1>,
    },
    Cube {
        size: Positive32,
    },
    Sphere {
        radius: Positive32,
        sectors: Segments<3>,
        stacks: Segments<2>,
    },
    Gltf {
        path: String,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        mesh: Option<String>,
    },
}

fn one_segment() -> Segments<1> {
    Segments(1)
}

/// Position, rotation (Euler angles in degrees, applied X then Y then Z, or aimed with
/// `look_at`) and scale, relative to the parent.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TransformDef {
    #[serde(default = "origin")]
    pub translation: Vector,
    #[serde(default = "origin")]
    pub rotation: Vector,
    /// Turns the entity so its −Z axis points here (cameras and lights look down −Z).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub look_at: Option<Vector>,
    #[serde(default = "unit_scale")]
    pub scale: (ScaleFactor, ScaleFactor, ScaleFactor),
}

impl Default for TransformDef {
    fn default() -> Self {
        Self {
            translation: origin(),
            rotation: origin(),
            look_at: None,
            scale: unit_scale(),
        }
    }
}

fn origin() -> Vector {
    (Finite(0.0), Finite(0.0), Finite(0.0))
}

fn unit_scale() -> (ScaleFactor, ScaleFactor, ScaleFactor) {
    (ScaleFactor(1.0), ScaleFactor(1.0), ScaleFactor(1.0))
}

impl TransformDef {
    pub(crate) fn to_transform(&self) -> Transform {
        let r = vector(self.rotation);
        let rotation = DQuat::from_euler(
            glam::EulerRot::ZYX,
            r.z.to_radians(),
            r.y.to_radians(),
            r.x.to_radians(),
        );
        let t = Transform::from_translation(vector(self.translation))
            .with_rotation(rotation)
            .with_scale(DVec3::new(self.scale.0.0, self.scale.1.0, self.scale.2.0));
        match self.look_at {
            Some(target) => t.looking_at(vector(target), DVec3::Y),
            None => t,
        }
    }
}

/// `f_att(d) = 1 / (a0 + a1·d + a2·d²)`; all three zero is refused.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttenuationDef(pub Attenuation);

impl<'de> Deserialize<'de> for AttenuationDef {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let (a0, a1, a2) = <(NonNegative, NonNegative, NonNegative)>::deserialize(d)?;
        let a = Attenuation {
            a0: a0.0,
            a1: a1.0,
            a2: a2.0,
        };
        a.validate().map_err(D::Error::custom)?;
        Ok(Self(a))
    }
}

impl Serialize for AttenuationDef {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let a = self.0;
        (a.a0.exact_f64(), a.a1.exact_f64(), a.a2.exact_f64()).serialize(s)
    }
}

impl AttenuationDef {
    /// a0, a1, a2 as the scene file reads them (each ≥ 0, not all three 0).
    pub fn new(a0: f64, a1: f64, a2: f64) -> Result<Self, String> {
        let a = Attenuation {
            a0: NonNegative::new(a0)?.0,
            a1: NonNegative::new(a1)?.0,
            a2: NonNegative::new(a2)?.0,
        };
        a.validate()?;
        Ok(Self(a))
    }
}

fn no_attenuation() -> AttenuationDef {
    AttenuationDef(Attenuation::NONE)
}

/// A light source: what every kind has, and what its kind adds. Direction (directional,
/// spot, Warn) comes from the entity's rotation: the light shines down its local −Z, so
/// `look_at` aims it.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(from = "LightSyntax", into = "LightSyntax")]
pub struct LightDef {
    pub common: LightCommon,
    pub kind: LightKindDef,
}

/// The fields every kind of light has.
#[derive(Clone, Debug, PartialEq)]
pub struct LightCommon {
    pub colour: LightColour,
    pub intensity: NonNegative,
    pub shadows: bool,
    /// Off: in the scene, lighting nothing (the viewer's panel switches it).
    pub enabled: bool,
    /// The light's own shadow quality, over the scene's.
    pub shadow: Option<ShadowQualityDef>,
}

/// How a positional light (point, spot, Warn) falls off with distance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FalloffDef {
    pub attenuation: AttenuationDef,
    /// None: the influence radius culls it.
    pub range: Option<Positive32>,
}

/// What each kind of light adds to the common fields.
#[derive(Clone, Debug, PartialEq)]
pub enum LightKindDef {
    Point {
        falloff: FalloffDef,
    },
    Directional,
    Spot {
        falloff: FalloffDef,
        cone_degrees: ConeDegrees,
        /// None: the spot light's default αc.
        exponent: Option<NonNegative>,
    },
    Warn {
        falloff: FalloffDef,
        concentration: NonNegative,
        flaps: FlapsDef,
        cone_degrees: Option<ConeDegrees>,
    },
}

impl LightKindDef {
    /// The kind's name in messages.
    pub fn name(&self) -> &'static str {
        match self {
            LightKindDef::Point { .. } => "point",
            LightKindDef::Directional => "directional",
            LightKindDef::Spot { .. } => "spot",
            LightKindDef::Warn { .. } => "Warn",
        }
    }

    /// The fall-off of a positional light; None for a directional one.
    pub fn falloff(&self) -> Option<&FalloffDef> {
        match self {
            LightKindDef::Point { falloff }
            | LightKindDef::Spot { falloff, .. }
            | LightKindDef::Warn { falloff, .. } => Some(falloff),
            LightKindDef::Directional => None,
        }
    }

    /// [`Self::falloff`], to change.
    pub fn falloff_mut(&mut self) -> Option<&mut FalloffDef> {
        match self {
            LightKindDef::Point { falloff }
            | LightKindDef::Spot { falloff, .. }
            | LightKindDef::Warn { falloff, .. } => Some(falloff),
            LightKindDef::Directional => None,
        }
    }
}

/// A light as the file spells it: every field inside its kind's variant
/// (`Spot(colour: ..., cone_degrees: 30, shadows: true)`).
#[derive(Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename = "LightDef")]
enum LightSyntax {
    Point {
        #[serde(default = "white")]
        colour: LightColour,
        #[serde(default = "one")]
        intensity: NonNegative,
        #[serde(default = "no_attenuation")]
        attenuation: AttenuationDef,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        range: Option<Positive32>,
        #[serde(default)]
        shadows: bool,
        /// Off: in the scene, lighting nothing (the viewer's panel switches it).
        #[serde(default = "yes", skip_serializing_if = "is_yes")]
        enabled: bool,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        shadow: Option<ShadowQualityDef>,
    },
    Directional {
        #[serde(default = "white")]
        colour: LightColour,
        #[serde(default = "one")]
        intensity: NonNegative,
        #[serde(default)]
        shadows: bool,
        /// Off: in the scene, lighting nothing (the viewer's panel switches it).
        #[serde(default = "yes", skip_serializing_if = "is_yes")]
        enabled: bool,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        shadow: Option<ShadowQualityDef>,
    },
    Spot {
        #[serde(default = "white")]
        colour: LightColour,
        #[serde(default = "one")]
        intensity: NonNegative,
        #[serde(default = "no_attenuation")]
        attenuation: AttenuationDef,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        range: Option<Positive32>,
        cone_degrees: ConeDegrees,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        exponent: Option<NonNegative>,
        #[serde(default)]
        shadows: bool,
        /// Off: in the scene, lighting nothing (the viewer's panel switches it).
        #[serde(default = "yes", skip_serializing_if = "is_yes")]
        enabled: bool,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        shadow: Option<ShadowQualityDef>,
    },
    Warn {
        #[serde(default = "white")]
        colour: LightColour,
        #[serde(default = "one")]
        intensity: NonNegative,
        #[serde(default = "no_attenuation")]
        attenuation: AttenuationDef,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        range: Option<Positive32>,
        concentration: NonNegative,
        #[serde(default)]
        flaps: FlapsDef,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        cone_degrees: Option<ConeDegrees>,
        #[serde(default)]
        shadows: bool,
        /// Off: in the scene, lighting nothing (the viewer's panel switches it).
        #[serde(default = "yes", skip_serializing_if = "is_yes")]
        enabled: bool,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        shadow: Option<ShadowQualityDef>,
    },
}

impl From<LightSyntax> for LightDef {
    fn from(light: LightSyntax) -> Self {
        let common = |colour, intensity, shadows, enabled, shadow| LightCommon {
            colour,
            intensity,
            shadows,
            enabled,
            shadow,
        };
        let falloff = |attenuation, range| FalloffDef { attenuation, range };
        match light {
            LightSyntax::Point {
                colour,
                intensity,
                attenuation,
                range,
                shadows,
                enabled,
                shadow,
            } => LightDef {
                common: common(colour, intensity, shadows, enabled, shadow),
                kind: LightKindDef::Point {
                    falloff: falloff(attenuation, range),
                },
            },
            LightSyntax::Directional {
                colour,
                intensity,
                shadows,
                enabled,
                shadow,
            } => LightDef {
                common: common(colour, intensity, shadows, enabled, shadow),
                kind: LightKindDef::Directional,
            },
            LightSyntax::Spot {
                colour,
                intensity,
                attenuation,
                range,
                cone_degrees,
                exponent,
                shadows,
                enabled,
                shadow,
            } => LightDef {
                common: common(colour, intensity, shadows, enabled, shadow),
                kind: LightKindDef::Spot {
                    falloff: falloff(attenuation, range),
                    cone_degrees,
                    exponent,
                },
            },
            LightSyntax::Warn {
                colour,
                intensity,
                attenuation,
                range,
                concentration,
                flaps,
                cone_degrees,
                shadows,
                enabled,
                shadow,
            } => LightDef {
                common: common(colour, intensity, shadows, enabled, shadow),
                kind: LightKindDef::Warn {
                    falloff: falloff(attenuation, range),
                    concentration,
                    flaps,
                    cone_degrees,
                },
            },
        }
    }
}

impl From<LightDef> for LightSyntax {
    fn from(light: LightDef) -> Self {
        let LightCommon {
            colour,
            intensity,
            shadows,
            enabled,
            shadow,
        } = light.common;
        match light.kind {
            LightKindDef::Point {
                falloff: FalloffDef { attenuation, range },
            } => LightSyntax::Point {
                colour,
                intensity,
                attenuation,
                range,
                shadows,
                enabled,
                shadow,
            },
            LightKindDef::Directional => LightSyntax::Directional {
                colour,
                intensity,
                shadows,
                enabled,
                shadow,
            },
            LightKindDef::Spot {
                falloff: FalloffDef { attenuation, range },
                cone_degrees,
                exponent,
            } => LightSyntax::Spot {
                colour,
                intensity,
                attenuation,
                range,
                cone_degrees,
                exponent,
                shadows,
                enabled,
                shadow,
            },
            LightKindDef::Warn {
                falloff: FalloffDef { attenuation, range },
                concentration,
                flaps,
                cone_degrees,
            } => LightSyntax::Warn {
                colour,
                intensity,
                attenuation,
                range,
                concentration,
                flaps,
                cone_degrees,
                shadows,
                enabled,
                shadow,
            },
        }
    }
}

/// Bounds on the light-space x, y and z of lit points, each `(min, max)` with either optional.
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FlapsDef {
    #[serde(default)]
    pub x: (Option<Finite>, Option<Finite>),
    #[serde(default)]
    pub y: (Option<Finite>, Option<Finite>),
    #[serde(default)]
    pub z: (Option<Finite>, Option<Finite>),
}

impl FlapsDef {
    pub(crate) fn to_flaps(&self) -> Flaps {
        let f = |b: Option<Finite>| b.map(|v| v.0 as f32);
        Flaps {
            min: [f(self.x.0), f(self.y.0), f(self.z.0)],
            max: [f(self.x.1), f(self.y.1), f(self.z.1)],
        }
    }
}

#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub enum ProjectionDef {
    Perspective {
        fov_y_degrees: FovDegrees,
        near: Positive,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        far: Option<Positive>,
    },
    Orthographic {
        height: Positive,
        near: Positive,
        far: Positive,
    },
}

#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CameraDef {
    pub projection: ProjectionDef,
    /// Overrides the settings' shading for this camera.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shading: Option<ShadingMode>,
    #[serde(default = "yes")]
    pub active: bool,
}

/// A glTF model placed under this entity: its node hierarchy, meshes, materials, lights and
/// cameras, relative to the scene file.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ModelDef {
    pub path: String,
    /// Replaces every material of the model with this one from `materials`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub material: Option<String>,
    /// Which of the model's animation clips plays, and how (a model with clips plays its
    /// first, looping, when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub animation: Option<AnimationDef>,
}

/// A model's animation: a clip (by name, or by its number from 0 written as text), its speed,
/// loop mode and start time, paused or playing, and an optional second clip mixed in.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AnimationDef {
    pub clip: String,
    /// Clip seconds per second (1 when absent; negative plays backward).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed: Option<Finite>,
    /// Loop, Once or PingPong (Loop when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mode: Option<LoopModeDef>,
    /// Seconds into the clip at the start (0 when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<Finite>,
    /// Whether it plays (true when absent); a paused clip holds the pose at `start`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub playing: Option<bool>,
    /// A second clip mixed in.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub blend: Option<BlendDef>,
}

/// A second clip: its share of the pose (`weight` in [0, 1]), its own start time, and a fade
/// (seconds over which its share falls to 0: a cross-fade into the main clip).
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BlendDef {
    pub clip: String,
    pub weight: Unit,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<Finite>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fade: Option<Positive>,
}

/// [`crate::scene::LoopMode`] as the file spells it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
pub enum LoopModeDef {
    Loop,
    Once,
    PingPong,
}

impl From<LoopModeDef> for crate::scene::LoopMode {
    fn from(mode: LoopModeDef) -> Self {
        match mode {
            LoopModeDef::Loop => Self::Loop,
            LoopModeDef::Once => Self::Once,
            LoopModeDef::PingPong => Self::PingPong,
        }
    }
}

impl From<crate::scene::LoopMode> for LoopModeDef {
    fn from(mode: crate::scene::LoopMode) -> Self {
        match mode {
            crate::scene::LoopMode::Loop => Self::Loop,
            crate::scene::LoopMode::Once => Self::Once,
            crate::scene::LoopMode::PingPong => Self::PingPong,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct EntityDef {
    pub name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parent: Option<String>,
    #[serde(default)]
    pub transform: TransformDef,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub material: Option<String>,
    /// Overrides the camera's shading mode for this object.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shading: Option<ShadingMode>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub light: Option<LightDef>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera: Option<CameraDef>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelDef>,
    /// The object (or the model's objects) casts shadows.
    #[serde(default = "yes", skip_serializing_if = "is_yes")]
    pub casts_shadows: bool,
    /// Shadows fall on the object (or the model's objects).
    #[serde(default = "yes", skip_serializing_if = "is_yes")]
    pub receives_shadows: bool,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_shown_as_written() {
        assert_eq!(written(1e39), "1e39");
        assert_eq!(written(1e-300), "1e-300");
        assert_eq!(written(2.5), "2.5");
        assert_eq!(written(0.0), "0");
    }

    #[test]
    fn a_cone_is_checked_on_the_radians_the_light_holds() {
        assert!(ConeDegrees::new(90.0).is_ok());
        let e = ConeDegrees::new(90.5).unwrap_err();
        assert_eq!(e, "90.5 is not a cone half-angle in (0°, 90°]");
        assert!(ConeDegrees::new(0.0).is_err());
        assert!(ConeDegrees::new(-1.0).is_err());
    }
}
