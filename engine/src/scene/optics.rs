//! What a scene asks of the mirror and glass terms (kr·I_r + kt·I_t) as a whole.

use bevy_ecs::prelude::*;

use glam::DVec3;

use crate::limits::{MAX_PROBE_BOUNCES, MAX_PROBE_SIZE, MAX_RAY_DEPTH};

/// How far reflected and refracted rays are followed, whether materials must conserve
/// energy, and how the GPU's environment probes are drawn. A resource; the scene file's
/// `optics`.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct OpticsSettings {
    /// Surfaces a view ray may meet after the first: at depth 0 a mirror shows black (only its
    /// local terms); two facing mirrors show `depth` images of each other. At most
    /// [`MAX_RAY_DEPTH`].
    pub depth: u32,
    /// When set, a material whose kd + ks + kr + kt exceeds 1 in a channel is an error
    /// ([`crate::scene::Material::check_energy`]).
    pub energy_conservation: bool,
    /// The side in texels of each face of a curved mirror's or glass's environment probe
    /// (the GPU's cube map of the scene around it), at most [`MAX_PROBE_SIZE`].
    pub probe_size: u32,
    /// How many times probes that see one another are drawn, each drawing reading the one
    /// before: 1, a mirror or glass seen in a probe shows black; 2 (the default), what its
    /// own probe's first drawing shows; at most [`MAX_PROBE_BOUNCES`].
    pub probe_bounces: u32,
    /// The box of the room the probes stand in, when the scene gives one: the probes are then
    /// sampled parallax-corrected (the reflected ray is followed to the box's wall and the
    /// probe read towards that point), which is exact for what lies on the box's walls.
    pub room: Option<RoomBox>,
}

/// An axis-aligned box in world space: the walls of a room.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoomBox {
    pub min: DVec3,
    pub max: DVec3,
}

impl Default for OpticsSettings {
    /// Depth 5: a mirror seen in a mirror seen in a glass sphere (which takes two refractions
    /// by itself) is still drawn; what lies deeper weighs kr⁵ or less. Probe faces of 256²,
    /// where the error against the exact rays stops falling for what the faces cost
    /// (docs/PERFORMANCE.md, "A curved mirror's environment probe"); two drawings.
    fn default() -> Self {
        Self {
            depth: 5,
            energy_conservation: false,
            probe_size: 256,
            probe_bounces: 2,
            room: None,
        }
    }
}

impl OpticsSettings {
    /// Checks the depth, the probe size and bounces against their limits and the room for a box;
    /// the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        if self.depth > MAX_RAY_DEPTH {
            return Err(format!(
                "optics depth = {} is past the limit of {MAX_RAY_DEPTH} bounces",
                self.depth
            ));
        }
        if !(8..=MAX_PROBE_SIZE).contains(&self.probe_size) {
            return Err(format!(
                "optics probe_size = {} is outside 8 ..= {MAX_PROBE_SIZE} texels",
                self.probe_size
            ));
        }
        if !(1..=MAX_PROBE_BOUNCES).contains(&self.probe_bounces) {
            return Err(format!(
                "optics probe_bounces = {} is outside 1 ..= {MAX_PROBE_BOUNCES}",
                self.probe_bounces
            ));
        }
        if let Some(room) = self.room
            && !(room.min.as_vec3().is_finite()
                && room.max.as_vec3().is_finite()
                && room.min.cmplt(room.max).all())
        {
            return Err(format!(
                "optics room = ({:?}, {:?}) is not a box: its corners must be finite (as f32, \
                 what the GPU reads) and min below max on every axis",
                room.min.to_array(),
                room.max.to_array()
            ));
        }
        Ok(())
    }
}
