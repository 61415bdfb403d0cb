//! Computed components: what the pipeline's stages write on entities each frame. Never set
//! these by hand; set the inputs (`Transform`, meshes, materials, lights, cameras) and run the
//! pipeline schedule. What the stages write for the whole frame is in [`super::frame`].
//!
//! | written by | what |
//! |---|---|
//! | propagation | [`GlobalTransform`], and [`WorldBounds`] of what moved |
//! | world bounds | [`WorldBounds`] of drawables whose mesh changed |
//! | projection | [`CameraView`] |
//! | frustum culling | [`ViewVisibility`], [`VisibleEntities`] |
//! | light assignment | [`ObjectLights`], [`LightListRegion`] |
//! | every stage | [`FrameChanges`] |

use bevy_ecs::prelude::*;
use glam::{DAffine3, DMat3, DMat4, DVec3};

use crate::scene::bounds::WorldBounds;

/// World matrix of an entity, written by transform propagation. Never set it by hand: set
/// [`Transform`]. Kept small (no normal matrix): every per-entity stage streams it, and only
/// the objects drawn need their normal matrix ([`GlobalTransform::normal_matrix`]).
///
/// [`Transform`]: crate::scene::Transform
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct GlobalTransform {
    /// world_from_local.
    pub affine: DAffine3,
    /// False when this entity or an ancestor has a non-finite [`Transform`]: such entities are
    /// not drawn (and a warning is logged once) until their transform is finite again.
    ///
    /// [`Transform`]: crate::scene::Transform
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

impl CameraView {
    /// The unit direction the camera looks along, in world space (−Z of its view): every
    /// consumer's one source (the GPU's orthographic viewer direction, the reference's,
    /// the cascades' split axis).
    pub fn forward(&self) -> DVec3 {
        self.view_from_world
            .inverse()
            .transform_vector3(DVec3::NEG_Z)
            .normalize_or_zero()
    }
}

/// Set by frustum culling on every drawable entity: false when no camera sees it.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ViewVisibility(pub bool);

/// The entities a camera may see this frame, in a stable order.
#[derive(Component, Clone, Debug, Default, PartialEq)]
pub struct VisibleEntities(pub Vec<Entity>);

/// The lights an object evaluates this frame: indices into [`GatheredLights::lights`], or
/// `None` for all of them (light culling off).
///
/// [`GatheredLights::lights`]: crate::scene::GatheredLights::lights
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
    /// Whether any drawable's mesh handle changed (or came) this frame: the bounds stage's
    /// scan, which the draw list and the shadow views read instead of scanning again.
    pub meshes_changed: bool,
    /// Whether any material changed (or came) this frame: the draw list's scan, which the
    /// shadow views read.
    pub materials_changed: bool,
}
