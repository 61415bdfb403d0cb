//! Exact rays for the f64 reference, through a bounding volume hierarchy: any-hit queries
//! for shadows (against every shadow-casting triangle) and closest-hit queries for the
//! reflected and refracted rays (against every drawn triangle).
//!
//! The hierarchy is built top-down with a binned surface area heuristic (16 bins per axis over
//! the triangle centroids, Wald 2007) into one flat array of nodes whose children sit side by
//! side. A query walks it with a fixed stack, nearer child first. An any-hit query stops at
//! the first hit: a shadow ray needs to know whether something is in the way, not what. A
//! closest-hit query shortens the ray at each hit and skips the boxes that lie past it.
//!
//! The ray–triangle test is the watertight one of Woop, Benthin and Wald ("Watertight
//! Ray/Triangle Intersection", JCGT 2(1), 2013). Every vertex is moved into a space where the
//! ray is the +z axis, by one shear that depends on the ray alone; each edge's side test is
//! then a 2×2 determinant of two sheared vertices. The triangle on the other side of a shared
//! edge computes the same determinant from the same rounded numbers, with the opposite sign,
//! so no ray can pass between two triangles of a closed mesh. A determinant of exactly 0 (the
//! ray through the edge or a vertex) counts as a hit, so both neighbours take such a ray.
//! The paper recomputes a 0 in double precision; there is no wider type than f64 at hand, and
//! none is needed here: it only decides which of the two neighbours is hit, and an any-hit
//! query does not care. There is no epsilon anywhere in the test.
//!
//! Rejected: Möller–Trumbore with a tolerance on the barycentrics. It computes each
//! triangle's barycentrics from its own edge vectors, so the two triangles by an edge round
//! differently and a ray through the edge can miss both; a tolerance closes the gap only at
//! the scale it guesses, and makes every triangle a little larger.

use glam::DVec3;

/// Bins per axis of the surface area heuristic: 16 is within a few per cent of a full sweep
/// over every centroid (Wald 2007) at a fraction of the build time.
const BINS: usize = 16;
/// The cost of visiting a node, in triangle tests, as the heuristic weighs it.
const TRAVERSAL_COST: f64 = 1.0;
/// The most triangles a leaf may hold when the heuristic finds a split no cheaper; above it
/// the node splits anyway.
const MAX_LEAF: usize = 8;
/// Below this depth nodes split by the heuristic, past it at the centroid median, which
/// halves every time: the tree is then at most `SAH_DEPTH + 32` deep, whatever the input.
const SAH_DEPTH: usize = 64;
/// The traversal stack holds at most one entry per level of the tree.
const STACK_SIZE: usize = SAH_DEPTH + 64;
/// Slack on the slab test, relative to the entry and exit distances: each is computed with
/// three roundings (the inverse, the difference, the product), 1.5 ε at most. Without it a ray
/// through a box's corner, where the true entry equals the true exit, could be culled by a
/// rounding, and with it the triangle at that corner.
const SLAB_SLACK: f64 = 4.0 * f64::EPSILON;

/// Triangles in world space (f64), with a bounding volume hierarchy for any-hit and
/// closest-hit queries.
pub struct TriangleBvh {
    /// In the order the leaves reference them: each leaf owns a contiguous run.
    triangles: Vec<[DVec3; 3]>,
    /// Per stored triangle, its index in the list [`TriangleBvh::new`] was given.
    original: Vec<u32>,
    /// Node 0 is the root; empty when there are no triangles.
    nodes: Vec<Node>,
}

/// An axis-aligned box; `EMPTY` has min > max so that growing it by anything gives that thing.
#[derive(Clone, Copy, Debug)]
struct Aabb {
    min: DVec3,
    max: DVec3,
}

impl Aabb {
    const EMPTY: Aabb = Aabb {
        min: DVec3::INFINITY,
        max: DVec3::NEG_INFINITY,
    };

    fn grow(&mut self, other: &Aabb) {
        self.min = self.min.min(other.min);
        self.max = self.max.max(other.max);
    }

    fn grow_point(&mut self, p: DVec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    fn surface_area(&self) -> f64 {
        if self.min.cmpgt(self.max).any() {
            return 0.0;
        }
        let d = self.max - self.min;
        2.0 * (d.x * d.y + d.y * d.z + d.z * d.x)
    }
}

#[derive(Clone, Copy, Debug)]
struct Node {
    bounds: Aabb,
    /// A leaf's first triangle, or an inner node's left child (the right one follows it).
    first: u32,
    /// Triangles in a leaf; 0 for an inner node.
    count: u32,
}

impl std::fmt::Debug for TriangleBvh {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TriangleBvh")
            .field("triangles", &self.triangles.len())
            .field("nodes", &self.nodes.len())
            .finish()
    }
}

impl TriangleBvh {
    /// Builds over `triangles` (degenerate or non-finite ones are dropped, never a panic).
    ///
    /// Dropped: a triangle with a non-finite coordinate, or whose edge cross product is zero
    /// (no area in f64) or overflows. A zero-area triangle could only be met edge-on, which
    /// the test never counts anyway.
    pub fn new(triangles: Vec<[DVec3; 3]>) -> Self {
        let (given, kept): (Vec<u32>, Vec<[DVec3; 3]>) = triangles
            .into_iter()
            .enumerate()
            .filter(|(_, [a, b, c])| {
                let normal = (*b - *a).cross(*c - *a);
                a.is_finite()
                    && b.is_finite()
                    && c.is_finite()
                    && normal.is_finite()
                    && normal != DVec3::ZERO
            })
            .map(|(i, t)| (i as u32, t))
            .unzip();
        if kept.is_empty() {
            return Self {
                triangles: kept,
                original: Vec::new(),
                nodes: Vec::new(),
            };
        }
        let count = u32::try_from(kept.len())
            .expect("fewer than 2^32 triangles: at 72 bytes each more would not fit in memory");
        let bounds: Vec<Aabb> = kept
            .iter()
            .map(|t| {
                let mut b = Aabb::EMPTY;
                t.iter().for_each(|v| b.grow_point(*v));
                b
            })
            .collect();
        let centroids: Vec<DVec3> = kept.iter().map(|[a, b, c]| (*a + *b + *c) / 3.0).collect();
        let mut builder = Builder {
            bounds: &bounds,
            centroids: &centroids,
            order: (0..count).collect(),
            nodes: Vec::with_capacity(2 * kept.len()),
        };
        builder.nodes.push(Node {
            bounds: Aabb::EMPTY,
            first: 0,
            count: 0,
        });
        builder.build(0, 0, kept.len(), 0);
        let Builder { order, nodes, .. } = builder;
        Self {
            triangles: order.iter().map(|&i| kept[i as usize]).collect(),
            original: order.iter().map(|&i| given[i as usize]).collect(),
            nodes,
        }
    }

    /// Triangles kept.
    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// Whether the open segment origin + t·direction, t in (t_min, t_max), meets any triangle
    /// (both faces count). `direction` need not be unit; t_max may be f64::INFINITY
    /// (a directional light).
    ///
    /// A ray through an edge or a vertex meets the triangles there (see the module docs).
    /// A ray lying in a triangle's plane never meets it. The bounds are compared exactly,
    /// with no tolerance: to keep a shaded point from shadowing itself, start t_min past the
    /// rounding of the surface it lies on. A non-finite origin or direction, a zero direction,
    /// a NaN bound or an empty interval meets nothing.
    pub fn occluded(&self, origin: DVec3, direction: DVec3, t_min: f64, t_max: f64) -> bool {
        let Some(mut ray) = self.ray(origin, direction, t_min, t_max) else {
            return false;
        };
        let mut found = false;
        self.walk(&mut ray, |ray, first, count| {
            found = self.triangles[first..first + count]
                .iter()
                .any(|t| ray.hit_triangle(t).is_some());
            found
        });
        found
    }

    /// The nearest triangle that the open segment origin + t·direction, t in (t_min, t_max),
    /// meets and that `accept` takes (given the triangle's index in the list
    /// [`TriangleBvh::new`] was given, and t): a reflected or refracted ray passes through
    /// what a renderer would not draw (a culled back face). Same rules as
    /// [`TriangleBvh::occluded`] otherwise; where a ray meets an edge exactly, either
    /// neighbour may be the one returned.
    pub fn closest_hit(
        &self,
        origin: DVec3,
        direction: DVec3,
        t_min: f64,
        t_max: f64,
        mut accept: impl FnMut(u32, f64) -> bool,
    ) -> Option<RayHit> {
        let mut ray = self.ray(origin, direction, t_min, t_max)?;
        let mut best: Option<RayHit> = None;
        self.walk(&mut ray, |ray, first, count| {
            for k in first..first + count {
                let Some((t, barycentric)) = ray.hit_triangle(&self.triangles[k]) else {
                    continue;
                };
                let triangle = self.original[k];
                if accept(triangle, t) {
                    // Later boxes and triangles are only taken nearer than this.
                    ray.t_max = t;
                    best = Some(RayHit {
                        triangle,
                        t,
                        barycentric,
                    });
                }
            }
            false
        });
        best
    }

    /// The query's precomputed ray, or None where it can meet nothing.
    fn ray(&self, origin: DVec3, direction: DVec3, t_min: f64, t_max: f64) -> Option<Ray> {
        // Written so that NaN bounds fail it too.
        let valid_interval = t_min < t_max;
        if self.nodes.is_empty()
            || !valid_interval
            || !origin.is_finite()
            || !direction.is_finite()
            || direction == DVec3::ZERO
        {
            return None;
        }
        Some(Ray::new(origin, direction, t_min, t_max))
    }

    /// Visits the leaves whose boxes the ray enters within (t_min, t_max), nearer child
    /// first, calling `leaf(ray, first, count)` on each until it returns true. The leaf may
    /// shorten `ray.t_max`; boxes are tested against the bound when they are reached.
    fn walk(&self, ray: &mut Ray, mut leaf: impl FnMut(&mut Ray, usize, usize) -> bool) {
        if ray.box_entry(&self.nodes[0].bounds).is_none() {
            return;
        }
        let mut stack = [0u32; STACK_SIZE];
        let mut stacked = 0;
        let mut node = &self.nodes[0];
        loop {
            if node.count > 0 {
                if leaf(ray, node.first as usize, node.count as usize) {
                    return;
                }
            } else {
                let left = node.first as usize;
                let (near, far) = (&self.nodes[left], &self.nodes[left + 1]);
                match (ray.box_entry(&near.bounds), ray.box_entry(&far.bounds)) {
                    (Some(l), Some(r)) => {
                        let (first, second) = if l <= r {
                            (left, left + 1)
                        } else {
                            (left + 1, left)
                        };
                        stack[stacked] = second as u32;
                        stacked += 1;
                        node = &self.nodes[first];
                        continue;
                    }
                    (Some(_), None) => {
                        node = near;
                        continue;
                    }
                    (None, Some(_)) => {
                        node = far;
                        continue;
                    }
                    (None, None) => {}
                }
            }
            // A stacked box may lie past a hit found since it was stacked.
            loop {
                if stacked == 0 {
                    return;
                }
                stacked -= 1;
                node = &self.nodes[stack[stacked] as usize];
                if ray.box_entry(&node.bounds).is_some() {
                    break;
                }
            }
        }
    }
}

/// A closest-hit answer: which triangle, where along the ray, and the barycentric weights of
/// its three corners there (summing to 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayHit {
    /// The index in the list [`TriangleBvh::new`] was given.
    pub triangle: u32,
    pub t: f64,
    pub barycentric: [f64; 3],
}

/// What a query precomputes once for every box and triangle it tests.
struct Ray {
    origin: DVec3,
    /// 1 / direction per axis; ±inf where the direction is ±0.
    inverse_direction: [f64; 3],
    /// Whether each slab is entered through its max face (the inverse is negative).
    enters_at_max: [bool; 3],
    t_min: f64,
    t_max: f64,
    /// The axis where the direction is largest (the sheared space's z), and the other two.
    kx: usize,
    ky: usize,
    kz: usize,
    /// The shear that maps the direction onto (0, 0, 1) in (kx, ky, kz).
    shear_x: f64,
    shear_y: f64,
    shear_z: f64,
}

impl Ray {
    fn new(origin: DVec3, direction: DVec3, t_min: f64, t_max: f64) -> Self {
        let d = direction.to_array();
        let inverse_direction = d.map(|c| 1.0 / c);
        let kz = direction.abs().max_position();
        let kx = (kz + 1) % 3;
        let ky = (kx + 1) % 3;
        Self {
            origin,
            inverse_direction,
            enters_at_max: inverse_direction.map(|c| c.is_sign_negative()),
            t_min,
            t_max,
            kx,
            ky,
            kz,
            shear_x: d[kx] / d[kz],
            shear_y: d[ky] / d[kz],
            shear_z: 1.0 / d[kz],
        }
    }

    /// Where the ray enters `b` within (t_min, t_max), if it does (up to [`SLAB_SLACK`]).
    ///
    /// Along an axis where the direction is 0, an origin strictly inside the slab gives
    /// −inf..inf and one outside gives an empty range; an origin exactly on a face gives
    /// 0 · inf = NaN, which `f64::max`/`min` ignore, so that axis then does not cull, as it
    /// must not: the ray runs along the face.
    fn box_entry(&self, b: &Aabb) -> Option<f64> {
        let (min, max, origin) = (b.min.to_array(), b.max.to_array(), self.origin.to_array());
        let mut entry = self.t_min;
        let mut exit = self.t_max;
        for axis in 0..3 {
            let (near, far) = if self.enters_at_max[axis] {
                (max[axis], min[axis])
            } else {
                (min[axis], max[axis])
            };
            entry = entry.max((near - origin[axis]) * self.inverse_direction[axis]);
            exit = exit.min((far - origin[axis]) * self.inverse_direction[axis]);
        }
        // An infinite entry (or −inf exit) from an axis that misses gives inf − inf = NaN
        // here, and the comparison fails, as it should.
        (entry - entry.abs() * SLAB_SLACK <= exit + exit.abs() * SLAB_SLACK).then_some(entry)
    }

    /// Woop, Benthin and Wald's watertight test, both faces, t in the open (t_min, t_max).
    /// The paper swaps kx and ky where the direction's kz component is negative, to keep the
    /// winding for back-face culling; with both faces counted the signs need only agree.
    /// Returns t and the barycentric weights of the corners where it hits.
    fn hit_triangle(&self, triangle: &[DVec3; 3]) -> Option<(f64, [f64; 3])> {
        let sheared = |v: DVec3| {
            let p = (v - self.origin).to_array();
            (
                p[self.kx] - self.shear_x * p[self.kz],
                p[self.ky] - self.shear_y * p[self.kz],
                self.shear_z * p[self.kz],
            )
        };
        let (ax, ay, az) = sheared(triangle[0]);
        let (bx, by, bz) = sheared(triangle[1]);
        let (cx, cy, cz) = sheared(triangle[2]);
        // Twice the signed areas of the ray's foot against each edge. Each product is
        // commutative in IEEE arithmetic, so the neighbour across an edge gets the exact
        // negative of the same value.
        let u = cx * by - cy * bx;
        let v = ax * cy - ay * cx;
        let w = bx * ay - by * ax;
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        let determinant = u + v + w;
        if determinant == 0.0 {
            return None;
        }
        let t = (u * az + v * bz + w * cz) / determinant;
        (self.t_min < t && t < self.t_max)
            .then(|| (t, [u / determinant, v / determinant, w / determinant]))
    }
}

struct Builder<'a> {
    bounds: &'a [Aabb],
    centroids: &'a [DVec3],
    /// Triangle indices, permuted so that every node's triangles are a contiguous run.
    order: Vec<u32>,
    nodes: Vec<Node>,
}

/// A split plane the heuristic chose: triangles whose centroid falls in bins 0..=`last_left_bin`
/// of `axis` go left.
struct Split {
    axis: usize,
    last_left_bin: usize,
    cost: f64,
}

impl Builder<'_> {
    /// Fills `nodes[index]` with the triangles `order[start..end]`, splitting recursively.
    fn build(&mut self, index: usize, start: usize, end: usize, depth: usize) {
        let mut bounds = Aabb::EMPTY;
        let mut centroid_bounds = Aabb::EMPTY;
        for &i in &self.order[start..end] {
            bounds.grow(&self.bounds[i as usize]);
            centroid_bounds.grow_point(self.centroids[i as usize]);
        }
        let count = end - start;
        self.nodes[index] = Node {
            bounds,
            first: start as u32,
            count: count as u32,
        };
        if count <= 2 {
            return;
        }
        let split = if depth < SAH_DEPTH {
            self.best_split(start, end, &centroid_bounds, bounds.surface_area())
        } else {
            None
        };
        let middle = match split {
            Some(split) if split.cost < count as f64 || count > MAX_LEAF => {
                self.partition(start, end, &split, &centroid_bounds)
            }
            Some(_) => return,
            None if count <= MAX_LEAF => return,
            // Every centroid in one point, or too deep for the heuristic: halve.
            None => self.median_split(start, end, &centroid_bounds),
        };
        let left = self.nodes.len();
        self.nodes.extend([self.nodes[index]; 2]);
        self.nodes[index].first = left as u32;
        self.nodes[index].count = 0;
        self.build(left, start, middle, depth + 1);
        self.build(left + 1, middle, end, depth + 1);
    }

    /// The cheapest of the `BINS − 1` planes per axis, with both sides non-empty; None when
    /// the centroids have no extent on any axis.
    fn best_split(
        &self,
        start: usize,
        end: usize,
        centroid_bounds: &Aabb,
        parent_area: f64,
    ) -> Option<Split> {
        let parent_area = if parent_area > 0.0 { parent_area } else { 1.0 };
        let mut best: Option<Split> = None;
        for axis in 0..3 {
            let Some(binning) = Binning::new(centroid_bounds, axis) else {
                continue;
            };
            let mut bins = [(Aabb::EMPTY, 0usize); BINS];
            for &i in &self.order[start..end] {
                let bin = &mut bins[binning.bin_of(self.centroids[i as usize])];
                bin.0.grow(&self.bounds[i as usize]);
                bin.1 += 1;
            }
            // right[k]: area and count of bins k+1.. (the right side of the plane after bin k).
            let mut right = [(0.0, 0usize); BINS - 1];
            let (mut area, mut n) = (Aabb::EMPTY, 0);
            for k in (1..BINS).rev() {
                area.grow(&bins[k].0);
                n += bins[k].1;
                right[k - 1] = (area.surface_area(), n);
            }
            let (mut area, mut n) = (Aabb::EMPTY, 0);
            for (k, &(right_area, right_count)) in right.iter().enumerate() {
                area.grow(&bins[k].0);
                n += bins[k].1;
                if n == 0 || right_count == 0 {
                    continue;
                }
                let cost = TRAVERSAL_COST
                    + (area.surface_area() * n as f64 + right_area * right_count as f64)
                        / parent_area;
                if best.as_ref().is_none_or(|b| cost < b.cost) {
                    best = Some(Split {
                        axis,
                        last_left_bin: k,
                        cost,
                    });
                }
            }
        }
        best
    }

    /// Moves the split's left triangles to the front of the run; returns where the right begin.
    fn partition(
        &mut self,
        start: usize,
        end: usize,
        split: &Split,
        centroid_bounds: &Aabb,
    ) -> usize {
        let binning = Binning::new(centroid_bounds, split.axis)
            .expect("a split was only chosen on an axis with extent");
        let goes_left = |i: u32| binning.bin_of(self.centroids[i as usize]) <= split.last_left_bin;
        let run = &mut self.order[start..end];
        let mut left = 0;
        let mut right = run.len();
        while left < right {
            if goes_left(run[left]) {
                left += 1;
            } else {
                right -= 1;
                run.swap(left, right);
            }
        }
        start + left
    }

    /// Halves the run at the centroid median of the widest axis.
    fn median_split(&mut self, start: usize, end: usize, centroid_bounds: &Aabb) -> usize {
        let axis = (centroid_bounds.max - centroid_bounds.min).max_position();
        let centroids = self.centroids;
        let half = (end - start) / 2;
        self.order[start..end].select_nth_unstable_by(half, |&a, &b| {
            centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis])
        });
        start + half
    }
}

/// The binning of centroids along one axis; the heuristic and the partition share it, so a
/// triangle lands on the same side in both.
struct Binning {
    axis: usize,
    low: f64,
    bins_per_unit: f64,
}

impl Binning {
    fn new(centroid_bounds: &Aabb, axis: usize) -> Option<Self> {
        let low = centroid_bounds.min[axis];
        let extent = centroid_bounds.max[axis] - low;
        (extent > 0.0).then(|| Self {
            axis,
            low,
            bins_per_unit: BINS as f64 / extent,
        })
    }

    fn bin_of(&self, centroid: DVec3) -> usize {
        (((centroid[self.axis] - self.low) * self.bins_per_unit) as usize).min(BINS - 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::random::SplitMix64;

    fn brute_force(triangles: &[[DVec3; 3]], o: DVec3, d: DVec3, t_min: f64, t_max: f64) -> bool {
        let valid_interval = t_min < t_max;
        if !valid_interval || !o.is_finite() || !d.is_finite() || d == DVec3::ZERO {
            return false;
        }
        let ray = Ray::new(o, d, t_min, t_max);
        triangles.iter().any(|t| ray.hit_triangle(t).is_some())
    }

    /// The nearest hit's t by testing every triangle, with its index.
    fn brute_nearest(triangles: &[[DVec3; 3]], o: DVec3, d: DVec3) -> Option<(f64, usize)> {
        let ray = Ray::new(o, d, 0.0, f64::INFINITY);
        (triangles.iter().enumerate())
            .filter_map(|(i, t)| ray.hit_triangle(t).map(|(t, _)| (t, i)))
            .min_by(|a, b| a.0.total_cmp(&b.0))
    }

    fn depth(bvh: &TriangleBvh, node: usize) -> usize {
        let n = &bvh.nodes[node];
        if n.count > 0 {
            1
        } else {
            1 + depth(bvh, n.first as usize).max(depth(bvh, n.first as usize + 1))
        }
    }

    fn unit_triangle() -> TriangleBvh {
        TriangleBvh::new(vec![[
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
        ]])
    }

    /// A UV sphere whose seam and poles share vertices: closed, convex, 2·rings·segments
    /// triangles less 2·segments.
    fn uv_sphere(rings: usize, segments: usize, radius: f64) -> (Vec<DVec3>, Vec<[usize; 3]>) {
        let mut vertices = vec![DVec3::new(0.0, radius, 0.0)];
        for j in 1..rings {
            let theta = std::f64::consts::PI * j as f64 / rings as f64;
            for i in 0..segments {
                let phi = std::f64::consts::TAU * i as f64 / segments as f64;
                vertices.push(
                    radius
                        * DVec3::new(
                            theta.sin() * phi.cos(),
                            theta.cos(),
                            theta.sin() * phi.sin(),
                        ),
                );
            }
        }
        vertices.push(DVec3::new(0.0, -radius, 0.0));
        let south = vertices.len() - 1;
        let ring = |j: usize, i: usize| 1 + (j - 1) * segments + i % segments;
        let mut faces = Vec::new();
        for i in 0..segments {
            faces.push([0, ring(1, i + 1), ring(1, i)]);
            faces.push([south, ring(rings - 1, i), ring(rings - 1, i + 1)]);
            for j in 1..rings - 1 {
                let (a, b) = (ring(j, i), ring(j, i + 1));
                let (c, d) = (ring(j + 1, i), ring(j + 1, i + 1));
                faces.push([a, b, d]);
                faces.push([a, d, c]);
            }
        }
        (vertices, faces)
    }

    /// The surface of the cube [−1, 1]³ cut into an n×n grid on each face, every vertex from
    /// its integer lattice point so that faces share their border vertices exactly.
    fn tessellated_cube(n: i32) -> (Vec<DVec3>, Vec<[usize; 3]>) {
        let mut index = std::collections::HashMap::new();
        let mut vertices = Vec::new();
        let mut vertex = |p: [i32; 3]| {
            *index.entry(p).or_insert_with(|| {
                vertices.push(DVec3::from_array(
                    p.map(|c| c as f64 * 2.0 / n as f64 - 1.0),
                ));
                vertices.len() - 1
            })
        };
        let mut faces = Vec::new();
        for axis in 0..3 {
            for side in [0, n] {
                for a in 0..n {
                    for b in 0..n {
                        let corner = |da: i32, db: i32| {
                            let mut p = [0; 3];
                            p[axis] = side;
                            p[(axis + 1) % 3] = a + da;
                            p[(axis + 2) % 3] = b + db;
                            p
                        };
                        let q = [corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)]
                            .map(&mut vertex);
                        faces.push([q[0], q[1], q[2]]);
                        faces.push([q[0], q[2], q[3]]);
                    }
                }
            }
        }
        (vertices, faces)
    }

    fn soup(vertices: &[DVec3], faces: &[[usize; 3]]) -> Vec<[DVec3; 3]> {
        faces.iter().map(|f| f.map(|i| vertices[i])).collect()
    }

    /// Rays from `origins` at every vertex and at points along every edge (its midpoint and
    /// `per_edge` random ones); returns how many found nothing, through the hierarchy and by
    /// testing every triangle.
    fn escapes(
        vertices: &[DVec3],
        faces: &[[usize; 3]],
        origins: &[DVec3],
        per_edge: usize,
        random: &mut SplitMix64,
    ) -> (usize, usize, usize) {
        let triangles = soup(vertices, faces);
        let bvh = TriangleBvh::new(triangles.clone());
        assert_eq!(bvh.len(), faces.len());
        let mut targets = vertices.to_vec();
        for f in faces {
            for k in 0..3 {
                let (a, b) = (vertices[f[k]], vertices[f[(k + 1) % 3]]);
                targets.push((a + b) * 0.5);
                for _ in 0..per_edge {
                    targets.push(a + (b - a) * random.next_f64());
                }
            }
        }
        let (mut through_bvh, mut brute, mut rays) = (0, 0, 0);
        for &o in origins {
            for &target in &targets {
                let d = target - o;
                rays += 1;
                through_bvh += usize::from(!bvh.occluded(o, d, 0.0, f64::INFINITY));
                brute += usize::from(!brute_force(&triangles, o, d, 0.0, f64::INFINITY));
            }
        }
        (through_bvh, brute, rays)
    }

    #[test]
    fn single_triangle_hit_from_either_side_and_inside_the_interval() {
        let bvh = unit_triangle();
        let down = DVec3::new(0.0, 0.0, -1.0);
        assert!(bvh.occluded(DVec3::new(0.25, 0.25, 1.0), down, 0.0, f64::INFINITY));
        assert!(
            bvh.occluded(DVec3::new(0.25, 0.25, -1.0), -down, 0.0, 10.0),
            "back face"
        );
        // Non-unit direction: the hit is at t = 0.5.
        assert!(bvh.occluded(DVec3::new(0.25, 0.25, 1.0), 2.0 * down, 0.0, 0.51));
        assert!(!bvh.occluded(DVec3::new(0.25, 0.25, 1.0), 2.0 * down, 0.0, 0.49));
        assert!(!bvh.occluded(DVec3::new(0.25, 0.25, 1.0), 2.0 * down, 0.51, 10.0));
    }

    #[test]
    fn single_triangle_missed_outside_behind_beyond_and_parallel() {
        let bvh = unit_triangle();
        let down = DVec3::new(0.0, 0.0, -1.0);
        assert!(
            !bvh.occluded(DVec3::new(0.6, 0.6, 1.0), down, 0.0, f64::INFINITY),
            "outside"
        );
        assert!(
            !bvh.occluded(DVec3::new(-0.1, 0.5, 1.0), down, 0.0, f64::INFINITY),
            "outside"
        );
        assert!(
            !bvh.occluded(DVec3::new(0.25, 0.25, -1.0), down, 0.0, f64::INFINITY),
            "behind"
        );
        assert!(
            !bvh.occluded(DVec3::new(0.25, 0.25, 1.0), down, 0.0, 0.999),
            "beyond t_max"
        );
        assert!(
            !bvh.occluded(DVec3::new(0.25, 0.25, 1.0), down, 1.001, 5.0),
            "before t_min"
        );
        // Open interval: a hit exactly at t_max (or t_min) does not count.
        assert!(!bvh.occluded(DVec3::new(0.25, 0.25, 1.0), down, 0.0, 1.0));
        assert!(!bvh.occluded(DVec3::new(0.25, 0.25, 1.0), down, 1.0, 2.0));
        let along_x = DVec3::X;
        assert!(
            !bvh.occluded(DVec3::new(-1.0, 0.25, 0.5), along_x, 0.0, f64::INFINITY),
            "parallel above"
        );
        assert!(
            !bvh.occluded(DVec3::new(-1.0, 0.25, 0.0), along_x, 0.0, f64::INFINITY),
            "in the plane"
        );
    }

    #[test]
    fn single_triangle_edges_and_vertices_count_as_hits() {
        let bvh = unit_triangle();
        let down = DVec3::new(0.0, 0.0, -1.0);
        for p in [
            (0.0, 0.0),
            (1.0, 0.0),
            (0.0, 1.0),
            (0.5, 0.0),
            (0.0, 0.5),
            (0.5, 0.5),
        ] {
            assert!(
                bvh.occluded(DVec3::new(p.0, p.1, 1.0), down, 0.0, f64::INFINITY),
                "{p:?}"
            );
        }
    }

    #[test]
    fn closed_box_occludes_every_ray_from_inside() {
        let (vertices, faces) = tessellated_cube(1);
        let bvh = TriangleBvh::new(soup(&vertices, &faces));
        assert_eq!(bvh.len(), 12);
        let mut random = SplitMix64(7);
        for _ in 0..5_000 {
            let o = DVec3::new(
                random.range(-0.99, 0.99),
                random.range(-0.99, 0.99),
                random.range(-0.99, 0.99),
            );
            let mut d = random.unit_vector() * random.range(0.01, 100.0);
            // Some directions along the axes and the box's planes, where slabs divide by 0.
            if random.next_f64() < 0.3 {
                d[(random.next_u64() % 3) as usize] = 0.0;
            }
            if random.next_f64() < 0.1 {
                d[(random.next_u64() % 3) as usize] = 0.0;
            }
            if d == DVec3::ZERO {
                continue;
            }
            assert!(
                bvh.occluded(o, d, 0.0, f64::INFINITY),
                "escaped from {o} along {d}"
            );
        }
    }

    #[test]
    fn rays_at_vertices_and_edges_of_a_uv_sphere_never_escape() {
        let (vertices, faces) = uv_sphere(24, 40, 1.5);
        let mut random = SplitMix64(11);
        let mut origins = vec![DVec3::ZERO, DVec3::new(0.0, 0.3, 0.0)];
        origins.extend((0..2).map(|_| random.unit_vector() * random.range(0.0, 1.0)));
        let (through_bvh, brute, rays) = escapes(&vertices, &faces, &origins, 1, &mut random);
        assert!(rays > 20_000, "{rays}");
        assert_eq!((through_bvh, brute), (0, 0), "escaped out of {rays} rays");
    }

    #[test]
    fn rays_at_vertices_and_edges_of_a_tessellated_cube_never_escape() {
        // From the centre the rays to the lattice run along axes and grid planes, so the slab
        // test sees origins exactly on box faces with zero direction components.
        let (vertices, faces) = tessellated_cube(8);
        let mut random = SplitMix64(13);
        let mut origins = vec![
            DVec3::ZERO,
            DVec3::new(0.25, 0.0, -0.5),
            DVec3::new(0.25, 0.5, 0.75),
        ];
        origins.push(DVec3::new(
            random.range(-0.9, 0.9),
            random.range(-0.9, 0.9),
            random.range(-0.9, 0.9),
        ));
        let (through_bvh, brute, rays) = escapes(&vertices, &faces, &origins, 1, &mut random);
        assert!(rays > 10_000, "{rays}");
        assert_eq!((through_bvh, brute), (0, 0), "escaped out of {rays} rays");
    }

    #[test]
    fn bvh_agrees_with_testing_every_triangle_on_random_rays() {
        let mut random = SplitMix64(2026);
        let triangles: Vec<[DVec3; 3]> = (0..5_000)
            .map(|_| {
                let centre = DVec3::new(
                    random.range(-10.0, 10.0),
                    random.range(-10.0, 10.0),
                    random.range(-10.0, 10.0),
                );
                let size = random.range(0.05, 1.5);
                [0, 1, 2].map(|_| centre + random.unit_vector() * size)
            })
            .collect();
        let bvh = TriangleBvh::new(triangles.clone());
        assert_eq!(bvh.len(), 5_000);
        let (mut hits, rays) = (0, 10_000);
        for _ in 0..rays {
            let mut o = DVec3::new(
                random.range(-12.0, 12.0),
                random.range(-12.0, 12.0),
                random.range(-12.0, 12.0),
            );
            let mut d = random.unit_vector() * random.range(0.01, 50.0);
            // Rays along the axes from origins on the coordinates of a vertex, which box faces
            // share: the 0·inf cases of the slab test.
            if random.next_f64() < 0.25 {
                let v = triangles[(random.next_u64() % 5_000) as usize]
                    [(random.next_u64() % 3) as usize];
                let axis = (random.next_u64() % 3) as usize;
                o[axis] = v[axis];
                d[axis] = 0.0;
                if random.next_f64() < 0.5 {
                    let other = (axis + 1) % 3;
                    o[other] = v[other];
                    d[other] = 0.0;
                }
            }
            let t_min = [0.0, 1e-6, random.range(0.0, 0.5), -1.0][(random.next_u64() % 4) as usize];
            let t_max = if random.next_f64() < 0.5 {
                f64::INFINITY
            } else {
                t_min + random.range(0.0, 1.0)
            };
            let expected = brute_force(&triangles, o, d, t_min, t_max);
            assert_eq!(
                bvh.occluded(o, d, t_min, t_max),
                expected,
                "from {o} along {d}, t in ({t_min}, {t_max})"
            );
            hits += usize::from(expected);
        }
        // Both answers are common, or the comparison proves little.
        assert!(
            hits > rays / 10 && hits < rays * 9 / 10,
            "{hits} hits of {rays}"
        );
    }

    #[test]
    fn closest_hit_is_the_nearest_of_every_triangle_and_skips_what_it_is_told_to() {
        let mut random = SplitMix64(77);
        // A few degenerate triangles first, dropped by the build: indices must still be the
        // caller's.
        let mut triangles = vec![[DVec3::ONE; 3], [DVec3::NAN, DVec3::ZERO, DVec3::X]];
        triangles.extend((0..3_000).map(|_| {
            let centre = DVec3::new(
                random.range(-10.0, 10.0),
                random.range(-10.0, 10.0),
                random.range(-10.0, 10.0),
            );
            [0, 1, 2].map(|_| centre + random.unit_vector() * random.range(0.1, 2.0))
        }));
        let bvh = TriangleBvh::new(triangles.clone());
        let mut hits = 0;
        for _ in 0..5_000 {
            let o = DVec3::new(
                random.range(-12.0, 12.0),
                random.range(-12.0, 12.0),
                random.range(-12.0, 12.0),
            );
            let d = random.unit_vector();
            let expected = brute_nearest(&triangles, o, d);
            let got = bvh.closest_hit(o, d, 0.0, f64::INFINITY, |_, _| true);
            assert_eq!(
                got.map(|h| h.t),
                expected.map(|e| e.0),
                "from {o} along {d}"
            );
            if let Some(hit) = got {
                hits += 1;
                // The barycentric point of the triangle returned lies on the ray.
                let corners = triangles[hit.triangle as usize];
                let on_triangle = (0..3)
                    .map(|k| corners[k] * hit.barycentric[k])
                    .sum::<DVec3>();
                let on_ray = o + d * hit.t;
                assert!(
                    (on_triangle - on_ray).length() < 1e-9,
                    "{on_triangle} vs {on_ray}"
                );
                // Skipping the nearest finds the next one, never a nearer one.
                let next = bvh.closest_hit(o, d, 0.0, f64::INFINITY, |t, _| t != hit.triangle);
                if let Some(next) = next {
                    assert!(next.t >= hit.t && next.triangle != hit.triangle);
                }
            }
        }
        assert!(hits > 500 && hits < 4_500, "{hits} hits of 5000");
        assert!(
            bvh.closest_hit(DVec3::ZERO, DVec3::X, 0.0, f64::INFINITY, |_, _| false)
                .is_none()
        );
    }

    #[test]
    fn empty_bvh_never_occludes() {
        for bvh in [
            TriangleBvh::new(Vec::new()),
            TriangleBvh::new(vec![[DVec3::ONE; 3]]),
        ] {
            assert!(bvh.is_empty());
            assert_eq!(bvh.len(), 0);
            assert!(!bvh.occluded(DVec3::ZERO, DVec3::X, 0.0, f64::INFINITY));
            assert!(!bvh.occluded(DVec3::ONE, DVec3::X, f64::NEG_INFINITY, f64::INFINITY));
        }
    }

    #[test]
    fn degenerate_and_non_finite_triangles_are_dropped_and_nan_queries_meet_nothing() {
        let good = [DVec3::ZERO, DVec3::X, DVec3::Y];
        let bvh = TriangleBvh::new(vec![
            good,
            [DVec3::ZERO, DVec3::X, DVec3::X * 2.0],
            [DVec3::ZERO, DVec3::NAN, DVec3::Y],
            [DVec3::ZERO, DVec3::X * f64::INFINITY, DVec3::Y],
            [DVec3::ZERO, DVec3::X * 1e300, DVec3::Y * 1e300],
        ]);
        assert_eq!(bvh.len(), 1);
        let (o, d) = (DVec3::new(0.2, 0.2, 1.0), DVec3::NEG_Z);
        assert!(bvh.occluded(o, d, 0.0, f64::INFINITY));
        assert!(!bvh.occluded(DVec3::NAN, d, 0.0, f64::INFINITY));
        assert!(!bvh.occluded(o, DVec3::NAN, 0.0, f64::INFINITY));
        assert!(!bvh.occluded(o, DVec3::new(0.0, f64::NAN, -1.0), 0.0, f64::INFINITY));
        assert!(!bvh.occluded(o, DVec3::new(f64::INFINITY, 0.0, -1.0), 0.0, f64::INFINITY));
        assert!(!bvh.occluded(o, DVec3::ZERO, 0.0, f64::INFINITY));
        assert!(!bvh.occluded(o, d, f64::NAN, f64::INFINITY));
        assert!(!bvh.occluded(o, d, 0.0, f64::NAN));
        assert!(!bvh.occluded(o, d, 2.0, 1.0));
    }

    #[test]
    fn depth_stays_within_the_traversal_stack_on_a_skewed_scene() {
        // Triangles at x = 1.5^i: the heuristic peels one off at a time, the deepest a tree
        // gets; past SAH_DEPTH the median takes over.
        let triangles: Vec<[DVec3; 3]> = (0..1_500)
            .map(|i| {
                let x = 1.5f64.powi(i);
                [
                    DVec3::new(x, 0.0, 0.0),
                    DVec3::new(x, 1.0, 0.0),
                    DVec3::new(x, 0.0, 1.0),
                ]
            })
            .collect();
        let bvh = TriangleBvh::new(triangles.clone());
        let d = depth(&bvh, 0);
        assert!(d > SAH_DEPTH && d <= STACK_SIZE, "depth {d}");
        let o = DVec3::new(-1.0, 0.25, 0.25);
        assert!(bvh.occluded(o, DVec3::X, 0.0, f64::INFINITY));
    }

    #[test]
    fn shared_across_threads() {
        fn send_sync<T: Send + Sync>(_: &T) {}
        let (vertices, faces) = uv_sphere(8, 12, 1.0);
        let bvh = TriangleBvh::new(soup(&vertices, &faces));
        send_sync(&bvh);
        std::thread::scope(|s| {
            for k in 0..2 {
                let bvh = &bvh;
                s.spawn(move || {
                    assert!(bvh.occluded(
                        DVec3::splat(0.1 * k as f64),
                        DVec3::X,
                        0.0,
                        f64::INFINITY
                    ))
                });
            }
        });
    }

    /// A 400 000-triangle height field: build time, then a million shadow rays to a point light
    /// and a million to a directional one. Run in release:
    /// `cargo test -p engine --release --lib bvh -- --ignored --nocapture`.
    #[test]
    #[ignore = "timing; run in release with --ignored --nocapture"]
    fn timing_400k_triangles() {
        let n = 448;
        let height = |i: usize, j: usize| {
            let (x, z) = (
                i as f64 / n as f64 * 40.0 - 20.0,
                j as f64 / n as f64 * 40.0 - 20.0,
            );
            2.0 * (x * 0.7).sin() * (z * 0.5).cos() + 0.5 * (x * 3.1 + z * 1.7).sin()
        };
        let point = |i: usize, j: usize| {
            DVec3::new(
                i as f64 / n as f64 * 40.0 - 20.0,
                height(i, j),
                j as f64 / n as f64 * 40.0 - 20.0,
            )
        };
        let mut triangles = Vec::with_capacity(2 * n * n);
        for i in 0..n {
            for j in 0..n {
                let (a, b, c, d) = (
                    point(i, j),
                    point(i + 1, j),
                    point(i + 1, j + 1),
                    point(i, j + 1),
                );
                triangles.push([a, b, c]);
                triangles.push([a, c, d]);
            }
        }
        let start = std::time::Instant::now();
        let bvh = TriangleBvh::new(triangles);
        let build = start.elapsed();
        let mut random = SplitMix64(5);
        let queries = 1_000_000;
        let origins: Vec<DVec3> = (0..queries)
            .map(|_| {
                let (i, j) = (
                    (random.next_u64() % n as u64) as usize,
                    (random.next_u64() % n as u64) as usize,
                );
                point(i, j) + DVec3::new(0.0, 1e-3, 0.0)
            })
            .collect();
        let light = DVec3::new(5.0, 8.0, -3.0);
        let start = std::time::Instant::now();
        let to_point = origins
            .iter()
            .filter(|&&o| bvh.occluded(o, light - o, 1e-6, 1.0))
            .count();
        let point_time = start.elapsed();
        let sun = DVec3::new(0.6, 0.35, 0.2);
        let start = std::time::Instant::now();
        let to_sun = origins
            .iter()
            .filter(|&&o| bvh.occluded(o, sun, 1e-6, f64::INFINITY))
            .count();
        let sun_time = start.elapsed();
        println!(
            "{} triangles, {} nodes, depth {}: build {:.0} ms; {queries} rays to a point light {:.2} s \
             ({:.1}% shadowed), to a directional light {:.2} s ({:.1}% shadowed)",
            bvh.len(),
            bvh.nodes.len(),
            depth(&bvh, 0),
            build.as_secs_f64() * 1e3,
            point_time.as_secs_f64(),
            to_point as f64 / queries as f64 * 100.0,
            sun_time.as_secs_f64(),
            to_sun as f64 / queries as f64 * 100.0,
        );
    }
}
