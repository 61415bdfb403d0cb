//! The Phong illumination model: the one specification of how a surface point is lit.
//!
//! For a surface point P with unit normal N, unit vector to the viewer V, and for each light
//! j a unit vector to the light L_j and its reflection R_j = 2 (N·L_j) N − L_j:
//!
//! ```text
//! I = Ia·ka + Σ_j Ij · f_att(d_j) · f_dir,j · [ kd·max(N·L_j, 0) + ks·max(R_j·V, 0)^n ]
//! ```
//!
//! with the specular term 0 wherever N·L_j ≤ 0. The Blinn–Phong variant replaces (R·V)^n by
//! (N·H)^n with H = normalize(L + V). f_dir is 1 for point and directional lights, the
//! cos^αc cone of a spot light, and for Warn's light (−L·D)^p inside its flaps and optional
//! cone. The same code is generated for f32 (what the
//! GPU computes) and f64 (the reference), and `lighting.wgsl` mirrors it line for line; tests
//! hold them to each other.
//!
//! Guards, the same in every copy, so that no finite input gives NaN or infinity:
//! - a vector shorter than 1e-12 normalises to zero (a zero normal lights nothing but ambient;
//!   a light exactly at the point, d = 0, has no direction and adds nothing);
//! - the attenuation denominator is at least [`MIN_ATTENUATION_DENOMINATOR`];
//! - `pow` is only called on a base in (0, 1], since WGSL leaves `pow(0, y)` undefined;
//! - a spot light lights nothing behind its apex (−L·D ≤ 0) whatever its cone.
//!
//! Whitted's global model adds what the surface shows of the objects around it:
//!
//! ```text
//! I = (the local terms above) + w_r · I_r + w_t · I_t
//! ```
//!
//! where I_r is the light arriving along the mirror direction R = 2 (N·V) N − V and I_t the
//! light arriving along the refracted direction T (Snell's law, the outside's index 1, the
//! material's `ior` inside; see [`self::f64::bounce`]). The weights are the material's mirror and
//! transmission coefficients kr and kt; with Fresnel on, kt is split by Schlick's F into a
//! reflected kt·F and a transmitted kt·(1 − F), and at total internal reflection (no T) all of
//! kr + kt goes to the reflection.

/// The smallest attenuation denominator: keeps `f_att` finite at d = 0 when a0 = 0.
pub const MIN_ATTENUATION_DENOMINATOR: f64 = 1e-6;

/// Below this squared length a vector has no direction (see the module guards).
pub const NORMALIZE_MIN_LENGTH_SQUARED: f64 = 1e-24;

/// The four kinds of light source of the model. Every consumer matches on it exhaustively,
/// so a fifth kind is found by the compiler, not by a search; the GPU sees it as
/// [`LightKind::code`], and the WGSL gets the same numbers injected as constants.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub enum LightKind {
    /// From a position in every direction, attenuated with distance.
    #[default]
    Point,
    /// From a direction, everywhere alike (the sun).
    Directional,
    /// A point light limited to a cone around its axis, with a cos^αc falloff.
    Spot,
    /// Warn's directed light: (−L·D)^p, limited by flaps and an optional cone.
    Warn,
}

impl LightKind {
    pub const ALL: [LightKind; 4] = [
        LightKind::Point,
        LightKind::Directional,
        LightKind::Spot,
        LightKind::Warn,
    ];

    /// The number the GPU structs and the WGSL use for this kind.
    pub const fn code(self) -> u32 {
        match self {
            LightKind::Point => 0,
            LightKind::Directional => 1,
            LightKind::Spot => 2,
            LightKind::Warn => 3,
        }
    }

    /// The kind whose [`LightKind::code`] this is.
    pub fn from_code(code: u32) -> Option<Self> {
        Self::ALL.into_iter().find(|kind| kind.code() == code)
    }

    /// The WGSL constant that holds [`LightKind::code`].
    pub const fn wgsl_name(self) -> &'static str {
        match self {
            LightKind::Point => "LIGHT_KIND_POINT",
            LightKind::Directional => "LIGHT_KIND_DIRECTIONAL",
            LightKind::Spot => "LIGHT_KIND_SPOT",
            LightKind::Warn => "LIGHT_KIND_WARN",
        }
    }

    pub const fn name(self) -> &'static str {
        match self {
            LightKind::Point => "point",
            LightKind::Directional => "directional",
            LightKind::Spot => "spot",
            LightKind::Warn => "Warn",
        }
    }

    /// Whether the light has a position (and so a distance that attenuates it).
    pub const fn is_positional(self) -> bool {
        !matches!(self, LightKind::Directional)
    }
}

/// Where the illumination model is evaluated.
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    Default,
    serde::Deserialize,
    serde::Serialize,
)]
pub enum ShadingMode {
    /// Per fragment: position and normal interpolated, the normal re-normalised.
    #[default]
    Phong,
    /// Per vertex: the lit colours interpolated across the triangle.
    Gouraud,
    /// Per face: one colour per triangle, lit at its centroid with its geometric normal.
    Flat,
}

impl ShadingMode {
    pub const ALL: [ShadingMode; 3] = [ShadingMode::Phong, ShadingMode::Gouraud, ShadingMode::Flat];

    /// Its place in [`ShadingMode::ALL`] (and in per-mode arrays).
    pub const fn index(self) -> usize {
        match self {
            ShadingMode::Phong => 0,
            ShadingMode::Gouraud => 1,
            ShadingMode::Flat => 2,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            ShadingMode::Phong => "phong",
            ShadingMode::Gouraud => "gouraud",
            ShadingMode::Flat => "flat",
        }
    }
}

impl std::str::FromStr for ShadingMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        ShadingMode::ALL
            .into_iter()
            .find(|m| m.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| format!("unknown shading mode {s:?}: expected phong, gouraud or flat"))
    }
}

impl std::fmt::Display for ShadingMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

macro_rules! lighting_model {
    ($float:ident, $vec3:ident) => {
        use glam::$vec3;

        /// One light, ready to evaluate.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Light {
            pub kind: crate::lighting::LightKind,
            /// World position (a directional light's lights nothing: it anchors the light's
            /// shadow cascades).
            pub position: $vec3,
            /// Unit direction the light travels along: the spot or Warn axis D, or the
            /// direction of a directional light.
            pub direction: $vec3,
            /// Ij: colour × intensity, linear RGB.
            pub intensity: $vec3,
            /// (a0, a1, a2).
            pub attenuation: $vec3,
            /// Distance past which the light adds nothing; `MAX` when unlimited.
            pub range: $float,
            /// cos θc of a spot light's cone, or of a Warn light's optional cone (−1: none).
            pub cos_cutoff: $float,
            /// αc of a spot light, p of a Warn light.
            pub exponent: $float,
            /// A Warn light's light-space x axis (unit, perpendicular to `direction`); its y
            /// axis is `right × direction` and its z axis `direction`.
            pub right: $vec3,
            /// A Warn light's flaps: bounds on the light-space x, y, z of the lit point
            /// (`−MAX` / `MAX` where a bound is absent).
            pub flaps_min: $vec3,
            pub flaps_max: $vec3,
        }

        impl Default for Light {
            /// A white point light at the origin with no fall-off, no range, no cone, no flaps.
            fn default() -> Self {
                Self {
                    kind: crate::lighting::LightKind::Point,
                    position: $vec3::ZERO,
                    direction: $vec3::NEG_Z,
                    intensity: $vec3::ONE,
                    attenuation: $vec3::X,
                    range: $float::MAX,
                    cos_cutoff: -1.0,
                    exponent: 0.0,
                    right: $vec3::X,
                    flaps_min: $vec3::splat(-$float::MAX),
                    flaps_max: $vec3::splat($float::MAX),
                }
            }
        }

        /// A surface point and its material.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Surface {
            pub position: $vec3,
            /// Need not be unit length: it is normalised here (zero stays zero).
            pub normal: $vec3,
            /// Unit vector from the point to the viewer.
            pub to_viewer: $vec3,
            pub ka: $vec3,
            pub kd: $vec3,
            pub ks: $vec3,
            pub shininess: $float,
            /// Blinn–Phong (N·H)^n instead of Phong (R·V)^n.
            pub blinn: bool,
        }

        /// `v / |v|`, or zero when `v` is too short to have a direction.
        pub fn safe_normalize(v: $vec3) -> $vec3 {
            let len2 = v.dot(v);
            if len2 > crate::lighting::NORMALIZE_MIN_LENGTH_SQUARED as $float {
                v / len2.sqrt()
            } else {
                $vec3::ZERO
            }
        }

        /// `f_att(d) = 1 / (a0 + a1·d + a2·d²)`, the denominator kept away from zero.
        pub fn attenuation(coefficients: $vec3, d: $float) -> $float {
            let denominator = coefficients.x + coefficients.y * d + coefficients.z * d * d;
            1.0 / denominator.max(crate::lighting::MIN_ATTENUATION_DENOMINATOR as $float)
        }

        /// `(−L·D)^exponent` where −L·D ≥ `cos_cutoff` and the point is in front of the light;
        /// 0 elsewhere. The spot light's f_dir, and the first factor of a Warn light's.
        pub fn cone_factor(
            to_light: $vec3,
            axis: $vec3,
            cos_cutoff: $float,
            exponent: $float,
        ) -> $float {
            let cos_angle = -to_light.dot(axis);
            if cos_angle >= cos_cutoff && cos_angle > 0.0 {
                cos_angle.min(1.0).powf(exponent)
            } else {
                0.0
            }
        }

        /// Whether `point` lies within a Warn light's flaps (its light-space box).
        pub fn inside_flaps(light: &Light, point: $vec3) -> bool {
            let offset = point - light.position;
            let up = light.right.cross(light.direction);
            let local = $vec3::new(
                offset.dot(light.right),
                offset.dot(up),
                offset.dot(light.direction),
            );
            local.cmpge(light.flaps_min).all() && local.cmple(light.flaps_max).all()
        }

        /// Every factor of one light's term at a surface point, as the lighting inspector
        /// shows them; [`light_terms`] is built on it.
        #[derive(Clone, Copy, Debug, Default, PartialEq)]
        pub struct Breakdown {
            /// L, the unit vector to the light (zero when it has no direction).
            pub to_light: $vec3,
            /// R, L reflected about N (for Blinn–Phong, H = normalize(L + V) instead).
            pub reflected: $vec3,
            pub f_att: $float,
            pub f_dir: $float,
            pub n_dot_l: $float,
            /// R·V (or N·H), before the exponent.
            pub highlight: $float,
            /// Ij·f_att·f_dir·kd·max(N·L, 0).
            pub diffuse: $vec3,
            /// Ij·f_att·f_dir·ks·highlight^n, 0 where N·L ≤ 0.
            pub specular: $vec3,
        }

        /// One light's term `Ij · f_att · f_dir · [kd·max(N·L, 0) + ks·spec^n]`, factor by factor.
        pub fn light_breakdown(light: &Light, surface: &Surface) -> Breakdown {
            let n = safe_normalize(surface.normal);
            let mut out = Breakdown::default();
            use crate::lighting::LightKind;
            let (to_light, f_att, f_dir) = if light.kind == LightKind::Directional {
                (safe_normalize(-light.direction), 1.0, 1.0)
            } else {
                let offset = light.position - surface.position;
                let d = offset.length();
                if d > light.range {
                    return out;
                }
                let l = safe_normalize(offset);
                let f_dir = match light.kind {
                    LightKind::Spot => {
                        cone_factor(l, light.direction, light.cos_cutoff, light.exponent)
                    }
                    LightKind::Warn if inside_flaps(light, surface.position) => {
                        cone_factor(l, light.direction, light.cos_cutoff, light.exponent)
                    }
                    LightKind::Warn => 0.0,
                    LightKind::Point | LightKind::Directional => 1.0,
                };
                (l, attenuation(light.attenuation, d), f_dir)
            };
            let n_dot_l = n.dot(to_light);
            out.to_light = to_light;
            out.f_att = f_att;
            out.f_dir = f_dir;
            out.n_dot_l = n_dot_l;
            if n_dot_l <= 0.0 || f_dir <= 0.0 {
                return out;
            }
            out.reflected = if surface.blinn {
                safe_normalize(to_light + surface.to_viewer)
            } else {
                2.0 * n_dot_l * n - to_light
            };
            let highlight = if surface.blinn {
                n.dot(out.reflected)
            } else {
                out.reflected.dot(surface.to_viewer)
            };
            out.highlight = highlight;
            let specular = if highlight > 0.0 {
                highlight.min(1.0).powf(surface.shininess)
            } else {
                0.0
            };
            let strength = light.intensity * (f_att * f_dir);
            out.diffuse = strength * surface.kd * n_dot_l;
            out.specular = strength * surface.ks * specular;
            out
        }

        /// One light's term as its diffuse and specular parts (a texture multiplies only the
        /// first).
        pub fn light_terms(light: &Light, surface: &Surface) -> ($vec3, $vec3) {
            let b = light_breakdown(light, surface);
            (b.diffuse, b.specular)
        }

        /// One light's whole term.
        pub fn light_contribution(light: &Light, surface: &Surface) -> $vec3 {
            let (diffuse, specular) = light_terms(light, surface);
            diffuse + specular
        }

        /// The whole model as (ambient + diffuse, specular): a texture's colour multiplies the
        /// first part (it modulates ka and kd), not the highlight. Not clamped.
        pub fn illuminate_split(
            ambient: $vec3,
            lights: &[Light],
            surface: &Surface,
        ) -> ($vec3, $vec3) {
            let mut diffuse = ambient * surface.ka;
            let mut specular = $vec3::ZERO;
            for light in lights {
                let (d, s) = light_terms(light, surface);
                diffuse += d;
                specular += s;
            }
            (diffuse, specular)
        }

        /// [`illuminate_split`] with each light's term scaled by its visibility S_j:
        /// `visibility(j)` (in [0, 1]) is asked only for lights whose term is not zero here,
        /// since finding it (a shadow map lookup, a shadow ray) costs more than the term.
        /// Ambient is never shadowed.
        pub fn illuminate_split_visible(
            ambient: $vec3,
            lights: &[Light],
            surface: &Surface,
            mut visibility: impl FnMut(usize) -> $float,
        ) -> ($vec3, $vec3) {
            let mut diffuse = ambient * surface.ka;
            let mut specular = $vec3::ZERO;
            for (j, light) in lights.iter().enumerate() {
                let (d, s) = light_terms(light, surface);
                if d == $vec3::ZERO && s == $vec3::ZERO {
                    continue;
                }
                let v = visibility(j);
                diffuse += d * v;
                specular += s * v;
            }
            (diffuse, specular)
        }

        /// Where a view ray goes on from a surface, and how much each way it brings back.
        #[derive(Clone, Copy, Debug, Default, PartialEq)]
        pub struct Bounce {
            /// R = 2 (N·V) N − V, unit, on the viewer's side (N turned towards V).
            pub reflected: $vec3,
            /// T by Snell's law, unit, on the far side; zero at total internal reflection.
            pub refracted: $vec3,
            /// w_r: the weight of I_r.
            pub reflect_weight: $float,
            /// w_t: the weight of I_t (0 at total internal reflection).
            pub refract_weight: $float,
            /// Whether V is on the side the normal faces (the ray enters the material).
            pub entering: bool,
        }

        /// Schlick's approximation of the Fresnel reflectance at an interface between
        /// indices `n1` (the incoming side) and `n2`, for the cosine `cos_i` of the incoming
        /// angle (in [0, 1]); 1 at total internal reflection. Where n1 > n2 the cosine of the
        /// transmitted angle is used, as the approximation is only right on the lighter side.
        pub fn schlick(cos_i: $float, n1: $float, n2: $float) -> $float {
            let r0 = ((n1 - n2) / (n1 + n2)) * ((n1 - n2) / (n1 + n2));
            let mut cos_used = cos_i;
            if n1 > n2 {
                let eta = n1 / n2;
                let k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
                if k < 0.0 {
                    return 1.0;
                }
                cos_used = k.sqrt();
            }
            let m = (1.0 - cos_used).clamp(0.0, 1.0);
            r0 + (1.0 - r0) * m * m * m * m * m
        }

        /// Whitted's two directions and their weights at a surface with the mesh's own
        /// (outward, unflipped) `normal` and unit `to_viewer` V, for mirror coefficient `kr`,
        /// transmission `kt` and index of refraction `ior` (the outside's is 1). V on the
        /// side the normal faces enters the material (1 → ior); on the other side it leaves
        /// it (ior → 1) and N is turned to face V.
        pub fn bounce(
            normal: $vec3,
            to_viewer: $vec3,
            kr: $float,
            kt: $float,
            ior: $float,
            fresnel: bool,
        ) -> Bounce {
            let mut n = safe_normalize(normal);
            let mut cos_i = n.dot(to_viewer);
            let entering = cos_i >= 0.0;
            let (n1, n2) = if entering { (1.0, ior) } else { (ior, 1.0) };
            if !entering {
                n = -n;
                cos_i = -cos_i;
            }
            let cos_i = cos_i.min(1.0);
            let reflected = 2.0 * cos_i * n - to_viewer;
            let eta = n1 / n2;
            let k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
            if k < 0.0 {
                return Bounce {
                    reflected,
                    refracted: $vec3::ZERO,
                    reflect_weight: kr + kt,
                    refract_weight: 0.0,
                    entering,
                };
            }
            // The incoming ray travels along −V.
            let refracted = safe_normalize(-eta * to_viewer + (eta * cos_i - k.sqrt()) * n);
            let f = if fresnel { schlick(cos_i, n1, n2) } else { 0.0 };
            Bounce {
                reflected,
                refracted,
                reflect_weight: kr + kt * f,
                refract_weight: kt * (1.0 - f),
                entering,
            }
        }

        /// The whole model: ambient plus every light. Not clamped: the output stage clamps.
        pub fn illuminate(ambient: $vec3, lights: &[Light], surface: &Surface) -> $vec3 {
            let (diffuse, specular) = illuminate_split(ambient, lights, surface);
            diffuse + specular
        }
    };
}

/// The model in f32, as the GPU evaluates it.
pub mod f32 {
    lighting_model!(f32, Vec3);
}

/// The model in f64: the reference.
pub mod f64 {
    lighting_model!(f64, DVec3);
}

#[cfg(test)]
mod tests {
    use super::f64::*;
    use super::*;
    use glam::DVec3;

    fn surface() -> Surface {
        Surface {
            position: DVec3::ZERO,
            normal: DVec3::Y,
            to_viewer: DVec3::Y,
            ka: DVec3::splat(0.2),
            kd: DVec3::splat(0.5),
            ks: DVec3::splat(0.5),
            shininess: 16.0,
            blinn: false,
        }
    }

    fn point(position: DVec3) -> Light {
        Light {
            kind: LightKind::Point,
            position,
            direction: DVec3::NEG_Y,
            intensity: DVec3::ONE,
            attenuation: DVec3::new(1.0, 0.0, 1.0),
            ..Default::default()
        }
    }

    #[test]
    fn head_on_point_light_gives_diffuse_plus_full_specular_attenuated() {
        let c = light_contribution(&point(DVec3::new(0.0, 2.0, 0.0)), &surface());
        // f_att = 1 / (1 + 4); N·L = 1; R = N = V so (R·V)^n = 1.
        assert!((c - DVec3::splat((0.5 + 0.5) / 5.0)).abs().max_element() < 1e-15);
    }

    #[test]
    fn light_below_the_surface_adds_nothing_not_even_specular() {
        let c = light_contribution(&point(DVec3::new(0.3, -1.0, 0.0)), &surface());
        assert_eq!(c, DVec3::ZERO);
    }

    #[test]
    fn spot_light_is_zero_outside_its_cone_and_cos_power_inside() {
        let mut spot = point(DVec3::new(0.0, 1.0, 0.0));
        spot.kind = LightKind::Spot;
        spot.attenuation = DVec3::new(1.0, 0.0, 0.0);
        spot.cos_cutoff = 30f64.to_radians().cos();
        spot.exponent = 4.0;
        // 20° off the axis: inside.
        let mut s = surface();
        s.ks = DVec3::ZERO;
        s.position = DVec3::new(20f64.to_radians().tan(), 0.0, 0.0);
        let inside = light_contribution(&spot, &s);
        let cos = 20f64.to_radians().cos();
        assert!((inside.x - cos.powi(4) * 0.5 * cos).abs() < 1e-12);
        s.position = DVec3::new(40f64.to_radians().tan(), 0.0, 0.0);
        assert_eq!(light_contribution(&spot, &s), DVec3::ZERO);
    }

    #[test]
    fn warn_light_is_cos_power_inside_its_flaps_and_zero_outside() {
        // Straight down from (0, 2, 0); light-space x = world x, y = right × D = world −z.
        let warn = Light {
            kind: LightKind::Warn,
            position: DVec3::new(0.0, 2.0, 0.0),
            direction: DVec3::NEG_Y,
            attenuation: DVec3::X,
            exponent: 3.0,
            right: DVec3::X,
            flaps_min: DVec3::new(-0.5, -f64::MAX, -f64::MAX),
            flaps_max: DVec3::new(1.0, f64::MAX, f64::MAX),
            ..Default::default()
        };
        let mut s = surface();
        s.ks = DVec3::ZERO;
        s.position = DVec3::new(0.8, 0.0, 0.0);
        let l = (warn.position - s.position).normalize();
        let expected = (-l.dot(warn.direction)).powi(3) * 0.5 * l.y;
        assert!((light_contribution(&warn, &s).x - expected).abs() < 1e-12);
        s.position = DVec3::new(-0.6, 0.0, 0.0); // beyond the x_min flap
        assert_eq!(light_contribution(&warn, &s), DVec3::ZERO);
        s.position = DVec3::new(1.2, 0.0, 0.0); // beyond the x_max flap
        assert_eq!(light_contribution(&warn, &s), DVec3::ZERO);
        // An optional cone: 10° limits the lit area even inside the flaps.
        let coned = Light {
            cos_cutoff: 10f64.to_radians().cos(),
            ..warn
        };
        s.position = DVec3::new(0.8, 0.0, 0.0); // 21.8° off the axis
        assert_eq!(light_contribution(&coned, &s), DVec3::ZERO);
    }

    #[test]
    fn blinn_phong_uses_the_half_vector() {
        let mut s = surface();
        s.kd = DVec3::ZERO;
        s.to_viewer = DVec3::new(1.0, 1.0, 0.0).normalize();
        let light = point(DVec3::new(-2.0, 2.0, 0.0));
        // L = (−1, 1, 0)/√2: R = (1, 1, 0)/√2 = V, so Phong's highlight is full; H = N too.
        let phong = light_contribution(&light, &s);
        s.blinn = true;
        let blinn = light_contribution(&light, &s);
        assert!((phong - blinn).abs().max_element() < 1e-12);
        // Move the viewer to the normal: R·V = cos 45°, N·H = cos 22.5°.
        s.to_viewer = DVec3::Y;
        let blinn = light_contribution(&light, &s).x;
        s.blinn = false;
        let phong = light_contribution(&light, &s).x;
        let f_att = 1.0 / (1.0 + 8.0);
        let n_dot_l = std::f64::consts::FRAC_1_SQRT_2;
        assert!((blinn - f_att * 0.5 * (22.5f64.to_radians().cos()).powf(16.0)).abs() < 1e-12);
        assert!((phong - f_att * 0.5 * n_dot_l.powf(16.0)).abs() < 1e-12);
    }

    #[test]
    fn degenerate_inputs_stay_finite() {
        let mut s = surface();
        s.normal = DVec3::ZERO;
        s.shininess = 0.0;
        let mut l = point(DVec3::ZERO); // the light exactly at the point
        l.attenuation = DVec3::ZERO;
        let c = illuminate(DVec3::splat(0.1), &[l], &s);
        assert!(c.is_finite());
        assert!((c - DVec3::splat(0.02)).abs().max_element() < 1e-15);
    }

    #[test]
    fn shading_mode_parses_names_and_rejects_others() {
        assert_eq!("Gouraud".parse::<ShadingMode>(), Ok(ShadingMode::Gouraud));
        assert!(
            "smooth"
                .parse::<ShadingMode>()
                .unwrap_err()
                .contains("unknown shading mode")
        );
    }

    #[test]
    fn mirror_direction_is_the_view_reflected_about_the_normal() {
        let v = DVec3::new(1.0, 1.0, 0.0).normalize();
        let b = bounce(DVec3::Y * 3.0, v, 0.7, 0.0, 1.5, false);
        assert!((b.reflected - DVec3::new(-1.0, 1.0, 0.0).normalize()).length() < 1e-15);
        assert_eq!((b.reflect_weight, b.refract_weight), (0.7, 0.0));
        assert!(b.entering);
    }

    #[test]
    fn refraction_obeys_snell_both_ways_and_totally_reflects_past_the_critical_angle() {
        let n = 1.5;
        for degrees in [0.0f64, 10.0, 30.0, 45.0, 60.0, 80.0, 89.0] {
            let theta = degrees.to_radians();
            // V points back along the incoming ray, from above the surface.
            let v = DVec3::new(-theta.sin(), theta.cos(), 0.0);
            let b = bounce(DVec3::Y, v, 0.0, 1.0, n, false);
            let sin_t = b.refracted.x;
            assert!((theta.sin() - n * sin_t).abs() < 1e-14, "{degrees}°");
            assert!(b.refracted.y < 0.0 && (b.refracted.length() - 1.0).abs() < 1e-14);
            assert_eq!((b.reflect_weight, b.refract_weight), (0.0, 1.0));
        }
        // Leaving the glass (V on the side the normal points away from).
        let critical = (1.0 / n).asin();
        for (theta, total) in [(critical - 1e-9, false), (critical + 1e-9, true)] {
            let v = DVec3::new(-theta.sin(), -theta.cos(), 0.0);
            let b = bounce(DVec3::Y, v, 0.0, 1.0, n, false);
            assert!(!b.entering);
            assert_eq!(b.refracted == DVec3::ZERO, total, "{theta} vs {critical}");
            if total {
                assert_eq!((b.reflect_weight, b.refract_weight), (1.0, 0.0));
                assert!(
                    (b.reflected - DVec3::new(theta.sin(), -theta.cos(), 0.0)).length() < 1e-12
                );
            } else {
                // Just under the critical angle the ray leaves almost along the surface.
                assert!(b.refracted.y > 0.0 && b.refracted.y < 1e-3);
            }
        }
    }

    #[test]
    fn schlick_gives_r0_head_on_one_at_grazing_and_splits_kt() {
        let r0 = (0.5f64 / 2.5).powi(2);
        assert!((schlick(1.0, 1.0, 1.5) - r0).abs() < 1e-15);
        assert!((schlick(1.0, 1.5, 1.0) - r0).abs() < 1e-15);
        assert_eq!(schlick(0.0, 1.0, 1.5), 1.0);
        // Inside, past the critical angle: all reflected.
        assert_eq!(schlick(0.5, 1.5, 1.0), 1.0);
        // At 60° from air: r0 + (1 − r0)(1 − cos)⁵.
        let f = schlick(0.5, 1.0, 1.5);
        assert!((f - (r0 + (1.0 - r0) / 32.0)).abs() < 1e-15);
        let v = DVec3::new(-(60f64.to_radians().sin()), 0.5, 0.0);
        let b = bounce(DVec3::Y, v, 0.1, 0.8, 1.5, true);
        assert!((b.reflect_weight - (0.1 + 0.8 * f)).abs() < 1e-12);
        assert!((b.refract_weight - 0.8 * (1.0 - f)).abs() < 1e-12);
    }

    #[test]
    fn f32_bounce_agrees_with_f64() {
        let mut rng = crate::random::SplitMix64(5);
        for _ in 0..10_000 {
            let normal = rng.unit_vector();
            let v = rng.unit_vector();
            let ior = rng.range(0.5, 3.0);
            let exact = bounce(normal, v, 0.3, 0.6, ior, true);
            let single =
                super::f32::bounce(normal.as_vec3(), v.as_vec3(), 0.3, 0.6, ior as f32, true);
            assert_eq!(single.entering, exact.entering);
            // Near total internal reflection one ulp flips the answer; elsewhere f32 is within
            // a few ulps of the directions (and weights).
            let k_margin =
                (exact.refracted == DVec3::ZERO) != (single.refracted == glam::Vec3::ZERO);
            if k_margin {
                continue;
            }
            assert!((single.reflected.as_dvec3() - exact.reflected).length() < 1e-5);
            assert!((single.reflect_weight as f64 - exact.reflect_weight).abs() < 1e-5);
            assert!((single.refract_weight as f64 - exact.refract_weight).abs() < 1e-5);
            // T's error grows as the ray approaches the critical angle (1/√k).
            let cos_t = exact.refracted.dot(normal).abs();
            if cos_t > 1e-2 {
                assert!((single.refracted.as_dvec3() - exact.refracted).length() < 1e-3);
            }
        }
    }
}
