//! What the pipeline's stages write for the whole frame: its lights, its draw list (what every
//! consumer draws) and its shadow list. Never set these by hand.
//!
//! | written by | what |
//! |---|---|
//! | light gathering | [`GatheredLights`] |
//! | the draw list | [`DrawList`] |
//! | shadow views | [`ShadowList`] |
//! | environment probes | [`EnvironmentProbes`] |

use bevy_ecs::prelude::*;
use glam::{DAffine3, DMat3, DMat4, DVec3};

use crate::error::EngineError;
use crate::lighting::ShadingMode;
use crate::lighting::f64::Light;
use crate::scene::Material;
use crate::scene::computed::GlobalTransform;
use crate::scene::mesh::{Mesh, MeshHandle, MeshStore};
use crate::scene::shadow::{ShadowFilter, ShadowQuality};
use crate::scene::texture::TextureHandle;

/// The lights of this frame, in f64 world space, written by light gathering. `reach[i]` is
/// how far `lights[i]` reaches (its range or its influence radius), for light culling.
#[derive(Resource, Clone, Debug, Default)]
pub struct GatheredLights {
    pub lights: Vec<Light>,
    pub reach: Vec<f64>,
    /// `shadows[i]`: how `lights[i]` casts shadows, `None` when it casts none.
    pub shadows: Vec<Option<ShadowQuality>>,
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
    /// Whether shadows fall on the object: some light casts and the object is not a
    /// `NotShadowReceiver`.
    pub receives_shadows: bool,
    /// The first [`SHADOW_SLOTS`] shadow-casting lights of the object's list (indices into
    /// [`GatheredLights::lights`]), when it receives shadows: the lights whose visibility the
    /// Gouraud and flat paths apply per fragment; the others' is applied per vertex.
    pub shadow_slots: [Option<u16>; SHADOW_SLOTS],
}

/// How many of an object's shadow-casting lights the Gouraud and flat paths shadow per
/// fragment (two: the slots pack into one 32-bit word of the GPU's object data).
pub const SHADOW_SLOTS: usize = 2;

/// How many shadow-casting lights the visibility output shows: one per channel.
pub const VISIBILITY_LIGHTS: usize = 4;

/// What one consumer of the draw list drew, item by item in its order: the GPU
/// (`Renderer::drawn`) and the reference (`ReferenceImage::drawn`) record it, and a test holds
/// them equal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DrawRecord {
    pub entity: Entity,
    pub mode: ShadingMode,
    pub cull: Cull,
}

impl From<&DrawItem> for DrawRecord {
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
    /// Objects that asked for auto shading without measured costs: every consumer refuses
    /// such a frame until calibrated ([`DrawList::check_drawable`]).
    pub auto_uncalibrated: usize,
    /// The frame's first [`VISIBILITY_LIGHTS`] shadow-casting lights, in the order of the
    /// gathered lights: the visibility output's channels.
    pub shadow_lights: [Option<u16>; VISIBILITY_LIGHTS],
    /// Whether the last update kept the items and only brought their positions, depths and
    /// light lists up to date (nothing about what is drawn, or how, had changed).
    pub updated_in_place: bool,
    /// A number each write of a list gets, no two alike in the process (a frame that keeps
    /// the list keeps it): what a copy made from the list can tell it by.
    pub revision: u64,
    /// The places in `items` whose items may differ from those of the list's revision named
    /// first, as sorted ranges (`None`: any of them; the list was built anew). The other items
    /// are the ones of that revision, in the same place: a copy of their data stands.
    pub changed_items: Option<(u64, Vec<std::ops::Range<u32>>)>,
}

impl DrawList {
    /// Whether the frame can be drawn: not when objects ask for auto shading uncalibrated.
    pub fn check_drawable(&self) -> Result<(), EngineError> {
        match self.auto_uncalibrated {
            0 => Ok(()),
            objects => Err(EngineError::AutoShadingNotCalibrated { objects }),
        }
    }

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

    /// The place in `items` of the first opaque item that is a planar mirror (kr > 0,
    /// kt = 0, a flat mesh): the one the GPU reflects the scene in (`render/mirror.rs`).
    /// A walk over the whole list, so callers keep the answer for the list's revision.
    pub fn planar_mirror(&self, store: &MeshStore) -> Option<usize> {
        self.items.iter().position(|item| {
            item.pass == Pass::Opaque
                && item.material.kr > 0.0
                && item.material.kt == 0.0
                && store
                    .get(item.mesh)
                    .is_some_and(|mesh| item.lies_flat(mesh))
        })
    }
}

/// Flatness a planar mirror's mesh must hold: its vertex normals within this of one another,
/// its vertices this far from their plane relative to the mesh's size.
const FLAT: f64 = 1e-5;

impl DrawItem {
    /// Whether `mesh` as this item places it lies in one plane with one normal.
    pub fn lies_flat(&self, mesh: &Mesh) -> bool {
        let (matrix, normal_matrix) = (DMat4::from(self.world_from_local), self.normal_matrix());
        let Some(first) = mesh.normals.first() else {
            return false;
        };
        let n = (normal_matrix * first.as_dvec3()).normalize_or_zero();
        let flat_normals = (mesh.normals.iter())
            .all(|m| ((normal_matrix * m.as_dvec3()).normalize_or_zero() - n).length() < FLAT);
        if n == DVec3::ZERO || !flat_normals {
            return false;
        }
        // Two walks over the positions rather than a copy of them.
        let points = || (mesh.positions.iter()).map(|p| matrix.transform_point3(p.as_dvec3()));
        let Some(p0) = points().next() else {
            return false;
        };
        let size = points().map(|p| (p - p0).length()).fold(0.0, f64::max);
        size > 0.0 && points().all(|p| n.dot(p - p0).abs() <= FLAT * size)
    }
}

/// A mirror or glass object the GPU shows its surroundings in through a cube map drawn from
/// its centre (`render/probes.rs`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvironmentProbe {
    pub entity: Entity,
    /// Where the cube is drawn from: the centre of the object's world bounds.
    pub centre: DVec3,
    /// How far the probe's near plane stands from the centre: a thousandth of the bounds'
    /// half-diagonal (nothing but the object itself lies that close, and it is left out).
    pub near: f64,
    /// The object's radius when it is a sphere about the centre (every vertex within a
    /// thousandth of one distance from it): a refracted ray's way out of it is then followed
    /// (the second refraction); otherwise the surface is taken as thin.
    pub sphere_radius: Option<f64>,
    /// The object's material as drawn (what the shading reads of its optics).
    pub material: Material,
    /// Drawn in the opaque pass: other probes see it (they draw opaque objects only).
    pub opaque: bool,
}

/// The frame's environment probes and what they draw, written after the draw list.
///
/// A probe sees all around it, so it draws every opaque drawable, the ones the camera culled
/// too (each with every light, as the camera's own list does with light culling off, and per
/// fragment whatever the camera's path, an object's own override aside). Kept
/// from frame to frame while nothing a probe shows changed: a camera that only moves keeps
/// them, and so does the GPU's copy of the cube maps (but for the sun's shadow cascades,
/// which follow the camera: `render::extract::ProbeKey`).
#[derive(Resource, Clone, Debug, Default)]
pub struct EnvironmentProbes {
    /// The nearest [`crate::limits::MAX_PROBES`] mirrors and glass objects of the draw list
    /// (the planar mirror only where a slot is left and another probe reads it), by entity.
    pub probes: Vec<EnvironmentProbe>,
    /// What every probe draws, as a draw list of opaque items (a probe leaves its own object
    /// out): their object numbers, shadow slots and order are the draw list's kind.
    pub surroundings: DrawList,
    /// A number that changes whenever what a probe shows may have changed (unique in the
    /// process, like [`DrawList::revision`]): the GPU draws the probes again then only.
    pub revision: u64,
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
    /// The mesh's [`MeshStore::revision`](crate::scene::MeshStore::revision): a posed
    /// caster's map is redrawn when its pose changes, though it did not move.
    pub mesh_revision: u64,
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
