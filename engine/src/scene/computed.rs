//! Computed components and resources: what the pipeline's stages write each frame, one home
//! for all of them. Never set these by hand; set the inputs (`Transform`, meshes, materials,
//! lights, cameras) and run the pipeline schedule.
//!
//! | written by | what |
//! |---|---|
//! | propagation | [`GlobalTransform`], and [`WorldBounds`] of what moved |
//! | world bounds | [`WorldBounds`] of drawables whose mesh changed |
//! | projection | [`CameraView`] |
//! | frustum culling | [`ViewVisibility`], [`VisibleEntities`] |
//! | light gathering | [`GatheredLights`] |
//! | light assignment | [`ObjectLights`], [`LightListRegion`] |
//! | the draw list | [`DrawList`] |
//! | shadow views | [`ShadowList`] |
//! | every stage | [`FrameChanges`] |

use bevy_ecs::prelude::*;
use glam::{DAffine3, DMat3, DMat4, DVec3};

use crate::lighting::ShadingMode;
use crate::lighting::f64::Light;
use crate::scene::{Aabb, Material, MeshHandle, ShadowFilter, TextureHandle};

/// World matrix of an entity, written by transform propagation. Never set it by hand: set
/// [`Transform`]. Kept small (no normal matrix): every per-entity stage streams it, and only
/// the objects drawn need their normal matrix ([`GlobalTransform::normal_matrix`]).
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct GlobalTransform {
    /// world_from_local.
    pub affine: DAffine3,
    /// False when this entity or an ancestor has a non-finite [`Transform`]: such entities are
    /// not drawn (and a warning is logged once) until their transform is finite again.
    pub valid: bool,
}

impl Default for GlobalTransform {
    fn default() -> Self {
        Self::from_affine(DAffine3::IDENTITY)
    }
}

impl GlobalTransform {
    #[inline]
    pub fn from_affine(affine: DAffine3) -> Self {
        Self {
            affine,
            valid: true,
        }
    }

    /// The inverse transpose of the linear part of `affine`: keeps normals perpendicular to
    /// surfaces under non-uniform scale. Zero when the matrix is singular.
    pub fn normal_matrix(&self) -> DMat3 {
        let m = self.affine.matrix3;
        // The inverse transpose is the cofactor matrix over the determinant: columns
        // y × z, z × x, x × y.
        let cofactors = DMat3::from_cols(
            m.y_axis.cross(m.z_axis),
            m.z_axis.cross(m.x_axis),
            m.x_axis.cross(m.y_axis),
        );
        let det = m.x_axis.dot(cofactors.x_axis);
        // A nearly singular matrix still has a usable inverse transpose up to scale; only an
        // exactly singular (or non-finite) one gives no normals at all.
        if det != 0.0 && det.is_finite() {
            cofactors * (1.0 / det)
        } else {
            DMat3::ZERO
        }
    }

    pub fn translation(&self) -> DVec3 {
        self.affine.translation
    }

    /// The direction of local −Z in world space: where a camera or light points.
    pub fn forward(&self) -> DVec3 {
        (-self.affine.matrix3.z_axis).normalize_or_zero()
    }

    #[inline]
    pub(crate) fn invalid() -> Self {
        Self {
            valid: false,
            ..Self::default()
        }
    }
}

/// The matrices of a camera for this frame, written by the projection system.
#[derive(Component, Clone, Copy, Debug, PartialEq, Default)]
pub struct CameraView {
    /// The camera's world position: the origin of camera-relative rendering.
    pub origin: glam::DVec3,
    pub view_from_world: DMat4,
    pub clip_from_view: DMat4,
    pub clip_from_world: DMat4,
}

/// Set by frustum culling on every drawable entity: false when no camera sees it.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ViewVisibility(pub bool);

/// The world-space bounds of a drawable entity, written with its world matrix, in f64 like
/// the world matrix itself.
///
/// Rejected: f32 bounds rounded outward (half the bytes, which the per-entity stages after
/// propagation stream through). Their rounding grows with the distance from the world's
/// origin, 64 units at 10⁹, and what they decide shows in the picture: which lights reach an
/// object, which 32 a crowded one keeps, auto shading's estimates, the transparent order
/// (measured in ARCHITECTURE.md; `tests/clusters.rs` holds the far case).
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct WorldBounds {
    min: DVec3,
    max: DVec3,
}

impl WorldBounds {
    /// Bounds that contain nothing (and meet no frustum).
    pub const EMPTY: Self = Self {
        min: DVec3::INFINITY,
        max: DVec3::NEG_INFINITY,
    };

    /// The bounds of `aabb` (NaN stays NaN, and meets nothing).
    #[inline]
    pub fn new(aabb: &Aabb) -> Self {
        Self {
            min: aabb.min,
            max: aabb.max,
        }
    }

    /// The box from its corners, as they are.
    #[inline]
    pub fn from_corners(min: DVec3, max: DVec3) -> Self {
        Self { min, max }
    }

    /// The box both boxes cover (empty where they do not meet).
    #[inline]
    pub fn intersection(&self, other: &WorldBounds) -> Self {
        Self {
            min: self.min.max(other.min),
            max: self.max.min(other.max),
        }
    }

    /// Whether `inner` is a box (not empty, not NaN) that lies within this one.
    #[inline]
    pub fn contains(&self, inner: &WorldBounds) -> bool {
        inner.min.cmple(inner.max).all()
            && inner.min.cmpge(self.min).all()
            && inner.max.cmple(self.max).all()
    }

    /// The box.
    #[inline]
    pub fn aabb(&self) -> Aabb {
        Aabb {
            min: self.min,
            max: self.max,
        }
    }
}

impl Default for WorldBounds {
    fn default() -> Self {
        Self::EMPTY
    }
}

/// The entities a camera may see this frame, in a stable order.
#[derive(Component, Clone, Debug, Default, PartialEq)]
pub struct VisibleEntities(pub Vec<Entity>);

/// The lights of this frame, in f64 world space, written by light gathering. `reach[i]` is
/// how far `lights[i]` reaches (its range or its influence radius), for light culling.
#[derive(Resource, Clone, Debug, Default)]
pub struct GatheredLights {
    pub lights: Vec<Light>,
    pub reach: Vec<f64>,
    /// `shadows[i]`: how `lights[i]` casts shadows, `None` when it casts none.
    pub shadows: Vec<Option<crate::scene::ShadowQuality>>,
}

impl GatheredLights {
    /// The lights an object's list names (`None`: every light), in list order: the one place
    /// a light list becomes lights.
    pub fn resolve<'a>(&'a self, list: Option<&'a [u16]>) -> impl Iterator<Item = &'a Light> + 'a {
        let (all, listed) = match list {
            Some(list) => (
                None,
                Some(list.iter().filter_map(|&i| self.lights.get(i as usize))),
            ),
            None => (Some(self.lights.iter()), None),
        };
        all.into_iter()
            .flatten()
            .chain(listed.into_iter().flatten())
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

/// What this frame's stages changed, written by each stage for the later ones: on a frame
/// where nothing moved, culling and light assignment skip their passes over the entities.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FrameChanges {
    /// Whether any entity's world bounds were recomputed this frame (by propagation, or for
    /// a changed mesh).
    pub bounds_changed: bool,
    /// Whether culling ran this frame (visibility may have changed).
    pub culled: bool,
}

/// Which faces a draw discards.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Cull {
    /// Two-sided opaque: both faces, each lit on its own side.
    None,
    /// One-sided: back faces are culled.
    Back,
    /// The first half of a two-sided transparent object: its back faces, drawn before its
    /// front faces so that they blend in the right order.
    Front,
}

/// Which pass draws an item.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Pass {
    /// Depth-tested and depth-written, in any order (sorted for few state changes).
    Opaque,
    /// Blended back to front over the opaque picture, depth-tested without depth writes.
    Transparent,
}

/// One thing to draw this frame: an object (or one side of a two-sided transparent object),
/// with everything every consumer needs to draw it the same way.
#[derive(Clone, Debug, PartialEq)]
pub struct DrawItem {
    pub entity: Entity,
    pub mesh: MeshHandle,
    /// The shading path: the object's override, the camera's fixed mode, or auto's choice.
    pub mode: ShadingMode,
    pub world_from_local: DAffine3,
    pub material: Material,
    /// Indices into [`GatheredLights::lights`] (see [`DrawList::lights_of`]); `None` for
    /// every light (light culling off).
    pub lights: Option<std::ops::Range<u32>>,
    /// Distance along the view axis to the bounds' centre (the transparent order).
    pub view_depth: f64,
    pub cull: Cull,
    pub pass: Pass,
    /// The object's number in draw order: two items of one two-sided transparent object share
    /// it (the GPU keeps one copy of its data).
    pub object: u32,
    /// With auto shading, the largest error auto predicted for the chosen path.
    pub predicted_error: Option<f64>,
}

/// What one consumer of the draw list drew, item by item in its order: the GPU
/// (`Renderer::drawn`) and the reference (`ReferenceImage::drawn`) record it, and a test holds
/// them equal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DrawnItem {
    pub entity: Entity,
    pub mode: ShadingMode,
    pub cull: Cull,
}

impl From<&DrawItem> for DrawnItem {
    fn from(item: &DrawItem) -> Self {
        Self {
            entity: item.entity,
            mode: item.mode,
            cull: item.cull,
        }
    }
}

impl DrawItem {
    /// The inverse transpose of the linear part of `world_from_local` (computed where needed:
    /// the list changes every frame something moves, and most of its cost is memory traffic).
    pub fn normal_matrix(&self) -> DMat3 {
        GlobalTransform::from_affine(self.world_from_local).normal_matrix()
    }

    /// What must be equal for two opaque items to share an instanced draw call; the opaque
    /// order groups by it (systems/draw_list.rs, `sort_opaque`).
    pub fn state(&self) -> (ShadingMode, Cull, Option<TextureHandle>, bool, MeshHandle) {
        let cutout = self.material.alpha_cutoff.is_some();
        (
            self.mode,
            self.cull,
            self.material.texture,
            cutout,
            self.mesh,
        )
    }
}

/// The frame's draw list, written by the draw-list stage for the render camera: what the GPU,
/// the f64 reference, the inspector and the benchmark all read, so that they draw the same
/// items in the same order.
#[derive(Resource, Clone, Debug, Default)]
pub struct DrawList {
    /// The render camera, when there is one.
    pub camera: Option<Entity>,
    /// Opaque items first, grouped by [`DrawItem::state`], front to back; then the transparent
    /// ones, farthest first (a two-sided object twice: back faces, then front faces).
    pub items: Vec<DrawItem>,
    /// Where the transparent items start in `items`.
    pub transparent_start: usize,
    /// How many objects the items draw (the largest [`DrawItem::object`] + 1).
    pub objects: usize,
    /// The light lists the items' `lights` ranges point into.
    pub light_indices: Vec<u16>,
    /// Drawable entities the render camera's frustum culled.
    pub culled: usize,
    /// Lights evaluated, summed over the objects drawn.
    pub lights_evaluated: usize,
    /// How many objects auto shading gave each path (indexed by [`ShadingMode::index`]), and
    /// the largest error it predicted; `None` when no object was auto-shaded.
    pub auto: Option<AutoSummary>,
    /// Objects that asked for auto shading without measured costs (drawn with Phong): the
    /// renderer refuses such a frame until calibrated.
    pub auto_uncalibrated: usize,
    /// Whether the last update kept the items and only brought their positions, depths and
    /// light lists up to date (nothing about what is drawn, or how, had changed).
    pub updated_in_place: bool,
}

impl DrawList {
    pub fn opaque(&self) -> &[DrawItem] {
        &self.items[..self.transparent_start]
    }

    pub fn transparent(&self) -> &[DrawItem] {
        &self.items[self.transparent_start..]
    }

    /// An item's light list as indices into [`GatheredLights::lights`] (`None`: every light).
    pub fn lights_of(&self, item: &DrawItem) -> Option<&[u16]> {
        item.lights
            .as_ref()
            .map(|r| &self.light_indices[r.start as usize..r.end as usize])
    }

    /// The item drawing `entity` first, if it is drawn.
    pub fn item(&self, entity: Entity) -> Option<&DrawItem> {
        self.items.iter().find(|item| item.entity == entity)
    }
}

/// What a shadow view's projection looks like (the lookup picks its view by it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShadowProjection {
    /// A directional light's cascade: orthographic, ending at `split_far` along the view.
    Cascade,
    /// A spot or Warn light's one perspective map: over its cone, or over the window its
    /// flaps leave.
    Cone,
    /// One face of a cube around the light (+X, −X, +Y, −Y, +Z, −Z, in that order).
    CubeFace,
}

/// One shadow map to draw: a light's view of its casters. Its matrix maps positions relative
/// to the map's own `origin` to clip space, with reverse-Z depth in [0, 1] (1 nearest the
/// light), like the cameras'.
///
/// The origin is a world point that moves with the scene: a point, spot or Warn light's
/// position, or a cascade's texel-snapped centre on a grid anchored at the directional
/// light's own position. Everything a map holds is computed relative to it (in f64, then
/// f32), so that a map depends on the light and its casters only: not on the camera (a map
/// kept while the camera moves is the one a new renderer would draw), and not on where the
/// scene stands in the world (a scene moved far from the origin draws the same maps).
#[derive(Clone, Debug, PartialEq)]
pub struct ShadowView {
    /// Index into [`GatheredLights::lights`].
    pub light: u16,
    pub projection: ShadowProjection,
    /// The world point the map's positions are taken relative to.
    pub origin: DVec3,
    /// Clip space from world positions relative to `origin` (zero for a view without casters).
    pub clip_from_origin: DMat4,
    /// Orthographic views: the world size of a texel; perspective views: its size at unit
    /// distance along the view axis.
    pub texel_size: f64,
    /// Cascades: the view depth (along the camera's forward axis) where this one ends.
    pub split_far: f64,
    /// The casters this view draws: a range of [`ShadowList::casters`]. Empty: nothing casts
    /// into it, so it is not drawn and lookups in it are lit.
    pub casters: std::ops::Range<u32>,
    pub map_size: u32,
    pub filter: ShadowFilter,
    pub depth_bias: f32,
    pub slope_bias: f32,
    pub normal_bias: f32,
}

/// A shadow caster as a view draws it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadowCaster {
    pub entity: Entity,
    pub mesh: MeshHandle,
    pub world_from_local: DAffine3,
}

/// The frame's shadow maps, written by the shadow-view stage after the draw list.
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct ShadowList {
    pub views: Vec<ShadowView>,
    /// Each view's casters, sorted by mesh (runs share an instanced draw).
    pub casters: Vec<ShadowCaster>,
    /// Per gathered light, its views: a range of `views` (empty for a light without shadows).
    pub light_views: Vec<std::ops::Range<u32>>,
}

impl ShadowView {
    /// The clip-space position of world point `p` in this map.
    pub fn clip_of(&self, p: DVec3) -> glam::DVec4 {
        self.clip_from_origin * (p - self.origin).extend(1.0)
    }
}

impl ShadowList {
    /// The views of light `light` (empty when it casts no shadow).
    pub fn views_of(&self, light: usize) -> &[ShadowView] {
        match self.light_views.get(light) {
            Some(r) => &self.views[r.start as usize..r.end as usize],
            None => &[],
        }
    }

    pub fn casters_of(&self, view: &ShadowView) -> &[ShadowCaster] {
        &self.casters[view.casters.start as usize..view.casters.end as usize]
    }
}

/// What auto shading chose this frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AutoSummary {
    pub objects: [usize; 3],
    pub max_predicted_error: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    /// World bounds keep the f64 box as it is, far from the origin too (where f32 corners
    /// would have been 64 apart at 10⁹); empty stays empty and meets nothing.
    #[test]
    fn world_bounds_keep_the_f64_box_exactly() {
        let mut random = crate::random::SplitMix64(3);
        for _ in 0..10_000 {
            let scale = 10f64.powf(random.range(-8.0, 12.0));
            let a = DVec3::new(random.range(-1.0, 1.0), random.range(-1.0, 1.0), 0.25) * scale;
            let b = a + DVec3::new(random.next_f64(), random.next_f64(), 0.0) * scale;
            let aabb = Aabb { min: a, max: b };
            assert_eq!(WorldBounds::new(&aabb).aabb(), aabb);
        }
        let huge = Aabb {
            min: DVec3::splat(-1e300),
            max: DVec3::splat(1e300),
        };
        assert_eq!(WorldBounds::new(&huge).aabb(), huge);
        assert_eq!(WorldBounds::new(&Aabb::EMPTY), WorldBounds::EMPTY);
        assert!(!WorldBounds::EMPTY.contains(&WorldBounds::EMPTY));
    }
}
