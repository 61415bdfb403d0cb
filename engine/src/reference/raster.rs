//! Rasterisation: pixel centres, the top-left fill rule, reverse-Z depth, perspective-correct
//! interpolation.
//!
//! Fill rule: a pixel centre exactly on an edge belongs to the triangle only if the edge is a
//! top edge (horizontal, the triangle below it) or a left edge — the rule of Direct3D and
//! Vulkan, so two triangles sharing an edge never both cover a pixel and never leave a gap.
//! The GPU snaps vertices to 1/256 pixel first; the reference does not, so coverage can
//! differ at silhouettes, which the metrics count apart.

use glam::{DVec3, UVec2};

use super::{ClippedTriangle, NO_OBJECT, ReferenceImage, ShadingContext, TriangleShading};

/// A vertex in screen space: pixel position, depth, 1/w, and the attributes divided by w.
#[derive(Clone, Copy, Debug)]
struct ScreenVertex {
    x: f64,
    y: f64,
    depth: f64,
    inv_w: f64,
    world_over_w: DVec3,
    normal_over_w: DVec3,
    colour_over_w: DVec3,
}

fn to_screen(v: &super::RefVertex, size: UVec2) -> ScreenVertex {
    let inv_w = 1.0 / v.clip.w;
    ScreenVertex {
        x: (v.clip.x * inv_w + 1.0) * 0.5 * size.x as f64,
        y: (1.0 - v.clip.y * inv_w) * 0.5 * size.y as f64,
        depth: v.clip.z * inv_w,
        inv_w,
        world_over_w: v.world * inv_w,
        normal_over_w: v.normal * inv_w,
        colour_over_w: v.colour * inv_w,
    }
}

/// `(b − a) × (p − a)`: positive on the inner side of edge a→b once the triangle is oriented.
fn edge(a: &ScreenVertex, b: &ScreenVertex, px: f64, py: f64) -> f64 {
    (b.x - a.x) * (py - a.y) - (b.y - a.y) * (px - a.x)
}

/// Whether a pixel centre lying exactly on edge a→b belongs to the triangle (top-left rule,
/// y pointing down, triangle oriented so the edge functions are positive inside).
fn owns_edge(a: &ScreenVertex, b: &ScreenVertex) -> bool {
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    (dy == 0.0 && dx > 0.0) || dy < 0.0
}

pub(crate) fn rasterize(
    triangles: &[ClippedTriangle],
    context: &ShadingContext,
    size: UVec2,
    clear: DVec3,
    threads: usize,
) -> ReferenceImage {
    let (width, height) = (size.x as usize, size.y as usize);
    let pixel_count = width * height;
    let mut image = ReferenceImage {
        width: size.x,
        height: size.y,
        colour: vec![clear; pixel_count],
        unclamped: vec![clear; pixel_count],
        depth: vec![0.0; pixel_count],
        object: vec![NO_OBJECT; pixel_count],
    };
    let screen: Vec<[ScreenVertex; 3]> = triangles
        .iter()
        .map(|t| t.vertices.map(|v| to_screen(&v, size)))
        .collect();

    let threads = threads.clamp(1, height.max(1));
    let rows_per_band = height.div_ceil(threads);
    let bands: Vec<(usize, &mut [DVec3], &mut [DVec3], &mut [f64], &mut [u32])> = image
        .colour
        .chunks_mut(rows_per_band * width)
        .zip(image.unclamped.chunks_mut(rows_per_band * width))
        .zip(image.depth.chunks_mut(rows_per_band * width))
        .zip(image.object.chunks_mut(rows_per_band * width))
        .enumerate()
        .map(|(i, (((c, u), d), o))| (i * rows_per_band, c, u, d, o))
        .collect();
    std::thread::scope(|scope| {
        for (first_row, colour, unclamped, depth, object) in bands {
            let screen = &screen;
            scope.spawn(move || {
                let rows = colour.len() / width;
                let band = Band {
                    first_row,
                    rows,
                    width,
                    colour,
                    unclamped,
                    depth,
                    object,
                };
                band.draw(triangles, screen, context);
            });
        }
    });
    image
}

/// A horizontal strip of the image, rendered by one thread.
struct Band<'a> {
    first_row: usize,
    rows: usize,
    width: usize,
    colour: &'a mut [DVec3],
    unclamped: &'a mut [DVec3],
    depth: &'a mut [f64],
    object: &'a mut [u32],
}

impl Band<'_> {
    fn draw(
        mut self,
        triangles: &[ClippedTriangle],
        screen: &[[ScreenVertex; 3]],
        context: &ShadingContext,
    ) {
        for (triangle, vertices) in triangles.iter().zip(screen) {
            self.draw_triangle(triangle, vertices, context);
        }
    }

    fn draw_triangle(
        &mut self,
        triangle: &ClippedTriangle,
        v: &[ScreenVertex; 3],
        context: &ShadingContext,
    ) {
        let [mut a, mut b, c] = *v;
        let mut area = edge(&a, &b, c.x, c.y);
        if !(area.is_finite()) || area == 0.0 {
            return; // degenerate (zero area on screen, or seen edge-on)
        }
        if area < 0.0 {
            std::mem::swap(&mut a, &mut b);
            area = -area;
        }
        let min_x = a.x.min(b.x).min(c.x).floor().max(0.0) as usize;
        let max_x = (a.x.max(b.x).max(c.x).ceil() as usize).min(self.width);
        let band_top = self.first_row as f64;
        let min_y = (a.y.min(b.y).min(c.y).floor().max(band_top) as usize).max(self.first_row);
        let max_y =
            (a.y.max(b.y).max(c.y).ceil().max(0.0) as usize).min(self.first_row + self.rows);
        let (own_bc, own_ca, own_ab) = (owns_edge(&b, &c), owns_edge(&c, &a), owns_edge(&a, &b));
        for y in min_y..max_y {
            let py = y as f64 + 0.5;
            for x in min_x..max_x {
                let px = x as f64 + 0.5;
                let w0 = edge(&b, &c, px, py);
                let w1 = edge(&c, &a, px, py);
                let w2 = edge(&a, &b, px, py);
                let inside = |w: f64, owns: bool| w > 0.0 || (w == 0.0 && owns);
                if !(inside(w0, own_bc) && inside(w1, own_ca) && inside(w2, own_ab)) {
                    continue;
                }
                let (l0, l1, l2) = (w0 / area, w1 / area, w2 / area);
                let depth = l0 * a.depth + l1 * b.depth + l2 * c.depth;
                let i = (y - self.first_row) * self.width + x;
                if depth <= self.depth[i] {
                    continue; // reverse-Z: greater is nearer; ties keep the first drawn
                }
                // Perspective-correct: interpolate attribute/w and 1/w, then divide.
                let inv_w = l0 * a.inv_w + l1 * b.inv_w + l2 * c.inv_w;
                let lerp =
                    |f: fn(&ScreenVertex) -> DVec3| (f(&a) * l0 + f(&b) * l1 + f(&c) * l2) / inv_w;
                let lit = match triangle.shading {
                    TriangleShading::Phong(material) => {
                        let world = lerp(|v| v.world_over_w);
                        let normal = lerp(|v| v.normal_over_w);
                        context.shade(world, normal, &material)
                    }
                    TriangleShading::Gouraud => lerp(|v| v.colour_over_w),
                    TriangleShading::Flat(colour) => colour,
                };
                self.depth[i] = depth;
                self.object[i] = triangle.object;
                self.unclamped[i] = lit;
                self.colour[i] = lit.clamp(DVec3::ZERO, DVec3::ONE);
            }
        }
    }
}
