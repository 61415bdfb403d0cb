//! What a scene asks of the mirror and glass terms (kr·I_r + kt·I_t) as a whole.

use bevy_ecs::prelude::*;

use crate::limits::MAX_RAY_DEPTH;

/// How far reflected and refracted rays are followed, and whether materials must conserve
/// energy. A resource; the scene file's `optics`.
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct OpticsSettings {
    /// Surfaces a view ray may meet after the first: at depth 0 a mirror shows black (only its
    /// local terms); two facing mirrors show `depth` images of each other. At most
    /// [`MAX_RAY_DEPTH`].
    pub depth: u32,
    /// When set, a material whose kd + ks + kr + kt exceeds 1 in a channel is an error
    /// ([`crate::scene::Material::check_energy`]).
    pub energy_conservation: bool,
}

impl Default for OpticsSettings {
    /// Depth 5: a mirror seen in a mirror seen in a glass sphere (which takes two refractions
    /// by itself) is still drawn; what lies deeper weighs kr⁵ or less.
    fn default() -> Self {
        Self {
            depth: 5,
            energy_conservation: false,
        }
    }
}

impl OpticsSettings {
    /// Checks the depth against its limit; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        if self.depth > MAX_RAY_DEPTH {
            return Err(format!(
                "optics depth = {} is past the limit of {MAX_RAY_DEPTH} bounces",
                self.depth
            ));
        }
        Ok(())
    }
}
