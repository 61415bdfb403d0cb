//! The light grid: lights bucketed by a uniform grid over their reach, so that an object
//! tests only the lights near it, and the exact test of one light against a box.

use glam::{DVec3, UVec3};

use crate::lighting::{self, LightKind};
use crate::scene::{Aabb, WorldBounds};

/// Whether `light` (reaching `reach`) can light anything inside `bounds`. Conservative: it
/// tests the box's bounding sphere against the light's cone and flaps.
#[inline]
pub fn light_reaches(light: &lighting::f64::Light, reach: f64, bounds: &Aabb) -> bool {
    if light.kind == LightKind::Directional {
        return true;
    }
    // Distance from the light to the box.
    let nearest = light.position.clamp(bounds.min, bounds.max);
    if nearest.distance_squared(light.position) > reach * reach {
        return false;
    }
    if light.kind == LightKind::Point {
        return true;
    }
    let center = bounds.center();
    let radius = bounds.half_extents().length();
    let v = center - light.position;
    let along = v.dot(light.direction);
    let across = (v - light.direction * along).length();
    // Spots are lit only in front of the apex, Warn lights too (f_dir = 0 behind): the cone
    // is at most a half-space.
    let cos_cutoff = light.cos_cutoff.max(0.0);
    let sin_cutoff = (1.0 - cos_cutoff * cos_cutoff).sqrt();
    // Signed distance from the sphere's centre to the cone's surface.
    if across * cos_cutoff - along * sin_cutoff > radius {
        return false;
    }
    if light.kind == LightKind::Warn {
        let up = light.right.cross(light.direction);
        let local = DVec3::new(v.dot(light.right), v.dot(up), along);
        if (local + radius).cmplt(light.flaps_min).any()
            || (local - radius).cmpgt(light.flaps_max).any()
        {
            return false;
        }
    }
    true
}

/// Lights bucketed by a uniform grid over their reach, so that an object tests only the lights
/// whose reach overlaps the cells its bounds touch instead of every light. Lights without a
/// finite reach (directional ones, unlimited ranges), or reaching over too many cells, are
/// tested by every object.
#[derive(Debug, Default)]
pub struct LightGrid {
    origin: DVec3,
    /// The far corner of the last cell.
    end: DVec3,
    /// 1 / the cell's width.
    inverse_cell: f64,
    dims: UVec3,
    /// Cell `c`'s lights are `cell_lights[cell_start[c]..cell_start[c + 1]]`: one array for
    /// all cells, so that neighbouring cells are neighbours in memory.
    cell_start: Vec<u32>,
    cell_lights: Vec<u16>,
    everywhere: Vec<u16>,
    /// Each light's reach as a sphere, by light index: the first (and for most lights the
    /// only) part of [`light_reaches`], kept small and together.
    spheres: Vec<ReachSphere>,
}

/// A light's reach as a sphere (infinite for directional lights and unlimited ranges), and
/// whether a cone test follows (spots, Warn lights).
#[derive(Clone, Copy, Debug, Default)]
struct ReachSphere {
    center: DVec3,
    radius: f64,
    radius_squared: f64,
    cone: bool,
}

impl LightGrid {
    /// The most cells on a side, and in all, that the grid may have.
    const MAX_SIDE: usize = 64;
    const MAX_CELLS: usize = 1 << 16;

    pub fn new(lights: &[lighting::f64::Light], reach: &[f64]) -> Self {
        let mut grid = Self::default();
        // A reach whose square overflows passes light_reaches' distance test for every finite
        // box (no range and no falloff give f64::MAX): such lights are unlimited.
        let finite: Vec<usize> = (0..lights.len())
            .filter(|&i| {
                (reach[i] * reach[i]).is_finite() && lights[i].kind != LightKind::Directional
            })
            .collect();
        grid.everywhere = (0..lights.len())
            .filter(|i| !finite.contains(i))
            .map(|i| i as u16)
            .collect();
        grid.spheres = lights
            .iter()
            .zip(reach)
            .map(|(light, &reach)| match light.kind {
                LightKind::Directional => ReachSphere {
                    center: DVec3::ZERO,
                    radius: f64::INFINITY,
                    radius_squared: f64::INFINITY,
                    cone: false,
                },
                kind => ReachSphere {
                    center: light.position,
                    radius: reach,
                    radius_squared: reach * reach,
                    cone: kind != LightKind::Point,
                },
            })
            .collect();
        if finite.is_empty() {
            return grid;
        }
        let (mut min, mut max) = (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN));
        for &i in &finite {
            min = min.min(lights[i].position - reach[i]);
            max = max.max(lights[i].position + reach[i]);
        }
        // Cells about as wide as a typical reach (so that a light covers a few per axis), but
        // no more than MAX_SIDE per axis.
        let mut reaches: Vec<f64> = finite.iter().map(|&i| reach[i]).collect();
        reaches.sort_by(f64::total_cmp);
        let extent = (max - min).max_element();
        let cell = reaches[reaches.len() / 2]
            .max(extent / Self::MAX_SIDE as f64)
            .max(1e-6);
        let dims = ((max - min) / cell).ceil().as_uvec3().max(UVec3::ONE);
        // Too many cells, or lights so far apart that the extent overflows.
        if !extent.is_finite() || dims.as_u64vec3().element_product() > Self::MAX_CELLS as u64 {
            grid.everywhere.extend(finite.iter().map(|&i| i as u16));
            grid.everywhere.sort();
            return grid;
        }
        grid.origin = min;
        grid.end = min + dims.as_dvec3() * cell;
        grid.inverse_cell = 1.0 / cell;
        grid.dims = dims;
        let mut cells = vec![Vec::new(); dims.element_product() as usize];
        for &i in &finite {
            let (lo, hi) =
                grid.cell_range(lights[i].position - reach[i], lights[i].position + reach[i]);
            grid.for_each_cell(lo, hi, |c| cells[c].push(i as u16));
        }
        grid.cell_start = std::iter::once(0)
            .chain(cells.iter().scan(0, |end, lights| {
                *end += lights.len() as u32;
                Some(*end)
            }))
            .collect();
        grid.cell_lights = cells.concat();
        grid
    }

    /// Calls `f` with the index of each cell from `lo` to `hi` (inclusive), x fastest.
    #[inline]
    fn for_each_cell(&self, lo: UVec3, hi: UVec3, mut f: impl FnMut(usize)) {
        for z in lo.z..=hi.z {
            for y in lo.y..=hi.y {
                let row = ((z * self.dims.y + y) * self.dims.x) as usize;
                for x in lo.x..=hi.x {
                    f(row + x as usize);
                }
            }
        }
    }

    /// The cell along `axis` that coordinate `v` falls in, clamped to the grid. Never
    /// decreasing in `v` (each step rounds monotonically), which [`Self::cells_region`] relies
    /// on. `v` must not be NaN.
    #[inline]
    fn cell_on_axis(&self, v: f64, axis: usize) -> u32 {
        let c = (v - self.origin[axis]) * self.inverse_cell;
        // Clamped at 0 first, so that truncation is the floor (plain comparisons: no NaN).
        let c = if c > 0.0 { c } else { 0.0 };
        (c as u32).min(self.dims[axis] - 1)
    }

    /// The cells a box touches, clamped to the grid. `min` and `max` must not be NaN.
    #[inline]
    fn cell_range(&self, min: DVec3, max: DVec3) -> (UVec3, UVec3) {
        let to_cell = |p: DVec3| {
            UVec3::new(
                self.cell_on_axis(p.x, 0),
                self.cell_on_axis(p.y, 1),
                self.cell_on_axis(p.z, 2),
            )
        };
        (to_cell(min), to_cell(max))
    }

    /// A box every point of which falls in the cells from `lo` to `hi`: a box inside it
    /// touches no other cells. Cells at the grid's edge extend to infinity (coordinates
    /// beyond are clamped to them). None if the rounding does not settle (it always should).
    fn cells_region(&self, lo: UVec3, hi: UVec3) -> Option<WorldBounds> {
        let (mut min, mut max) = (DVec3::NEG_INFINITY, DVec3::INFINITY);
        let cell = 1.0 / self.inverse_cell;
        for axis in 0..3 {
            if lo[axis] > 0 {
                // Near the cell's lower face; then up to where the cell index is `lo`.
                let mut v = self.origin[axis] + f64::from(lo[axis]) * cell;
                let mut steps = 0;
                while self.cell_on_axis(v, axis) < lo[axis] {
                    v = v.next_up();
                    steps += 1;
                    if steps > 64 || !v.is_finite() {
                        return None;
                    }
                }
                min[axis] = v;
            }
            if hi[axis] < self.dims[axis] - 1 {
                let mut v = self.origin[axis] + f64::from(hi[axis] + 1) * cell;
                let mut steps = 0;
                while self.cell_on_axis(v, axis) > hi[axis] {
                    v = v.next_down();
                    steps += 1;
                    if steps > 64 || !v.is_finite() {
                        return None;
                    }
                }
                max[axis] = v;
            }
        }
        Some(WorldBounds::from_corners(min, max))
    }

    /// [`light_reaches`] for light `i` of `lights` (the lights this grid was built from),
    /// its sphere test done here.
    #[inline]
    pub fn reaches(
        &self,
        i: u16,
        lights: &[lighting::f64::Light],
        reach: &[f64],
        bounds: &Aabb,
    ) -> bool {
        let sphere = &self.spheres[i as usize];
        let nearest = sphere.center.clamp(bounds.min, bounds.max);
        // As light_reaches compares (NaN passes), so that both agree to the bit.
        if nearest.distance_squared(sphere.center) > sphere.radius_squared {
            return false;
        }
        !sphere.cone || light_reaches(&lights[i as usize], reach[i as usize], bounds)
    }

    /// The lights that may reach `bounds`, ascending and without repeats, into `out`, and
    /// the cells it looked in (none when the bounds are empty or beyond the grid).
    #[inline]
    pub fn candidates(&self, bounds: &Aabb, out: &mut Vec<u16>) -> Option<(UVec3, UVec3)> {
        out.clear();
        out.extend_from_slice(&self.everywhere);
        if self.cell_lights.is_empty() || !bounds.min.cmple(bounds.max).all() {
            return None;
        }
        if bounds.max.cmplt(self.origin).any() || bounds.min.cmpgt(self.end).any() {
            return None; // outside every finite light's reach
        }
        let (lo, hi) = self.cell_range(bounds.min, bounds.max);
        let cell = |c: usize| {
            &self.cell_lights[self.cell_start[c] as usize..self.cell_start[c + 1] as usize]
        };
        if lo == hi {
            // The usual case, a box within one cell: its list is ascending already.
            let lights = cell(((lo.z * self.dims.y + lo.y) * self.dims.x + lo.x) as usize);
            if out.is_empty() || lights.is_empty() {
                out.extend_from_slice(lights);
                return Some((lo, hi));
            }
        }
        let before = out.len();
        let mut cells_with_lights = 0;
        self.for_each_cell(lo, hi, |c| {
            let lights = cell(c);
            cells_with_lights += !lights.is_empty() as u32;
            out.extend_from_slice(lights);
        });
        // One cell's list is ascending already; so are the lights everywhere.
        if cells_with_lights > 1 || (before > 0 && out.len() > before) {
            out.sort_unstable();
            out.dedup();
        }
        Some((lo, hi))
    }

    /// A box around `bounds` wholly inside or wholly outside the reach of every light in
    /// `candidates` (what [`Self::candidates`] gave for `bounds`, from `cells`) and within
    /// those cells: any box inside it is reached by the same lights as `bounds`. None when
    /// `bounds` lie across a reach's surface, or a candidate has a cone.
    pub fn list_region(
        &self,
        cells: (UVec3, UVec3),
        candidates: &[u16],
        bounds: &Aabb,
    ) -> Option<WorldBounds> {
        // How far every side of the box may move before it could cross a reach's surface:
        // the distance from a point to a box changes by at most √3 times that.
        let mut clearance = f64::INFINITY;
        // What the distances' rounding scales with.
        let mut scale = bounds.min.abs().max(bounds.max.abs()).max_element();
        for &i in candidates {
            let sphere = &self.spheres[i as usize];
            if sphere.cone {
                return None;
            }
            if sphere.radius_squared == f64::INFINITY {
                continue; // reaches everything
            }
            let nearest = sphere
                .center
                .clamp(bounds.min, bounds.max)
                .distance(sphere.center);
            let farthest = (sphere.center - bounds.min)
                .abs()
                .max((sphere.center - bounds.max).abs())
                .length();
            let margin = if farthest < sphere.radius {
                sphere.radius - farthest
            } else if nearest > sphere.radius {
                nearest - sphere.radius
            } else {
                return None; // across the surface
            };
            clearance = clearance.min(margin);
            scale = scale.max(sphere.center.abs().max_element() + sphere.radius);
        }
        // Kept well clear of the surfaces, where light_reaches' rounding could tip a test.
        let grow = (clearance - 1e-12 * scale) / 3f64.sqrt() * (1.0 - 1e-9);
        if grow.is_nan() || grow <= 0.0 {
            return None;
        }
        let cells = self.cells_region(cells.0, cells.1)?;
        let grown = Aabb {
            min: bounds.min - grow,
            max: bounds.max + grow,
        };
        Some(WorldBounds::new(&grown).intersection(&cells))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::systems::lights::gather::reach;

    #[test]
    fn the_light_grid_never_misses_a_light_that_reaches_a_box() {
        let mut random = crate::random::SplitMix64(7);
        let mut lights = Vec::new();
        for i in 0..80 {
            let position = DVec3::new(
                random.range(-50.0, 50.0),
                random.range(-5.0, 5.0),
                random.range(-50.0, 50.0),
            );
            lights.push(lighting::f64::Light {
                kind: match i % 10 {
                    0 => LightKind::Directional,
                    1 | 2 => LightKind::Spot,
                    _ => LightKind::Point,
                },
                position,
                direction: DVec3::NEG_Y,
                cos_cutoff: 0.7,
                attenuation: DVec3::new(1.0, 0.0, 0.5),
                // Some unlimited, some short, some long.
                range: [f64::MAX, 2.0, 8.0, 30.0][i % 4],
                ..Default::default()
            });
        }
        let reach: Vec<f64> = lights.iter().map(reach).collect();
        let grid = LightGrid::new(&lights, &reach);
        let mut candidates = Vec::new();
        for _ in 0..2000 {
            let centre = DVec3::new(
                random.range(-70.0, 70.0),
                random.range(-10.0, 10.0),
                random.range(-70.0, 70.0),
            );
            let half = DVec3::splat(random.range(0.01, 6.0));
            let bounds = Aabb {
                min: centre - half,
                max: centre + half,
            };
            grid.candidates(&bounds, &mut candidates);
            assert!(
                candidates.windows(2).all(|w| w[0] < w[1]),
                "ascending, no repeats"
            );
            for (i, light) in lights.iter().enumerate() {
                if light_reaches(light, reach[i], &bounds) {
                    assert!(
                        candidates.contains(&(i as u16)),
                        "light {i} reaches {bounds:?} but the grid left it out"
                    );
                }
            }
        }
        // The grid does prune: a box far from every finite light gets the unlimited ones only.
        let far = Aabb {
            min: DVec3::splat(500.0),
            max: DVec3::splat(501.0),
        };
        grid.candidates(&far, &mut candidates);
        assert!(candidates.len() < lights.len() / 2, "{candidates:?}");
    }

    /// Any box inside the list region of another is reached by the same lights, right up to
    /// the region's faces (and beyond the grid's edges, where the region may be unbounded);
    /// the region holds the box it came from; no region comes from a box across a reach's
    /// surface or from a cone among the candidates.
    #[test]
    fn a_box_inside_its_list_region_is_reached_by_the_same_lights() {
        let mut random = crate::random::SplitMix64(5);
        let lights: Vec<lighting::f64::Light> = (0..40)
            .map(|i| lighting::f64::Light {
                kind: match i {
                    0 => LightKind::Directional,
                    1..4 => LightKind::Spot,
                    _ => LightKind::Point,
                },
                position: DVec3::new(
                    random.range(-1e3, 1e3),
                    random.range(-20.0, 20.0),
                    random.range(-1e3, 1e3),
                ),
                direction: DVec3::NEG_Y,
                cos_cutoff: 0.8,
                attenuation: DVec3::new(1.0, 0.0, 0.5),
                range: random.range(3.0, 60.0),
                ..Default::default()
            })
            .collect();
        let reach: Vec<f64> = lights.iter().map(reach).collect();
        let grid = LightGrid::new(&lights, &reach);
        let reached_by = |bounds: &Aabb| -> Vec<usize> {
            (0..lights.len())
                .filter(|&i| light_reaches(&lights[i], reach[i], bounds))
                .collect()
        };
        let mut candidates = Vec::new();
        let (mut regions, mut lit_regions, mut unbounded, mut refused) = (0, 0, 0, 0);
        for _ in 0..4000 {
            let centre = DVec3::new(
                random.range(-1.2e3, 1.2e3),
                random.range(-40.0, 40.0),
                random.range(-1.2e3, 1.2e3),
            );
            let bounds = Aabb {
                min: centre - random.range(0.0, 5.0),
                max: centre + random.range(0.0, 5.0),
            };
            let bounds = WorldBounds::new(&bounds).aabb();
            let Some(cells) = grid.candidates(&bounds, &mut candidates) else {
                continue;
            };
            let expected = reached_by(&bounds);
            let Some(region) = grid.list_region(cells, &candidates, &bounds) else {
                refused += 1;
                continue;
            };
            assert!(region.contains(&WorldBounds::new(&bounds)));
            assert!(
                !candidates
                    .iter()
                    .any(|&i| lights[i as usize].kind == LightKind::Spot),
                "a region despite a cone"
            );
            regions += 1;
            lit_regions += (expected.len() > 1) as usize;
            let (min, max) = (region.aabb().min, region.aabb().max);
            unbounded += (min.is_finite() && max.is_finite()) as usize ^ 1;
            // Boxes within the region, some on its faces (clamped where it is unbounded).
            for k in 0..20 {
                let mut pick = |lo: f64, hi: f64| {
                    let (lo, hi) = (lo.max(-1e7), hi.min(1e7));
                    match k {
                        0 => (lo, lo),
                        1 => (hi, hi),
                        2 => (lo, hi),
                        _ => {
                            let (a, b) = (random.range(lo, hi), random.range(lo, hi));
                            (a.min(b), a.max(b))
                        }
                    }
                };
                let (x, y, z) = (pick(min.x, max.x), pick(min.y, max.y), pick(min.z, max.z));
                let inner = WorldBounds::new(&Aabb {
                    min: DVec3::new(x.0, y.0, z.0),
                    max: DVec3::new(x.1, y.1, z.1),
                });
                if !region.contains(&inner) {
                    continue; // rounded out of it
                }
                assert_eq!(
                    reached_by(&inner.aabb()),
                    expected,
                    "{inner:?} in {region:?} of {bounds:?}"
                );
            }
        }
        assert!(
            regions > 500 && lit_regions > 20 && unbounded > 0 && refused > 20,
            "{regions} regions, {lit_regions} lit, {unbounded} unbounded, {refused} refused"
        );
    }

    #[test]
    fn light_reach_test_respects_distance_cone_and_flaps() {
        let bounds = |c: DVec3| Aabb {
            min: c - 0.5,
            max: c + 0.5,
        };
        let spot = lighting::f64::Light {
            kind: LightKind::Spot,
            position: DVec3::new(0.0, 5.0, 0.0),
            direction: DVec3::NEG_Y,
            cos_cutoff: 20f64.to_radians().cos(),
            ..Default::default()
        };
        assert!(light_reaches(&spot, 10.0, &bounds(DVec3::ZERO)));
        assert!(
            !light_reaches(&spot, 4.0, &bounds(DVec3::ZERO)),
            "beyond the reach"
        );
        assert!(
            !light_reaches(&spot, 10.0, &bounds(DVec3::new(4.0, 0.0, 0.0))),
            "outside the cone"
        );
        assert!(
            !light_reaches(&spot, 10.0, &bounds(DVec3::new(0.0, 8.0, 0.0))),
            "behind the apex"
        );
        let warn = lighting::f64::Light {
            kind: LightKind::Warn,
            cos_cutoff: -1.0,
            right: DVec3::X,
            flaps_max: DVec3::new(1.0, f64::MAX, f64::MAX),
            ..spot
        };
        assert!(light_reaches(
            &warn,
            10.0,
            &bounds(DVec3::new(0.5, 0.0, 0.0))
        ));
        assert!(
            !light_reaches(&warn, 10.0, &bounds(DVec3::new(3.0, 0.0, 0.0))),
            "past the x flap"
        );
    }
}
