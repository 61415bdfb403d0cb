//! The lighting inspector: the illumination equation at the surface point under a pixel.
//!
//! A ray through the pixel centre is cast in f64 against the triangles of every item of the
//! frame's draw list; at the nearest hit the normal is interpolated as Phong shading does, and each
//! of the object's lights is broken down factor by factor with the engine's lighting model,
//! with its exact shadow (a ray to the light, as the reference traces it) where it casts one,
//! and, at a mirror or glass, the reflected and refracted terms with the rays' paths.

use bevy_ecs::prelude::*;
use glam::{DMat4, DVec3, DVec4, UVec2};

use crate::colour::luminance;
use crate::lighting::f64::{Breakdown, Light, light_breakdown, safe_normalize};
use crate::reference::trace::{SurroundingsAt, surroundings_at};
use crate::scene::{AmbientLight, DrawItem, DrawList, GatheredLights, Material, MeshStore, Name};
use crate::systems::{RenderView, render_view};

/// One light's part in the colour at the inspected point.
#[derive(Clone, Debug)]
pub struct LightTerm {
    pub light: Light,
    pub breakdown: Breakdown,
    /// This light's share of the whole (unclamped) colour, by luminance.
    pub share: f64,
    /// Its exact visibility S at the point, when it casts shadows onto this object.
    pub shadow: Option<f64>,
    /// S as the GPU's shadow map gave it at the pixel, when the caller looked it up
    /// (`Renderer::render_visibility`; the first four shadow-casting lights).
    pub map_shadow: Option<f32>,
    /// The light's index among the frame's gathered lights.
    pub index: usize,
}

/// The illumination equation at one surface point.
#[derive(Clone, Debug)]
pub struct Inspection {
    pub entity: Entity,
    pub name: Option<String>,
    pub position: DVec3,
    /// N, unit.
    pub normal: DVec3,
    /// V, unit.
    pub to_viewer: DVec3,
    pub material: Material,
    /// ka·Ia.
    pub ambient: DVec3,
    pub lights: Vec<LightTerm>,
    /// What a mirror or glass shows there (kr·I_r, kt·I_t, the rays' paths), traced
    /// exactly; None for a material without kr or kt.
    pub surroundings: Option<SurroundingsAt>,
    /// The sum, before clamping (and before any texture), the two terms included.
    pub total: DVec3,
}

/// Möller–Trumbore: the distance along the ray and the barycentrics (u, v) of the hit.
fn intersect(origin: DVec3, dir: DVec3, a: DVec3, b: DVec3, c: DVec3) -> Option<(f64, f64, f64)> {
    let (e1, e2) = (b - a, c - a);
    let p = dir.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-18 {
        return None;
    }
    let inv = 1.0 / det;
    let s = origin - a;
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = dir.dot(q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(q) * inv;
    (t > 0.0).then_some((t, u, v))
}

/// Inspects pixel (`x`, `y`) of a `size` image of the World as last prepared by the pipeline
/// schedule (render a frame first). `None` when the pixel shows no object.
pub fn inspect_pixel(world: &mut World, size: UVec2, x: u32, y: u32) -> Option<Inspection> {
    let RenderView { camera, view, .. } = render_view(world).ok()?;
    let projection = camera.projection;
    let world_from_clip: DMat4 = view.clip_from_world.inverse();
    let ndc = (
        (x as f64 + 0.5) / size.x as f64 * 2.0 - 1.0,
        1.0 - (y as f64 + 0.5) / size.y as f64 * 2.0,
    );
    let unproject = |depth: f64| {
        let p = world_from_clip * DVec4::new(ndc.0, ndc.1, depth, 1.0);
        p.truncate() / p.w
    };
    let origin = unproject(1.0);
    let dir = (unproject(0.5) - origin).normalize();

    // What the frame draws: the draw list's items (a two-sided transparent object's two
    // items hit alike; the first wins).
    let (store, list) = (world.resource::<MeshStore>(), world.resource::<DrawList>());
    let mut best: Option<(f64, &DrawItem, u32, DVec3, DVec3, DVec3)> = None;
    for item in &list.items {
        let Some(mesh) = store.get(item.mesh) else {
            continue;
        };
        let m = DMat4::from(item.world_from_local);
        for (index, tri) in mesh.indices.chunks_exact(3).enumerate() {
            let [a, b, c] =
                [0, 1, 2].map(|k| m.transform_point3(mesh.positions[tri[k] as usize].as_dvec3()));
            if let Some((t, u, v)) = intersect(origin, dir, a, b, c)
                && best.is_none_or(|(bt, ..)| t < bt)
            {
                let [na, nb, nc] = [0, 1, 2].map(|k| mesh.normals[tri[k] as usize].as_dvec3());
                let local_normal = na * (1.0 - u - v) + nb * u + nc * v;
                best = Some((
                    t,
                    item,
                    index as u32,
                    origin + dir * t,
                    item.normal_matrix() * local_normal,
                    (b - a).cross(c - a).normalize_or_zero(),
                ));
            }
        }
    }
    let (_, item, triangle, position, normal, geometric_normal) = best?;
    let (entity, material, receives) = (item.entity, item.material, item.receives_shadows);
    let ids: Vec<usize> = match list.lights_of(item) {
        Some(ids) => ids.iter().map(|&i| i as usize).collect(),
        None => (0..world.resource::<GatheredLights>().lights.len()).collect(),
    };
    let item_lights = list.lights_of(item).map(<[u16]>::to_vec);
    let mut normal = safe_normalize(normal);
    let outward = normal;
    let to_viewer = if projection.is_orthographic() {
        -dir
    } else {
        safe_normalize(view.origin - position)
    };
    if material.two_sided && normal.dot(to_viewer) < 0.0 {
        normal = -normal; // the back face, lit with the flipped normal
    }
    let rays = crate::reference::shadow::ShadowRays::of(world).filter(|_| receives);
    let gathered = world.resource::<GatheredLights>();
    let lights: Vec<Light> = gathered.resolve(item_lights.as_deref()).copied().collect();
    let ambient = world.resource::<AmbientLight>().0.as_dvec3() * material.ka.as_dvec3();
    let surface = material.surface_at(position, normal, to_viewer);
    let mut terms: Vec<LightTerm> = lights
        .iter()
        .zip(ids)
        .map(|(light, index)| LightTerm {
            light: *light,
            breakdown: light_breakdown(light, &surface),
            share: 0.0,
            shadow: rays
                .as_ref()
                .filter(|r| r.casts(index))
                .map(|r| r.visibility(light, position, geometric_normal, view.origin)),
            map_shadow: None,
            index,
        })
        .collect();
    let term =
        |t: &LightTerm| (t.breakdown.diffuse + t.breakdown.specular) * t.shadow.unwrap_or(1.0);
    let surroundings = surroundings_at(
        world,
        (entity, triangle),
        position,
        (outward, geometric_normal),
        to_viewer,
        &material,
    );
    let seen = surroundings
        .as_ref()
        .map_or(DVec3::ZERO, |s| s.terms[0] + s.terms[1]);
    let total = ambient + terms.iter().map(term).sum::<DVec3>() + seen;
    let whole = luminance(total).max(1e-12);
    for t in &mut terms {
        t.share = luminance(term(t)) / whole;
    }
    Some(Inspection {
        entity,
        name: world.get::<Name>(entity).map(|n| n.0.clone()),
        position,
        normal,
        to_viewer,
        material,
        ambient,
        lights: terms,
        surroundings,
        total,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_inspector_reproduces_the_reference_colour_at_the_centre_pixel() {
        let mut world = crate::scenes::sphere_scene(crate::scenes::LightKind::Point, 64, 64.0);
        let size = UVec2::new(81, 61);
        let reference = crate::reference::render_reference(&mut world, size).unwrap();
        let i = inspect_pixel(&mut world, size, 40, 30).expect("the sphere is at the centre");
        let r = reference.unclamped[reference.index(40, 30)];
        assert!(
            (i.total - r).abs().max_element() < 1e-9,
            "inspector {} vs reference {r}",
            i.total
        );
        assert!((i.normal.length() - 1.0).abs() < 1e-12);
        let shares: f64 = i.lights.iter().map(|t| t.share).sum::<f64>()
            + luminance(i.ambient) / luminance(i.total);
        assert!((shares - 1.0).abs() < 1e-9);
        assert!(
            inspect_pixel(&mut world, size, 0, 0).is_none(),
            "the corner shows no object"
        );
    }

    #[test]
    fn at_a_mirror_the_inspector_gives_the_reference_colour_and_the_rays() {
        let mut world = crate::scenes::build("mirror-plane").expect("built-in");
        let size = UVec2::new(80, 60);
        let reference = crate::reference::render_reference(&mut world, size).unwrap();
        // A floor pixel below the sphere, where its image lies.
        let (x, y) = (33, 44);
        let i = inspect_pixel(&mut world, size, x, y).expect("the floor");
        let at = reference.index(x, y);
        let s = i.surroundings.as_ref().expect("a mirror");
        // The same ray from a point found two ways (a ray cast here, interpolation there).
        assert!(
            (s.terms[0] - reference.optics[at].reflected)
                .abs()
                .max_element()
                < 1e-9
        );
        assert!((i.total - reference.unclamped[at]).abs().max_element() < 1e-9);
        // The mirror ray goes up and meets the red sphere, which shows nothing further.
        let (path, escapes) = &s.paths[0];
        assert!(path.is_empty() && escapes.is_none(), "{path:?} {escapes:?}");
        assert!(s.bounce.reflected.y > 0.0 && s.terms[0].x > 2.0 * s.terms[0].y);
    }
}
