//! Light gathering: light components → the lights the shaders read, relative to the camera.

use std::collections::HashSet;

use bevy_ecs::prelude::*;
use glam::{DVec3, Vec3};

use crate::lighting::{self, LIGHT_KIND_DIRECTIONAL, LIGHT_KIND_POINT, LIGHT_KIND_SPOT};
use crate::render::gpu_types::LightRaw;
use crate::scene::{
    Attenuation, Camera, CameraView, DirectionalLight, GlobalTransform, PointLight, SpotLight,
};

/// The most lights a frame evaluates; the shaders are built with the same number.
pub const MAX_LIGHTS: usize = 256;

/// The lights of this frame: in f64 world space for the reference, and camera-relative f32 for
/// the GPU, relative to `origin`, the render camera's position.
#[derive(Resource, Clone, Debug, Default)]
pub struct GatheredLights {
    pub origin: DVec3,
    pub lights: Vec<lighting::f64::Light>,
    pub raw: Vec<LightRaw>,
}

/// The camera the renderer draws: the active one with the lowest order (then the oldest).
pub fn render_camera<'a>(cameras: impl Iterator<Item = (Entity, &'a Camera)>) -> Option<Entity> {
    cameras
        .filter(|(_, c)| c.active)
        .min_by_key(|(e, c)| (c.order, *e))
        .map(|(e, _)| e)
}

fn check_common(colour: Vec3, intensity: f32) -> Result<(), String> {
    if !colour.is_finite() || colour.min_element() < 0.0 {
        return Err(format!("colour {colour} must be finite and ≥ 0"));
    }
    if !intensity.is_finite() || intensity < 0.0 {
        return Err(format!("intensity {intensity} must be finite and ≥ 0"));
    }
    Ok(())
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

pub(crate) fn point_light(
    light: &PointLight,
    global: &GlobalTransform,
) -> Result<lighting::f64::Light, String> {
    check_common(light.colour, light.intensity)?;
    Ok(lighting::f64::Light {
        kind: LIGHT_KIND_POINT,
        position: global.translation(),
        direction: global.forward(),
        intensity: (light.colour * light.intensity).as_dvec3(),
        attenuation: attenuation_vector(&light.attenuation)?,
        range: check_range(light.range)?,
        cos_cutoff: -1.0,
        exponent: 0.0,
    })
}

pub(crate) fn directional_light(
    light: &DirectionalLight,
    global: &GlobalTransform,
) -> Result<lighting::f64::Light, String> {
    check_common(light.colour, light.intensity)?;
    let direction = global.forward();
    if direction == DVec3::ZERO {
        return Err("direction is undefined (its entity's rotation or scale is degenerate)".into());
    }
    Ok(lighting::f64::Light {
        kind: LIGHT_KIND_DIRECTIONAL,
        position: DVec3::ZERO,
        direction,
        intensity: (light.colour * light.intensity).as_dvec3(),
        attenuation: DVec3::X,
        range: f64::MAX,
        cos_cutoff: -1.0,
        exponent: 0.0,
    })
}

pub(crate) fn spot_light(
    light: &SpotLight,
    global: &GlobalTransform,
) -> Result<lighting::f64::Light, String> {
    check_common(light.colour, light.intensity)?;
    let angle = light.cone_half_angle;
    if !(angle > 0.0 && angle <= std::f32::consts::FRAC_PI_2) {
        return Err(format!("cone half-angle {angle} rad must be in (0, π/2]"));
    }
    if !light.exponent.is_finite() || light.exponent < 0.0 {
        return Err(format!(
            "exponent {} must be finite and ≥ 0",
            light.exponent
        ));
    }
    Ok(lighting::f64::Light {
        kind: LIGHT_KIND_SPOT,
        position: global.translation(),
        direction: global.forward(),
        intensity: (light.colour * light.intensity).as_dvec3(),
        attenuation: attenuation_vector(&light.attenuation)?,
        range: check_range(light.range)?,
        cos_cutoff: (angle as f64).cos(),
        exponent: light.exponent as f64,
    })
}

/// Collects every valid light; an invalid one is skipped with a warning naming it (once).
pub fn gather_lights(
    cameras: Query<(Entity, &Camera, &CameraView)>,
    points: Query<(Entity, &PointLight, &GlobalTransform)>,
    directionals: Query<(Entity, &DirectionalLight, &GlobalTransform)>,
    spots: Query<(Entity, &SpotLight, &GlobalTransform)>,
    mut out: ResMut<GatheredLights>,
    mut warned: Local<HashSet<Entity>>,
) {
    let origin = render_camera(cameras.iter().map(|(e, c, _)| (e, c)))
        .and_then(|e| cameras.get(e).ok())
        .map_or(DVec3::ZERO, |(_, _, view)| view.origin);
    let mut candidates: Vec<(Entity, bool, Result<lighting::f64::Light, String>)> = Vec::new();
    candidates.extend(
        points
            .iter()
            .map(|(e, l, g)| (e, g.valid, point_light(l, g))),
    );
    candidates.extend(
        directionals
            .iter()
            .map(|(e, l, g)| (e, g.valid, directional_light(l, g))),
    );
    candidates.extend(spots.iter().map(|(e, l, g)| (e, g.valid, spot_light(l, g))));

    let mut lights = Vec::with_capacity(candidates.len().min(MAX_LIGHTS));
    for (entity, valid, light) in candidates {
        match light {
            Ok(light) if valid => lights.push(light),
            Ok(_) => {} // its transform is invalid; propagation already warned
            Err(reason) => {
                if warned.insert(entity) {
                    tracing::warn!(?entity, "light skipped: {reason}");
                }
            }
        }
    }
    if lights.len() > MAX_LIGHTS {
        if warned.insert(Entity::PLACEHOLDER) {
            tracing::warn!(
                count = lights.len(),
                max = MAX_LIGHTS,
                "too many lights: the first {MAX_LIGHTS} are used"
            );
        }
        lights.truncate(MAX_LIGHTS);
    }
    out.raw = lights
        .iter()
        .map(|l| LightRaw::from_light(l, origin))
        .collect();
    out.lights = lights;
    out.origin = origin;
}
