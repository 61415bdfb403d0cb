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
//!    sampling and back-to-front blending of transparent objects as the GPU;
//! 6. what mirrors and glass show of the scene (kr·I_r + kt·I_t), by exact rays ([`trace`]).
//!
//! Rows are split into bands rendered on separate threads; every pixel sees the triangles in
//! the same order whatever the band, so the result is the same for any number of threads.

pub mod analytic;
pub mod approximations;
pub mod bvh;
pub mod clip;
mod image;
pub mod overdraw;
pub mod raster;
pub(crate) mod shading;
pub mod shadow;
mod shape;
pub mod trace;

pub use image::{NO_OBJECT, OpticalKind, PixelOptics, ReferenceImage};
use shading::{
    ClippedTriangle, DrawLights, DrawShading, FlatTerms, RefVertex, ShadingContext, TriangleShading,
};
pub use trace::Seen;

use bevy_ecs::prelude::*;
use glam::{DMat4, DVec3, UVec2};

use crate::error::EngineError;
use crate::lighting::ShadingMode;
use crate::limits::MAX_SUPERSAMPLING_GRID;
use crate::scene::{
    ClearColour, Cull, DrawItem, DrawList, DrawRecord, GatheredLights, MeshStore, RenderTargetSize,
    TextureStore,
};
use crate::systems::{RenderView, render_view, run_pipeline};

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
/// edge figures compare with ([`crate::metrics::compare_antialiased`]).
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
    context.surroundings = trace::SceneRays::of(world);
    if context.surroundings.is_some() {
        context.gpu_optics = Some(approximations::GpuOptics::of(world));
    }
    let clear = world.resource::<ClearColour>().0.as_dvec3();
    // The frame's draw list, in its order: the GPU draws the same items the same way.
    let list = world.resource::<DrawList>();
    list.check_drawable()?;
    let gathered = world.resource::<GatheredLights>();
    let lights: Vec<DrawLights> = list
        .items
        .iter()
        .map(|item| {
            let ids: Vec<u16> = match list.lights_of(item) {
                Some(ids) => ids.to_vec(),
                None => (0..gathered.lights.len() as u16).collect(),
            };
            // The draw list's slots, as places in this draw's lights.
            let slots = item
                .shadow_slots
                .map(|light| light.and_then(|light| ids.iter().position(|&id| id == light)));
            DrawLights {
                lights: gathered.resolve(list.lights_of(item)).copied().collect(),
                ids,
                receives: item.receives_shadows,
                slots,
            }
        })
        .collect();
    let blended = !list.transparent().is_empty();

    let store = world.resource::<MeshStore>();
    let textures = world.resource::<TextureStore>();
    let mut drawn = Vec::with_capacity(list.items.len());
    let triangles = setup_triangles(
        &list.items,
        lights,
        store,
        &view.clip_from_world,
        &context,
        &mut drawn,
    )?;
    let mut image = raster::rasterize(&triangles, textures, size, clear, threads, blended, grid);
    image.drawn = drawn;
    if context.shadows.is_none() {
        image.visibility = Vec::new();
        image.visibility_compared = Vec::new();
    }
    if context.surroundings.is_none() {
        image.optics = Vec::new();
    }
    Ok(image)
}

/// The draw list's items as clipped triangles with their vertex terms, in the list's order;
/// each item is recorded into `drawn` as its triangles join the rasteriser's input.
fn setup_triangles<'a>(
    items: &[DrawItem],
    lights: Vec<DrawLights>,
    store: &MeshStore,
    clip_from_world: &DMat4,
    context: &'a ShadingContext,
    drawn: &mut Vec<DrawRecord>,
) -> Result<(Vec<ClippedTriangle>, DrawShading<'a>), EngineError> {
    let mut out = Vec::new();
    let mut next_surface = 0u32;
    for (index, (item, draw_lights)) in items.iter().zip(&lights).enumerate() {
        let Some(mesh) = store.get(item.mesh) else {
            return Err(EngineError::InvalidScene(format!(
                "entity {:?}: its mesh {:?} is not in the mesh store",
                item.entity, item.mesh
            )));
        };
        let world_from_local = DMat4::from(item.world_from_local);
        let normal_matrix = item.normal_matrix();
        let components = surface_components(mesh);
        let surfaces = components.iter().copied().max().map_or(0, |m| m + 1);
        let m = &item.material;
        let sides = |p: DVec3, n: DVec3, n_g: DVec3| {
            let front = context.shade_parts(p, n, n_g, m, draw_lights);
            let back = if m.two_sided {
                context.shade_parts(p, -n, n_g, m, draw_lights)
            } else {
                front
            };
            (front, back)
        };
        let vertices: Vec<RefVertex> = (0..mesh.positions.len())
            .map(|i| {
                let world = world_from_local.transform_point3(mesh.positions[i].as_dvec3());
                let normal = normal_matrix * mesh.normals[i].as_dvec3();
                // Per-vertex visibility (lights past the slots) steps off along the vertex
                // normal, as the GPU's vertex stage looks its maps up there.
                let (front, back) = if item.mode == ShadingMode::Gouraud {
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
            let shading = match item.mode {
                ShadingMode::Phong => TriangleShading::Phong,
                ShadingMode::Gouraud => TriangleShading::Gouraud,
                ShadingMode::Flat => {
                    let centroid = world_from_local.transform_point3(mesh.face_centroid(t));
                    let normal = normal_matrix * mesh.face_normal(t);
                    let (front, back) = sides(centroid, normal, normal);
                    TriangleShading::Flat(FlatTerms { front, back })
                }
            };
            let surface = match item.mode {
                ShadingMode::Flat => next_surface + surfaces + t as u32,
                _ => next_surface + components[t],
            };
            let polygon = [0, 1, 2].map(|k| vertices[tri[k] as usize]);
            let clipped = clip::clip_polygon(&polygon);
            if clipped.len() < 3 {
                continue;
            }
            let front_facing = ndc_area(&clipped) > 0.0;
            let keep = match item.cull {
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
                    material: item.material,
                    object: surface,
                    draw: index,
                    geometric_normal,
                    entity: item.entity,
                    mesh_triangle: t as u32,
                });
            }
        }
        next_surface += surfaces + mesh.triangle_count() as u32;
        drawn.push(DrawRecord::from(item));
    }
    Ok((out, DrawShading { context, lights }))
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
