//! Shadow views: for each light that casts shadows, the maps it needs this frame and the
//! casters each one draws ([`ShadowList`]), after the draw list.
//!
//! - A directional light gets cascades: the view frustum between the nearest and farthest
//!   visible object is cut into slices (a blend of uniform and logarithmic splits), and each
//!   slice gets an orthographic map around its bounding sphere. The sphere's radius is
//!   rounded up to a step of 2^(1/8) and its centre snapped to the map's texel grid, so a
//!   camera that moves or turns slides the grid by whole texels and shadow edges do not
//!   shimmer. Each cascade's depth range is fitted to the casters that overlap it.
//! - A spot light, and a Warn light with a cone, get one perspective map over the cone (plus a
//!   margin of a few texels for the filter). A Warn light without one whose flaps bound x and
//!   y and keep z in front of it gets one map over the window of directions its flaps leave
//!   (off the light's axis where they are). Wider than [`MAX_CONE_MAP_HALF_ANGLE`], or a Warn
//!   light neither limits, gets a cube like a point light.
//! - A point light gets a cube: six 90° faces, each drawn only where a caster meets it.
//!
//! Perspective maps use an infinite reverse-Z projection whose near plane is fitted to the
//! nearest caster: a receiver nearer the light than that is lit, whatever the map holds.
//!
//! Every view is built relative to an origin that moves with the scene ([`ShadowView`]): a
//! light's own position, or for cascades a grid anchored at the directional light's position
//! (which means nothing else to a directional light). The boxes the fits read are the f64
//! [`WorldBounds`] (f32 bounds, rounded outward by 64 units at 10⁹, moved every fit): so a
//! scene moved far from the origin, with its lights and camera, fits the same maps.
//!
//! Rejected: anchoring the cascades' grid at the camera (it would slide with every step and
//! the edges would crawl) or at the world's origin (a moved scene lands on another grid).

use bevy_ecs::prelude::*;
use glam::{DMat4, DVec3, DVec4};

use crate::lighting::LightKind;
use crate::lighting::f64::Light;
use crate::scene::{
    Aabb, Camera, CameraView, DrawList, FrameChanges, GatheredLights, GlobalTransform, Material,
    MeshHandle, MeshStore, NotShadowCaster, ShadowCaster, ShadowList, ShadowProjection,
    ShadowQuality, ShadowView, WorldBounds, is_shadow_caster,
};
use crate::scene::{CASCADE_BLEND, ShadowFilter};

/// Cones wider than this (half-angle) are shadowed with a cube: a single perspective map
/// spreads its texels too thin toward the edge of a very wide cone.
pub const MAX_CONE_MAP_HALF_ANGLE: f64 = 75.0 * std::f64::consts::PI / 180.0;

/// Texels of margin around a cone's or a cube face's map, so that the widest filter's taps at
/// the edge of what it covers still read the map.
const FILTER_MARGIN_TEXELS: f64 = 4.0;
// The widest filter's footprint (its tap radius, and a texel more for the bilinear
// comparison) must fit in the margin.
const _: () = assert!(
    FILTER_MARGIN_TEXELS >= (ShadowFilter::Pcf5.tap_radius() + 1) as f64,
    "the map margin must hold the widest filter's footprint"
);

/// How many texels from the view a directional light's position may anchor its cascades'
/// grid: f64 keeps 12 bits below the texel there.
const MAX_ANCHOR_TEXELS: f64 = (1u64 << 40) as f64;

/// A shadow caster with its world box.
struct CasterBox {
    caster: ShadowCaster,
    aabb: Aabb,
}

type Casters<'w, 's> = Query<
    'w,
    's,
    (
        Entity,
        &'static MeshHandle,
        &'static GlobalTransform,
        &'static Material,
        &'static WorldBounds,
    ),
    Without<NotShadowCaster>,
>;

/// (Changed materials and meshes come from [`FrameChanges`]: the draw list's and the bounds
/// stage's scans.)
type CasterLooksChanged = Added<NotShadowCaster>;

/// What can change the shadow list besides the lights and the draw list (which follows the
/// cameras and what is visible): any caster's place, looks, mesh or opt-out.
#[derive(bevy_ecs::system::SystemParam)]
pub struct CasterChanges<'w, 's> {
    changes: Res<'w, FrameChanges>,
    changed: Query<'w, 's, (), CasterLooksChanged>,
    removed_casters: RemovedComponents<'w, 's, NotShadowCaster>,
    removed_meshes: RemovedComponents<'w, 's, MeshHandle>,
    /// The meshes, whose revisions are part of each caster (a posed caster redraws its map).
    store: Res<'w, MeshStore>,
}

impl CasterChanges<'_, '_> {
    fn any(&mut self) -> bool {
        let removed = self.removed_casters.read().count() + self.removed_meshes.read().count();
        let changes = &self.changes;
        changes.bounds_changed
            || changes.materials_changed
            || changes.meshes_changed
            || removed > 0
            || crate::systems::any_match(&self.changed)
    }
}

/// Builds the frame's [`ShadowList`]; writes it only when it differs, so that an unchanged
/// frame is seen as one. A frame where neither the lights, the draw list nor any caster
/// changed keeps it without looking at the casters.
pub fn shadow_views_build(
    gathered: Res<GatheredLights>,
    list: Res<DrawList>,
    cameras: Query<(&Camera, &CameraView)>,
    casters: Casters,
    bounds: Query<&WorldBounds>,
    mut caster_changes: CasterChanges,
    mut out: ResMut<ShadowList>,
) {
    let casters_changed = caster_changes.any();
    if !gathered.is_changed() && !list.is_changed() && !casters_changed && !out.is_added() {
        return;
    }
    let camera = list.camera.and_then(|e| cameras.get(e).ok());
    let (Some((camera, view)), true) = (camera, gathered.shadows.iter().any(Option::is_some))
    else {
        if !out.views.is_empty() || !out.light_views.is_empty() {
            *out = ShadowList::default();
        }
        return;
    };
    let mut all: Vec<CasterBox> = casters
        .iter()
        .filter(|(_, _, global, material, bounds)| is_shadow_caster(global, material, bounds))
        .map(|(entity, mesh, global, _, bounds)| CasterBox {
            caster: ShadowCaster {
                entity,
                mesh: *mesh,
                mesh_revision: caster_changes.store.revision(*mesh),
                world_from_local: global.affine,
            },
            aabb: bounds.aabb(),
        })
        .collect();
    // Sorted by mesh, then entity: a view's casters come out in runs that instance.
    all.sort_by_key(|c| (c.caster.mesh, c.caster.entity));

    let receivers: Vec<Aabb> = list
        .items
        .iter()
        .filter_map(|item| bounds.get(item.entity).ok().map(|b| b.aabb()))
        .collect();
    let mut new = ShadowList::default();
    for (index, light) in gathered.lights.iter().enumerate() {
        let start = new.views.len() as u32;
        if let Some(Some(quality)) = gathered.shadows.get(index) {
            let reach = gathered.reach.get(index).copied().unwrap_or(f64::INFINITY);
            let light_views = LightViews {
                light,
                index: index as u16,
                quality,
                reach,
                casters: &all,
            };
            match shadow_shape(light) {
                ShadowShape::Cascades => light_views.cascades(camera, view, &receivers, &mut new),
                ShadowShape::Cone => {
                    let tan = light.cos_cutoff.clamp(-1.0, 1.0).acos().tan();
                    let (x, y) = basis(light.direction);
                    let frustum = Frustum::symmetric(x, y, light.direction, tan);
                    light_views.perspective(&frustum, ShadowProjection::Cone, &mut new);
                }
                ShadowShape::Flaps(frustum) => {
                    light_views.perspective(&frustum, ShadowProjection::Cone, &mut new);
                }
                ShadowShape::Cube => {
                    for axis in CUBE_FACES {
                        let (x, y) = basis(axis);
                        let frustum = Frustum::symmetric(x, y, axis, 1.0);
                        light_views.perspective(&frustum, ShadowProjection::CubeFace, &mut new);
                    }
                }
            }
        }
        new.light_views.push(start..new.views.len() as u32);
    }
    if *out != new {
        *out = new;
    }
}

/// The cube's face axes, in the order the lookup picks them (+X, −X, +Y, −Y, +Z, −Z).
pub const CUBE_FACES: [DVec3; 6] = [
    DVec3::X,
    DVec3::NEG_X,
    DVec3::Y,
    DVec3::NEG_Y,
    DVec3::Z,
    DVec3::NEG_Z,
];

/// What kind of shadow a light gets (see the module's doc).
pub(crate) enum ShadowShape {
    Cascades,
    /// One map over a spot's or a Warn light's cone.
    Cone,
    /// One map over the window a Warn light's flaps leave.
    Flaps(Frustum),
    Cube,
}

/// The one place that decides a light's kind of shadow: the view builder and light
/// gathering's budget (how many maps it needs) both ask it.
pub(crate) fn shadow_shape(light: &Light) -> ShadowShape {
    let max_tan = MAX_CONE_MAP_HALF_ANGLE.tan();
    match light.kind {
        LightKind::Directional => ShadowShape::Cascades,
        LightKind::Spot | LightKind::Warn if light.cos_cutoff > MAX_CONE_MAP_HALF_ANGLE.cos() => {
            ShadowShape::Cone
        }
        LightKind::Warn => match flaps_frustum(light) {
            // A window wider than the widest cone spreads its texels as thin: a cube instead.
            Some(f)
                if (f.centre.0.abs() + f.half.0).max(f.centre.1.abs() + f.half.1) <= max_tan =>
            {
                ShadowShape::Flaps(f)
            }
            _ => ShadowShape::Cube,
        },
        LightKind::Point | LightKind::Spot => ShadowShape::Cube,
    }
}

/// A perspective map's view from a light: its axes, and the window it covers on the plane
/// at unit distance along `axis` (centre and half extents, in tangents: an off-axis window
/// for a Warn light's flaps).
pub(crate) struct Frustum {
    x: DVec3,
    y: DVec3,
    axis: DVec3,
    centre: (f64, f64),
    half: (f64, f64),
}

impl Frustum {
    fn symmetric(x: DVec3, y: DVec3, axis: DVec3, tan_half: f64) -> Self {
        Self {
            x,
            y,
            axis,
            centre: (0.0, 0.0),
            half: (tan_half, tan_half),
        }
    }
}

/// The frustum a Warn light's flaps bound, when they do: x and y bounded on both sides and
/// z bounded in front of the light (z_min > 0), so that the lit box lies in a window of
/// directions from the light. In light space (x: the light's right, y = x × D, z along D).
fn flaps_frustum(light: &Light) -> Option<Frustum> {
    let (lo, hi) = (light.flaps_min, light.flaps_max);
    let bounded = |v: f64| v.abs() < f64::MAX / 2.0;
    let in_front = lo.z > 0.0; // false for NaN too
    if !(bounded(lo.x) && bounded(hi.x) && bounded(lo.y) && bounded(hi.y) && in_front) {
        return None;
    }
    // The window spans the box's corners' directions; with z unbounded the nearest face's
    // corners are the widest.
    let zs = [lo.z, if bounded(hi.z) { hi.z } else { lo.z }];
    let (mut tx, mut ty) = ((f64::MAX, f64::MIN), (f64::MAX, f64::MIN));
    for z in zs {
        for x in [lo.x, hi.x] {
            tx = (tx.0.min(x / z), tx.1.max(x / z));
        }
        for y in [lo.y, hi.y] {
            ty = (ty.0.min(y / z), ty.1.max(y / z));
        }
    }
    let y_axis = light.right.cross(light.direction);
    Some(Frustum {
        x: light.right,
        y: y_axis,
        axis: light.direction,
        centre: ((tx.0 + tx.1) / 2.0, (ty.0 + ty.1) / 2.0),
        half: ((tx.1 - tx.0) / 2.0, (ty.1 - ty.0) / 2.0),
    })
}

/// Two unit axes perpendicular to `forward` and to each other (x, y), chosen the same way
/// every frame for the same `forward`.
fn basis(forward: DVec3) -> (DVec3, DVec3) {
    let hint = if forward.y.abs() < 0.99 {
        DVec3::Y
    } else {
        DVec3::X
    };
    let x = forward.cross(hint).normalize();
    (x, x.cross(forward))
}

/// The matrix whose rows are `x`, `y`, `z` (world → the light's axes, about the origin).
fn rows(x: DVec3, y: DVec3, z: DVec3) -> DMat4 {
    DMat4::from_cols(
        DVec4::new(x.x, y.x, z.x, 0.0),
        DVec4::new(x.y, y.y, z.y, 0.0),
        DVec4::new(x.z, y.z, z.z, 0.0),
        DVec4::W,
    )
}

/// One light's views, built into a [`ShadowList`].
struct LightViews<'a> {
    light: &'a Light,
    index: u16,
    quality: &'a ShadowQuality,
    reach: f64,
    casters: &'a [CasterBox],
}

impl LightViews<'_> {
    #[expect(
        clippy::too_many_arguments,
        reason = "one private helper: each of the view's fields as the fit computed it"
    )]
    fn push(
        &self,
        out: &mut ShadowList,
        projection: ShadowProjection,
        origin: DVec3,
        clip_from_origin: DMat4,
        texel_size: f64,
        split_far: f64,
        casters: &[&CasterBox],
    ) {
        let start = out.casters.len() as u32;
        out.casters.extend(casters.iter().map(|c| c.caster));
        out.views.push(ShadowView {
            light: self.index,
            projection,
            origin,
            clip_from_origin,
            texel_size,
            split_far,
            casters: start..out.casters.len() as u32,
            map_size: self.quality.map_size,
            filter: self.quality.filter,
            depth_bias: self.quality.depth_bias,
            slope_bias: self.quality.slope_bias,
            normal_bias: self.quality.normal_bias,
        });
    }

    /// A perspective map from the light's position through `frustum`'s window.
    fn perspective(&self, frustum: &Frustum, projection: ShadowProjection, out: &mut ShadowList) {
        let map_size = self.quality.map_size as f64;
        let margin = 1.0 + 2.0 * FILTER_MARGIN_TEXELS / map_size;
        let (hx, hy) = (frustum.half.0 * margin, frustum.half.1 * margin);
        let (cx, cy) = frustum.centre;
        let position = self.light.position;
        // Light space about the light's own position: the map's origin.
        let light_from_origin = rows(frustum.x, frustum.y, frustum.axis);
        let light_from_world = |p: DVec3| light_from_origin.transform_point3(p - position);
        // Casters whose box meets the view's frustum (and the light's reach); the nearest
        // corner of each along the axis sets the near plane.
        let mut nearest = f64::INFINITY;
        let mut farthest: f64 = 0.0;
        let inside: Vec<&CasterBox> = self
            .casters
            .iter()
            .filter(|c| {
                if distance_to_box(position, &c.aabb) > self.reach {
                    return false;
                }
                let corners = c.aabb.corners().map(light_from_world);
                let outside = |f: &dyn Fn(DVec3) -> bool| corners.iter().all(|&p| f(p));
                let meets = !(outside(&|p| p.z <= 0.0)
                    || outside(&|p| p.x > (cx + hx) * p.z)
                    || outside(&|p| p.x < (cx - hx) * p.z)
                    || outside(&|p| p.y > (cy + hy) * p.z)
                    || outside(&|p| p.y < (cy - hy) * p.z));
                if meets {
                    for p in corners {
                        nearest = nearest.min(p.z);
                        farthest = farthest.max(p.z);
                    }
                }
                meets
            })
            .collect();
        // A caster around the light itself: a near plane a little way off, relative to the
        // scene's size there, so that the depth stays well conditioned.
        // A view without casters gets no matrix: it is not drawn, its lookups are lit.
        let near = (nearest * 0.99).max(farthest * 1e-5).max(f64::MIN_POSITIVE);
        let clip_from_light = DMat4::from_cols(
            DVec4::new(1.0 / hx, 0.0, 0.0, 0.0),
            DVec4::new(0.0, 1.0 / hy, 0.0, 0.0),
            DVec4::new(-cx / hx, -cy / hy, 0.0, 1.0),
            DVec4::new(0.0, 0.0, near, 0.0),
        );
        let clip_from_origin = if inside.is_empty() {
            DMat4::ZERO
        } else {
            clip_from_light * light_from_origin
        };
        self.push(
            out,
            projection,
            position,
            clip_from_origin,
            2.0 * hx.max(hy) / map_size,
            f64::INFINITY,
            &inside,
        );
    }

    /// A directional light's cascades over the render camera's view of `receivers`.
    fn cascades(
        &self,
        camera: &Camera,
        view: &CameraView,
        receivers: &[Aabb],
        out: &mut ShadowList,
    ) {
        let world_from_view = view.view_from_world.inverse();
        let forward = view.forward();
        // The view depths the visible objects span, within the camera's near and far.
        let (mut first, mut last) = (f64::INFINITY, f64::NEG_INFINITY);
        for b in receivers {
            let centre = (b.center() - view.origin).dot(forward);
            let half = b.half_extents().dot(forward.abs());
            first = first.min(centre - half);
            last = last.max(centre + half);
        }
        let (near, far) = match camera.projection {
            crate::scene::Projection::Perspective { near, far, .. } => {
                (near, far.unwrap_or(f64::INFINITY))
            }
            crate::scene::Projection::Orthographic { near, far, .. } => (near, far),
        };
        let (first, last) = (first.max(near), last.min(far));
        if !(first < last && last.is_finite()) {
            return; // nothing visible to receive a shadow
        }
        let count = self.quality.cascades as usize;
        let lambda = self.quality.cascade_split as f64;
        let split = |i: usize| {
            let f = i as f64 / count as f64;
            let uniform = first + (last - first) * f;
            let logarithmic = first * (last / first).powf(f);
            lambda * logarithmic + (1.0 - lambda) * uniform
        };
        // The corner rays of the view: each NDC corner at two depths, as world points.
        let view_from_clip = view.clip_from_view.inverse();
        let at_depth = |ndc: (f64, f64), t: f64| {
            let unproject = |d: f64| {
                let p = view_from_clip * DVec4::new(ndc.0, ndc.1, d, 1.0);
                p.truncate() / p.w
            };
            let (a, b) = (unproject(1.0), unproject(0.5));
            // The point of the line a→b at view depth t (depth is −z in view space).
            let s = (t + a.z) / (a.z - b.z);
            world_from_view.transform_point3(a + (b - a) * s)
        };
        let toward_light = -self.light.direction;
        let (x, y) = basis(toward_light);
        let light_axes = rows(x, y, toward_light);
        let map_size = self.quality.map_size as f64;
        for i in 0..count {
            let (t0, t1) = (split(i), split(i + 1));
            // The end of the cascade before blends into this one: its casters count too.
            let t0 = if i > 0 {
                t0 - CASCADE_BLEND * (t0 - split(i - 1))
            } else {
                t0
            };
            let corners: Vec<DVec3> = [t0, t1]
                .into_iter()
                .flat_map(|t| {
                    [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)].map(|ndc| at_depth(ndc, t))
                })
                .collect();
            let centre = corners.iter().sum::<DVec3>() / corners.len() as f64;
            let radius = corners
                .iter()
                .map(|c| c.distance(centre))
                .fold(0.0, f64::max);
            // Rounded up to a step of 2^(1/8): the texel size stays put while the slice's
            // shape changes a little from frame to frame.
            let radius = 2f64.powf((radius.max(1e-12).log2() * 8.0).ceil() / 8.0);
            // Padded so that the snapped square (its centre moves by up to half a texel)
            // still holds the slice, with room for the widest filter's taps.
            let radius = radius * (1.0 + 2.0 * (FILTER_MARGIN_TEXELS + 1.0) / map_size);
            let texel = 2.0 * radius / map_size;
            // Light space about the grid's anchor: the light's own position, which moves with
            // the scene and not with the camera. A sun placed so far from the view that f64
            // keeps no sub-texel precision between them (past 2^40 texels) anchors nothing
            // there: the grid follows the camera instead (its edges may crawl; the maps hold).
            let anchor = if (self.light.position - view.origin).abs().max_element()
                < texel * MAX_ANCHOR_TEXELS
            {
                self.light.position
            } else {
                view.origin
            };
            let light_from_world = |p: DVec3| light_axes.transform_point3(p - anchor);
            let c = light_from_world(centre);
            let (cx, cy) = ((c.x / texel).round() * texel, (c.y / texel).round() * texel);
            let slice_bottom = corners
                .iter()
                .map(|p| light_from_world(*p).z)
                .fold(f64::INFINITY, f64::min);
            // The depth range spans the casters only: a receiver beyond it is farther from the
            // light than every caster, and its clamped depth compares as it should.
            let (mut top, mut bottom) = (f64::NEG_INFINITY, f64::INFINITY);
            let inside: Vec<&CasterBox> = self
                .casters
                .iter()
                .filter(|caster| {
                    let b = Aabb::from_points(caster.aabb.corners().map(light_from_world));
                    let meets = b.max.x >= cx - radius
                        && b.min.x <= cx + radius
                        && b.max.y >= cy - radius
                        && b.min.y <= cy + radius
                        && b.max.z >= slice_bottom;
                    if meets {
                        top = top.max(b.max.z);
                        bottom = bottom.min(b.min.z);
                    }
                    meets
                })
                .collect();
            // The map's origin: the snapped centre, a whole number of texels from the anchor.
            let origin = anchor + x * cx + y * cy;
            let clip_from_origin = if inside.is_empty() {
                DMat4::ZERO
            } else {
                let depth = (top - bottom).max(radius * 1e-6);
                let top = top + depth * 1e-3;
                let depth = top - bottom;
                DMat4::from_cols(
                    DVec4::new(1.0 / radius, 0.0, 0.0, 0.0),
                    DVec4::new(0.0, 1.0 / radius, 0.0, 0.0),
                    DVec4::new(0.0, 0.0, 1.0 / depth, 0.0),
                    DVec4::new(0.0, 0.0, -bottom / depth, 1.0),
                ) * light_axes
            };
            self.push(
                out,
                ShadowProjection::Cascade,
                origin,
                clip_from_origin,
                texel,
                t1,
                &inside,
            );
        }
    }
}

/// The distance from `p` to the nearest point of `b` (0 inside).
fn distance_to_box(p: DVec3, b: &Aabb) -> f64 {
    (b.min - p).max(p - b.max).max(DVec3::ZERO).length()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{DirectionalLight, Mesh, MeshStore, PointLight, ShadowList, Transform};
    use crate::systems::run_pipeline;

    fn stage(light: impl Bundle) -> World {
        let mut world = crate::scene::new_world();
        let mut store = world.resource_mut::<MeshStore>();
        let plane = store.add(Mesh::plane(20.0, 1));
        let cube = store.add(Mesh::cube(1.0));
        world.spawn((plane, Material::default(), Transform::default()));
        world.spawn((
            cube,
            Material::default(),
            Transform::from_xyz(0.0, 1.0, 0.0),
        ));
        world.spawn((
            Camera::default(),
            Transform::from_xyz(0.0, 4.0, 10.0).looking_at(DVec3::ZERO, DVec3::Y),
        ));
        world.spawn(light);
        world
    }

    /// A Warn light whose flaps bound a window in front of it gets one map over that window,
    /// and the window holds every lit point: the flaps' box corners project inside it.
    #[test]
    fn a_warn_light_with_bounding_flaps_gets_one_map_over_their_window() {
        let mut world = crate::scenes::build("shadow-warn").unwrap();
        run_pipeline(&mut world);
        let views = world.resource::<ShadowList>().views_of(0).to_vec();
        assert_eq!(views.len(), 1, "{} views", views.len());
        assert_eq!(views[0].projection, ShadowProjection::Cone);
        let light = world.resource::<crate::scene::GatheredLights>().lights[0];
        let up = light.right.cross(light.direction);
        for (x, y, z) in [
            (-1.5, -2.5, 2.0),
            (3.0, 2.5, 2.0),
            (-1.5, 2.5, 9.0),
            (3.0, -2.5, 9.0),
        ] {
            let p = light.position + light.right * x + up * y + light.direction * z;
            let clip = views[0].clip_of(p);
            let ndc = clip.truncate() / clip.w;
            assert!(
                ndc.x.abs() <= 1.0 && ndc.y.abs() <= 1.0 && (0.0..=1.0).contains(&ndc.z),
                "flap corner {x}, {y}, {z} outside the map: {ndc}"
            );
        }
    }

    #[test]
    fn a_point_light_draws_only_the_cube_faces_that_see_a_caster() {
        let mut world = stage((
            PointLight {
                shadows: true,
                ..Default::default()
            },
            Transform::from_xyz(0.0, 3.0, 0.0),
        ));
        run_pipeline(&mut world);
        let list = world.resource::<ShadowList>();
        let views = list.views_of(0);
        assert_eq!(views.len(), 6);
        // Below the light (−Y) are the cube and the plane; the plane's edges reach the four
        // side faces too (it is 20 wide, the light 3 above), but nothing is above it (+Y).
        assert!(
            views[3].casters.len() == 2,
            "−Y face: {:?}",
            views[3].casters
        );
        assert!(views[2].casters.is_empty(), "+Y face sees a caster");
        // An empty face has no matrix (no NaN from its near plane at infinity), so a still
        // frame leaves the list as it was.
        assert_eq!(views[2].clip_from_origin, DMat4::ZERO);
        world.clear_trackers();
        run_pipeline(&mut world);
        assert!(
            !world.is_resource_changed::<ShadowList>(),
            "a still frame rewrote the shadow list"
        );
    }

    /// A sun whose entity stands absurdly far from the view (its position means nothing to
    /// its light) still gets finite cascades around the view: the grid is anchored at the
    /// camera there, not at a point f64 cannot resolve texels from.
    #[test]
    fn a_sun_placed_far_beyond_the_view_still_fits_cascades_around_it() {
        for far in [1e13, 1e300] {
            let mut world = stage((
                DirectionalLight {
                    shadows: true,
                    ..Default::default()
                },
                Transform::from_xyz(far, far, -far)
                    .looking_at(DVec3::new(far - 0.3, far - 1.0, -far - 0.2), DVec3::Y),
            ));
            run_pipeline(&mut world);
            let views = world.resource::<ShadowList>().views_of(0).to_vec();
            assert_eq!(views.len(), ShadowQuality::default().cascades as usize);
            for view in &views {
                assert!(
                    view.origin.length() < 100.0 && view.clip_from_origin.is_finite(),
                    "{far:e}: a cascade at {} with {:?}",
                    view.origin,
                    view.clip_from_origin
                );
                assert!(
                    !view.casters.is_empty(),
                    "{far:e}: a cascade without casters"
                );
            }
        }
    }

    #[test]
    fn cascades_cover_the_view_in_order_and_keep_their_texel_grid_under_small_moves() {
        let mut world = stage((
            DirectionalLight {
                shadows: true,
                ..Default::default()
            },
            Transform::default().looking_at(DVec3::new(-0.3, -1.0, -0.2), DVec3::Y),
        ));
        run_pipeline(&mut world);
        let views = world.resource::<ShadowList>().views_of(0).to_vec();
        assert_eq!(views.len(), ShadowQuality::default().cascades as usize);
        assert!(views.windows(2).all(|w| w[0].split_far < w[1].split_far));
        assert!(views.iter().all(|v| !v.casters.is_empty()));
        // Move the camera sideways by 1.37 texels of the first cascade: every map keeps its
        // size and moves by whole texels of its own, so a still shadow edge stays on the same
        // texels.
        let mut cameras = world.query_filtered::<&mut Transform, With<Camera>>();
        let texel = views[0].texel_size;
        cameras.single_mut(&mut world).unwrap().translation.x += texel * 1.37;
        run_pipeline(&mut world);
        let moved = world.resource::<ShadowList>().views_of(0).to_vec();
        for (a, b) in views.iter().zip(&moved) {
            let (ma, mb) = (a.clip_from_origin, b.clip_from_origin);
            assert!(
                ma.x_axis.abs_diff_eq(mb.x_axis, 1e-12)
                    && ma.y_axis.abs_diff_eq(mb.y_axis, 1e-12)
                    && ma.z_axis.abs_diff_eq(mb.z_axis, 1e-12),
                "a cascade changed size or turned"
            );
            // The origin moved by whole texels across the map (clip space spans 2 over
            // map_size texels).
            let texel_clip = 2.0 / a.map_size as f64;
            let moved = ma.transform_vector3(b.origin - a.origin);
            for shift in [moved.x, moved.y] {
                let texels = shift / texel_clip;
                assert!(
                    (texels - texels.round()).abs() < 1e-6,
                    "moved {texels} texels"
                );
            }
        }
    }
}
