//! Cameras and their projections.
//!
//! Conventions (the wgpu ones): right-handed view space, the camera looks down −Z with +Y up;
//! NDC x and y in [−1, 1] with +Y up; NDC depth in [0, 1] and **reversed**: the near plane maps
//! to 1 and the far plane (or infinity) to 0. Reverse-Z puts f32's dense range near zero where
//! perspective depth needs it, so surfaces far away do not z-fight.

use bevy_ecs::prelude::*;
use glam::{DMat4, DVec4, UVec2};

use crate::lighting::ShadingMode;
use crate::scene::{CameraView, VisibleEntities};

/// How view space maps to clip space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// `fov_y` is the vertical field of view in radians; `far: None` is an infinite far plane.
    Perspective {
        fov_y: f64,
        near: f64,
        far: Option<f64>,
    },
    /// `height` is the height of the view volume in world units.
    Orthographic { height: f64, near: f64, far: f64 },
}

impl Projection {
    /// clip_from_view for the given width / height aspect ratio, reverse-Z.
    pub fn clip_from_view(&self, aspect: f64) -> DMat4 {
        match *self {
            Projection::Perspective { fov_y, near, far } => {
                let f = 1.0 / (0.5 * fov_y).tan();
                // depth = a + b / t where t = −z_view is the distance along the view axis.
                let (a, b) = match far {
                    Some(far) => (near / (far - near), far * near / (far - near)),
                    None => (0.0, near),
                };
                DMat4::from_cols(
                    DVec4::new(f / aspect, 0.0, 0.0, 0.0),
                    DVec4::new(0.0, f, 0.0, 0.0),
                    DVec4::new(0.0, 0.0, a, -1.0),
                    DVec4::new(0.0, 0.0, b, 0.0),
                )
            }
            Projection::Orthographic { height, near, far } => {
                let half_h = 0.5 * height;
                let half_w = half_h * aspect;
                // depth = (far − t) / (far − near): near → 1, far → 0.
                let depth_scale = 1.0 / (far - near);
                DMat4::from_cols(
                    DVec4::new(1.0 / half_w, 0.0, 0.0, 0.0),
                    DVec4::new(0.0, 1.0 / half_h, 0.0, 0.0),
                    DVec4::new(0.0, 0.0, depth_scale, 0.0),
                    DVec4::new(0.0, 0.0, far * depth_scale, 1.0),
                )
            }
        }
    }

    pub fn is_orthographic(&self) -> bool {
        matches!(self, Projection::Orthographic { .. })
    }

    /// Checks that the projection is usable; the message names the bad value.
    pub fn validate(&self) -> Result<(), String> {
        match *self {
            Projection::Perspective { fov_y, near, far } => {
                if !(fov_y > 0.0 && fov_y < std::f64::consts::PI) {
                    return Err(format!("camera fov_y = {fov_y} rad must be in (0, π)"));
                }
                if !(near > 0.0 && near.is_finite()) {
                    return Err(format!("camera near = {near} must be finite and > 0"));
                }
                if let Some(far) = far
                    && !(far > near && far.is_finite())
                {
                    return Err(format!(
                        "camera far = {far} must be finite and > near = {near}"
                    ));
                }
            }
            Projection::Orthographic { height, near, far } => {
                if !(height > 0.0 && height.is_finite()) {
                    return Err(format!("camera height = {height} must be finite and > 0"));
                }
                if !(far > near && near.is_finite() && far.is_finite()) {
                    return Err(format!(
                        "camera near = {near}, far = {far}: need near < far, both finite"
                    ));
                }
            }
        }
        Ok(())
    }
}

/// A camera looks down its entity's local −Z. The renderer draws the active camera with the
/// lowest `order`.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
#[require(crate::scene::Transform, CameraView, VisibleEntities)]
pub struct Camera {
    pub projection: Projection,
    /// How objects without a [`crate::scene::ShadingOverride`] are shaded.
    pub shading: Shading,
    pub active: bool,
    pub order: i32,
}

impl Default for Camera {
    fn default() -> Self {
        Self {
            projection: Projection::Perspective {
                fov_y: 60f64.to_radians(),
                near: 0.1,
                far: None,
            },
            shading: Shading::Fixed(ShadingMode::Phong),
            active: true,
            order: 0,
        }
    }
}

/// The size in pixels of the image the cameras render into; it sets their aspect ratio.
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct RenderTargetSize(pub UVec2);

impl Default for RenderTargetSize {
    fn default() -> Self {
        Self(UVec2::new(1280, 720))
    }
}

/// The one shading setting: a camera's, which [`crate::scene::ShadingOverride`] overrides
/// per object. The CLI, the benchmark, the scene files and the viewer all set this.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
pub enum Shading {
    /// Every object with this path.
    Fixed(ShadingMode),
    /// Per object, the cheapest path whose predicted error against Phong is at most `budget`
    /// (linear colour, 0–1, per channel), on the costs the renderer measured
    /// (`Renderer::calibrate_auto_shading`, which must be called first).
    Auto { budget: f64 },
}

impl Shading {
    /// Auto shading's default budget: two 8-bit levels of full scale.
    pub const DEFAULT_AUTO_BUDGET: f64 = 2.0 / 255.0;

    /// Auto shading with the default budget.
    pub const AUTO: Self = Self::Auto {
        budget: Self::DEFAULT_AUTO_BUDGET,
    };

    pub fn is_auto(self) -> bool {
        matches!(self, Shading::Auto { .. })
    }

    /// `phong`, `gouraud`, `flat` or `auto`.
    pub fn name(self) -> &'static str {
        match self {
            Shading::Fixed(mode) => mode.name(),
            Shading::Auto { .. } => "auto",
        }
    }
}

impl Default for Shading {
    fn default() -> Self {
        Shading::Fixed(ShadingMode::Phong)
    }
}

impl From<ShadingMode> for Shading {
    fn from(mode: ShadingMode) -> Self {
        Shading::Fixed(mode)
    }
}

impl std::str::FromStr for Shading {
    type Err = String;
    /// `phong`, `gouraud`, `flat` or `auto` (with the default budget).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s.eq_ignore_ascii_case("auto") {
            return Ok(Self::AUTO);
        }
        s.parse::<ShadingMode>().map(Shading::Fixed).map_err(|_| {
            format!("unknown shading mode {s:?}: expected phong, gouraud, flat or auto")
        })
    }
}

impl std::fmt::Display for Shading {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
