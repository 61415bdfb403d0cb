//! Overdraw, counted on the CPU from the frame's draw list: how many fragments the opaque
//! items rasterise per covered pixel (what a fragment stage shades when the depth test runs
//! after it), how many pass the depth test in the draw list's order (what it shades with an
//! early depth test), and how many would pass in front-to-back order; and how many lights
//! each shaded Phong fragment evaluates ([`count_fragment_lights`]). What the counts showed,
//! and the draw order chosen from them: docs/PERFORMANCE.md, "Overdraw".
//!
//! Pixel centres, the top-left rule, reverse-Z (greater is nearer), triangles clipped in
//! homogeneous space where they cross the clip volume (`reference::clip`). Transparent items
//! are not counted.

use bevy_ecs::prelude::*;
use glam::{DVec2, DVec3, DVec4, UVec2};

use super::clip::clip_polygon;

use crate::error::EngineError;
use crate::lighting::ShadingMode;
use crate::scene::{CameraView, Cull, DrawItem, DrawList, GatheredLights, MeshStore, Pass};
use crate::systems::clusters::ClusterLists;
use crate::systems::clusters::{light_mask, listed_lights, mask_has};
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
    let items = opaque_items(list);
    let mut sorted = items.clone();
    sorted.sort_by(|a, b| a.view_depth.total_cmp(&b.view_depth));
    let pixels = (size.x * size.y) as usize;
    let run = |items: &[&DrawItem]| {
        let mut depth = vec![0.0f64; pixels];
        let (mut rasterised, mut passed) = (0usize, 0usize);
        rasterise(items, store, &view, size, |_, at, z| {
            rasterised += 1;
            if z > depth[at] {
                depth[at] = z;
                passed += 1;
            }
        });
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

/// How many lights the Phong fragment stage evaluates per fragment it shades: over the
/// Phong fragments that pass the depth test in the draw list's order (what an early depth
/// test lets through), exactly as the shader picks them (`illuminate_clustered` and
/// `add_object_lights` in lighting.wgsl).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FragmentLights {
    /// Phong fragments shaded.
    pub fragments: usize,
    /// Lights evaluated (light_terms run) per fragment, mean and largest.
    pub mean: f64,
    pub max: u32,
    /// Turns of the light loop per fragment, mean: with clusters, a cluster list's light
    /// that is not on the object's list costs a turn but is not evaluated.
    pub turns_mean: f64,
}

/// Counts [`FragmentLights`] for `world`'s last frame at `size`, the fragments picking
/// their lights from `clusters` when the frame used them. The cluster of a fragment comes
/// from its view depth in f64, where the shader's is f32: a fragment within a rounding error
/// of a slice boundary may be counted in the neighbouring cluster.
pub fn count_fragment_lights(
    world: &mut World,
    size: UVec2,
    clusters: Option<&ClusterLists>,
) -> Result<FragmentLights, EngineError> {
    let view = render_view(world)?.view;
    let list = world.resource::<DrawList>();
    let store = world.resource::<MeshStore>();
    let frame_lights = world.resource::<GatheredLights>().lights.len();
    let items = opaque_items(list);
    // Per item: its lights as the GPU holds them (a mask), and how many its loop runs.
    let lists: Vec<_> = items
        .iter()
        .map(|item| {
            let lights = list.lights_of(item);
            (
                light_mask(lights, frame_lights),
                listed_lights(lights, frame_lights),
            )
        })
        .collect();
    let world_from_clip = view.clip_from_world.inverse();
    let pixels = (size.x * size.y) as usize;
    let mut depth = vec![0.0f64; pixels];
    let (mut fragments, mut evaluated, mut turns, mut max) = (0usize, 0u64, 0u64, 0u32);
    rasterise(&items, store, &view, size, |index, at, z| {
        if z <= depth[at] {
            return;
        }
        depth[at] = z;
        if items[index].mode != ShadingMode::Phong {
            return;
        }
        let (mask, listed) = &lists[index];
        let (mut n, mut turned) = (*listed, *listed);
        if let Some(lists) = clusters
            && let Some(grid) = lists.grid
        {
            let (x, y) = (
                (at % size.x as usize) as f64 + 0.5,
                (at / size.x as usize) as f64 + 0.5,
            );
            let ndc = DVec3::new(
                x / size.x as f64 * 2.0 - 1.0,
                1.0 - y / size.y as f64 * 2.0,
                z,
            );
            let point = world_from_clip.project_point3(ndc);
            let view_depth = -view.view_from_world.transform_point3(point).z;
            let pixel = glam::Vec2::new(x as f32, y as f32);
            let in_cluster = lists.lights_of(grid.cluster_of(pixel, view_depth as f32));
            if (in_cluster.len() as u32) < *listed {
                turned = in_cluster.len() as u32;
                n = in_cluster.iter().filter(|&&l| mask_has(mask, l)).count() as u32;
            }
        }
        fragments += 1;
        evaluated += n as u64;
        turns += turned as u64;
        max = max.max(n);
    });
    let per = |total: u64| total as f64 / fragments.max(1) as f64;
    Ok(FragmentLights {
        fragments,
        mean: per(evaluated),
        max,
        turns_mean: per(turns),
    })
}

fn opaque_items(list: &DrawList) -> Vec<&DrawItem> {
    list.items
        .iter()
        .filter(|i| i.pass == Pass::Opaque)
        .collect()
}

/// Rasterises `items` at pixel centres (top-left rule), calling `fragment(item index, pixel
/// index, NDC depth)` for every fragment in order; the caller keeps its own depth buffer.
fn rasterise(
    items: &[&DrawItem],
    store: &MeshStore,
    view: &CameraView,
    size: UVec2,
    mut fragment: impl FnMut(usize, usize, f64),
) {
    for (index, item) in items.iter().enumerate() {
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
                        let z = (w0 * a.z + w1 * b.z + w2 * c.z) / area;
                        fragment(index, (y * size.x + x) as usize, z);
                    }
                }
            }
        }
    }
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

    /// An orthographic camera 10 units above the origin looking down, seeing 10 × 10 units.
    fn spawn_camera_above(world: &mut World) {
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
    }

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
        spawn_camera_above(&mut world);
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

    /// Seen from above, orthographic, 128 × 128 pixels (4 × 4 tiles of 32): a 10 × 10 floor
    /// under the sun and two point lights of range 2 half a unit above it at x = ±3, each
    /// reaching a 4 × 4 unit patch: two tiles by two of the sixteen (each tile 2.5 units).
    /// The floor's list holds all three lights, so unclustered every fragment evaluates 3; with
    /// clusters, the eight tiles a point light reaches evaluate the sun and it, the other eight
    /// the sun alone: 1.5 on average, 2 at most.
    #[test]
    fn clusters_cut_the_lights_a_fragment_evaluates_to_those_that_reach_its_tile() {
        use crate::scene::{DirectionalLight, GatheredLights, PointLight};
        use crate::systems::clusters::{self, ClusterView};
        let mut world = new_world();
        let floor = world.resource_mut::<MeshStore>().add(Mesh::plane(10.0, 8));
        world.spawn((floor, Material::BASE, Transform::IDENTITY));
        world.spawn((
            DirectionalLight::default(),
            Transform::IDENTITY.looking_at(DVec3::new(0.0, -1.0, -0.2), DVec3::Y),
        ));
        for x in [-3.0, 3.0] {
            world.spawn((
                PointLight {
                    range: Some(2.0),
                    ..Default::default()
                },
                Transform::from_xyz(x, 0.5, 0.0),
            ));
        }
        spawn_camera_above(&mut world);
        let size = UVec2::new(128, 128);
        world.insert_resource(RenderTargetSize(size));
        run_pipeline(&mut world);
        let unclustered = count_fragment_lights(&mut world, size, None).expect("a camera");
        assert_eq!(unclustered.fragments, 128 * 128);
        assert_eq!(
            (unclustered.mean, unclustered.max),
            (3.0, 3),
            "{unclustered:?}"
        );

        let view = render_view(&mut world).expect("a camera").view;
        let cluster_view = ClusterView::of(&view, size);
        let lists = clusters::build(&cluster_view, &world.resource::<GatheredLights>().lights);
        let clustered = count_fragment_lights(&mut world, size, Some(&lists)).expect("a camera");
        assert_eq!(clustered.fragments, 128 * 128);
        assert_eq!((clustered.mean, clustered.max), (1.5, 2), "{clustered:?}");
        // Every cluster list is shorter than the floor's, so a turn is an evaluation.
        assert_eq!(clustered.turns_mean, clustered.mean);
    }
}
