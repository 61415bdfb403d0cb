//! Light gathering: the light components → the lights of the frame, in the lighting model's
//! f64 form, with how far each reaches. The GPU's camera-relative copies are made at
//! extraction, not here, so a moving camera changes nothing in this stage.

use std::collections::HashSet;

use bevy_ecs::prelude::*;
use glam::DVec3;

use crate::lighting::{self, LightKind};
use crate::limits::{MAX_LIGHTS, MAX_SHADOW_ATLAS_BYTES, MAX_SHADOW_VIEWS};
use crate::scene::{
    GatheredLights, GlobalTransform, LightComponentVisitor, LightDisabled, LightShadowQuality,
    LightSource, ShadowQuality, ShadowSettings, ViewSettings, for_each_light_component,
};
use crate::systems::shadows::{ShadowShape, shadow_shape};

/// A light component as found: its entity, whether its transform is valid, its model (or why
/// not), its shadow switch and its own shadow quality.
type Candidate = (
    Entity,
    bool,
    Result<lighting::f64::Light, String>,
    (bool, Option<ShadowQuality>),
);

/// Below this, `Ij · f_att(d)` (largest channel) cannot show: times kd + ks ≤ 2 it stays under
/// 1/2048 linear, half of the smallest 8-bit sRGB step (1/255/12.92 ≈ 3e-4, at black).
/// Where a light has no range, the distance at which it falls under this is its influence
/// radius, and objects past it do not evaluate it.
pub const INFLUENCE_THRESHOLD: f64 = 1.0 / 4096.0;

/// The distance past which a light with attenuation `a` and intensity `intensity` cannot
/// show (see [`INFLUENCE_THRESHOLD`]): the root of a0 + a1·d + a2·d² = 2·Imax / threshold.
/// Infinite when the light does not fall off; zero when it never shows at all.
pub fn influence_radius(a: DVec3, intensity: DVec3) -> f64 {
    let k = intensity.max_element() / INFLUENCE_THRESHOLD;
    let (a0, a1, a2) = (a.x, a.y, a.z);
    if a0 >= k {
        return 0.0;
    }
    if a2 > 0.0 {
        // The larger root, in the form that does not cancel.
        let disc = a1 * a1 + 4.0 * a2 * (k - a0);
        2.0 * (k - a0) / (a1 + disc.sqrt())
    } else if a1 > 0.0 {
        (k - a0) / a1
    } else {
        f64::INFINITY
    }
}

/// How far a light reaches: its range, or its influence radius, whichever is shorter.
pub(crate) fn reach(light: &lighting::f64::Light) -> f64 {
    if light.kind == LightKind::Directional {
        return f64::INFINITY;
    }
    light
        .range
        .min(influence_radius(light.attenuation, light.intensity))
}

/// Collects every valid light; an invalid one is skipped with a warning naming it (once).
/// An exclusive system: it visits each kind of light component through the one list of them
/// ([`for_each_light_component`]).
pub fn gather_lights(
    world: &mut World,
    mut warned: Local<HashSet<Entity>>,
    mut warned_budget: Local<bool>,
) {
    struct Collect<'w> {
        world: &'w mut World,
        candidates: Vec<Candidate>,
    }
    impl LightComponentVisitor for Collect<'_> {
        fn visit<L: LightSource>(&mut self) {
            let mut query = self.world.query_filtered::<(
                Entity,
                &L,
                &GlobalTransform,
                Option<&LightShadowQuality>,
            ), Without<LightDisabled>>();
            self.candidates
                .extend(query.iter(self.world).map(|(e, light, global, quality)| {
                    (
                        e,
                        global.valid,
                        light.to_model(global),
                        (light.shadows(), quality.map(|q| q.0)),
                    )
                }));
        }
    }
    let mut collect = Collect {
        world,
        candidates: Vec::new(),
    };
    for_each_light_component(&mut collect);
    let Collect { world, candidates } = collect;
    let settings = world
        .get_resource::<ShadowSettings>()
        .copied()
        .unwrap_or_default();
    // The view's light solo and shadow switch (the viewer's keys), decided here for every
    // consumer.
    let view = world
        .get_resource::<ViewSettings>()
        .copied()
        .unwrap_or_default();

    let mut lights = Vec::with_capacity(candidates.len().min(MAX_LIGHTS));
    let mut shadows = Vec::with_capacity(lights.capacity());
    for (entity, valid, light, shadow) in candidates {
        if !view.shows_light(entity) {
            continue;
        }
        let (on, own) = shadow;
        let shadow = view
            .casts_shadow(on, settings.force)
            .then(|| own.unwrap_or(settings.quality))
            .filter(|quality| match quality.validate() {
                Ok(()) => true,
                Err(reason) => {
                    if warned.insert(entity) {
                        tracing::warn!(?entity, "light casts no shadow: {reason}");
                    }
                    false
                }
            });
        match light {
            Ok(light) if valid => {
                lights.push(light);
                shadows.push(shadow);
            }
            Ok(_) => {} // its transform is invalid; propagation already warned
            Err(reason) => {
                if warned.insert(entity) {
                    tracing::warn!(?entity, "light skipped: {reason}");
                }
            }
        }
    }
    if keep_within_shadow_budgets(&lights, &mut shadows) && !*warned_budget {
        *warned_budget = true;
        tracing::warn!(
            max_views = MAX_SHADOW_VIEWS,
            max_atlas_mib = MAX_SHADOW_ATLAS_BYTES >> 20,
            "shadow budget reached: the lights past it cast no shadow"
        );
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
        shadows.truncate(MAX_LIGHTS);
    }
    // Written only when something differs, so that light assignment can tell an unchanged
    // frame.
    let gathered = world.resource::<GatheredLights>();
    if gathered.lights != lights || gathered.shadows != shadows {
        let mut out = world.resource_mut::<GatheredLights>();
        out.reach = lights.iter().map(reach).collect();
        out.lights = lights;
        out.shadows = shadows;
    }
}

/// Switches off the shadows of lights past the frame's budgets (in gathering order, with a
/// warning once): the shadow maps a frame may have ([`MAX_SHADOW_VIEWS`], each light counted
/// at the most it may need) and the atlas's memory ([`MAX_SHADOW_ATLAS_BYTES`], every layer as
/// large as the largest map). The maps and the reference's rays both follow what is left.
/// Returns whether it switched any off.
fn keep_within_shadow_budgets(
    lights: &[lighting::f64::Light],
    shadows: &mut [Option<ShadowQuality>],
) -> bool {
    let (mut views, mut largest, mut dropped) = (0usize, 0u64, false);
    for (light, shadow) in lights.iter().zip(shadows.iter_mut()) {
        let Some(quality) = shadow else { continue };
        let needed = match shadow_shape(light) {
            ShadowShape::Cascades => quality.cascades as usize,
            ShadowShape::Cone | ShadowShape::Flaps(_) => 1,
            ShadowShape::Cube => 6,
        };
        let side = largest.max(quality.map_size as u64);
        let bytes = (views + needed) as u64 * side * side * 4;
        if views + needed > MAX_SHADOW_VIEWS || bytes > MAX_SHADOW_ATLAS_BYTES {
            *shadow = None;
            dropped = true;
            continue;
        }
        views += needed;
        largest = side;
    }
    dropped
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lights_past_the_shadow_budgets_cast_none() {
        let point = lighting::f64::Light::default();
        let sun = lighting::f64::Light {
            kind: LightKind::Directional,
            ..Default::default()
        };
        let q = ShadowQuality::default();
        // 64 views: ten point lights' cubes of 512² maps take 60; an eleventh does not fit.
        let small = ShadowQuality { map_size: 512, ..q };
        let lights = vec![point; 12];
        let mut shadows = vec![Some(small); 12];
        assert!(keep_within_shadow_budgets(&lights, &mut shadows));
        assert_eq!(shadows.iter().filter(|s| s.is_some()).count(), 10);
        // Memory: at 2048² (16 MiB a layer) 512 MiB holds 32 layers: five cubes.
        let mut shadows = vec![Some(q); 12];
        assert!(keep_within_shadow_budgets(&lights, &mut shadows));
        assert_eq!(shadows.iter().filter(|s| s.is_some()).count(), 5);
        // Memory: 8192² maps take 256 MiB a layer, so one sun's three cascades do not fit.
        let big = ShadowQuality {
            map_size: 8192,
            ..q
        };
        let mut shadows = vec![Some(big)];
        assert!(keep_within_shadow_budgets(&[sun], &mut shadows));
        assert_eq!(shadows, vec![None]);
        let mut shadows = vec![Some(q), Some(q)];
        assert!(!keep_within_shadow_budgets(&[sun, point], &mut shadows));
        assert!(shadows.iter().all(Option::is_some));
    }

    #[test]
    fn influence_radius_solves_the_attenuation_for_the_threshold() {
        let intensity = DVec3::new(2.0, 1.0, 0.5);
        for a in [
            DVec3::new(1.0, 0.0, 1.0),
            DVec3::new(1.0, 2.0, 0.0),
            DVec3::new(0.5, 0.1, 0.02),
        ] {
            let r = influence_radius(a, intensity);
            let f = 2.0 * lighting::f64::attenuation(a, r);
            assert!(
                (f - INFLUENCE_THRESHOLD).abs() < 1e-12,
                "{a}: at r = {r}, Imax·f_att = {f}"
            );
        }
        assert_eq!(influence_radius(DVec3::X, intensity), f64::INFINITY);
        assert_eq!(influence_radius(DVec3::new(1e9, 0.0, 1.0), intensity), 0.0);
    }
}
