//! Whitted's reflected and refracted rays, exactly: what a mirror or a piece of glass shows of
//! the objects around it (kr·I_r + kt·I_t), traced in f64 through a [`TriangleBvh`] of every
//! drawable triangle of the scene, and through analytic spheres where a test gives them.
//!
//! A ray leaves the surface the rasteriser shaded along R or T ([`crate::lighting::f64::bounce`])
//! and meets the nearest surface a renderer would draw there: a one-sided opaque surface seen
//! from behind is culled, as the GPU culls it, and the ray goes on; a surface with kt > 0 is
//! met from both sides (a ray inside glass leaves through the far side). At what it meets:
//!
//! - the local terms of the Phong model at the point, with its interpolated normal (turned to
//!   the ray where a two-sided surface is seen from behind), V = −direction, over every light
//!   of the frame, each shadow-casting light times its exact visibility;
//! - times the texture at its finest level (a ray has no footprint to pick a level from);
//! - plus the surface's own reflected and refracted terms, one level deeper;
//! - a transparent surface (opacity < 1) blended over what the ray meets past it, clamped as
//!   the GPU's blending is; an alpha-tested fragment cut out lets the ray through.
//!
//! A ray that meets nothing brings the clear colour back; at the scene's depth
//! ([`crate::scene::OpticsSettings::depth`]) a ray is no longer followed and brings black, as
//! does a branch weighing less than [`MIN_RAY_WEIGHT`] or one past the pixel's
//! [`MAX_RAYS_PER_PIXEL`] (so a pixel's work is bounded whatever the scene asks). Every
//! object's path at a secondary hit is the per-point model (Phong's): what the GPU's Gouraud
//! or flat objects look like in a mirror differs from it by their own interpolation error.

use std::cell::Cell;
use std::collections::HashMap;

use bevy_ecs::prelude::*;
use glam::{DVec2, DVec3, DVec4};

use crate::lighting;
use crate::limits::{MAX_RAYS_PER_PIXEL, MIN_RAY_WEIGHT};
use crate::reference::bvh::TriangleBvh;
use crate::reference::shadow::ShadowRays;
use crate::reference::shape::AnalyticShape;
use crate::scene::{
    AmbientLight, ClearColour, GatheredLights, GlobalTransform, Material, MeshHandle, MeshStore,
    NotShadowReceiver, OpticsSettings, TextureStore, WorldBounds,
};

/// What tracing reflected and refracted rays needs: every drawable triangle with what shading
/// it needs, and the analytic spheres.
pub struct SceneRays {
    bvh: TriangleBvh,
    triangles: Vec<TracedTriangle>,
    objects: Vec<TracedObject>,
    spheres: Vec<(AnalyticShape, Material)>,
    /// Per object entity, the index of its first triangle in `triangles`.
    first_triangle: HashMap<Entity, u32>,
    depth: u32,
    clear: DVec3,
}

/// A triangle's shading data in world space.
struct TracedTriangle {
    normals: [DVec3; 3],
    uvs: [DVec2; 3],
    /// The unit normal of the winding (counter-clockwise seen from the front).
    geometric: DVec3,
    object: u32,
}

struct TracedObject {
    entity: Entity,
    material: Material,
    receives_shadows: bool,
}

impl SceneRays {
    /// The scene's drawable objects, when some material shows its surroundings (kr or kt
    /// above 0); None otherwise, so a scene without mirrors or glass costs nothing.
    pub fn of(world: &mut World) -> Option<Self> {
        let mut materials = world.query::<&Material>();
        materials
            .iter(world)
            .any(|m| m.shows_surroundings() && m.validate().is_ok())
            .then(|| Self::build(world))
    }

    /// Every drawable object of `world` (after the pipeline schedule ran), mirrors or not.
    pub fn build(world: &mut World) -> Self {
        let mut query = world.query::<(
            Entity,
            &MeshHandle,
            &GlobalTransform,
            &Material,
            &WorldBounds,
            Has<NotShadowReceiver>,
        )>();
        let store = world.resource::<MeshStore>();
        let mut corners = Vec::new();
        let mut triangles = Vec::new();
        let mut objects = Vec::new();
        let mut first_triangle = HashMap::new();
        for (entity, mesh, global, material, bounds, not_receiver) in query.iter(world) {
            let aabb = bounds.aabb();
            let drawable = global.valid
                && material.validate().is_ok()
                && aabb.min.is_finite()
                && aabb.max.is_finite();
            let Some(mesh) = store.get(*mesh).filter(|_| drawable) else {
                continue;
            };
            let object = objects.len() as u32;
            first_triangle.insert(entity, triangles.len() as u32);
            objects.push(TracedObject {
                entity,
                material: *material,
                receives_shadows: !not_receiver,
            });
            let normal_matrix = global.normal_matrix();
            let positions: Vec<DVec3> = (mesh.positions.iter())
                .map(|p| global.affine.transform_point3(p.as_dvec3()))
                .collect();
            let normals: Vec<DVec3> = (mesh.normals.iter())
                .map(|n| lighting::f64::safe_normalize(normal_matrix * n.as_dvec3()))
                .collect();
            for tri in mesh.indices.chunks_exact(3) {
                let [a, b, c] = [0, 1, 2].map(|k| tri[k] as usize);
                let world = [positions[a], positions[b], positions[c]];
                corners.push(world);
                let uv = |i: usize| DVec2::new(mesh.uvs[i][0] as f64, mesh.uvs[i][1] as f64);
                triangles.push(TracedTriangle {
                    normals: [normals[a], normals[b], normals[c]],
                    uvs: [uv(a), uv(b), uv(c)],
                    geometric: (world[1] - world[0])
                        .cross(world[2] - world[0])
                        .normalize_or_zero(),
                    object,
                });
            }
        }
        let depth = world
            .get_resource::<OpticsSettings>()
            .copied()
            .unwrap_or_default()
            .depth;
        Self {
            bvh: TriangleBvh::new(corners),
            triangles,
            objects,
            spheres: Vec::new(),
            first_triangle,
            depth,
            clear: world.resource::<ClearColour>().0.as_dvec3(),
        }
    }

    /// Adds an analytic sphere (or another shape) with its material.
    pub fn add_shape(&mut self, shape: AnalyticShape, material: Material) {
        self.spheres.push((shape, material));
    }

    /// How many triangles the rays are traced against.
    pub fn triangles(&self) -> usize {
        self.bvh.len()
    }

    /// Which traced surface triangle `t` (its index in the mesh's index list) of `entity`
    /// is: the surface a ray leaving it must not meet again at once.
    pub(crate) fn triangle_of(&self, entity: Entity, t: u32) -> SurfaceId {
        self.first_triangle
            .get(&entity)
            .map_or(SurfaceId::Nothing, |first| SurfaceId::Triangle(first + t))
    }

    /// The last shape added ([`SceneRays::add_shape`]).
    pub(crate) fn last_shape(&self) -> SurfaceId {
        self.spheres
            .len()
            .checked_sub(1)
            .map_or(SurfaceId::Nothing, SurfaceId::Shape)
    }

    /// w_r·I_r and w_t·I_t at a surface the rasteriser shaded, seen along the unit
    /// `to_viewer` V. Zero for both where the material shows nothing of its surroundings.
    pub(crate) fn surroundings(
        &self,
        context: &SceneLighting<'_>,
        textures: &TextureStore,
        point: &SurfacePoint,
        to_viewer: DVec3,
        material: &Material,
    ) -> [DVec3; 2] {
        if !material.shows_surroundings() {
            return [DVec3::ZERO; 2];
        }
        let tracer = Tracer::new(self, context, textures);
        tracer.bounced(point, to_viewer, material, self.depth, 1.0)
    }
}

/// What shading a traced hit needs of the frame: the eye (it scales the shadow rays' step),
/// the ambient light, every gathered light and the exact shadows.
pub(crate) struct SceneLighting<'a> {
    pub eye: DVec3,
    pub ambient: DVec3,
    pub lights: &'a [lighting::f64::Light],
    pub shadows: Option<&'a ShadowRays>,
}

impl<'a> SceneLighting<'a> {
    fn new(
        world: &World,
        eye: DVec3,
        lights: &'a [lighting::f64::Light],
        shadows: Option<&'a ShadowRays>,
    ) -> Self {
        Self {
            eye,
            ambient: world.resource::<AmbientLight>().0.as_dvec3(),
            lights,
            shadows,
        }
    }
}

/// The frame's gathered lights and exact shadows, after the pipeline schedule ran.
fn lights_of(world: &mut World) -> (Vec<lighting::f64::Light>, Option<ShadowRays>) {
    let lights = world.resource::<GatheredLights>().lights.clone();
    (lights, ShadowRays::of(world))
}

/// Which surface a ray met, or leaves: a traced triangle, an analytic shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum SurfaceId {
    Triangle(u32),
    Shape(usize),
    /// A ray that leaves no surface (a probe's first ray).
    Nothing,
}

/// A point on a surface, as a bounce needs it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SurfacePoint {
    pub position: DVec3,
    /// The mesh's interpolated (or the face's, or the exact) normal, not turned to the
    /// viewer: which side it points to says whether a ray enters or leaves.
    pub normal: DVec3,
    /// The surface's own unit normal (a triangle's winding, either way round; a sphere's
    /// exact normal).
    pub geometric: DVec3,
    pub surface: SurfaceId,
}

impl SurfacePoint {
    /// The normal a bounce seen along `to_viewer` uses: the mesh's, unless it and the
    /// surface's own put the viewer on different sides (near a smooth mesh's silhouette,
    /// where the interpolated normal turns away from a face the camera sees), where the
    /// surface's own, turned to agree with the mesh's, decides: a mirror there does not
    /// reflect into itself, and glass is entered where it is seen from outside.
    pub fn bounce_normal(&self, to_viewer: DVec3) -> DVec3 {
        if self.geometric == DVec3::ZERO {
            return self.normal;
        }
        let outward = if self.geometric.dot(self.normal) < 0.0 {
            -self.geometric
        } else {
            self.geometric
        };
        if (self.normal.dot(to_viewer) >= 0.0) == (outward.dot(to_viewer) >= 0.0) {
            self.normal
        } else {
            outward
        }
    }
}

/// One pixel's tracing: the rays, the lights and the textures, and the rays left to follow
/// ([`MAX_RAYS_PER_PIXEL`]).
struct Tracer<'a> {
    rays: &'a SceneRays,
    context: &'a SceneLighting<'a>,
    textures: &'a TextureStore,
    budget: Cell<u32>,
}

impl<'a> Tracer<'a> {
    fn new(
        rays: &'a SceneRays,
        context: &'a SceneLighting<'a>,
        textures: &'a TextureStore,
    ) -> Self {
        Self {
            rays,
            context,
            textures,
            budget: Cell::new(MAX_RAYS_PER_PIXEL),
        }
    }

    /// Takes one ray from the budget; false when it is spent.
    fn spend(&self) -> bool {
        let left = self.budget.get();
        self.budget.set(left.saturating_sub(1));
        left > 0
    }

    /// The two terms at a surface with `remaining` bounces left to follow, on a branch that
    /// weighs `carried` so far.
    fn bounced(
        &self,
        point: &SurfacePoint,
        to_viewer: DVec3,
        material: &Material,
        remaining: u32,
        carried: f64,
    ) -> [DVec3; 2] {
        let bounce = material.bounce(point.bounce_normal(to_viewer), to_viewer);
        let follow = |weight: f64, direction: DVec3| {
            let carried = carried * weight;
            // A ray at the depth brings black without being traced: it costs no budget.
            if remaining == 0
                || carried < MIN_RAY_WEIGHT
                || direction == DVec3::ZERO
                || !self.spend()
            {
                return DVec3::ZERO;
            }
            weight * self.radiance(point.position, point.surface, direction, remaining, carried)
        };
        [
            follow(bounce.reflect_weight, bounce.reflected),
            follow(bounce.refract_weight, bounce.refracted),
        ]
    }

    /// The light arriving at `from` (on surface `leaving`) along unit `direction` (I_r or
    /// I_t), with `remaining` bounces left (0 brings black), on a branch weighing `carried`.
    fn radiance(
        &self,
        from: DVec3,
        leaving: SurfaceId,
        direction: DVec3,
        remaining: u32,
        carried: f64,
    ) -> DVec3 {
        let context = self.context;
        if remaining == 0 {
            return DVec3::ZERO;
        }
        let (mut origin, mut leaving) = (from, leaving);
        // Surfaces the ray passes through (cut out by the alpha test) are not bounces; each
        // pass moves past one surface, so the loop ends by the number of surfaces on the ray.
        loop {
            let Some(hit) = self.rays.nearest(origin, direction, leaving) else {
                return self.rays.clear;
            };
            let v = -direction;
            let m = &hit.material;
            let texel = match m.texture.and_then(|h| self.textures.get(h)) {
                Some(texture) => texture.sample(hit.uv, 0.0),
                None => DVec4::ONE,
            };
            let alpha = m.opacity as f64 * texel.w;
            if m.alpha_cutoff.is_some_and(|cutoff| alpha < cutoff as f64) {
                (origin, leaving) = (hit.point.position, hit.point.surface);
                continue;
            }
            let front = hit.geometric.dot(v) >= 0.0;
            let lit_normal = if front || !m.two_sided {
                hit.point.normal
            } else {
                -hit.point.normal
            };
            let p = hit.point.position;
            let surface = m.surface_at(p, lit_normal, v);
            let (diffuse, specular) = lighting::f64::illuminate_split_visible(
                context.ambient,
                context.lights,
                &surface,
                |k| match (context.shadows, hit.receives_shadows) {
                    (Some(rays), true) if rays.casts(k) => {
                        rays.visibility(&context.lights[k], p, hit.geometric, context.eye)
                    }
                    _ => 1.0,
                },
            );
            let mut lit = diffuse * texel.truncate() + specular;
            if m.shows_surroundings() {
                let [r, t] = self.bounced(&hit.point, v, m, remaining - 1, carried);
                lit += r + t;
            }
            if !m.is_transparent() {
                return lit;
            }
            let behind = self.radiance(p, hit.point.surface, direction, remaining, carried);
            return lit.clamp(DVec3::ZERO, DVec3::ONE) * alpha + behind * (1.0 - alpha);
        }
    }
}

/// Where a ray meets a surface.
struct Hit {
    point: SurfacePoint,
    /// The unit normal of the winding; the exact normal for a sphere.
    geometric: DVec3,
    uv: DVec2,
    material: Material,
    receives_shadows: bool,
}

impl SceneRays {
    /// The nearest surface along the ray from `origin` on surface `leaving` that a renderer
    /// would draw there (see the module docs). The ray starts at the point itself, not
    /// stepped off it: the surface it leaves is skipped by name, and others only count past
    /// [`ray_start`] (a neighbour sharing the edge the point lies on).
    fn nearest(&self, origin: DVec3, direction: DVec3, leaving: SurfaceId) -> Option<Hit> {
        self.nearest_except(origin, direction, leaving, None)
    }

    /// [`SceneRays::nearest`] passing through every surface of `skip`.
    fn nearest_except(
        &self,
        origin: DVec3,
        direction: DVec3,
        leaving: SurfaceId,
        skip: Option<Entity>,
    ) -> Option<Hit> {
        let drawn = |material: &Material, geometric: DVec3| {
            material.two_sided || material.kt > 0.0 || geometric.dot(direction) <= 0.0
        };
        let t_min = ray_start(origin);
        let triangle = self
            .bvh
            .closest_hit(origin, direction, t_min, f64::INFINITY, |i, _| {
                let t = &self.triangles[i as usize];
                let object = &self.objects[t.object as usize];
                leaving != SurfaceId::Triangle(i)
                    && Some(object.entity) != skip
                    && drawn(&object.material, t.geometric)
            });
        let mut best = triangle.map(|hit| {
            let t = &self.triangles[hit.triangle as usize];
            let object = &self.objects[t.object as usize];
            let w = hit.barycentric;
            let normal = t.normals[0] * w[0] + t.normals[1] * w[1] + t.normals[2] * w[2];
            let normal = match lighting::f64::safe_normalize(normal) {
                n if n == DVec3::ZERO => t.geometric,
                n => n,
            };
            let point = SurfacePoint {
                position: origin + direction * hit.t,
                normal,
                geometric: t.geometric,
                surface: SurfaceId::Triangle(hit.triangle),
            };
            (
                hit.t,
                Hit {
                    point,
                    geometric: t.geometric,
                    uv: t.uvs[0] * w[0] + t.uvs[1] * w[1] + t.uvs[2] * w[2],
                    material: object.material,
                    receives_shadows: object.receives_shadows,
                },
            )
        });
        for (index, (shape, material)) in self.spheres.iter().enumerate() {
            // Leaving a sphere, its root at the origin is skipped by t_min.
            let Some((t, position, normal)) = shape.hit_after(origin, direction, t_min) else {
                continue;
            };
            if best.as_ref().is_none_or(|(best_t, _)| t < *best_t) && drawn(material, normal) {
                let point = SurfacePoint {
                    position,
                    normal,
                    geometric: normal,
                    surface: SurfaceId::Shape(index),
                };
                best = Some((
                    t,
                    Hit {
                        point,
                        geometric: normal,
                        uv: DVec2::ZERO,
                        material: *material,
                        receives_shadows: true,
                    },
                ));
            }
        }
        best.map(|(_, hit)| hit)
    }
}

impl SceneRays {
    /// What surface `surface` belongs to.
    fn seen_of(&self, surface: SurfaceId) -> Seen {
        match surface {
            SurfaceId::Triangle(i) => {
                let object = self.triangles[i as usize].object as usize;
                Seen::Object(self.objects[object].entity)
            }
            SurfaceId::Shape(i) => Seen::Shape(i),
            SurfaceId::Nothing => Seen::Background,
        }
    }

    /// The object a ray leaving `surface` of `entity` at `origin` along `direction` shows:
    /// the first surface it meets of another object (or the background), following the
    /// stronger branch through `entity`'s own surfaces (a glass solid's far side).
    pub(crate) fn seen_leaving(
        &self,
        origin: DVec3,
        surface: SurfaceId,
        direction: DVec3,
        entity: Entity,
    ) -> Seen {
        let (mut from, mut leaving, mut direction) = (origin, surface, direction);
        for _ in 0..=self.depth.max(1) {
            let Some(hit) = self.nearest(from, direction, leaving) else {
                return Seen::Background;
            };
            let seen = self.seen_of(hit.point.surface);
            if seen != Seen::Object(entity) {
                return seen;
            }
            let b = (hit.material).bounce(hit.point.bounce_normal(-direction), -direction);
            let refracts = b.refracted != DVec3::ZERO && b.refract_weight >= b.reflect_weight;
            direction = if refracts { b.refracted } else { b.reflected };
            (from, leaving) = (hit.point.position, hit.point.surface);
        }
        Seen::Object(entity)
    }

    /// The object a ray from `origin` along `direction` meets first, passing through
    /// `skip`'s surfaces (a probe's own object, which its cube leaves out).
    pub(crate) fn seen_from(&self, origin: DVec3, direction: DVec3, skip: Entity) -> Seen {
        self.nearest_except(origin, direction, SurfaceId::Nothing, Some(skip))
            .map_or(Seen::Background, |hit| self.seen_of(hit.point.surface))
    }
}

/// What a mirror or glass pixel shows along its stronger branch: the object there, by the
/// exact rays or by a GPU approximation ([`crate::reference::approximations`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Seen {
    /// Not a mirror or glass pixel, or the approximation shows nothing there (an object
    /// past the probes' number: its own terms only).
    #[default]
    Nothing,
    /// The clear colour: the ray meets nothing.
    Background,
    Object(Entity),
    /// An analytic shape a test added (its index).
    Shape(usize),
}

/// The least distance at which a ray leaving a surface at `p` may meet another: above the
/// rounding of coordinates of `p`'s size (a relative 1e-16 per operation, a few dozen
/// operations from the mesh to the hit), and far below any gap a scene models.
fn ray_start(p: DVec3) -> f64 {
    1e-10 * p.abs().max_element().max(1.0)
}

/// What one ray brings back ([`probe_rays`]).
#[derive(Clone, Debug, PartialEq)]
pub struct RayProbe {
    /// The light arriving along the ray, as a camera ray's: the surface it meets counts as
    /// the first, and [`crate::scene::OpticsSettings::depth`] more are followed.
    pub radiance: DVec3,
    /// The ray's stronger branch at each mirror or glass surface (refracted where it weighs
    /// at least as much as the reflected), from the first surface on: where each turn is.
    pub path: Vec<PathStep>,
    /// The direction the path leaves the scene in, where it meets nothing more.
    pub escapes: Option<DVec3>,
}

/// One turn of a probed ray's path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathStep {
    pub point: DVec3,
    /// The unit direction it goes on in.
    pub direction: DVec3,
    /// Reflected (a mirror, or total internal reflection) rather than refracted.
    pub reflected: bool,
    /// The weights of the two branches there (w_r, w_t).
    pub weights: [f64; 2],
}

/// Traces `rays` (origin, direction) through `world` after the pipeline schedule ran, with
/// the analytic `shapes` added to its meshes: what the inspector draws and what the
/// hand-computed tests check. Needs a camera (its eye scales the step off each surface).
pub fn probe_rays(
    world: &mut World,
    rays: &[(DVec3, DVec3)],
    shapes: &[(AnalyticShape, Material)],
) -> Result<Vec<RayProbe>, crate::error::EngineError> {
    crate::systems::run_pipeline(world);
    let crate::systems::RenderView { view, .. } = crate::systems::render_view(world)?;
    let (lights, shadows) = lights_of(world);
    let mut scene = SceneRays::build(world);
    for (shape, material) in shapes {
        scene.add_shape(*shape, *material);
    }
    let context = SceneLighting::new(world, view.origin, &lights, shadows.as_ref());
    let textures = world.resource::<TextureStore>();
    Ok(rays
        .iter()
        .map(|&(origin, direction)| {
            let direction = lighting::f64::safe_normalize(direction);
            let tracer = Tracer::new(&scene, &context, textures);
            let radiance =
                tracer.radiance(origin, SurfaceId::Nothing, direction, scene.depth + 1, 1.0);
            let (path, escapes) =
                scene.path(origin, SurfaceId::Nothing, direction, scene.depth + 1);
            RayProbe {
                radiance,
                path,
                escapes,
            }
        })
        .collect())
}

impl SceneRays {
    /// The stronger branch of a ray from `origin` on `leaving`, surface after surface, over
    /// at most `surfaces` surfaces.
    fn path(
        &self,
        origin: DVec3,
        leaving: SurfaceId,
        direction: DVec3,
        surfaces: u32,
    ) -> (Vec<PathStep>, Option<DVec3>) {
        let mut path = Vec::new();
        let (mut from, mut leaving, mut direction) = (origin, leaving, direction);
        for _ in 0..surfaces {
            let Some(hit) = self.nearest(from, direction, leaving) else {
                return (path, Some(direction));
            };
            if !hit.material.shows_surroundings() {
                return (path, None);
            }
            let b = (hit.material).bounce(hit.point.bounce_normal(-direction), -direction);
            let refracts = b.refracted != DVec3::ZERO && b.refract_weight >= b.reflect_weight;
            direction = if refracts { b.refracted } else { b.reflected };
            path.push(PathStep {
                point: hit.point.position,
                direction,
                reflected: !refracts,
                weights: [b.reflect_weight, b.refract_weight],
            });
            (from, leaving) = (hit.point.position, hit.point.surface);
        }
        (path, None)
    }
}

/// What a mirror or glass surface shows at one point, term by term: the inspector's readout.
#[derive(Clone, Debug)]
pub struct SurroundingsAt {
    /// The two directions and their weights.
    pub bounce: lighting::f64::Bounce,
    /// w_r·I_r and w_t·I_t.
    pub terms: [DVec3; 2],
    /// Where the reflected and the refracted ray go on (their stronger branches), and the
    /// direction each leaves the scene in, if it does.
    pub paths: [(Vec<PathStep>, Option<DVec3>); 2],
}

/// [`SurroundingsAt`] at `position` on triangle `triangle` (its index in the mesh's index
/// list) of `entity`, whose mesh normal there is `normal` (not turned to the viewer) and
/// whose own normal is `geometric_normal`, seen along `to_viewer`; None where the material
/// shows nothing of its surroundings. Runs after the pipeline schedule (a camera is needed).
pub fn surroundings_at(
    world: &mut World,
    (entity, triangle): (Entity, u32),
    position: DVec3,
    (normal, geometric_normal): (DVec3, DVec3),
    to_viewer: DVec3,
    material: &Material,
) -> Option<SurroundingsAt> {
    if !material.shows_surroundings() {
        return None;
    }
    let crate::systems::RenderView { view, .. } = crate::systems::render_view(world).ok()?;
    let (lights, shadows) = lights_of(world);
    let scene = SceneRays::build(world);
    let context = SceneLighting::new(world, view.origin, &lights, shadows.as_ref());
    let point = SurfacePoint {
        position,
        normal,
        geometric: geometric_normal,
        surface: scene.triangle_of(entity, triangle),
    };
    let textures = world.resource::<TextureStore>();
    let terms = scene.surroundings(&context, textures, &point, to_viewer, material);
    let bounce = material.bounce(point.bounce_normal(to_viewer), to_viewer);
    let path = |weight: f64, direction: DVec3| {
        if weight > 0.0 && direction != DVec3::ZERO {
            scene.path(position, point.surface, direction, scene.depth)
        } else {
            (Vec::new(), None)
        }
    };
    Some(SurroundingsAt {
        bounce,
        terms,
        paths: [
            path(bounce.reflect_weight, bounce.reflected),
            path(bounce.refract_weight, bounce.refracted),
        ],
    })
}
