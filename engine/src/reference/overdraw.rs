//! Overdraw, counted on the CPU from the frame's draw list (issue 18, item 2): how many
//! fragments the opaque items rasterise per covered pixel (what a fragment stage shades when
//! the depth test runs after it), how many pass the depth test in the draw list's order (what
//! it shades with an early depth test), and how many would pass in front-to-back order.
//!
//! Pixel centres, the top-left rule, reverse-Z (greater is nearer), triangles clipped in
//! homogeneous space where they cross the clip volume (`reference::clip`). Transparent items
//! are not counted.

use bevy_ecs::prelude::*;
use glam::{DVec2, DVec3, DVec4, UVec2};

use super::clip::clip_polygon;

use crate::EngineError;
use crate::scene::{Cull, DrawItem, DrawList, MeshStore, Pass};
use crate::systems::render_view;

/// Fragments per covered pixel, three ways (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Overdraw {
    pub covered_pixels: usize,
    /// Every rasterised fragment (late depth test).
    pub rasterised: f64,
    /// Fragments passing the depth test in the draw list's order (early depth test).
    pub in_draw_order: f64,
    /// The same with the opaque items sorted front to back by view depth.
    pub front_to_back: f64,
}

/// Counts the overdraw of `world`'s last frame (run the pipeline schedule first) at `size`.
pub fn count_overdraw(world: &mut World, size: UVec2) -> Result<Overdraw, EngineError> {
    let view = render_view(world)?.view;
    let list = world.resource::<DrawList>();
    let store = world.resource::<MeshStore>();
    let items: Vec<&DrawItem> = list
        .items
        .iter()
        .filter(|i| i.pass == Pass::Opaque)
        .collect();
    let mut sorted = items.clone();
    sorted.sort_by(|a, b| a.view_depth.total_cmp(&b.view_depth));
    let pixels = (size.x * size.y) as usize;
    let run = |items: &[&DrawItem]| {
        let mut depth = vec![0.0f64; pixels];
        let (mut rasterised, mut passed) = (0usize, 0usize);
        for item in items {
            let Some(mesh) = store.get(item.mesh) else {
                continue;
            };
            let clip_from_local = view.clip_from_world * glam::DMat4::from(item.world_from_local);
            let clip: Vec<DVec4> = mesh
                .positions
                .iter()
                .map(|p| clip_from_local * p.as_dvec3().extend(1.0))
                .collect();
            let to_screen = |c: DVec4| {
                let n = c.truncate() / c.w;
                DVec3::new(
                    (n.x * 0.5 + 0.5) * size.x as f64,
                    (0.5 - n.y * 0.5) * size.y as f64,
                    n.z,
                )
            };
            let mut polygon = Vec::with_capacity(9);
            for t in mesh.indices.chunks_exact(3) {
                let corners = [
                    clip[t[0] as usize],
                    clip[t[1] as usize],
                    clip[t[2] as usize],
                ];
                polygon.clear();
                if corners.iter().all(|c| c.w > 1e-9 && c.z <= c.w) {
                    polygon.extend(corners.map(to_screen));
                } else {
                    polygon.extend(clip_polygon(&corners).into_iter().map(to_screen));
                }
                for k in 2..polygon.len() {
                    let (a, b, c) = (polygon[0], polygon[k - 1], polygon[k]);
                    // Counter-clockwise in NDC (y up) is clockwise on the screen (y down).
                    let area = edge(a, b, c.truncate());
                    let keep = match item.cull {
                        Cull::None => area != 0.0,
                        Cull::Back => area < 0.0,
                        Cull::Front => area > 0.0,
                    };
                    if !keep {
                        continue;
                    }
                    let (a, b) = if area < 0.0 { (b, a) } else { (a, b) };
                    let area = area.abs();
                    let lo = a.min(b).min(c).truncate().max(DVec2::ZERO).floor();
                    let hi = a.max(b).max(c).truncate().min(size.as_dvec2()).ceil();
                    for y in lo.y as u32..hi.y as u32 {
                        for x in lo.x as u32..hi.x as u32 {
                            let p = DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
                            let (w0, w1, w2) = (edge(b, c, p), edge(c, a, p), edge(a, b, p));
                            if !(inside(w0, b, c) && inside(w1, c, a) && inside(w2, a, b)) {
                                continue;
                            }
                            rasterised += 1;
                            let z = (w0 * a.z + w1 * b.z + w2 * c.z) / area;
                            let at = (y * size.x + x) as usize;
                            if z > depth[at] {
                                depth[at] = z;
                                passed += 1;
                            }
                        }
                    }
                }
            }
        }
        let covered = depth.iter().filter(|&&d| d > 0.0).count();
        (rasterised, passed, covered)
    };
    let (rasterised, in_order, covered) = run(&items);
    let (_, front_to_back, _) = run(&sorted);
    let per = |n: usize| n as f64 / covered.max(1) as f64;
    Ok(Overdraw {
        covered_pixels: covered,
        rasterised: per(rasterised),
        in_draw_order: per(in_order),
        front_to_back: per(front_to_back),
    })
}

/// Twice the signed area of (a, b, p) on the screen.
fn edge(a: DVec3, b: DVec3, p: DVec2) -> f64 {
    (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x)
}

/// The top-left rule, for a triangle ordered so that inside is positive: a pixel centre on
/// an edge belongs to one of the two triangles that share the edge, never both.
fn inside(w: f64, a: DVec3, b: DVec3) -> bool {
    if w != 0.0 {
        return w > 0.0;
    }
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    (dy == 0.0 && dx < 0.0) || dy > 0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{
        Camera, Material, Mesh, Projection, RenderTargetSize, Transform, new_world,
    };
    use crate::systems::run_pipeline;

    /// Seen from above, orthographic: a 10 × 10 floor filling the view and a 5 × 5 square one
    /// unit above it, a quarter of the view. Every pixel is covered; the square's quarter is
    /// rasterised twice. Drawn floor first (the draw list's order here), the square's
    /// fragments pass the depth test over the floor's: 1.25 per pixel; front to back, the
    /// floor's fragments under the square fail: 1.0.
    #[test]
    fn overdraw_counts_the_second_layer_and_what_depth_order_saves() {
        let mut world = new_world();
        let (floor, square) = {
            let mut store = world.resource_mut::<MeshStore>();
            (
                store.add(Mesh::plane(10.0, 4)),
                store.add(Mesh::plane(5.0, 3)),
            )
        };
        world.spawn((floor, Material::BASE, Transform::IDENTITY));
        world.spawn((square, Material::BASE, Transform::from_xyz(0.0, 1.0, 0.0)));
        world.spawn((
            Camera {
                projection: Projection::Orthographic {
                    height: 10.0,
                    near: 1.0,
                    far: 20.0,
                },
                ..Default::default()
            },
            Transform::from_xyz(0.0, 10.0, 0.0).looking_at(DVec3::ZERO, DVec3::NEG_Z),
        ));
        let size = UVec2::new(64, 64);
        world.insert_resource(RenderTargetSize(size));
        run_pipeline(&mut world);
        let o = count_overdraw(&mut world, size).expect("a camera");
        assert_eq!(o.covered_pixels, 64 * 64);
        assert!((o.rasterised - 1.25).abs() < 1e-9, "{o:?}");
        assert!((o.front_to_back - 1.0).abs() < 1e-9, "{o:?}");
        assert!(
            o.in_draw_order >= o.front_to_back && o.in_draw_order <= o.rasterised,
            "{o:?}"
        );
    }
}
