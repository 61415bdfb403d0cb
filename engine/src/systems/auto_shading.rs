//! Automatic shading: per object, the cheapest shading path whose predicted error against
//! per-fragment Phong stays within a budget.
//!
//! The prediction bounds what drives interpolation error, light by light:
//! - the angle the lighting's arguments sweep across one triangle: the normal turns by the
//!   mesh's normal spread, and the directions to the light and to the eye turn by about
//!   edge / distance;
//! - the curvature of the lighting in that angle: 1 for the diffuse cosine, n for the
//!   highlight (cos^n θ ≈ e^(−nθ²/2)), αc for a spot's fall-off;
//! - kinks and jumps no interpolation follows: the terminator (N·L = 0), a cone's edge or a
//!   Warn flap crossing the object.
//!
//! Gouraud interpolates linearly: its error is second order, about curvature × angle² / 6
//! (the bound for linear interpolation over a triangle of that circumradius), or the whole
//! lobe when the lobe is narrower than a triangle; at a kink it is first order, slope ×
//! angle / 4. Flat shading holds one value per face: its error is first order everywhere,
//! slope × 2/3 of the angle (the farthest point of a face from its centroid). Both are
//! summed over the object's lights and scaled by each light's largest contribution at the
//! object (its attenuation at the nearest point of the bounds).
//!
//! The cost comes from [`ShadingCosts`], measured on the adapter: per lit vertex and per lit
//! fragment, per light, for each path. On llvmpipe a vertex costs far more than a fragment,
//! so Gouraud only pays off when triangles cover many pixels each.
//!
//! This is a pure predictor: the draw-list stage calls [`choose`] per object with the costs
//! in the World; measuring them (on the GPU) is an explicit call, in `render::calibrate`.

use bevy_ecs::prelude::*;
use glam::{DMat4, DVec3, UVec2};

use crate::error::EngineError;
use crate::lighting::{self, ShadingMode};
use crate::scene::{
    CameraView, GatheredLights, GlobalTransform, Material, Mesh, MeshHandle, MeshStore,
    ObjectLights, RenderTargetSize, SpecularModel, WorldBounds,
};

/// What drives interpolation error in a mesh, in its local space; measured once per mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshShape {
    /// The longest triangle edge.
    pub max_edge: f64,
    /// The largest angle (radians) between two vertex normals of one triangle.
    pub normal_spread: f64,
    /// The largest angle of any vertex normal from the mean normal (π for closed shapes).
    pub normal_cone: f64,
    /// The mean normal (unit), or zero when the normals cancel out.
    pub mean_normal: DVec3,
    pub vertices: usize,
    pub triangles: usize,
}

fn angle_between(a: DVec3, b: DVec3) -> f64 {
    a.normalize_or_zero()
        .dot(b.normalize_or_zero())
        .clamp(-1.0, 1.0)
        .acos()
}

impl MeshShape {
    pub fn of(mesh: &Mesh) -> Self {
        let position = |i: u32| mesh.positions[i as usize].as_dvec3();
        let normal = |i: u32| mesh.normals[i as usize].as_dvec3();
        let (mut max_edge, mut normal_spread) = (0.0f64, 0.0f64);
        for t in mesh.indices.chunks_exact(3) {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                max_edge = max_edge.max(position(a).distance(position(b)));
                normal_spread = normal_spread.max(angle_between(normal(a), normal(b)));
            }
        }
        let sum: DVec3 = mesh
            .normals
            .iter()
            .map(|n| n.as_dvec3().normalize_or_zero())
            .sum();
        let mean_normal = if sum.length() > 1e-3 * mesh.normals.len() as f64 {
            sum.normalize()
        } else {
            DVec3::ZERO
        };
        let normal_cone = if mean_normal == DVec3::ZERO {
            std::f64::consts::PI
        } else {
            mesh.normals
                .iter()
                .map(|n| angle_between(n.as_dvec3(), mean_normal))
                .fold(0.0, f64::max)
        };
        Self {
            max_edge,
            normal_spread,
            normal_cone,
            mean_normal,
            vertices: mesh.positions.len(),
            triangles: mesh.triangle_count(),
        }
    }
}

/// One object as the predictor sees it, in world space.
#[derive(Clone, Debug)]
pub struct ObjectSituation<'a> {
    pub shape: MeshShape,
    /// The largest scale of the object's transform.
    pub scale: f64,
    /// The object's bounding sphere.
    pub centre: DVec3,
    pub radius: f64,
    /// The object's mean normal in world space (zero when it has none).
    pub mean_normal: DVec3,
    pub material: &'a Material,
    /// The eye, in world space.
    pub eye: DVec3,
    /// The lights that reach the object.
    pub lights: Vec<lighting::f64::Light>,
    /// How many pixels the object covers, about.
    pub pixels: f64,
}

impl<'a> ObjectSituation<'a> {
    /// An object as the pipeline schedule left it, lit by `lights` (its light list, resolved),
    /// seen by the render camera's `view` at `size`.
    #[allow(
        clippy::too_many_arguments,
        reason = "each is one fact about the object"
    )]
    pub fn new(
        shape: MeshShape,
        material: &'a Material,
        global: &GlobalTransform,
        bounds: &WorldBounds,
        lights: Vec<lighting::f64::Light>,
        view: &CameraView,
        size: UVec2,
    ) -> Self {
        let (centre, radius) = (
            bounds.aabb().center(),
            bounds.aabb().half_extents().length(),
        );
        let linear = global.affine.matrix3;
        Self {
            shape,
            scale: linear
                .x_axis
                .length()
                .max(linear.y_axis.length())
                .max(linear.z_axis.length()),
            centre,
            radius,
            mean_normal: (global.normal_matrix() * shape.mean_normal).normalize_or_zero(),
            material,
            eye: view.origin,
            lights,
            pixels: projected_pixels(
                centre,
                area_radius(&bounds.aabb()),
                &view.view_from_world,
                &view.clip_from_view,
                size,
            ),
        }
    }
}

/// The predicted error of each path (indexed by [`ShadingMode::index`]) for every object the render
/// camera sees, as the last run of the pipeline schedule left the World.
pub fn predictions(world: &mut World) -> Result<Vec<(Entity, [f64; 3])>, EngineError> {
    let view = crate::systems::render_view(world)?;
    let size = world.resource::<RenderTargetSize>().0;
    let mut objects = world.query::<(
        &MeshHandle,
        &GlobalTransform,
        &Material,
        &WorldBounds,
        &ObjectLights,
    )>();
    let (store, gathered) = (
        world.resource::<MeshStore>(),
        world.resource::<GatheredLights>(),
    );
    let mut out = Vec::new();
    for entity in view.visible {
        let Ok((mesh, global, material, bounds, lights)) = objects.get(world, entity) else {
            continue;
        };
        let Some(mesh) = store.get(*mesh) else {
            continue;
        };
        let situation = ObjectSituation::new(
            MeshShape::of(mesh),
            material,
            global,
            bounds,
            gathered.resolve(lights.0.as_deref()).copied().collect(),
            &view.view,
            size,
        );
        out.push((
            entity,
            ShadingMode::ALL.map(|m| predict_error(m, &situation)),
        ));
    }
    Ok(out)
}

/// The largest value over a colour's channels.
fn peak(v: glam::Vec3) -> f64 {
    v.max_element().max(0.0) as f64
}

/// Predicted largest interior error of `mode` against Phong, in linear colour per channel.
pub fn predict_error(mode: ShadingMode, object: &ObjectSituation<'_>) -> f64 {
    if mode == ShadingMode::Phong {
        return 0.0;
    }
    let material = object.material;
    let h = object.shape.max_edge * object.scale;
    let spread = object.shape.normal_spread;
    let to_eye = object.eye - object.centre;
    let eye_distance = (to_eye.length() - object.radius).max(h).max(1e-9);
    let (kd, ks) = (peak(material.kd), peak(material.ks));
    // The highlight turns with R (Phong, twice the normal) or with H (Blinn, once).
    let blinn = material.specular == SpecularModel::BlinnPhong;
    let n = material.shininess as f64;
    let mut error = 0.0;
    for light in &object.lights {
        let directional = light.kind == lighting::LightKind::Directional;
        let (to_light, light_distance, strength) = if directional {
            (-light.direction, f64::INFINITY, 1.0)
        } else {
            let offset = light.position - object.centre;
            let nearest = (offset.length() - object.radius).max(0.0);
            if nearest > light.range {
                continue;
            }
            (
                offset.normalize_or_zero(),
                nearest.max(1e-9),
                lighting::f64::attenuation(light.attenuation, nearest),
            )
        };
        let intensity = light.intensity.max_element().max(0.0) * strength;
        let (diffuse, specular) = (intensity * kd, intensity * ks);
        if diffuse + specular <= 0.0 {
            continue;
        }
        let across_light = (h / light_distance).min(std::f64::consts::PI);
        let across_eye = (h / eye_distance).min(std::f64::consts::PI);
        let normal_angle = spread + across_light;
        let lobe_angle = if blinn {
            spread + (across_light + across_eye) / 2.0
        } else {
            2.0 * spread + across_light + across_eye
        };
        // The object's angular radius seen from the light.
        let beta = if directional {
            0.0
        } else {
            (object.radius / (light_distance + object.radius))
                .min(1.0)
                .asin()
        };
        let terminator = object.mean_normal == DVec3::ZERO
            || (angle_between(object.mean_normal, to_light) - std::f64::consts::FRAC_PI_2).abs()
                <= object.shape.normal_cone + beta;
        // At the terminator a highlight seen against the light is cut off (backlighting).
        let cut_highlight = specular * (-to_light.dot(to_eye.normalize_or_zero())).max(0.0).powf(n);
        let mut e = match mode {
            ShadingMode::Gouraud => {
                diffuse * normal_angle * normal_angle / 6.0
                    + specular * (n * lobe_angle * lobe_angle / 6.0).min(1.0)
            }
            ShadingMode::Flat => {
                diffuse * (2.0 / 3.0 * normal_angle).min(1.0)
                    + specular
                        * ((n / std::f64::consts::E).sqrt() * 2.0 / 3.0 * lobe_angle).min(1.0)
            }
            ShadingMode::Phong => unreachable!("returned above"),
        };
        if terminator {
            e += diffuse * normal_angle / 4.0 + cut_highlight;
        }
        e += cone_error(mode, light, object, across_light, beta, diffuse + specular);
        error += e;
    }
    error
}

/// The error a spot or Warn light's cone and flaps add: the cos^α fall-off inside the cone is
/// a lobe like the highlight's; an edge crossing the object is a jump nothing interpolates.
fn cone_error(
    mode: ShadingMode,
    light: &lighting::f64::Light,
    object: &ObjectSituation<'_>,
    across_light: f64,
    beta: f64,
    amplitude: f64,
) -> f64 {
    let spot = light.kind == lighting::LightKind::Spot;
    let warn = light.kind == lighting::LightKind::Warn;
    if !spot && !warn {
        return 0.0;
    }
    let alpha = light.exponent.max(0.0);
    let falloff = match mode {
        ShadingMode::Gouraud => (alpha * across_light * across_light / 6.0).min(1.0),
        _ => ((alpha / std::f64::consts::E).sqrt() * 2.0 / 3.0 * across_light).min(1.0),
    };
    let mut edge = false;
    if light.cos_cutoff > -1.0 {
        let cutoff = light.cos_cutoff.clamp(-1.0, 1.0).acos();
        let centre_angle = angle_between(light.direction, object.centre - light.position);
        edge |= (centre_angle - cutoff).abs() <= beta;
    }
    if warn {
        // Light-space coordinates of the bounds' centre against each flap.
        let up = light.right.cross(light.direction);
        let local = object.centre - light.position;
        let coords = DVec3::new(
            local.dot(light.right),
            local.dot(up),
            local.dot(light.direction),
        );
        for axis in 0..3 {
            for bound in [light.flaps_min[axis], light.flaps_max[axis]] {
                edge |= bound.abs() < f64::MAX && (coords[axis] - bound).abs() <= object.radius;
            }
        }
    }
    amplitude * (falloff + if edge { 1.0 } else { 0.0 })
}

/// What each path costs on this adapter, measured on the adapter by `Renderer::calibrate_auto_shading` and kept in the World as a resource, indexed by
/// [`ShadingMode::index`]: nanoseconds per vertex and per fragment. The stage that lights (Phong's
/// fragments, Gouraud's and flat's vertices) is counted per light evaluation plus one (the
/// work that does not depend on the lights); the other stage per vertex or fragment.
#[derive(Resource, Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ShadingCosts {
    pub vertex_ns: [f64; 3],
    pub fragment_ns: [f64; 3],
}

impl ShadingCosts {
    /// Predicted GPU time (ns) of drawing `object` with `mode`, `lights` lights evaluated per
    /// shaded point.
    pub fn predict(&self, mode: ShadingMode, object: &ObjectSituation<'_>, two_sided: bool) -> f64 {
        let per_point = object.lights.len() as f64 + 1.0;
        let i = mode.index();
        let sides = if two_sided { 2.0 } else { 1.0 };
        let (vertex, fragment) = (self.vertex_ns[i], self.fragment_ns[i]);
        let vertices = object.shape.vertices as f64;
        // Flat draws unshared vertices, each lighting its face.
        let flat_vertices = 3.0 * object.shape.triangles as f64;
        match mode {
            ShadingMode::Phong => vertex * vertices + fragment * per_point * object.pixels,
            ShadingMode::Gouraud => {
                vertex * per_point * sides * vertices + fragment * object.pixels
            }
            ShadingMode::Flat => {
                vertex * per_point * sides * flat_vertices + fragment * object.pixels
            }
        }
    }
}

/// What the auto mode chose for one object.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Choice {
    pub mode: ShadingMode,
    pub predicted_error: f64,
}

/// The radius of a disc about as large as what a box's contents show: the root mean square of
/// its two largest half extents (a sphere's own radius for a sphere's box; the bounding sphere
/// of the box, √3 larger, would triple a sphere's pixels and favour the per-vertex paths).
fn area_radius(bounds: &crate::scene::Aabb) -> f64 {
    let mut h = bounds.half_extents().abs().to_array();
    h.sort_by(f64::total_cmp);
    ((h[1] * h[1] + h[2] * h[2]) / 2.0).sqrt()
}

/// How many pixels a disc of `radius` at `centre`, facing the camera, covers, about.
pub fn projected_pixels(
    centre: DVec3,
    radius: f64,
    view_from_world: &DMat4,
    clip_from_view: &DMat4,
    size: UVec2,
) -> f64 {
    let depth = -view_from_world.transform_point3(centre).z;
    let perspective = clip_from_view.w_axis.w == 0.0;
    let scale = clip_from_view.y_axis.y * size.y as f64 / 2.0;
    let radius_px = if perspective {
        if depth <= radius {
            // The eye is inside or next to the bounds: the object may fill the screen.
            return (size.x * size.y) as f64;
        }
        radius * scale / depth
    } else {
        radius * scale
    };
    (std::f64::consts::PI * radius_px * radius_px).min((size.x * size.y) as f64)
}

/// The cheapest path predicted within `budget`; Phong (the exact path) when none is.
pub fn choose(costs: &ShadingCosts, object: &ObjectSituation<'_>, budget: f64) -> Choice {
    let two_sided = object.material.two_sided;
    let mut best = Choice {
        mode: ShadingMode::Phong,
        predicted_error: 0.0,
    };
    let mut best_cost = costs.predict(ShadingMode::Phong, object, two_sided);
    for mode in [ShadingMode::Gouraud, ShadingMode::Flat] {
        let error = predict_error(mode, object);
        let cost = costs.predict(mode, object, two_sided);
        if error <= budget && cost < best_cost {
            best = Choice {
                mode,
                predicted_error: error,
            };
            best_cost = cost;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Projection;

    fn situation<'a>(
        shape: &MeshShape,
        material: &'a Material,
        lights: &[lighting::f64::Light],
    ) -> ObjectSituation<'a> {
        ObjectSituation {
            shape: *shape,
            scale: 1.0,
            centre: DVec3::ZERO,
            radius: 1.0,
            mean_normal: shape.mean_normal,
            material,
            eye: DVec3::new(0.0, 0.0, 5.0),
            lights: lights.to_vec(),
            pixels: 10_000.0,
        }
    }

    fn point_light(position: DVec3) -> lighting::f64::Light {
        lighting::f64::Light {
            position,
            ..Default::default()
        }
    }

    #[test]
    fn a_sphere_covers_about_its_disc_in_pixels() {
        // A unit sphere 4 units ahead, 60° vertical field of view, 720 pixels high: its
        // silhouette is a disc of radius f·r/√(d² − r²) with f = 360 / tan 30°.
        let camera = Projection::Perspective {
            fov_y: 60f64.to_radians(),
            near: 0.1,
            far: None,
        };
        let clip_from_view = camera.clip_from_view(16.0 / 9.0);
        let view_from_world = DMat4::IDENTITY;
        let bounds = crate::scene::Aabb {
            min: DVec3::new(-1.0, -1.0, -5.0),
            max: DVec3::new(1.0, 1.0, -3.0),
        };
        let pixels = projected_pixels(
            bounds.center(),
            area_radius(&bounds),
            &view_from_world,
            &clip_from_view,
            UVec2::new(1280, 720),
        );
        let f = 360.0 / 30f64.to_radians().tan();
        let silhouette = std::f64::consts::PI * (f / 15f64.sqrt()).powi(2);
        assert!(
            (pixels / silhouette - 1.0).abs() < 0.1,
            "{pixels} pixels for a silhouette of {silhouette}"
        );
    }

    #[test]
    fn mesh_shape_measures_edges_and_normal_spread() {
        let plane = MeshShape::of(&Mesh::plane(2.0, 1));
        assert!((plane.max_edge - 2.0 * 2f64.sqrt()).abs() < 1e-6);
        assert_eq!(plane.normal_spread, 0.0);
        assert_eq!(plane.normal_cone, 0.0);
        let sphere = MeshShape::of(&Mesh::uv_sphere(1.0, 32, 16));
        // Neighbouring normals of a 32-sector sphere differ by up to 2π/32 along a diagonal.
        assert!(sphere.normal_spread >= std::f64::consts::TAU / 32.0 - 1e-6);
        assert!(sphere.normal_spread < 0.5);
        assert_eq!(sphere.normal_cone, std::f64::consts::PI);
    }

    #[test]
    fn predicted_error_grows_with_shininess_and_falls_with_tessellation() {
        let lights = [point_light(DVec3::new(0.0, 3.0, 3.0))];
        let material = |n: f32| Material {
            shininess: n,
            ..Material::glossy(glam::Vec3::splat(0.6))
        };
        let coarse = MeshShape::of(&Mesh::uv_sphere(1.0, 16, 8));
        let fine = MeshShape::of(&Mesh::uv_sphere(1.0, 256, 128));
        let (m8, m512) = (material(8.0), material(512.0));
        let error = |shape, m, mode| predict_error(mode, &situation(shape, m, &lights));
        assert!(
            error(&fine, &m8, ShadingMode::Gouraud) < error(&coarse, &m8, ShadingMode::Gouraud)
        );
        assert!(
            error(&fine, &m8, ShadingMode::Gouraud) < error(&fine, &m512, ShadingMode::Gouraud)
        );
        assert!(error(&fine, &m8, ShadingMode::Gouraud) < error(&fine, &m8, ShadingMode::Flat));
        assert_eq!(error(&fine, &m8, ShadingMode::Phong), 0.0);
    }

    #[test]
    fn a_cone_edge_across_the_object_rules_out_interpolation() {
        let shape = MeshShape::of(&Mesh::uv_sphere(1.0, 256, 128));
        let material = Material::matte(glam::Vec3::splat(0.6));
        let spot = |cutoff_degrees: f64| lighting::f64::Light {
            kind: lighting::LightKind::Spot,
            position: DVec3::new(0.0, 10.0, 0.0),
            direction: DVec3::NEG_Y,
            cos_cutoff: cutoff_degrees.to_radians().cos(),
            exponent: 1.0,
            ..Default::default()
        };
        // The sphere (radius 1 at distance 10) spans about ±5.7° around the axis.
        let edge = [spot(3.0)];
        let wide = [spot(40.0)];
        let crossed = predict_error(ShadingMode::Gouraud, &situation(&shape, &material, &edge));
        let inside = predict_error(ShadingMode::Gouraud, &situation(&shape, &material, &wide));
        assert!(crossed > 0.3, "{crossed}");
        assert!(inside < crossed / 10.0, "{inside} vs {crossed}");
    }

    #[test]
    fn the_cheapest_path_within_budget_wins() {
        let shape = MeshShape::of(&Mesh::plane(2.0, 1));
        let material = Material::matte(glam::Vec3::splat(0.6));
        // A directional light on a plane: every path is exact but for the viewer's direction.
        let lights = [lighting::f64::Light {
            kind: lighting::LightKind::Directional,
            direction: DVec3::NEG_Y,
            ..Default::default()
        }];
        let mut object = situation(&shape, &material, &lights);
        object.eye = DVec3::new(0.0, 1e6, 0.0);
        object.mean_normal = DVec3::Y;
        let cheap_flat = ShadingCosts {
            vertex_ns: [1.0, 2.0, 2.0],
            fragment_ns: [1.0, 0.1, 0.1],
        };
        let choice = choose(&cheap_flat, &object, 2.0 / 255.0);
        assert_eq!(choice.mode, ShadingMode::Gouraud, "{choice:?}");
        // With expensive vertices, per-fragment lighting is the better buy.
        let costly_vertices = ShadingCosts {
            vertex_ns: [1.0, 1e9, 1e9],
            fragment_ns: [1.0, 0.9, 0.9],
        };
        assert_eq!(
            choose(&costly_vertices, &object, 2.0 / 255.0).mode,
            ShadingMode::Phong
        );
        // A point light close above the plane: only Phong is within budget.
        let near = [point_light(DVec3::new(0.0, 0.2, 0.0))];
        let object = ObjectSituation {
            lights: near.to_vec(),
            ..object
        };
        assert_eq!(
            choose(&cheap_flat, &object, 2.0 / 255.0).mode,
            ShadingMode::Phong
        );
    }
}
