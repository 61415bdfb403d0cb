//! Rasterisation: pixel centres, the top-left fill rule, reverse-Z depth, perspective-correct
//! interpolation, texture sampling and blending.
//!
//! Fill rule: a pixel centre exactly on an edge belongs to the triangle only if the edge is a
//! top edge (horizontal, the triangle below it) or a left edge — the rule of Direct3D and
//! Vulkan, so two triangles sharing an edge never both cover a pixel and never leave a gap.
//! The GPU snaps vertices to 1/256 pixel first; the reference does not, so coverage can
//! differ at silhouettes, which the metrics count apart.
//!
//! Supersampling: with a grid of N×N samples per pixel (`rasterize`'s `grid`), coverage,
//! depth, the alpha test and blending are taken at each sample (jittered stratified
//! positions, one per cell of the N×N grid, fixed by a hash of pixel and sample), while each
//! triangle is shaded once per pixel it covers at any sample, at the pixel centre
//! (extrapolated when the centre lies outside it) — what the GPU's MSAA does, so that the two
//! differ in where coverage is sampled, not in where colour is. The samples are box-filtered
//! in linear colour. Depth, the object map and the exact shadow visibility stay those of the
//! pixel centre (N = 1 is the centre alone: the unsupersampled picture, bit for bit).
//!
//! Textures are sampled trilinearly at a level of detail from the exact screen-space
//! derivatives of the texture coordinates (one pixel right and one down, on the triangle's
//! plane), as a GPU's sampler does from its 2×2 quads.

use glam::{DVec2, DVec3, UVec2};

use crate::colour::{linear_to_srgb, srgb_to_linear};
use crate::reference::image::{NO_OBJECT, OpticalKind, PixelOptics, ReferenceImage};
use crate::reference::shading::{
    ClippedTriangle, DrawShading, RefVertex, ShadingContext, TriangleShading,
};
use crate::reference::shadow;
use crate::reference::trace::SurfacePoint;
use crate::scene::TextureStore;

/// A vertex in screen space: pixel position, depth, 1/w, and the attributes divided by w.
#[derive(Clone, Copy, Debug)]
struct ScreenVertex {
    x: f64,
    y: f64,
    depth: f64,
    inv_w: f64,
    vertex: RefVertex,
}

fn to_screen(v: &RefVertex, size: UVec2) -> ScreenVertex {
    let inv_w = 1.0 / v.clip.w;
    ScreenVertex {
        x: (v.clip.x * inv_w + 1.0) * 0.5 * size.x as f64,
        y: (1.0 - v.clip.y * inv_w) * 0.5 * size.y as f64,
        depth: v.clip.z * inv_w,
        inv_w,
        vertex: *v,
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

/// The most samples a band of rows holds at once (56 bytes each): bands are cut to it, so
/// that an 8×8 grid over a large image is rendered band after band, not all at once.
const MAX_BAND_SAMPLES: usize = 1 << 21;
/// The most samples all threads' bands hold at once (448 MiB): fewer threads work at a time
/// where bands are large, so memory does not grow with the number of cores either.
const MAX_LIVE_SAMPLES: usize = 1 << 23;

/// The position in its pixel (0–1) of sample `s` of an N×N grid: the centre for N = 1, else
/// a point in cell `s`, jittered by a hash of the pixel and the sample.
fn sample_offset(x: usize, y: usize, s: usize, grid: usize) -> (f64, f64) {
    if grid == 1 {
        return (0.5, 0.5);
    }
    let mut h = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ (s as u64).wrapping_mul(0x1656_67B1_9E37_79F9);
    // splitmix64's finaliser.
    h = (h ^ (h >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h = (h ^ (h >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    h ^= h >> 31;
    let unit = |bits: u64| (bits >> 11) as f64 / (1u64 << 53) as f64;
    let (jx, jy) = (unit(h), unit(h.rotate_left(32)));
    let (cx, cy) = ((s % grid) as f64, (s / grid) as f64);
    ((cx + jx) / grid as f64, (cy + jy) / grid as f64)
}

pub(crate) fn rasterize(
    (triangles, shading): &(Vec<ClippedTriangle>, DrawShading<'_>),
    textures: &TextureStore,
    size: UVec2,
    clear: DVec3,
    threads: usize,
    blended: bool,
    grid: u32,
) -> ReferenceImage {
    let (width, height) = (size.x as usize, size.y as usize);
    let grid = grid.max(1) as usize;
    let samples_per_pixel = grid * grid;
    let mut image = ReferenceImage::blank(size, clear);
    let screen: Vec<[ScreenVertex; 3]> = triangles
        .iter()
        .map(|t| t.vertices.map(|v| to_screen(&v, size)))
        .collect();

    let threads = threads.clamp(1, height.max(1));
    let most_rows = (MAX_BAND_SAMPLES / (width * samples_per_pixel).max(1)).max(1);
    let rows_per_band = height.div_ceil(threads).min(most_rows);
    let band_len = rows_per_band * width;
    let threads = threads.min((MAX_LIVE_SAMPLES / (band_len * samples_per_pixel).max(1)).max(1));
    let bands: Vec<_> = image
        .colour
        .chunks_mut(band_len)
        .zip(image.unclamped.chunks_mut(band_len))
        .zip(image.depth.chunks_mut(band_len))
        .zip(image.object.chunks_mut(band_len))
        .zip(image.visibility.chunks_mut(band_len))
        .zip(image.visibility_compared.chunks_mut(band_len))
        .zip(image.optics.chunks_mut(band_len))
        .enumerate()
        .map(|(i, ((((((c, u), d), o), v), vc), op))| (i * rows_per_band, c, u, d, o, v, vc, op))
        .collect();
    // Threads take the bands in turn; each band's image does not depend on which.
    let bands = std::sync::Mutex::new(bands);
    std::thread::scope(|scope| {
        for _ in 0..threads {
            let (screen, bands) = (&screen, &bands);
            scope.spawn(move || {
                loop {
                    let next = bands.lock().unwrap_or_else(|p| p.into_inner()).pop();
                    let Some((
                        first_row,
                        colour,
                        unclamped,
                        depth,
                        object,
                        visibility,
                        compared,
                        optics,
                    )) = next
                    else {
                        break;
                    };
                    let rows = colour.len() / width;
                    let samples = rows * width * samples_per_pixel;
                    let mut band = Band {
                        first_row,
                        rows,
                        width,
                        grid,
                        sample_colour: vec![clear; samples],
                        sample_unclamped: vec![clear; samples],
                        sample_depth: vec![0.0; samples],
                        depth,
                        object,
                        visibility,
                        visibility_compared: compared,
                        optics,
                        blended,
                    };
                    for (triangle, vertices) in triangles.iter().zip(screen) {
                        band.draw_triangle(triangle, vertices, shading, textures);
                    }
                    band.resolve(colour, unclamped);
                }
            });
        }
    });
    image
}

/// A horizontal strip of the image, rendered by one thread: its samples, and the centre's
/// depth, object and visibility.
struct Band<'a> {
    first_row: usize,
    rows: usize,
    width: usize,
    /// N: N×N samples per pixel.
    grid: usize,
    /// Per sample (pixel-major): the clamped colour, the unclamped one, reverse-Z depth.
    sample_colour: Vec<DVec3>,
    sample_unclamped: Vec<DVec3>,
    sample_depth: Vec<f64>,
    depth: &'a mut [f64],
    object: &'a mut [u32],
    visibility: &'a mut [[f64; 4]],
    visibility_compared: &'a mut [u8],
    optics: &'a mut [PixelOptics],
    /// The frame has transparent objects: the target holds 8-bit sRGB between draws.
    blended: bool,
}

/// Perspective-correct barycentric weights at a point (extrapolated outside the triangle).
fn weights(
    a: &ScreenVertex,
    b: &ScreenVertex,
    c: &ScreenVertex,
    area: f64,
    px: f64,
    py: f64,
) -> [f64; 3] {
    let l = [
        edge(b, c, px, py) / area,
        edge(c, a, px, py) / area,
        edge(a, b, px, py) / area,
    ];
    let inv_w = l[0] * a.inv_w + l[1] * b.inv_w + l[2] * c.inv_w;
    [
        l[0] * a.inv_w / inv_w,
        l[1] * b.inv_w / inv_w,
        l[2] * c.inv_w / inv_w,
    ]
}

fn mix<T: std::ops::Mul<f64, Output = T> + std::ops::Add<Output = T>>(w: [f64; 3], f: [T; 3]) -> T {
    let [f0, f1, f2] = f;
    f0 * w[0] + f1 * w[1] + f2 * w[2]
}

/// The object id of a pixel where a transparent surface covers what was there: one id for
/// the pair, so that a silhouette seen through glass still changes the id (an edge).
fn seen_through(below: u32, pane: u32) -> u32 {
    let id = (below.rotate_left(13) ^ pane).wrapping_mul(0x9E37_79B1) ^ 0x5BD1_E995;
    if id == NO_OBJECT { id - 1 } else { id }
}

/// The value an 8-bit sRGB target stores for a linear colour, back in linear.
fn quantise(c: DVec3) -> DVec3 {
    let q = |v: f64| srgb_to_linear((linear_to_srgb(v) * 255.0).round() / 255.0);
    DVec3::new(q(c.x), q(c.y), q(c.z))
}

/// The exact visibility of the frame's first four shadow-casting lights at a pixel's opaque
/// surface (NaN where a light cannot reach it), and which of them count in the shadow figures
/// (see [`ReferenceImage::visibility`]).
fn exact_visibility(
    context: &ShadingContext,
    rays: &shadow::ShadowRays,
    receives: bool,
    p: DVec3,
    normal: DVec3,
    geometric_normal: DVec3,
    material: &crate::scene::Material,
) -> ([f64; 4], u8) {
    let mut out = [f64::NAN; 4];
    let mut compared = 0u8;
    let surface = material.surface_at(p, normal, context.to_viewer(p));
    for (slot, &index) in rays.slots.iter().enumerate() {
        let light = &context.lights[index];
        let b = crate::lighting::f64::light_breakdown(light, &surface);
        // f_att is 0 past the range; f_dir 0 outside a cone or flaps, and behind a spot.
        if b.f_att > 0.0 && b.f_dir > 0.0 {
            out[slot] = if receives {
                rays.visibility(light, p, geometric_normal, context.eye)
            } else {
                1.0
            };
            if b.n_dot_l >= shadow::MIN_COMPARED_N_DOT_L {
                compared |= 1 << slot;
            }
        }
    }
    (out, compared)
}

impl Band<'_> {
    /// The box filter: each pixel's samples averaged, in linear colour.
    fn resolve(&self, colour: &mut [DVec3], unclamped: &mut [DVec3]) {
        let n = self.grid * self.grid;
        let mean = |samples: &[DVec3]| samples.iter().fold(DVec3::ZERO, |a, &b| a + b) / n as f64;
        for (i, (c, u)) in colour.iter_mut().zip(unclamped.iter_mut()).enumerate() {
            *c = mean(&self.sample_colour[i * n..(i + 1) * n]);
            *u = mean(&self.sample_unclamped[i * n..(i + 1) * n]);
        }
    }

    fn draw_triangle(
        &mut self,
        triangle: &ClippedTriangle,
        v: &[ScreenVertex; 3],
        shading: &DrawShading<'_>,
        textures: &TextureStore,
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
        let material = &triangle.material;
        let transparent = material.is_transparent();
        let texture = material.texture.and_then(|h| textures.get(h));
        let min_x = a.x.min(b.x).min(c.x).floor().max(0.0) as usize;
        let max_x = (a.x.max(b.x).max(c.x).ceil() as usize).min(self.width);
        let min_y =
            (a.y.min(b.y).min(c.y).floor().max(self.first_row as f64) as usize).max(self.first_row);
        let max_y =
            (a.y.max(b.y).max(c.y).ceil().max(0.0) as usize).min(self.first_row + self.rows);
        let (own_bc, own_ca, own_ab) = (owns_edge(&b, &c), owns_edge(&c, &a), owns_edge(&a, &b));
        let vx = [a.vertex, b.vertex, c.vertex];
        let front = triangle.front_facing;
        let samples_per_pixel = self.grid * self.grid;
        let inside = |w: f64, owns: bool| w > 0.0 || (w == 0.0 && owns);
        // Whether a point is covered (top-left rule), and its depth there.
        let covers = |px: f64, py: f64| -> Option<f64> {
            let w0 = edge(&b, &c, px, py);
            let w1 = edge(&c, &a, px, py);
            let w2 = edge(&a, &b, px, py);
            (inside(w0, own_bc) && inside(w1, own_ca) && inside(w2, own_ab)).then(|| {
                let (l0, l1, l2) = (w0 / area, w1 / area, w2 / area);
                l0 * a.depth + l1 * b.depth + l2 * c.depth
            })
        };
        // The samples of this pixel that the triangle covers in front of what they hold.
        let mut passing: Vec<(usize, f64, f64, f64)> = Vec::with_capacity(samples_per_pixel);
        for y in min_y..max_y {
            let py = y as f64 + 0.5;
            for x in min_x..max_x {
                let px = x as f64 + 0.5;
                let i = (y - self.first_row) * self.width + x;
                // The centre: depth, object and visibility are its.
                let centre = covers(px, py).filter(|&depth| depth > self.depth[i]);
                passing.clear();
                for s in 0..samples_per_pixel {
                    let (ox, oy) = sample_offset(x, y, s, self.grid);
                    let (sx, sy) = (x as f64 + ox, y as f64 + oy);
                    let k = i * samples_per_pixel + s;
                    // Reverse-Z: greater is nearer; ties keep the first drawn.
                    if let Some(depth) = covers(sx, sy).filter(|&d| d > self.sample_depth[k]) {
                        passing.push((k, depth, sx, sy));
                    }
                }
                if passing.is_empty() && centre.is_none() {
                    continue;
                }
                let depth = centre.unwrap_or(0.0);
                let w = weights(&a, &b, &c, area, px, py);
                let lights = &shading.lights[triangle.draw];
                let world = mix(w, vx.map(|v| v.world));
                let normal = mix(w, vx.map(|v| v.normal));
                let normal = if front { normal } else { -normal };
                let context = shading.context;
                let n_g = triangle.geometric_normal;
                // The Gouraud and flat paths: the base terms plus each shadow slot's terms
                // times its visibility at this fragment.
                let with_slots = |parts: [(DVec3, DVec3); 3]| {
                    let (mut d, mut s) = parts[0];
                    for (slot, part) in lights.slots.iter().zip(&parts[1..]) {
                        if let Some(k) = *slot {
                            let v = context.visibility(&lights.lights[k], world, n_g);
                            d += part.0 * v;
                            s += part.1 * v;
                        }
                    }
                    (d, s)
                };
                let (diffuse, specular) = match triangle.shading {
                    TriangleShading::Phong => {
                        context.shade_visible(world, normal, n_g, material, lights)
                    }
                    TriangleShading::Gouraud => {
                        let side = |v: &RefVertex| if front { v.front } else { v.back };
                        with_slots(std::array::from_fn(|k| {
                            (
                                mix(w, vx.map(|v| side(&v)[k].0)),
                                mix(w, vx.map(|v| side(&v)[k].1)),
                            )
                        }))
                    }
                    TriangleShading::Flat(ref terms) => {
                        with_slots(if front { terms.front } else { terms.back })
                    }
                };
                let mut texture_lod = None;
                let texel4 = match texture {
                    Some(texture) => {
                        let uv = mix(w, vx.map(|v| v.uv));
                        let dx =
                            mix(weights(&a, &b, &c, area, px + 1.0, py), vx.map(|v| v.uv)) - uv;
                        let dy =
                            mix(weights(&a, &b, &c, area, px, py + 1.0), vx.map(|v| v.uv)) - uv;
                        let extent = DVec2::new(texture.width() as f64, texture.height() as f64);
                        let rho = (dx * extent).length().max((dy * extent).length());
                        texture_lod = Some(rho.log2());
                        texture.sample(uv, rho.log2())
                    }
                    None => glam::DVec4::ONE,
                };
                let texel = texel4.truncate();
                let alpha = material.opacity as f64 * texel4.w;
                let cut_out = |alpha: f64| {
                    material
                        .alpha_cutoff
                        .is_some_and(|cutoff| alpha < cutoff as f64)
                };
                // The alpha test at each sample, where the texture's alpha is sampled (at
                // the centre's level of detail): the cut-out's own edge, supersampled.
                if let (Some(_), Some(texture)) = (material.alpha_cutoff, texture)
                    && self.grid > 1
                {
                    let lod = texture_lod.expect("textured");
                    passing.retain(|&(_, _, sx, sy)| {
                        let uv = mix(weights(&a, &b, &c, area, sx, sy), vx.map(|v| v.uv));
                        !cut_out(material.opacity as f64 * texture.sample(uv, lod).w)
                    });
                } else if cut_out(alpha) {
                    passing.clear();
                }
                let centre_drawn = centre.is_some() && !cut_out(alpha);
                // Whitted's terms from the unturned normal (the face's on the flat path), not
                // textured: what a mirror shows is not its own colour.
                let (surroundings, seen) = match &context.surroundings {
                    Some(rays)
                        if material.shows_surroundings()
                            && (centre.is_some() || !passing.is_empty()) =>
                    {
                        let outward = mix(w, vx.map(|v| v.normal));
                        let n = match triangle.shading {
                            TriangleShading::Flat(_) if n_g.dot(outward) < 0.0 => -n_g,
                            TriangleShading::Flat(_) => n_g,
                            _ => outward,
                        };
                        let point = SurfacePoint {
                            position: world,
                            normal: n,
                            geometric: n_g,
                            surface: rays.triangle_of(triangle.entity, triangle.mesh_triangle),
                        };
                        let v = context.to_viewer(world);
                        let seen = (context.gpu_optics.as_ref())
                            .filter(|_| centre.is_some())
                            .map(|g| g.seen(rays, &point, v, material, triangle.entity))
                            .unwrap_or_default();
                        let terms =
                            rays.surroundings(&context.lighting(), textures, &point, v, material);
                        (terms, seen)
                    }
                    _ => ([DVec3::ZERO; 2], Default::default()),
                };
                let lit = diffuse * texel + specular + surroundings[0] + surroundings[1];
                let shown = lit.clamp(DVec3::ZERO, DVec3::ONE);
                for &(k, sample_depth, _, _) in &passing {
                    if transparent {
                        let below = if self.blended {
                            quantise(self.sample_colour[k])
                        } else {
                            self.sample_colour[k]
                        };
                        self.sample_colour[k] = shown * alpha + below * (1.0 - alpha);
                        self.sample_unclamped[k] = self.sample_colour[k];
                    } else {
                        self.sample_depth[k] = sample_depth;
                        self.sample_unclamped[k] = lit;
                        self.sample_colour[k] = shown;
                    }
                }
                if !centre_drawn {
                    continue;
                }
                if !transparent {
                    self.depth[i] = depth;
                    if let Some(rays) = &context.shadows {
                        let surface_normal = match triangle.shading {
                            TriangleShading::Flat(_) => {
                                if n_g.dot(context.to_viewer(world)) >= 0.0 {
                                    n_g
                                } else {
                                    -n_g
                                }
                            }
                            _ => normal,
                        };
                        (self.visibility[i], self.visibility_compared[i]) = exact_visibility(
                            context,
                            rays,
                            lights.receives,
                            world,
                            surface_normal,
                            n_g,
                            material,
                        );
                    }
                }
                if let Some(pixel) = self.optics.get_mut(i) {
                    *pixel = PixelOptics {
                        reflected: surroundings[0],
                        refracted: surroundings[1],
                        kind: OpticalKind::of(material),
                        seen,
                    };
                }
                self.object[i] = if transparent {
                    seen_through(self.object[i], triangle.object)
                } else {
                    triangle.object
                };
            }
        }
    }
}
