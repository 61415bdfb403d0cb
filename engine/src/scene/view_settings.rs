//! How a scene is shown, apart from what the scene says: the viewer's view keys (a light
//! alone, Blinn–Phong everywhere, shadows from every light or none, a shading path, MSAA).
//!
//! The CPU stages read this resource where they decide (light gathering: the solo and the
//! shadow switch; the draw list: the shading path and the highlight model), so the GPU, the
//! f64 reference and the inspector all see the same decision through the draw list, and no
//! scene component or scene-file resource is ever written to show the scene differently.
//! Rejected: the view keys writing `LightDisabled`, `Material::specular` and every camera's
//! `shading`, which the scene file owns too: a lab panel editing the file and the World then
//! saw two different scenes.

use bevy_ecs::prelude::*;

use super::{Material, Msaa, Shading, SpecularModel};

/// The view over the scene; [`Default`] shows the scene as it says.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq)]
pub struct ViewSettings {
    /// Every camera's shading in its place (an object's own `ShadingOverride` still wins).
    pub shading: Option<Shading>,
    /// Every material's highlight as Blinn–Phong, whatever its own `specular`.
    pub blinn_everywhere: bool,
    /// Only this light is gathered (None: every light the scene has on). A light the scene
    /// switched off stays off.
    pub solo_light: Option<Entity>,
    /// `Some(on)`: every light casts a shadow, or none does, over the scene's switches.
    pub shadows: Option<bool>,
    /// The samples per pixel, over the scene's `Msaa` (the renderer reads it; only
    /// `RenderSettings::msaa_override` wins over it).
    pub msaa: Option<Msaa>,
}

impl ViewSettings {
    /// The shading a camera with `own` shading draws with.
    pub fn shading_of(&self, own: Shading) -> Shading {
        self.shading.unwrap_or(own)
    }

    /// The material as drawn: `material` with Blinn–Phong when that is on everywhere.
    pub fn material_of(&self, material: &Material) -> Material {
        let mut shown = *material;
        if self.blinn_everywhere {
            shown.specular = SpecularModel::BlinnPhong;
        }
        shown
    }

    /// Whether the light `entity` (on in the scene) is gathered.
    pub fn shows_light(&self, entity: Entity) -> bool {
        self.solo_light.is_none_or(|solo| solo == entity)
    }

    /// Whether a light casts a shadow, given its own switch and the scene's override.
    pub fn casts_shadow(&self, own: bool, scene_force: Option<bool>) -> bool {
        self.shadows.or(scene_force).unwrap_or(own)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lighting::ShadingMode;

    #[test]
    fn the_default_shows_what_the_scene_says() {
        let view = ViewSettings::default();
        let gouraud = Shading::Fixed(ShadingMode::Gouraud);
        assert_eq!(view.shading_of(gouraud), gouraud);
        let m = Material::default();
        assert_eq!(view.material_of(&m), m);
        assert!(view.shows_light(World::new().spawn_empty().id()));
        assert!(view.casts_shadow(true, None));
        assert!(!view.casts_shadow(false, None));
        assert!(view.casts_shadow(false, Some(true)));
    }

    #[test]
    fn each_setting_overrides_only_its_own_decision() {
        let mut world = World::new();
        let (a, b) = (world.spawn_empty().id(), world.spawn_empty().id());
        let view = ViewSettings {
            shading: Some(Shading::AUTO),
            blinn_everywhere: true,
            solo_light: Some(a),
            shadows: Some(false),
            msaa: None,
        };
        assert_eq!(
            view.shading_of(Shading::Fixed(ShadingMode::Flat)),
            Shading::AUTO
        );
        let m = Material::default();
        assert_eq!(view.material_of(&m).specular, SpecularModel::BlinnPhong);
        assert_eq!(view.material_of(&m).kd, m.kd);
        assert!(view.shows_light(a) && !view.shows_light(b));
        assert!(!view.casts_shadow(true, Some(true)));
    }
}
