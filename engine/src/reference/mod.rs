//! The CPU reference renderer in f64: the oracle the GPU paths are measured against.
//!
//! It renders the same World as the GPU, after the same systems (the pipeline schedule), and
//! goes through the whole classical pipeline by itself, in f64:
//!
//! 1. world and view transforms of every vertex ([`crate::scene::GlobalTransform`], the
//!    camera's matrices);
//! 2. clipping of every triangle against the six clip planes in homogeneous coordinates,
//!    before the divide ([`clip`]);
//! 3. perspective divide and viewport;
//! 4. rasterisation at pixel centres with the top-left fill rule and a reverse-Z depth buffer
//!    ([`raster`]), with perspective-correct interpolation;
//! 5. flat, Gouraud or Phong shading through [`crate::lighting::f64`], the same model the WGSL
//!    mirrors.
//!
//! Rows are split into bands rendered on separate threads; every pixel sees the triangles in
//! the same order whatever the band, so the result is the same for any number of threads.

pub mod analytic;
pub mod clip;
pub mod raster;

use bevy_ecs::prelude::*;
use glam::{DMat3, DMat4, DVec3, DVec4, UVec2};

use crate::EngineError;
use crate::lighting::{self, ShadingMode};
use crate::render::run_pipeline;
use crate::scene::{
    AmbientLight, Camera, CameraView, ClearColour, GlobalTransform, Material, MeshHandle,
    MeshStore, RenderTargetSize, ShadingOverride,
};
use crate::systems::{GatheredLights, VisibleEntities, render_camera};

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
    pub object: Vec<u32>,
}

/// The object id of an uncovered pixel.
pub const NO_OBJECT: u32 = u32::MAX;

impl ReferenceImage {
    /// The picture as the GPU's Rgba8UnormSrgb target would hold it (rounded to nearest).
    pub fn to_srgb8(&self) -> image::RgbaImage {
        crate::metrics::encode_srgb8(&self.colour, self.width, self.height)
    }

    pub fn index(&self, x: u32, y: u32) -> usize {
        (y * self.width + x) as usize
    }
}

/// One object to draw, in f64.
struct RefDraw {
    mesh: MeshHandle,
    mode: ShadingMode,
    world_from_local: DMat4,
    normal_matrix: DMat3,
    material: Material,
}

/// What shading needs about the camera and the lights.
pub(crate) struct ShadingContext {
    pub eye: DVec3,
    /// Some(forward) for an orthographic camera: V is then −forward everywhere.
    pub orthographic_forward: Option<DVec3>,
    pub ambient: DVec3,
    pub lights: Vec<lighting::f64::Light>,
}

impl ShadingContext {
    pub fn to_viewer(&self, p: DVec3) -> DVec3 {
        match self.orthographic_forward {
            Some(forward) => -forward,
            None => lighting::f64::safe_normalize(self.eye - p),
        }
    }

    pub fn shade(&self, p: DVec3, n: DVec3, m: &Material) -> DVec3 {
        let surface = lighting::f64::Surface {
            position: p,
            normal: n,
            to_viewer: self.to_viewer(p),
            ka: m.ka.as_dvec3(),
            kd: m.kd.as_dvec3(),
            ks: m.ks.as_dvec3(),
            shininess: m.shininess as f64,
        };
        lighting::f64::illuminate(self.ambient, &self.lights, &surface)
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
    if size.x == 0 || size.y == 0 || size.x > 16_384 || size.y > 16_384 {
        return Err(EngineError::InvalidSize {
            width: size.x,
            height: size.y,
            max: 16_384,
        });
    }
    world.insert_resource(RenderTargetSize(size));
    run_pipeline(world);

    let mut cameras = world.query::<(Entity, &Camera)>();
    let camera_entity = render_camera(cameras.iter(world)).ok_or(EngineError::NoCamera)?;
    let camera = *world.get::<Camera>(camera_entity).expect("queried above");
    camera
        .projection
        .validate()
        .map_err(|e| EngineError::InvalidScene(format!("camera {camera_entity}: {e}")))?;
    let view = *world
        .get::<CameraView>(camera_entity)
        .expect("Camera requires CameraView");
    let visible = world
        .get::<VisibleEntities>(camera_entity)
        .expect("Camera requires it")
        .0
        .clone();
    let forward = view
        .view_from_world
        .inverse()
        .transform_vector3(DVec3::NEG_Z)
        .normalize_or_zero();
    let context = ShadingContext {
        eye: view.origin,
        orthographic_forward: camera.projection.is_orthographic().then_some(forward),
        ambient: world.resource::<AmbientLight>().0.as_dvec3(),
        lights: world.resource::<GatheredLights>().lights.clone(),
    };
    let clear = world.resource::<ClearColour>().0.as_dvec3();

    let mut objects = world.query::<(
        &MeshHandle,
        &GlobalTransform,
        &Material,
        Option<&ShadingOverride>,
    )>();
    let mut draws: Vec<(ShadingMode, MeshHandle, Entity, RefDraw)> = Vec::new();
    for entity in visible {
        let Ok((mesh, global, material, shading)) = objects.get(world, entity) else {
            continue;
        };
        if material.validate().is_err() {
            continue; // the GPU path skips it too (and warns)
        }
        let mode = shading.map_or(camera.shading, |s| s.0);
        draws.push((
            mode,
            *mesh,
            entity,
            RefDraw {
                mesh: *mesh,
                mode,
                world_from_local: DMat4::from(global.affine),
                normal_matrix: global.normal_matrix,
                material: *material,
            },
        ));
    }
    // The GPU's draw order, so equal depths resolve the same way.
    draws.sort_by_key(|(mode, mesh, entity, _)| (*mode, *mesh, *entity));
    let draws: Vec<RefDraw> = draws.into_iter().map(|(_, _, _, d)| d).collect();

    let store = world.resource::<MeshStore>();
    let triangles = setup_triangles(&draws, store, &view.clip_from_world, &context, size);
    Ok(raster::rasterize(
        &triangles, &context, size, clear, threads,
    ))
}

/// A vertex on its way through clipping: clip position plus what shading interpolates.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RefVertex {
    pub clip: DVec4,
    pub world: DVec3,
    pub normal: DVec3,
    /// The lit colour, for Gouraud.
    pub colour: DVec3,
}

impl clip::ClipVertex for RefVertex {
    fn clip_position(&self) -> DVec4 {
        self.clip
    }
    fn lerp(&self, other: &Self, t: f64) -> Self {
        Self {
            clip: self.clip + (other.clip - self.clip) * t,
            world: self.world + (other.world - self.world) * t,
            normal: self.normal + (other.normal - self.normal) * t,
            colour: self.colour + (other.colour - self.colour) * t,
        }
    }
}

/// How a clipped triangle is coloured.
#[derive(Clone, Copy, Debug)]
pub(crate) enum TriangleShading {
    /// Per pixel, from the interpolated position and normal.
    Phong(Material),
    /// Interpolated vertex colours.
    Gouraud,
    /// One colour for the whole face.
    Flat(DVec3),
}

/// A triangle after clipping, ready to rasterise.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ClippedTriangle {
    pub vertices: [RefVertex; 3],
    pub shading: TriangleShading,
    pub object: u32,
}

fn setup_triangles(
    draws: &[RefDraw],
    store: &MeshStore,
    clip_from_world: &DMat4,
    context: &ShadingContext,
    _size: UVec2,
) -> Vec<ClippedTriangle> {
    let mut out = Vec::new();
    let mut next_surface = 0u32;
    for draw in draws {
        let Some(mesh) = store.get(draw.mesh) else {
            continue;
        };
        let components = surface_components(mesh);
        let surfaces = components.iter().copied().max().map_or(0, |m| m + 1);
        let vertices: Vec<RefVertex> = (0..mesh.positions.len())
            .map(|i| {
                let world = draw
                    .world_from_local
                    .transform_point3(mesh.positions[i].as_dvec3());
                let normal = draw.normal_matrix * mesh.normals[i].as_dvec3();
                let colour = if draw.mode == ShadingMode::Gouraud {
                    context.shade(world, normal, &draw.material)
                } else {
                    DVec3::ZERO
                };
                RefVertex {
                    clip: *clip_from_world * world.extend(1.0),
                    world,
                    normal,
                    colour,
                }
            })
            .collect();
        for (t, tri) in mesh.indices.chunks_exact(3).enumerate() {
            let shading = match draw.mode {
                ShadingMode::Phong => TriangleShading::Phong(draw.material),
                ShadingMode::Gouraud => TriangleShading::Gouraud,
                ShadingMode::Flat => {
                    let centroid = draw
                        .world_from_local
                        .transform_point3(mesh.face_centroid(t));
                    let normal = draw.normal_matrix * mesh.face_normal(t);
                    TriangleShading::Flat(context.shade(centroid, normal, &draw.material))
                }
            };
            let surface = match draw.mode {
                ShadingMode::Flat => next_surface + surfaces + t as u32,
                _ => next_surface + components[t],
            };
            let polygon = [0, 1, 2].map(|k| vertices[tri[k] as usize]);
            let clipped = clip::clip_polygon(&polygon);
            // Fan-triangulate the convex polygon that clipping left.
            for k in 1..clipped.len().saturating_sub(1) {
                out.push(ClippedTriangle {
                    vertices: [clipped[0], clipped[k], clipped[k + 1]],
                    shading,
                    object: surface,
                });
            }
        }
        next_surface += surfaces + mesh.triangle_count() as u32;
    }
    out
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
