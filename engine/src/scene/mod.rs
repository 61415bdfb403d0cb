//! What a scene is made of: ECS components and resources, in meaningful CPU types.
//!
//! Positions, rotations and the world matrices are f64: the render side converts them to
//! camera-relative f32 only at the last step, so large coordinates keep their precision.
//! GPU layouts live apart, in `render::gpu_types`. This is the bottom layer: it imports
//! nothing from the stages (`systems`, `render`, `reference`) or from `assets`; what the
//! stages compute each frame is here too: per entity in `computed`, for the frame in `frame`.
//!
//! A scene is entities with these components; what is not set has a default:
//!
//! ```
//! use engine::prelude::*;
//! use engine::scene::{Mesh, Projection, new_world};
//!
//! let mut world = new_world();
//! let cube = world.resource_mut::<MeshStore>().add(Mesh::cube(1.0));
//! // A drawable: a mesh, a material and a place.
//! world.spawn((cube, Material::matte(Vec3::new(0.8, 0.3, 0.2)), Transform::IDENTITY));
//! // A spot light casting shadows, aimed by its transform (it shines down its −Z).
//! world.spawn((
//!     SpotLight { shadows: true, ..SpotLight::default() },
//!     Transform::from_xyz(0.0, 4.0, 2.0).looking_at(DVec3::ZERO, DVec3::Y),
//! ));
//! // The camera: a 50° perspective, Gouraud shading for every object without an override.
//! world.spawn((
//!     Camera {
//!         projection: Projection::Perspective { fov_y: 50f64.to_radians(), near: 0.1, far: None },
//!         shading: Shading::Fixed(ShadingMode::Gouraud),
//!         ..Camera::default()
//!     },
//!     Transform::from_xyz(0.0, 1.5, 5.0).looking_at(DVec3::ZERO, DVec3::Y),
//! ));
//! engine::scene::validate_scene(&mut world).expect("every value is one the model can use");
//! ```

mod animation;
mod bounds;
mod camera;
mod computed;
mod frame;
mod light;
mod mesh;
mod msaa;
mod optics;
mod shadow;
mod texture;
mod transform;
mod validate;
mod values;
mod view_settings;

pub use animation::{
    AnimationClip, AnimationClips, AnimationPlayer, Blend, Channel, Deform, DeformData, Fade,
    Interpolation, LoopMode, MAX_INFLUENCES, MorphWeights, PoseKey, Property, Sampler, SkinBinding,
    advance_players, animation_status, edit_players, pose_players_at, pose_vertices,
    set_animation_clock,
};
pub use bounds::{Aabb, WorldBounds};
pub use camera::{Camera, Projection, RenderTargetSize, Shading};
pub use computed::{
    CameraView, FrameChanges, GlobalTransform, LightListRegion, ObjectLights, ViewVisibility,
    VisibleEntities,
};
pub use frame::{
    AutoSummary, Cull, DrawItem, DrawList, DrawRecord, EnvironmentProbe, EnvironmentProbes,
    GatheredLights, Pass, SHADOW_SLOTS, ShadowCaster, ShadowList, ShadowProjection, ShadowView,
    VISIBILITY_LIGHTS,
};
pub use light::check_light_power;
pub use light::{
    AmbientLight, Attenuation, DirectionalLight, Flaps, LightComponentVisitor, LightCulling,
    LightDisabled, LightSource, PointLight, SpotLight, WarnLight, for_each_light_component,
};
pub use mesh::{Mesh, MeshHandle, MeshStore};
pub use msaa::{MSAA_COUNTS, Msaa};
pub use optics::{OpticsSettings, RoomBox};
pub use shadow::{
    CASCADE_BLEND, LightShadowQuality, NotShadowCaster, NotShadowReceiver, ShadowFilter,
    ShadowQuality, ShadowSettings, is_shadow_caster,
};
pub use texture::{AddressMode, Texture, TextureHandle, TextureStore};
pub use transform::Transform;
pub use validate::{check_projection, scene_problems, validate_scene};
pub use values::{written, written32};
pub use view_settings::ViewSettings;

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
    /// Mirror coefficient kr in [0, 1]: the weight of the light arriving along the reflected
    /// view ray (Whitted's kr·I_r). 0 shows nothing of the surroundings.
    pub kr: f32,
    /// Transmission coefficient kt in [0, 1]: the weight of the light arriving along the
    /// refracted view ray (kt·I_t). Independent of `opacity`, which blends the surface over
    /// what lies straight behind it.
    pub kt: f32,
    /// Index of refraction of the material (the outside's is 1): bends the refracted ray and
    /// gives Schlick's F. Finite and positive.
    pub ior: f32,
    /// Splits kt by Schlick's Fresnel term from the indices (reflected kt·F, transmitted
    /// kt·(1 − F)) instead of constant weights.
    pub fresnel: bool,
}

/// Which highlight term a material uses (the scene file's `specular: Phong | BlinnPhong`).
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Deserialize, serde::Serialize,
)]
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
        kr: 0.0,
        kt: 0.0,
        ior: 1.5,
        fresnel: false,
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

    /// A mirror reflecting `kr` of what it faces: dark itself, with a sharp highlight.
    pub fn mirror(kr: f32) -> Self {
        Self {
            ka: Vec3::splat(0.02),
            kd: Vec3::splat(0.02),
            ks: Vec3::splat(0.3),
            shininess: 500.0,
            kr,
            ..Self::BASE
        }
    }

    /// Clear glass of index `ior`: almost all transmission, split by Fresnel, with a sharp
    /// highlight and no diffuse colour of its own.
    pub fn glass(ior: f32) -> Self {
        Self {
            ka: Vec3::ZERO,
            kd: Vec3::ZERO,
            ks: Vec3::splat(0.5),
            shininess: 400.0,
            kt: 0.95,
            ior,
            fresnel: true,
            ..Self::BASE
        }
    }

    /// Whether it shows the objects around it (kr or kt above 0).
    pub fn shows_surroundings(&self) -> bool {
        self.kr > 0.0 || self.kt > 0.0
    }

    /// Whitted's directions and weights at this material (see [`crate::lighting::f64::bounce`]).
    pub fn bounce(
        &self,
        normal: glam::DVec3,
        to_viewer: glam::DVec3,
    ) -> crate::lighting::f64::Bounce {
        crate::lighting::f64::bounce(
            normal,
            to_viewer,
            self.kr as f64,
            self.kt as f64,
            self.ior as f64,
            self.fresnel,
        )
    }

    /// Whether it is drawn in the transparent pass.
    pub fn is_transparent(&self) -> bool {
        self.opacity < 1.0
    }

    /// The lighting model's surface: this material at `position`, with unit `normal` and unit
    /// `to_viewer` (V). The one place a material becomes a lit surface.
    pub fn surface_at(
        &self,
        position: glam::DVec3,
        normal: glam::DVec3,
        to_viewer: glam::DVec3,
    ) -> crate::lighting::f64::Surface {
        crate::lighting::f64::Surface {
            position,
            normal,
            to_viewer,
            ka: self.ka.as_dvec3(),
            kd: self.kd.as_dvec3(),
            ks: self.ks.as_dvec3(),
            shininess: self.shininess as f64,
            blinn: self.specular == SpecularModel::BlinnPhong,
        }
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
        for (name, k) in [("kr", self.kr), ("kt", self.kt)] {
            if !(0.0..=1.0).contains(&k) {
                return Err(format!("material {name} = {k} must be in [0, 1]"));
            }
        }
        if !self.ior.is_finite() || self.ior <= 0.0 {
            return Err(format!(
                "material ior = {} must be finite and > 0",
                self.ior
            ));
        }
        Ok(())
    }

    /// Energy conservation, where a scene asks for it: per channel, what the surface returns
    /// of the light on it (kd + ks + kr + kt) must not exceed 1. The message names the
    /// channel and the sum.
    pub fn check_energy(&self) -> Result<(), String> {
        let sum = self.kd + self.ks + Vec3::splat(self.kr + self.kt);
        for (channel, value) in ["red", "green", "blue"].into_iter().zip(sum.to_array()) {
            if value > 1.0 + 1e-6 {
                return Err(format!(
                    "kd + ks + kr + kt = {value} in the {channel} channel exceeds 1, \
                     and the scene asks for energy conservation"
                ));
            }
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

/// The colour the target is cleared to, linear RGB.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct ClearColour(pub Vec3);

impl Default for ClearColour {
    fn default() -> Self {
        Self(Vec3::new(0.02, 0.02, 0.03))
    }
}

/// A World with every resource the pipeline needs, ready for entities. The CPU stages run
/// on it without a GPU:
///
/// ```
/// use engine::prelude::*;
///
/// let mut world = engine::scene::new_world();
/// let lamp = world
///     .spawn((PointLight::default(), Transform::from_xyz(1.0, 2.0, 3.0)))
///     .id();
/// run_pipeline(&mut world);
/// let global = world.get::<GlobalTransform>(lamp).expect("propagation writes it");
/// assert_eq!(DVec3::from(global.affine.translation), DVec3::new(1.0, 2.0, 3.0));
/// ```
pub fn new_world() -> World {
    let mut world = World::new();
    world.init_resource::<MeshStore>();
    world.init_resource::<TextureStore>();
    world.init_resource::<AmbientLight>();
    world.init_resource::<ClearColour>();
    world.init_resource::<RenderTargetSize>();
    world.init_resource::<LightCulling>();
    world.init_resource::<GatheredLights>();
    world.init_resource::<FrameChanges>();
    world.init_resource::<DrawList>();
    world.init_resource::<ShadowSettings>();
    world.init_resource::<OpticsSettings>();
    world.init_resource::<ShadowList>();
    world.init_resource::<EnvironmentProbes>();
    world
}
