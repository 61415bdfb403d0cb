//! Light gathering: light components → the lights the shaders read, relative to the camera.

use std::collections::HashSet;
use std::sync::Mutex;

use bevy_ecs::prelude::*;
use glam::{DVec3, UVec3, Vec3};

use crate::lighting::{
    self, LIGHT_KIND_DIRECTIONAL, LIGHT_KIND_POINT, LIGHT_KIND_SPOT, LIGHT_KIND_WARN,
};
use crate::render::gpu_types::LightRaw;
use crate::scene::{
    Aabb, Attenuation, Camera, CameraView, DirectionalLight, GlobalTransform, LightDisabled,
    PointLight, SpotLight, ViewVisibility, WarnLight, WorldBounds,
};
use crate::systems::FrameChanges;

/// The most lights a frame evaluates; the shaders are built with the same number.
pub const MAX_LIGHTS: usize = 256;

/// The most lights one object evaluates; beyond it the strongest at the object are kept
/// (and a warning is logged once per object). Directional lights count too.
pub const MAX_LIGHTS_PER_OBJECT: usize = 32;

/// Below this, `Ij · f_att(d)` (largest channel) cannot show: times kd + ks ≤ 2 it stays under
/// 1/2048 linear, half of the smallest 8-bit sRGB step (1/255/12.92 ≈ 3e-4, at black).
/// Where a light has no range, the distance at which it falls under this is its influence
/// radius, and objects past it do not evaluate it.
pub const INFLUENCE_THRESHOLD: f64 = 1.0 / 4096.0;

/// The lights of this frame: in f64 world space for the reference, and camera-relative f32 for
/// the GPU, relative to `origin`, the render camera's position. `influence[i]` is how far
/// `lights[i]` reaches, for culling.
#[derive(Resource, Clone, Debug, Default)]
pub struct GatheredLights {
    pub origin: DVec3,
    pub lights: Vec<lighting::f64::Light>,
    pub raw: Vec<LightRaw>,
    pub influence: Vec<f64>,
}

/// Whether objects evaluate only the lights that reach them (the default) or every light.
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct LightCulling(pub bool);

impl Default for LightCulling {
    fn default() -> Self {
        Self(true)
    }
}

/// The lights an object evaluates this frame: indices into [`GatheredLights::lights`], or
/// `None` for all of them (light culling off).
#[derive(Component, Clone, Debug, Default, PartialEq, Eq)]
#[require(LightListRegion)]
pub struct ObjectLights(pub Option<Vec<u16>>);

/// A box around an object's bounds that lies wholly inside or wholly outside the reach of
/// each light that might reach it: while its bounds stay inside (and the lights do not
/// change), its light list stands, and light assignment skips it without looking at the
/// grid. Most objects move a little per frame, well within (or away from) each light's reach.
/// Empty (nothing fits) until assignment finds one, and where none exists (bounds across
/// the edge of a light's reach, a spot's cone, more lights than an object takes).
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct LightListRegion(pub(crate) WorldBounds);

/// The camera the renderer draws: the active one with the lowest order (then the oldest).
pub fn render_camera<'a>(cameras: impl Iterator<Item = (Entity, &'a Camera)>) -> Option<Entity> {
    cameras
        .filter(|(_, c)| c.active)
        .min_by_key(|(e, c)| (c.order, *e))
        .map(|(e, _)| e)
}

fn check_common(colour: Vec3, intensity: f32) -> Result<(), String> {
    if !colour.is_finite() || colour.min_element() < 0.0 {
        return Err(format!("colour {colour} must be finite and ≥ 0"));
    }
    if !intensity.is_finite() || intensity < 0.0 {
        return Err(format!("intensity {intensity} must be finite and ≥ 0"));
    }
    Ok(())
}

fn check_range(range: Option<f32>) -> Result<f64, String> {
    match range {
        None => Ok(f64::MAX),
        Some(r) if r > 0.0 && r.is_finite() => Ok(r as f64),
        Some(r) => Err(format!("range {r} must be finite and > 0")),
    }
}

fn attenuation_vector(a: &Attenuation) -> Result<DVec3, String> {
    a.validate()?;
    Ok(DVec3::new(a.a0 as f64, a.a1 as f64, a.a2 as f64))
}

/// The distance past which a light with attenuation `a` and intensity `intensity` cannot
/// show (see [`INFLUENCE_THRESHOLD`]): the root of a0 + a1·d + a2·d² = 2·Imax / threshold.
/// Infinite when the light does not fall off; zero when it never shows at all.
pub fn influence_radius(a: DVec3, intensity: DVec3) -> f64 {
    let k = intensity.max_element() / INFLUENCE_THRESHOLD;
    let (a0, a1, a2) = (a.x, a.y, a.z);
    if a0 >= k {
        return 0.0;
    }
    if a2 > 0.0 {
        // The larger root, in the form that does not cancel.
        let disc = a1 * a1 + 4.0 * a2 * (k - a0);
        2.0 * (k - a0) / (a1 + disc.sqrt())
    } else if a1 > 0.0 {
        (k - a0) / a1
    } else {
        f64::INFINITY
    }
}

pub(crate) fn point_light(
    light: &PointLight,
    global: &GlobalTransform,
) -> Result<lighting::f64::Light, String> {
    check_common(light.colour, light.intensity)?;
    Ok(lighting::f64::Light {
        kind: LIGHT_KIND_POINT,
        position: global.translation(),
        direction: global.forward(),
        intensity: (light.colour * light.intensity).as_dvec3(),
        attenuation: attenuation_vector(&light.attenuation)?,
        range: check_range(light.range)?,
        ..Default::default()
    })
}

pub(crate) fn directional_light(
    light: &DirectionalLight,
    global: &GlobalTransform,
) -> Result<lighting::f64::Light, String> {
    check_common(light.colour, light.intensity)?;
    Ok(lighting::f64::Light {
        kind: LIGHT_KIND_DIRECTIONAL,
        direction: aim(global)?,
        intensity: (light.colour * light.intensity).as_dvec3(),
        ..Default::default()
    })
}

fn aim(global: &GlobalTransform) -> Result<DVec3, String> {
    match global.forward() {
        DVec3::ZERO => {
            Err("direction is undefined (its entity's rotation or scale is degenerate)".into())
        }
        d => Ok(d),
    }
}

fn check_cone(angle: f32) -> Result<f64, String> {
    if angle > 0.0 && angle <= std::f32::consts::FRAC_PI_2 {
        Ok((angle as f64).cos())
    } else {
        Err(format!("cone half-angle {angle} rad must be in (0, π/2]"))
    }
}

fn check_exponent(name: &str, value: f32) -> Result<f64, String> {
    if value.is_finite() && value >= 0.0 {
        Ok(value as f64)
    } else {
        Err(format!("{name} {value} must be finite and ≥ 0"))
    }
}

pub(crate) fn spot_light(
    light: &SpotLight,
    global: &GlobalTransform,
) -> Result<lighting::f64::Light, String> {
    check_common(light.colour, light.intensity)?;
    Ok(lighting::f64::Light {
        kind: LIGHT_KIND_SPOT,
        position: global.translation(),
        direction: aim(global)?,
        intensity: (light.colour * light.intensity).as_dvec3(),
        attenuation: attenuation_vector(&light.attenuation)?,
        range: check_range(light.range)?,
        cos_cutoff: check_cone(light.cone_half_angle)?,
        exponent: check_exponent("exponent", light.exponent)?,
        ..Default::default()
    })
}

pub(crate) fn warn_light(
    light: &WarnLight,
    global: &GlobalTransform,
) -> Result<lighting::f64::Light, String> {
    check_common(light.colour, light.intensity)?;
    light.flaps.validate()?;
    let direction = aim(global)?;
    // Light-space x: the entity's local +X, made exactly perpendicular to the direction.
    let x = global.affine.matrix3.x_axis;
    let right = (x - direction * x.dot(direction)).normalize_or_zero();
    if right == DVec3::ZERO {
        return Err("light-space x axis is undefined (degenerate rotation or scale)".into());
    }
    let bound = |b: Option<f32>, none: f64| b.map_or(none, |v| v as f64);
    let flaps = &light.flaps;
    Ok(lighting::f64::Light {
        kind: LIGHT_KIND_WARN,
        position: global.translation(),
        direction,
        intensity: (light.colour * light.intensity).as_dvec3(),
        attenuation: attenuation_vector(&light.attenuation)?,
        range: check_range(light.range)?,
        cos_cutoff: light.cone_half_angle.map_or(Ok(-1.0), check_cone)?,
        exponent: check_exponent("concentration", light.concentration)?,
        right,
        flaps_min: DVec3::from_array(std::array::from_fn(|i| bound(flaps.min[i], -f64::MAX))),
        flaps_max: DVec3::from_array(std::array::from_fn(|i| bound(flaps.max[i], f64::MAX))),
    })
}

/// How far a light reaches: its range, or its influence radius, whichever is shorter.
fn reach(light: &lighting::f64::Light) -> f64 {
    if light.kind == LIGHT_KIND_DIRECTIONAL {
        return f64::INFINITY;
    }
    light
        .range
        .min(influence_radius(light.attenuation, light.intensity))
}

/// Collects every valid light; an invalid one is skipped with a warning naming it (once).
pub fn gather_lights(
    cameras: Query<(Entity, &Camera, &CameraView)>,
    points: Query<(Entity, &PointLight, &GlobalTransform), Without<LightDisabled>>,
    directionals: Query<(Entity, &DirectionalLight, &GlobalTransform), Without<LightDisabled>>,
    spots: Query<(Entity, &SpotLight, &GlobalTransform), Without<LightDisabled>>,
    warns: Query<(Entity, &WarnLight, &GlobalTransform), Without<LightDisabled>>,
    mut out: ResMut<GatheredLights>,
    mut warned: Local<HashSet<Entity>>,
) {
    let origin = render_camera(cameras.iter().map(|(e, c, _)| (e, c)))
        .and_then(|e| cameras.get(e).ok())
        .map_or(DVec3::ZERO, |(_, _, view)| view.origin);
    let mut candidates: Vec<(Entity, bool, Result<lighting::f64::Light, String>)> = Vec::new();
    candidates.extend(
        points
            .iter()
            .map(|(e, l, g)| (e, g.valid, point_light(l, g))),
    );
    candidates.extend(
        directionals
            .iter()
            .map(|(e, l, g)| (e, g.valid, directional_light(l, g))),
    );
    candidates.extend(spots.iter().map(|(e, l, g)| (e, g.valid, spot_light(l, g))));
    candidates.extend(warns.iter().map(|(e, l, g)| (e, g.valid, warn_light(l, g))));

    let mut lights = Vec::with_capacity(candidates.len().min(MAX_LIGHTS));
    for (entity, valid, light) in candidates {
        match light {
            Ok(light) if valid => lights.push(light),
            Ok(_) => {} // its transform is invalid; propagation already warned
            Err(reason) => {
                if warned.insert(entity) {
                    tracing::warn!(?entity, "light skipped: {reason}");
                }
            }
        }
    }
    if lights.len() > MAX_LIGHTS {
        if warned.insert(Entity::PLACEHOLDER) {
            tracing::warn!(
                count = lights.len(),
                max = MAX_LIGHTS,
                "too many lights: the first {MAX_LIGHTS} are used"
            );
        }
        lights.truncate(MAX_LIGHTS);
    }
    // Written only when something differs, so that light assignment can tell an unchanged
    // frame.
    if out.lights != lights || out.origin != origin {
        out.raw = lights
            .iter()
            .map(|l| LightRaw::from_light(l, origin))
            .collect();
        out.influence = lights.iter().map(reach).collect();
        out.lights = lights;
        out.origin = origin;
    }
}

/// Whether `light` (reaching `reach`) can light anything inside `bounds`. Conservative: it
/// tests the box's bounding sphere against the light's cone and flaps.
#[inline]
pub fn light_reaches(light: &lighting::f64::Light, reach: f64, bounds: &Aabb) -> bool {
    if light.kind == LIGHT_KIND_DIRECTIONAL {
        return true;
    }
    // Distance from the light to the box.
    let nearest = light.position.clamp(bounds.min, bounds.max);
    if nearest.distance_squared(light.position) > reach * reach {
        return false;
    }
    if light.kind == LIGHT_KIND_POINT {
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
    if light.kind == LIGHT_KIND_WARN {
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
                (reach[i] * reach[i]).is_finite() && lights[i].kind != LIGHT_KIND_DIRECTIONAL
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
                LIGHT_KIND_DIRECTIONAL => ReachSphere {
                    center: DVec3::ZERO,
                    radius: f64::INFINITY,
                    radius_squared: f64::INFINITY,
                    cone: false,
                },
                kind => ReachSphere {
                    center: light.position,
                    radius: reach,
                    radius_squared: reach * reach,
                    cone: kind != LIGHT_KIND_POINT,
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

    /// An f32 box every point of which falls in the cells from `lo` to `hi`: a box inside it
    /// touches no other cells. Cells at the grid's edge extend to infinity (coordinates
    /// beyond are clamped to them). None if the rounding does not settle (it always should).
    fn cells_region(&self, lo: UVec3, hi: UVec3) -> Option<WorldBounds> {
        let (mut min, mut max) = (Vec3::NEG_INFINITY, Vec3::INFINITY);
        let cell = 1.0 / self.inverse_cell;
        for axis in 0..3 {
            if lo[axis] > 0 {
                // Near the cell's lower face; then up to where the cell index is `lo`.
                let mut v = (self.origin[axis] + f64::from(lo[axis]) * cell) as f32;
                let mut steps = 0;
                while self.cell_on_axis(f64::from(v), axis) < lo[axis] {
                    v = v.next_up();
                    steps += 1;
                    if steps > 64 || !v.is_finite() {
                        return None;
                    }
                }
                min[axis] = v;
            }
            if hi[axis] < self.dims[axis] - 1 {
                let mut v = (self.origin[axis] + f64::from(hi[axis] + 1) * cell) as f32;
                let mut steps = 0;
                while self.cell_on_axis(f64::from(v), axis) > hi[axis] {
                    v = v.next_down();
                    steps += 1;
                    if steps > 64 || !v.is_finite() {
                        return None;
                    }
                }
                max[axis] = v;
            }
        }
        Some(WorldBounds::from_f32(min, max))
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
        Some(WorldBounds::within(&grown).intersection(&cells))
    }
}

/// What assigning lights to objects shares between them in a frame.
struct Assignment<'a> {
    grid: &'a LightGrid,
    gathered: &'a GatheredLights,
    /// Objects with more lights than they can take, noted for a warning (rare: a lock is
    /// fine).
    crowded: Mutex<Vec<(Entity, usize)>>,
}

impl Assignment<'_> {
    /// Rebuilds an object's list, and its region, from the grid. Kept out of the loop over
    /// objects, which mostly skips it.
    #[inline(never)]
    fn reassign(
        &self,
        scratch: &mut AssignScratch,
        entity: Entity,
        bounds: &WorldBounds,
        mut assigned: Mut<ObjectLights>,
        mut region: Mut<LightListRegion>,
    ) {
        let (grid, gathered) = (self.grid, self.gathered);
        let AssignScratch {
            candidates,
            reaching,
        } = scratch;
        let bounds = bounds.aabb();
        let cells = grid.candidates(&bounds, candidates);
        reaching.clear();
        reaching.extend(
            candidates
                .iter()
                .copied()
                .filter(|&i| grid.reaches(i, &gathered.lights, &gathered.influence, &bounds)),
        );
        // The region is internal bookkeeping: setting it is not a change to report. A
        // crowded object's list depends on the lights' strengths: it gets none.
        region.bypass_change_detection().0 = cells
            .filter(|_| reaching.len() <= MAX_LIGHTS_PER_OBJECT)
            .and_then(|cells| grid.list_region(cells, candidates, &bounds))
            .unwrap_or(WorldBounds::EMPTY);
        if reaching.len() > MAX_LIGHTS_PER_OBJECT {
            self.crowded
                .lock()
                .expect("no panics while held")
                .push((entity, reaching.len()));
            // Strengths only matter here, where some lights must be dropped.
            let strength = |i: u16| strength_at(&gathered.lights[i as usize], &bounds);
            reaching.sort_by(|&a, &b| strength(b).total_cmp(&strength(a)).then(a.cmp(&b)));
            reaching.truncate(MAX_LIGHTS_PER_OBJECT);
            reaching.sort_unstable();
        }
        let list = reaching.iter().copied();
        // Written only when different, so that unchanged lists do not look changed.
        let same = assigned
            .bypass_change_detection()
            .0
            .as_ref()
            .is_some_and(|existing| existing.iter().copied().eq(list.clone()));
        if !same {
            match &mut assigned.0 {
                Some(existing) => {
                    existing.clear();
                    existing.extend(list);
                }
                none => *none = Some(list.collect()),
            }
        }
    }
}

/// Buffers light assignment reuses from object to object (one per batch of objects).
#[derive(Default)]
struct AssignScratch {
    candidates: Vec<u16>,
    /// The lights that reach it, ascending.
    reaching: Vec<u16>,
}

/// What light assignment reads and writes of each object.
type Objects<'w, 's> = Query<
    'w,
    's,
    (
        Entity,
        Ref<'static, WorldBounds>,
        Ref<'static, ViewVisibility>,
        &'static mut ObjectLights,
        &'static mut LightListRegion,
    ),
>;

/// Gives each visible object the list of lights that reach its bounds, strongest first when
/// more than [`MAX_LIGHTS_PER_OBJECT`] do. The lists depend on world-space bounds and lights
/// only, so an object's list is rebuilt only when the lights or the setting changed, it moved
/// out of its [`LightListRegion`], or it just became visible (invisible objects keep a stale
/// list until then).
///
/// Skipped when none of those happened to any object: an unchanged frame costs a pass over
/// the change ticks.
#[allow(clippy::too_many_arguments, reason = "a system's parameters")]
pub fn lights_assign_to_objects(
    settings: Option<Res<LightCulling>>,
    gathered: Res<GatheredLights>,
    mut objects: Objects,
    changes: Option<Res<FrameChanges>>,
    mut warned: Local<HashSet<Entity>>,
    mut last_lights: Local<Option<Vec<lighting::f64::Light>>>,
    mut grid: Local<LightGrid>,
) {
    let setting_changed = settings.as_ref().is_some_and(|s| s.is_changed());
    let lights_changed = last_lights.as_ref() != Some(&gathered.lights);
    // Bounds and visibility change only when the earlier stages say so.
    let objects_changed = changes.is_none_or(|c| c.bounds_changed || c.culled);
    if !setting_changed && !lights_changed && !objects_changed {
        return;
    }
    if lights_changed {
        *grid = LightGrid::new(&gathered.lights, &gathered.influence);
        *last_lights = Some(gathered.lights.clone());
    }
    let everything = setting_changed || lights_changed;
    let culling = settings.is_none_or(|s| s.0);
    let assignment = Assignment {
        grid: &grid,
        gathered: &gathered,
        crowded: Mutex::new(Vec::new()),
    };
    super::for_each_item(
        &mut objects,
        AssignScratch::default,
        // Inlined into the loop: most objects end here, still in their region.
        #[inline(always)]
        |scratch: &mut AssignScratch, item| {
            let (entity, bounds, visibility, mut assigned, region) = item;
            if !visibility.0 || !(everything || bounds.is_changed() || visibility.is_changed()) {
                return;
            }
            if !culling {
                if assigned.0.is_some() {
                    assigned.0 = None;
                }
                return;
            }
            // Still in its region, under the same lights (an object that was out of view may
            // have missed a change of them): the list stands.
            if !everything && !visibility.is_changed() && region.0.contains(&bounds) {
                return;
            }
            assignment.reassign(scratch, entity, &bounds, assigned, region);
        },
    );
    let mut crowded = assignment
        .crowded
        .into_inner()
        .expect("no panics while held");
    crowded.sort();
    for (entity, reaching) in crowded {
        if warned.insert(entity) {
            tracing::warn!(
                ?entity,
                reaching,
                max = MAX_LIGHTS_PER_OBJECT,
                "more lights reach this object than it can evaluate: the strongest are kept"
            );
        }
    }
}

/// The most a light can give a point of `bounds`: its intensity attenuated to the box.
fn strength_at(light: &lighting::f64::Light, bounds: &Aabb) -> f64 {
    if light.kind == LIGHT_KIND_DIRECTIONAL {
        return light.intensity.max_element();
    }
    let d = light
        .position
        .clamp(bounds.min, bounds.max)
        .distance(light.position);
    light.intensity.max_element() * lighting::f64::attenuation(light.attenuation, d)
}

#[cfg(test)]
mod tests {
    use super::*;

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
                    0 => LIGHT_KIND_DIRECTIONAL,
                    1 | 2 => LIGHT_KIND_SPOT,
                    _ => LIGHT_KIND_POINT,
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
                    0 => LIGHT_KIND_DIRECTIONAL,
                    1..4 => LIGHT_KIND_SPOT,
                    _ => LIGHT_KIND_POINT,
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
                    .any(|&i| lights[i as usize].kind == LIGHT_KIND_SPOT),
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
    fn influence_radius_solves_the_attenuation_for_the_threshold() {
        let intensity = DVec3::new(2.0, 1.0, 0.5);
        for a in [
            DVec3::new(1.0, 0.0, 1.0),
            DVec3::new(1.0, 2.0, 0.0),
            DVec3::new(0.5, 0.1, 0.02),
        ] {
            let r = influence_radius(a, intensity);
            let f = 2.0 * lighting::f64::attenuation(a, r);
            assert!(
                (f - INFLUENCE_THRESHOLD).abs() < 1e-12,
                "{a}: at r = {r}, Imax·f_att = {f}"
            );
        }
        assert_eq!(influence_radius(DVec3::X, intensity), f64::INFINITY);
        assert_eq!(influence_radius(DVec3::new(1e9, 0.0, 1.0), intensity), 0.0);
    }

    #[test]
    fn light_reach_test_respects_distance_cone_and_flaps() {
        let bounds = |c: DVec3| Aabb {
            min: c - 0.5,
            max: c + 0.5,
        };
        let spot = lighting::f64::Light {
            kind: LIGHT_KIND_SPOT,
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
            kind: LIGHT_KIND_WARN,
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
