//! The CPU reference renderer in f64: the oracle the GPU paths are measured against.
//!
//! It renders the same World as the GPU, after the same systems (the pipeline schedule): the
//! same draw list, item for item and in the same order. From there it goes through the whole
//! classical pipeline by itself, in f64:
//!
//! 1. world and view transforms of every vertex ([`crate::scene::GlobalTransform`], the
//!    camera's matrices);
//! 2. clipping of every triangle against the six clip planes in homogeneous coordinates,
//!    before the divide ([`clip`]);
//! 3. perspective divide and viewport;
//! 4. rasterisation at pixel centres with the top-left fill rule and a reverse-Z depth buffer
//!    ([`raster`]), with perspective-correct interpolation;
//! 5. flat, Gouraud or Phong shading through [`crate::lighting::f64`], the same model the WGSL
//!    mirrors, with the same light lists, face culling, two-sided lighting, trilinear texture
//!    sampling and back-to-front blending of transparent objects as the GPU.
//!
//! Rows are split into bands rendered on separate threads; every pixel sees the triangles in
//! the same order whatever the band, so the result is the same for any number of threads.

pub mod analytic;
pub mod bvh;
pub mod clip;
pub mod overdraw;
pub mod raster;
pub mod shadow;

use bevy_ecs::prelude::*;
use glam::{DMat3, DMat4, DVec3, DVec4, UVec2};

use crate::error::EngineError;
use crate::lighting::{self, ShadingMode};
use crate::limits::MAX_SUPERSAMPLING_GRID;
use crate::scene::{
    AmbientLight, Camera, CameraView, ClearColour, Cull, DrawList, DrawnItem, GatheredLights,
    Material, MeshHandle, MeshStore, RenderTargetSize, TextureStore,
};
use crate::systems::{RenderView, render_view, run_pipeline};

/// A rendered frame in linear f64, with what covered each pixel.
#[derive(Clone, Debug)]
pub struct ReferenceImage {
    pub width: u32,
    pub height: u32,
    /// Linear RGB, clamped to [0, 1] as the GPU's output stage clamps; the clear colour where
    /// nothing was drawn.
    pub colour: Vec<DVec3>,
    /// The lit colour before clamping (the clear colour where nothing was drawn).
    pub unclamped: Vec<DVec3>,
    /// Reverse-Z depth: 0 where nothing was drawn.
    pub depth: Vec<f64>,
    /// Which surface covers each pixel, [`NO_OBJECT`] where none does. A surface is a piece
    /// of one object across which shading is continuous: a connected set of triangles sharing
    /// vertices (a sphere is one surface, a cube six), or a single face under flat shading.
    /// Pixels next to a change of surface are silhouette or crease pixels, whose coverage
    /// hangs on sub-pixel snapping; the metrics count them apart.
    /// Where transparent surfaces cover an opaque one, the id stands for the pile (an edge
    /// seen through glass is an edge too).
    pub object: Vec<u32>,
    /// The draw list's items in the order they were rasterised.
    pub drawn: Vec<DrawnItem>,
    /// With shadows: per pixel, the exact visibility of the frame's first four
    /// shadow-casting lights at its opaque surface (the GPU's `render_visibility` channels);
    /// NaN where the light cannot reach it (outside its range, cone or flaps) or nothing
    /// opaque is drawn. Empty when no light casts shadows.
    pub visibility: Vec<[f64; 4]>,
    /// Per pixel, bit k: light k's visibility counts in the shadow figures there (its term is
    /// not negligible: N·L at least [`shadow::MIN_COMPARED_N_DOT_L`]). Where it does not, the
    /// visibility still places the exact shadow edge (a terminator band's edge lies in it).
    pub visibility_compared: Vec<u8>,
}

/// The object id of an uncovered pixel.
pub const NO_OBJECT: u32 = u32::MAX;

impl ReferenceImage {
    /// The picture as the GPU's Rgba8UnormSrgb target would hold it (rounded to nearest).
    pub fn to_srgb8(&self) -> image::RgbaImage {
        crate::colour::encode_srgb8(&self.colour, self.width, self.height)
    }

    /// A `size` image showing only `clear`, nothing drawn yet.
    pub fn blank(size: UVec2, clear: DVec3) -> Self {
        let n = (size.x * size.y) as usize;
        Self {
            width: size.x,
            height: size.y,
            colour: vec![clear; n],
            unclamped: vec![clear; n],
            depth: vec![0.0; n],
            object: vec![NO_OBJECT; n],
            drawn: Vec::new(),
            visibility: vec![[f64::NAN; 4]; n],
            visibility_compared: vec![0; n],
        }
    }

    pub fn index(&self, x: u32, y: u32) -> usize {
        (y * self.width + x) as usize
    }
}

/// One draw-list item, in the form the rasteriser's setup reads.
struct RefDraw {
    entity: Entity,
    mesh: MeshHandle,
    mode: ShadingMode,
    world_from_local: DMat4,
    normal_matrix: DMat3,
    material: Material,
    /// The lights this object evaluates (its light list, as on the GPU).
    lights: DrawLights,
    cull: Cull,
}

/// An object's lights as its shading reads them: the lights, their indices among the
/// gathered lights, and the shadow slots.
#[derive(Clone, Debug, Default)]
pub(crate) struct DrawLights {
    pub lights: Vec<lighting::f64::Light>,
    pub ids: Vec<u16>,
    /// Whether shadows fall on the object.
    pub receives: bool,
    /// The places in `lights` of the first two shadow-casting ones: the Gouraud and flat
    /// paths apply their visibility per fragment, as the GPU's do (`ObjectRaw::flags.w`).
    pub slots: [Option<usize>; 2],
}

/// What shading needs about the camera and the lights.
pub(crate) struct ShadingContext {
    pub eye: DVec3,
    /// Some(forward) for an orthographic camera: V is then −forward everywhere.
    pub orthographic_forward: Option<DVec3>,
    pub ambient: DVec3,
    pub lights: Vec<lighting::f64::Light>,
    /// The casters, when some light casts shadows.
    pub shadows: Option<shadow::ShadowRays>,
}

impl ShadingContext {
    /// The context of `camera` (after the pipeline schedule ran): its position and viewing
    /// direction, the ambient light and the gathered lights.
    pub(crate) fn for_camera(world: &World, camera: &Camera, view: &CameraView) -> Self {
        let forward = view
            .view_from_world
            .inverse()
            .transform_vector3(DVec3::NEG_Z)
            .normalize_or_zero();
        Self {
            eye: view.origin,
            orthographic_forward: camera.projection.is_orthographic().then_some(forward),
            ambient: world.resource::<AmbientLight>().0.as_dvec3(),
            lights: world.resource::<GatheredLights>().lights.clone(),
            shadows: None,
        }
    }

    /// Whether light `id` (among the gathered lights) casts shadows.
    fn casts(&self, id: u16) -> bool {
        self.shadows.as_ref().is_some_and(|s| s.casts(id as usize))
    }

    /// S of `light` at `p` (1 without shadows).
    pub fn visibility(
        &self,
        light: &lighting::f64::Light,
        p: DVec3,
        geometric_normal: DVec3,
    ) -> f64 {
        match &self.shadows {
            Some(rays) => rays.visibility(light, p, geometric_normal, self.eye),
            None => 1.0,
        }
    }

    /// (ambient + diffuse, specular) at `p` over the object's lights, each shadow-casting
    /// light's term times its exact visibility at `p`: the Phong path's fragment.
    pub(crate) fn shade_visible(
        &self,
        p: DVec3,
        n: DVec3,
        geometric_normal: DVec3,
        m: &Material,
        lights: &DrawLights,
    ) -> (DVec3, DVec3) {
        let surface = m.surface_at(p, n, self.to_viewer(p));
        lighting::f64::illuminate_split_visible(self.ambient, &lights.lights, &surface, |k| {
            if lights.receives && self.casts(lights.ids[k]) {
                self.visibility(&lights.lights[k], p, geometric_normal)
            } else {
                1.0
            }
        })
    }

    /// The lit terms at `p` as the Gouraud and flat paths carry them: the base (ambient, the
    /// unshadowed lights, and shadow-casting lights past the two slots with their
    /// visibility at `p`), then the two slot lights' terms without their visibility, which
    /// is applied per fragment.
    pub(crate) fn shade_parts(
        &self,
        p: DVec3,
        n: DVec3,
        geometric_normal: DVec3,
        m: &Material,
        lights: &DrawLights,
    ) -> [(DVec3, DVec3); 3] {
        let surface = m.surface_at(p, n, self.to_viewer(p));
        let mut parts = [
            (self.ambient * surface.ka, DVec3::ZERO),
            Default::default(),
            Default::default(),
        ];
        for (k, light) in lights.lights.iter().enumerate() {
            let (d, s) = lighting::f64::light_terms(light, &surface);
            if let Some(slot) = lights.slots.iter().position(|&slot| slot == Some(k)) {
                parts[slot + 1] = (d, s);
                continue;
            }
            let v = if lights.receives
                && self.casts(lights.ids[k])
                && (d != DVec3::ZERO || s != DVec3::ZERO)
            {
                self.visibility(light, p, geometric_normal)
            } else {
                1.0
            };
            parts[0].0 += d * v;
            parts[0].1 += s * v;
        }
        parts
    }

    pub fn to_viewer(&self, p: DVec3) -> DVec3 {
        match self.orthographic_forward {
            Some(forward) => -forward,
            None => lighting::f64::safe_normalize(self.eye - p),
        }
    }

    /// (ambient + diffuse, specular) at `p` with normal `n`, over `lights`.
    pub fn shade_split(
        &self,
        p: DVec3,
        n: DVec3,
        m: &Material,
        lights: &[lighting::f64::Light],
    ) -> (DVec3, DVec3) {
        let surface = m.surface_at(p, n, self.to_viewer(p));
        lighting::f64::illuminate_split(self.ambient, lights, &surface)
    }

    /// The whole lit colour at `p` over every light of the frame, untextured.
    pub fn shade(&self, p: DVec3, n: DVec3, m: &Material) -> DVec3 {
        let (d, s) = self.shade_split(p, n, m, &self.lights);
        d + s
    }
}

/// Runs the pipeline schedule on `world` and renders its active camera at `size` on the CPU,
/// on as many threads as the machine has.
pub fn render_reference(world: &mut World, size: UVec2) -> Result<ReferenceImage, EngineError> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    render_reference_on(world, size, threads)
}

/// [`render_reference`] on `threads` threads; the image does not depend on the number.
pub fn render_reference_on(
    world: &mut World,
    size: UVec2,
    threads: usize,
) -> Result<ReferenceImage, EngineError> {
    render_reference_with(world, size, threads, 1)
}

/// [`render_reference`] with `grid` × `grid` samples per pixel, box-filtered in linear colour:
/// the anti-aliased picture MSAA approximates, each triangle shaded once per pixel at its
/// centre as MSAA shades (see [`raster`]). `grid = 1` is [`render_reference`] itself. What the
/// edge figures compare with ([`crate::metrics::compare_edges`]).
pub fn render_reference_supersampled(
    world: &mut World,
    size: UVec2,
    grid: u32,
) -> Result<ReferenceImage, EngineError> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    render_reference_with(world, size, threads, grid)
}

fn render_reference_with(
    world: &mut World,
    size: UVec2,
    threads: usize,
    grid: u32,
) -> Result<ReferenceImage, EngineError> {
    if size.x == 0 || size.y == 0 || size.x > 16_384 || size.y > 16_384 {
        return Err(EngineError::InvalidSize {
            width: size.x,
            height: size.y,
            max: 16_384,
        });
    }
    if !(1..=MAX_SUPERSAMPLING_GRID).contains(&grid) {
        return Err(EngineError::Unsupported(format!(
            "the reference takes 1 to {MAX_SUPERSAMPLING_GRID} samples per pixel side, not {grid}"
        )));
    }
    world.insert_resource(RenderTargetSize(size));
    run_pipeline(world);

    let RenderView { camera, view, .. } = render_view(world)?;
    let mut context = ShadingContext::for_camera(world, &camera, &view);
    context.shadows = shadow::ShadowRays::of(world);
    let clear = world.resource::<ClearColour>().0.as_dvec3();
    // The frame's draw list, in its order: the GPU draws the same items the same way.
    let list = world.resource::<DrawList>();
    if list.auto_uncalibrated > 0 {
        return Err(EngineError::AutoShadingNotCalibrated {
            objects: list.auto_uncalibrated,
        });
    }
    let gathered = world.resource::<GatheredLights>();
    let draws: Vec<RefDraw> = list
        .items
        .iter()
        .map(|item| {
            let ids: Vec<u16> = match list.lights_of(item) {
                Some(ids) => ids.to_vec(),
                None => (0..gathered.lights.len() as u16).collect(),
            };
            let receives = context.shadows.is_some() && shadow::receives(world, item.entity);
            let mut slots = [None; 2];
            if receives {
                let casting = (0..ids.len()).filter(|&k| context.casts(ids[k]));
                for (slot, k) in casting.take(2).enumerate() {
                    slots[slot] = Some(k);
                }
            }
            RefDraw {
                entity: item.entity,
                mesh: item.mesh,
                mode: item.mode,
                world_from_local: DMat4::from(item.world_from_local),
                normal_matrix: item.normal_matrix(),
                material: item.material,
                lights: DrawLights {
                    lights: gathered.resolve(list.lights_of(item)).copied().collect(),
                    ids,
                    receives,
                    slots,
                },
                cull: item.cull,
            }
        })
        .collect();
    let blended = !list.transparent().is_empty();

    let store = world.resource::<MeshStore>();
    let textures = world.resource::<TextureStore>();
    let triangles = setup_triangles(&draws, store, &view.clip_from_world, &context);
    let mut image = raster::rasterize(&triangles, textures, size, clear, threads, blended, grid);
    if context.shadows.is_none() {
        image.visibility = Vec::new();
        image.visibility_compared = Vec::new();
    }
    image.drawn = draws
        .iter()
        .map(|d| DrawnItem {
            entity: d.entity,
            mode: d.mode,
            cull: d.cull,
        })
        .collect();
    Ok(image)
}

/// A vertex on its way through clipping: clip position plus what shading interpolates.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RefVertex {
    pub clip: DVec4,
    pub world: DVec3,
    pub normal: DVec3,
    pub uv: glam::DVec2,
    /// Gouraud's lit terms at the vertex, for its front and its back side: the base, then
    /// the two shadow slots' (see [`ShadingContext::shade_parts`]).
    pub front: [(DVec3, DVec3); 3],
    pub back: [(DVec3, DVec3); 3],
}

impl clip::ClipVertex for RefVertex {
    fn clip_position(&self) -> DVec4 {
        self.clip
    }
    fn lerp(&self, other: &Self, t: f64) -> Self {
        let mix = |a: DVec3, b: DVec3| a + (b - a) * t;
        Self {
            clip: self.clip + (other.clip - self.clip) * t,
            world: mix(self.world, other.world),
            normal: mix(self.normal, other.normal),
            uv: self.uv + (other.uv - self.uv) * t,
            front: std::array::from_fn(|k| {
                (
                    mix(self.front[k].0, other.front[k].0),
                    mix(self.front[k].1, other.front[k].1),
                )
            }),
            back: std::array::from_fn(|k| {
                (
                    mix(self.back[k].0, other.back[k].0),
                    mix(self.back[k].1, other.back[k].1),
                )
            }),
        }
    }
}

/// How a clipped triangle is coloured.
#[derive(Clone, Copy, Debug)]
#[expect(
    clippy::large_enum_variant,
    reason = "copied once per clipped triangle; a box would allocate per face instead"
)]
pub(crate) enum TriangleShading {
    /// Per pixel, from the interpolated position and normal, over the draw's lights.
    Phong,
    /// Interpolated vertex terms.
    Gouraud,
    /// One set of terms for the whole face (front side, back side).
    Flat(FlatTerms),
}

/// A flat face's lit terms, front side and back side (base, then the two shadow slots).
#[derive(Clone, Copy, Debug)]
pub(crate) struct FlatTerms {
    pub front: [(DVec3, DVec3); 3],
    pub back: [(DVec3, DVec3); 3],
}

/// A triangle after clipping, ready to rasterise.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ClippedTriangle {
    pub vertices: [RefVertex; 3],
    pub shading: TriangleShading,
    /// Which side faces the camera (counter-clockwise on screen: the front).
    pub front_facing: bool,
    pub material: Material,
    pub object: u32,
    /// The draw-list item it belongs to (its lights are `DrawShading::lights[draw]`).
    pub draw: usize,
    /// The triangle's own unit normal (either side): where shadow rays step off.
    pub geometric_normal: DVec3,
}

/// Per draw, what the rasteriser needs to shade Phong fragments.
pub(crate) struct DrawShading<'a> {
    pub context: &'a ShadingContext,
    pub lights: Vec<DrawLights>,
}

fn setup_triangles<'a>(
    draws: &[RefDraw],
    store: &MeshStore,
    clip_from_world: &DMat4,
    context: &'a ShadingContext,
) -> (Vec<ClippedTriangle>, DrawShading<'a>) {
    let mut out = Vec::new();
    let mut next_surface = 0u32;
    for (index, draw) in draws.iter().enumerate() {
        let Some(mesh) = store.get(draw.mesh) else {
            continue;
        };
        let components = surface_components(mesh);
        let surfaces = components.iter().copied().max().map_or(0, |m| m + 1);
        let m = &draw.material;
        let sides = |p: DVec3, n: DVec3, n_g: DVec3| {
            let front = context.shade_parts(p, n, n_g, m, &draw.lights);
            let back = if m.two_sided {
                context.shade_parts(p, -n, n_g, m, &draw.lights)
            } else {
                front
            };
            (front, back)
        };
        let vertices: Vec<RefVertex> = (0..mesh.positions.len())
            .map(|i| {
                let world = draw
                    .world_from_local
                    .transform_point3(mesh.positions[i].as_dvec3());
                let normal = draw.normal_matrix * mesh.normals[i].as_dvec3();
                // Per-vertex visibility (lights past the slots) steps off along the vertex
                // normal, as the GPU's vertex stage looks its maps up there.
                let (front, back) = if draw.mode == ShadingMode::Gouraud {
                    sides(world, normal, normal)
                } else {
                    Default::default()
                };
                let uv = glam::DVec2::new(mesh.uvs[i][0] as f64, mesh.uvs[i][1] as f64);
                RefVertex {
                    clip: *clip_from_world * world.extend(1.0),
                    world,
                    normal,
                    uv,
                    front,
                    back,
                }
            })
            .collect();
        for (t, tri) in mesh.indices.chunks_exact(3).enumerate() {
            let corners = [0, 1, 2].map(|k| vertices[tri[k] as usize].world);
            let geometric_normal = (corners[1] - corners[0])
                .cross(corners[2] - corners[0])
                .normalize_or_zero();
            let shading = match draw.mode {
                ShadingMode::Phong => TriangleShading::Phong,
                ShadingMode::Gouraud => TriangleShading::Gouraud,
                ShadingMode::Flat => {
                    let centroid = draw
                        .world_from_local
                        .transform_point3(mesh.face_centroid(t));
                    let normal = draw.normal_matrix * mesh.face_normal(t);
                    let (front, back) = sides(centroid, normal, normal);
                    TriangleShading::Flat(FlatTerms { front, back })
                }
            };
            let surface = match draw.mode {
                ShadingMode::Flat => next_surface + surfaces + t as u32,
                _ => next_surface + components[t],
            };
            let polygon = [0, 1, 2].map(|k| vertices[tri[k] as usize]);
            let clipped = clip::clip_polygon(&polygon);
            if clipped.len() < 3 {
                continue;
            }
            let front_facing = ndc_area(&clipped) > 0.0;
            let keep = match draw.cull {
                Cull::None => true,
                Cull::Back => front_facing,
                Cull::Front => !front_facing,
            };
            if !keep {
                continue;
            }
            // Fan-triangulate the convex polygon that clipping left.
            for k in 1..clipped.len() - 1 {
                out.push(ClippedTriangle {
                    vertices: [clipped[0], clipped[k], clipped[k + 1]],
                    shading,
                    front_facing,
                    material: draw.material,
                    object: surface,
                    draw: index,
                    geometric_normal,
                });
            }
        }
        next_surface += surfaces + mesh.triangle_count() as u32;
    }
    let lights = draws.iter().map(|d| d.lights.clone()).collect();
    (out, DrawShading { context, lights })
}

/// Twice the signed area of a polygon in NDC (y up): positive when counter-clockwise.
fn ndc_area(polygon: &[RefVertex]) -> f64 {
    let p: Vec<glam::DVec2> = polygon
        .iter()
        .map(|v| v.clip.truncate().truncate() / v.clip.w)
        .collect();
    (0..p.len())
        .map(|i| p[i].perp_dot(p[(i + 1) % p.len()]))
        .sum()
}
/// For each triangle, the connected component (triangles sharing a vertex index) it is in,
/// numbered from 0.
fn surface_components(mesh: &crate::scene::Mesh) -> Vec<u32> {
    let mut parent: Vec<u32> = (0..mesh.positions.len() as u32).collect();
    fn find(parent: &mut [u32], mut i: u32) -> u32 {
        while parent[i as usize] != i {
            parent[i as usize] = parent[parent[i as usize] as usize];
            i = parent[i as usize];
        }
        i
    }
    for tri in mesh.indices.chunks_exact(3) {
        let root = find(&mut parent, tri[0]);
        for &v in &tri[1..] {
            let r = find(&mut parent, v);
            parent[r as usize] = root;
        }
    }
    let mut numbering = std::collections::HashMap::new();
    mesh.indices
        .chunks_exact(3)
        .map(|tri| {
            let root = find(&mut parent, tri[0]);
            let next = numbering.len() as u32;
            *numbering.entry(root).or_insert(next)
        })
        .collect()
}
