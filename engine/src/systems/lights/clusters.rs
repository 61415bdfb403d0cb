//! Light clusters: the fine level of light culling under the per-object lists. The view
//! frustum is cut into screen tiles × depth slices; each cluster lists the lights whose reach
//! meets its box, tested as conservatively as the object lists are (range, cone and flaps,
//! through [`light_reaches`]). A Phong fragment evaluates the lights of its cluster that are
//! also on its object's list (a bit mask per object), or its object's list where that is
//! shorter: the same lights with a non-zero term, in the same ascending order, so the picture
//! is the unclustered one to the bit (a test holds this on the linear target).
//!
//! Built on the CPU, once per change of the camera, the target size or a light (the
//! [`ClusterCache`] key): at 1280×720, 40 × 23 tiles × 16 slices = 14 720 boxes, each tested
//! against every light, so the build grows with the light count (its time is logged at debug
//! level; docs/PERFORMANCE.md, "Light clusters"), paid on every frame of a moving camera. A
//! compute pass was not tried: on a CPU rasteriser it would run on the same cores as the
//! CPU build.
//!
//! The range test uses the light's range, not the influence radius the object lists also
//! cut at: a light past its influence radius still adds a tiny non-zero term, and dropping
//! it per cluster would make the picture differ from the unclustered one.

use glam::{DMat4, DVec3, UVec2, Vec3};

use crate::lighting;
use crate::limits::{MAX_LIGHTS, MAX_LIGHTS_PER_OBJECT};
use crate::scene::Aabb;
use crate::systems::light_reaches;

/// Side of a screen tile, in pixels: of 32, 64 and 128, 32 saved the most at spheres N = 20,
/// K = 8 on lavapipe (docs/PERFORMANCE.md, "Light clusters").
pub const TILE_PIXELS: u32 = 32;
/// Depth slices: slice 0 ends at [`FIRST_SLICE_END`], the others grow geometrically by
/// [`SLICE_RATIO`], the last reaches to infinity (the projection has no far plane).
pub const SLICES: u32 = 16;
pub const FIRST_SLICE_END: f32 = 1.0;
pub const SLICE_RATIO: f32 = 1.35;
/// How far a cluster's box is widened, relative to its far depth: the shader picks a slice
/// from an f32 logarithm and a position interpolated in f32, so a point may land in the
/// neighbouring cluster by a hair; the box must hold it anyway (1e-3 is ~10⁴ times the f32
/// error there).
const RELATIVE_MARGIN: f64 = 1e-3;
/// The last slice's far depth: "infinity" as a finite number the box arithmetic keeps.
const FAR: f64 = 1e30;

/// Whether Phong fragments use the clusters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ClusterMode {
    Off,
    /// Always (tests, and the benchmark's "clusters on" rows).
    On,
    /// Where they cut the lights evaluated: when the clusters' mean list is at most
    /// [`AUTO_RATIO`] of the objects' mean list. On llvmpipe a clustered fragment costs more per
    /// light (its light index is read per pixel, a gather, and checked against its object's
    /// mask), so lists of nearly the same length measured slower (spheres N = 10, K = 64:
    /// 28 against 32 lights; docs/PERFORMANCE.md, "Light clusters").
    #[default]
    Auto,
}

/// See [`ClusterMode::Auto`].
pub const AUTO_RATIO: f64 = 0.5;

impl ClusterMode {
    /// Whether a frame whose objects evaluate `object_mean` lights each uses `lists`.
    pub fn uses(self, lists: &ClusterLists, object_mean: f64) -> bool {
        match self {
            ClusterMode::Off => false,
            ClusterMode::On => true,
            ClusterMode::Auto => lists.mean_and_max().0 <= AUTO_RATIO * object_mean,
        }
    }
}

/// The grid for one target size.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ClusterGrid {
    pub tiles: UVec2,
    pub slices: u32,
}

impl ClusterGrid {
    pub fn for_size(size: UVec2) -> Self {
        Self {
            tiles: UVec2::new(
                size.x.div_ceil(TILE_PIXELS).max(1),
                size.y.div_ceil(TILE_PIXELS).max(1),
            ),
            slices: SLICES,
        }
    }

    pub fn count(&self) -> usize {
        (self.tiles.x * self.tiles.y * self.slices) as usize
    }

    /// The cluster of a fragment at pixel centre `pixel` with view depth `depth`, as the
    /// shader computes it (`cluster_of` in lighting.wgsl), in f32.
    pub fn cluster_of(&self, pixel: glam::Vec2, depth: f32) -> u32 {
        let tile = (pixel / TILE_PIXELS as f32).as_uvec2().min(self.tiles - 1);
        let slice = slice_of(depth).min(self.slices - 1);
        (slice * self.tiles.y + tile.y) * self.tiles.x + tile.x
    }

    /// The view depths slice `slice` covers.
    fn slice_depths(&self, slice: u32) -> (f64, f64) {
        let end = |k: u32| FIRST_SLICE_END as f64 * (SLICE_RATIO as f64).powi(k as i32);
        let near = if slice == 0 { 0.0 } else { end(slice - 1) };
        let far = if slice + 1 >= self.slices {
            FAR
        } else {
            end(slice)
        };
        (near, far)
    }
}

/// The slice of view depth `depth`, as the shader computes it (unclamped above).
fn slice_of(depth: f32) -> u32 {
    if depth < FIRST_SLICE_END {
        return 0;
    }
    let s = (depth / FIRST_SLICE_END).ln() / SLICE_RATIO.ln();
    1 + s.max(0.0) as u32
}

/// What the WGSL needs to pick a cluster: tiles x, y, slices, tile pixels; first slice end,
/// 1 / ln(ratio).
pub fn shader_params(grid: ClusterGrid) -> ([u32; 4], [f32; 4]) {
    (
        [grid.tiles.x, grid.tiles.y, grid.slices, TILE_PIXELS],
        [FIRST_SLICE_END, 1.0 / SLICE_RATIO.ln(), 0.0, 0.0],
    )
}

/// The camera a cluster grid is cut from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClusterView {
    /// Clip space from camera-relative world space (f64).
    pub clip_from_relative: DMat4,
    /// The camera's position: adding it makes camera-relative points world points.
    pub origin: DVec3,
    pub size: UVec2,
}

impl ClusterView {
    /// The render camera's clusters at `size`: its projection of camera-relative space (the
    /// view keeps only the camera's rotation), as the frame draws it.
    pub fn of(view: &crate::scene::CameraView, size: UVec2) -> Self {
        let mut rotation_only = view.view_from_world;
        rotation_only.w_axis = glam::DVec4::W;
        Self {
            clip_from_relative: view.clip_from_view * rotation_only,
            origin: view.origin,
            size,
        }
    }
}

/// Every cluster's lights: cluster `c`'s are `indices[offsets[c].0 ..][.. offsets[c].1]`,
/// ascending.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ClusterLists {
    pub grid: Option<ClusterGrid>,
    pub ranges: Vec<[u32; 2]>,
    pub indices: Vec<u32>,
}

impl ClusterLists {
    /// The GPU's form: the ranges, then the indices, in one array of u32 (the indices'
    /// offsets counted from the array's start).
    pub fn to_gpu(&self) -> Vec<u32> {
        let base = 2 * self.ranges.len() as u32;
        let mut out = Vec::with_capacity(2 * self.ranges.len() + self.indices.len());
        for [first, count] in &self.ranges {
            out.extend([base + first, *count]);
        }
        out.extend(&self.indices);
        out
    }

    /// The lights of cluster `c`.
    pub fn lights_of(&self, c: u32) -> &[u32] {
        let [first, count] = self.ranges[c as usize];
        &self.indices[first as usize..(first + count) as usize]
    }

    /// Mean and largest number of lights over the clusters.
    pub fn mean_and_max(&self) -> (f64, u32) {
        let max = self.ranges.iter().map(|r| r[1]).max().unwrap_or(0);
        let sum: u64 = self.ranges.iter().map(|r| r[1] as u64).sum();
        (sum as f64 / self.ranges.len().max(1) as f64, max)
    }
}

/// Cluster `(tile, slice)`'s box in world space: the box of its eight corners (the cluster is
/// the convex hull of them), widened by [`RELATIVE_MARGIN`] of its far depth and by a pixel
/// on each side of the tile.
fn cluster_box(
    view: &ClusterView,
    inverse: &DMat4,
    grid: ClusterGrid,
    tile: UVec2,
    slice: u32,
) -> Aabb {
    let (near, far) = grid.slice_depths(slice);
    let px = |x: f64, extent: u32| (x / extent as f64) * 2.0 - 1.0;
    let t = TILE_PIXELS as f64;
    let x0 = px(tile.x as f64 * t - 1.0, view.size.x).max(-1.0);
    let x1 = px((tile.x + 1) as f64 * t + 1.0, view.size.x).min(1.0);
    // NDC y grows upward, pixel y downward.
    let y0 = -px((tile.y + 1) as f64 * t + 1.0, view.size.y).min(1.0);
    let y1 = -px(tile.y as f64 * t - 1.0, view.size.y).max(-1.0);
    let mut min = DVec3::INFINITY;
    let mut max = DVec3::NEG_INFINITY;
    for (x, y) in [(x0, y0), (x1, y0), (x0, y1), (x1, y1)] {
        let (origin, direction) = ray_through(inverse, x, y);
        for depth in [near, far] {
            let p = origin + direction * depth;
            min = min.min(p);
            max = max.max(p);
        }
    }
    let margin = DVec3::splat(RELATIVE_MARGIN * far.clamp(1.0, 1e6));
    Aabb {
        min: min - margin + view.origin,
        max: max + margin + view.origin,
    }
}

/// The camera-relative ray through NDC (x, y), parametrised by view depth: origin at depth 0,
/// direction advancing one unit of depth per unit of t (perspective: from the eye; orthographic:
/// from the near plane's point, along the view axis).
fn ray_through(inverse: &DMat4, x: f64, y: f64) -> (DVec3, DVec3) {
    // Reverse-Z: NDC z = 1 at the near plane, smaller further away; two points on the ray.
    let a = inverse.project_point3(DVec3::new(x, y, 1.0));
    let b = inverse.project_point3(DVec3::new(x, y, 0.5));
    let forward = forward_of(inverse);
    let step = b - a;
    let along = step.dot(forward);
    let direction = if along.abs() > 0.0 {
        step / along
    } else {
        forward
    };
    // Back to depth 0: a point at depth d is a + direction * (d − depth(a)).
    let origin = a - direction * a.dot(forward);
    (origin, direction)
}

/// The view axis in camera-relative space: from the eye through the screen's centre.
fn forward_of(inverse: &DMat4) -> DVec3 {
    let near = inverse.project_point3(DVec3::new(0.0, 0.0, 1.0));
    let further = inverse.project_point3(DVec3::new(0.0, 0.0, 0.5));
    (further - near).normalize_or_zero()
}

/// Every cluster's lights for `view`: each light tested against each cluster's box by
/// [`light_reaches`] with the light's range (widened by 1e-4 of itself for the f32 distance
/// the shader compares).
pub fn build(view: &ClusterView, lights: &[lighting::f64::Light]) -> ClusterLists {
    let grid = ClusterGrid::for_size(view.size);
    let inverse = view.clip_from_relative.inverse();
    let mut ranges = Vec::with_capacity(grid.count());
    let mut indices = Vec::new();
    for slice in 0..grid.slices {
        for ty in 0..grid.tiles.y {
            for tx in 0..grid.tiles.x {
                let bounds = cluster_box(view, &inverse, grid, UVec2::new(tx, ty), slice);
                let first = indices.len() as u32;
                indices.extend(
                    lights
                        .iter()
                        .enumerate()
                        .filter(|(_, l)| light_reaches(l, l.range * (1.0 + 1e-4), &bounds))
                        .map(|(i, _)| i as u32),
                );
                ranges.push([first, indices.len() as u32 - first]);
            }
        }
    }
    ClusterLists {
        grid: Some(grid),
        ranges,
        indices,
    }
}

/// The last frame's clusters and what they were built from: rebuilt only when the camera,
/// the target size or a light changed.
#[derive(Default)]
pub struct ClusterCache {
    key: Option<(ClusterView, Vec<lighting::f64::Light>)>,
    pub lists: ClusterLists,
    /// Whether the last [`ClusterCache::update`] built them (for the frame statistics).
    pub rebuilt: bool,
}

impl ClusterCache {
    pub fn update(&mut self, view: ClusterView, lights: &[lighting::f64::Light]) -> &ClusterLists {
        let same = self
            .key
            .as_ref()
            .is_some_and(|(v, l)| *v == view && l.as_slice() == lights);
        self.rebuilt = !same;
        if !same {
            let started = std::time::Instant::now();
            self.lists = build(&view, lights);
            tracing::debug!(
                clusters = self.lists.ranges.len(),
                lights = lights.len(),
                ms = started.elapsed().as_secs_f64() * 1e3,
                "light clusters built"
            );
            self.key = Some((view, lights.to_vec()));
        }
        &self.lists
    }
}

/// The view depth of a camera-relative point (the shader's `dot(position, view.forward)`).
pub fn view_depth(forward: Vec3, position: Vec3) -> f32 {
    position.dot(forward)
}

/// Room for a bit per light of the frame, 128 per `vec4<u32>`.
pub const LIGHT_MASK_VECTORS: usize = MAX_LIGHTS / 128;

/// How many lights an object's shader loop runs: its list's (at most
/// [`MAX_LIGHTS_PER_OBJECT`]), or, with `lights` `None`, the frame's (at most [`MAX_LIGHTS`]).
pub fn listed_lights(lights: Option<&[u16]>, frame_lights: usize) -> u32 {
    lights.map_or(frame_lights.min(MAX_LIGHTS), |l| {
        l.len().min(MAX_LIGHTS_PER_OBJECT)
    }) as u32
}

/// The lights an object evaluates as bits: light i is bit i % 32 of word i / 32 (the clustered
/// shader keeps a cluster's light only if its bit is set).
pub fn light_mask(lights: Option<&[u16]>, frame_lights: usize) -> [[u32; 4]; LIGHT_MASK_VECTORS] {
    let mut mask = [[0u32; 4]; LIGHT_MASK_VECTORS];
    let mut set = |i: usize| {
        if i < MAX_LIGHTS {
            mask[i / 128][(i / 32) % 4] |= 1 << (i % 32);
        }
    };
    match lights {
        Some(lights) => lights
            .iter()
            .take(MAX_LIGHTS_PER_OBJECT)
            .for_each(|&i| set(i as usize)),
        None => (0..frame_lights.min(MAX_LIGHTS)).for_each(set),
    }
    mask
}

/// Whether `mask` ([`light_mask`]) holds light `light`.
pub fn mask_has(mask: &[[u32; 4]; LIGHT_MASK_VECTORS], light: u32) -> bool {
    let i = light as usize;
    i < MAX_LIGHTS && (mask[i / 128][(i / 32) % 4] >> (i % 32)) & 1 != 0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lighting::LightKind;
    use crate::random::SplitMix64;
    use crate::scene::Projection;
    use glam::{DVec3, Vec2};

    /// The light as the GPU holds it: camera-relative, in f32 (what `LightRaw` carries).
    fn gpu_light(light: &lighting::f64::Light, origin: DVec3) -> lighting::f32::Light {
        let clamp = |v: DVec3| {
            v.clamp(
                DVec3::splat(-(f32::MAX as f64)),
                DVec3::splat(f32::MAX as f64),
            )
            .as_vec3()
        };
        lighting::f32::Light {
            kind: light.kind,
            position: (light.position - origin).as_vec3(),
            direction: light.direction.as_vec3(),
            intensity: light.intensity.as_vec3(),
            attenuation: light.attenuation.as_vec3(),
            range: light.range.min(f32::MAX as f64) as f32,
            cos_cutoff: light.cos_cutoff as f32,
            exponent: light.exponent as f32,
            right: light.right.as_vec3(),
            flaps_min: clamp(light.flaps_min),
            flaps_max: clamp(light.flaps_max),
        }
    }

    fn random_light(rng: &mut SplitMix64) -> lighting::f64::Light {
        let kind = [
            LightKind::Point,
            LightKind::Spot,
            LightKind::Warn,
            LightKind::Directional,
        ][(rng.next_u64() % 4) as usize];
        let direction = rng.unit_vector();
        let right = direction.any_orthonormal_vector();
        let mut light = lighting::f64::Light {
            kind,
            position: DVec3::new(
                rng.range(-30.0, 30.0),
                rng.range(-5.0, 15.0),
                rng.range(-60.0, 10.0),
            ),
            direction,
            intensity: DVec3::splat(rng.range(0.1, 2.0)),
            attenuation: DVec3::new(1.0, rng.range(0.0, 0.3), rng.range(0.0, 0.2)),
            range: if rng.next_f64() < 0.2 {
                f64::MAX
            } else {
                rng.range(0.5, 15.0)
            },
            cos_cutoff: if kind == LightKind::Point {
                -1.0
            } else {
                rng.range(0.3, 0.98)
            },
            exponent: rng.range(1.0, 20.0),
            right,
            ..Default::default()
        };
        if kind == LightKind::Warn {
            let a = rng.range(0.2, 4.0);
            light.flaps_min = DVec3::new(-a, -rng.range(0.2, 4.0), -f64::MAX);
            light.flaps_max = DVec3::new(rng.range(0.2, 4.0), a, f64::MAX);
        }
        light
    }

    /// Camera-relative clip from world for a camera at `origin` looking at `target`.
    fn camera(rng: &mut SplitMix64, size: UVec2) -> ClusterView {
        let origin = DVec3::new(
            rng.range(-10.0, 10.0),
            rng.range(1.0, 20.0),
            rng.range(0.0, 30.0),
        );
        let target = DVec3::new(rng.range(-5.0, 5.0), 0.0, rng.range(-30.0, 0.0));
        let view_from_world = glam::dcamera::rh::view::look_at_mat4(origin, target, DVec3::Y);
        let mut rotation_only = view_from_world;
        rotation_only.w_axis = glam::DVec4::W;
        let aspect = size.x as f64 / size.y as f64;
        let projection = if rng.next_f64() < 0.25 {
            Projection::Orthographic {
                height: rng.range(5.0, 40.0),
                near: 0.1,
                far: 200.0,
            }
        } else {
            Projection::Perspective {
                fov_y: rng.range(0.4, 1.6),
                near: rng.range(0.05, 1.0),
                far: None,
            }
        };
        ClusterView {
            clip_from_relative: projection.clip_from_view(aspect) * rotation_only,
            origin,
            size,
        }
    }

    /// Every light whose term is non-zero at a point (lit from the front, the normal facing
    /// it) must be in the point's cluster: random lights of every kind, random cameras and
    /// target sizes, frame after frame through the cache, points anywhere in the view, the
    /// cluster picked as the shader picks it, each light evaluated as the GPU evaluates it.
    #[test]
    fn every_light_that_lights_a_point_is_in_its_cluster() {
        let mut rng = SplitMix64(18);
        let mut cache = ClusterCache::default();
        let mut checked = 0;
        for frame in 0..24 {
            let size = [
                UVec2::new(1280, 720),
                UVec2::new(333, 201),
                UVec2::new(64, 480),
            ][frame % 3];
            let view = camera(&mut rng, size);
            let lights: Vec<_> = (0..12).map(|_| random_light(&mut rng)).collect();
            let lists = cache.update(view, &lights).clone();
            let grid = lists.grid.expect("a grid");
            let inverse = view.clip_from_relative.inverse();
            let forward = forward_of(&inverse).as_vec3();
            let gpu: Vec<_> = lights.iter().map(|l| gpu_light(l, view.origin)).collect();
            for _ in 0..4000 {
                let pixel = Vec2::new(
                    (rng.next_u64() % size.x as u64) as f32 + 0.5,
                    (rng.next_u64() % size.y as u64) as f32 + 0.5,
                );
                let ndc = (
                    pixel.x as f64 / size.x as f64 * 2.0 - 1.0,
                    1.0 - pixel.y as f64 / size.y as f64 * 2.0,
                );
                let (start, direction) = ray_through(&inverse, ndc.0, ndc.1);
                let depth = (rng.range(-3.0, 5.5) * std::f64::consts::LN_10).exp();
                let position = (start + direction * depth).as_vec3();
                let cluster = grid.cluster_of(pixel, view_depth(forward, position));
                let listed = lists.lights_of(cluster);
                for (i, light) in gpu.iter().enumerate() {
                    let to_light = if light.kind == LightKind::Directional {
                        -light.direction
                    } else {
                        light.position - position
                    };
                    let surface = lighting::f32::Surface {
                        position,
                        normal: to_light,
                        to_viewer: -position.normalize_or_zero(),
                        ka: Vec3::ZERO,
                        kd: Vec3::ONE,
                        ks: Vec3::ONE,
                        shininess: 8.0,
                        blinn: false,
                    };
                    let (diffuse, specular) = lighting::f32::light_terms(light, &surface);
                    if diffuse != Vec3::ZERO || specular != Vec3::ZERO {
                        checked += 1;
                        assert!(
                            listed.contains(&(i as u32)),
                            "frame {frame}: light {i} ({:?}) lights {position} (pixel {pixel}, \
                             depth {depth}) but is not in its cluster {cluster}: {listed:?}",
                            light.kind
                        );
                    }
                }
            }
        }
        assert!(checked > 10_000, "only {checked} lit points checked");
    }

    /// The clusters cull: a point light of range 1 far to the side of the view is in no
    /// cluster of the view's other side, and a directional light is in every cluster.
    #[test]
    fn clusters_keep_only_the_lights_that_reach_them() {
        let size = UVec2::new(640, 360);
        let view_from_world =
            glam::dcamera::rh::view::look_at_mat4(DVec3::ZERO, DVec3::NEG_Z, DVec3::Y);
        let projection = Projection::Perspective {
            fov_y: 1.0,
            near: 0.1,
            far: None,
        };
        let view = ClusterView {
            clip_from_relative: projection.clip_from_view(16.0 / 9.0) * view_from_world,
            origin: DVec3::ZERO,
            size,
        };
        let lights = [
            lighting::f64::Light {
                position: DVec3::new(-8.0, 0.0, -10.0),
                range: 1.0,
                ..Default::default()
            },
            lighting::f64::Light {
                kind: LightKind::Directional,
                ..Default::default()
            },
        ];
        let lists = build(&view, &lights);
        let grid = lists.grid.expect("a grid");
        let right_edge = grid.cluster_of(Vec2::new(630.0, 180.0), 10.0);
        assert_eq!(lists.lights_of(right_edge), &[1]);
        let left = grid.cluster_of(Vec2::new(5.0, 180.0), 10.0);
        assert_eq!(lists.lights_of(left), &[0, 1]);
        assert!(lists.ranges.iter().all(|r| r[1] >= 1));
        let (mean, max) = lists.mean_and_max();
        assert!(mean < 1.5 && max == 2, "mean {mean}, max {max}");
    }
}
