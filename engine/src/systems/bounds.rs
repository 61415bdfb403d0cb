//! World-space bounds of drawable entities.

use bevy_ecs::prelude::*;

use crate::scene::{Aabb, GlobalTransform, MeshHandle, MeshStore, WorldBounds};
use crate::systems::FrameChanges;

/// The components bounds are computed from and written to.
type BoundsItem<'a> = (
    Entity,
    &'a MeshHandle,
    &'a GlobalTransform,
    Mut<'a, WorldBounds>,
);

/// Drawables whose bounds may need recomputing, by filter `F`.
type Drawables<'w, 's, F> = Query<
    'w,
    's,
    (
        Entity,
        &'static MeshHandle,
        &'static GlobalTransform,
        &'static mut WorldBounds,
    ),
    F,
>;

/// Recomputes the world bounds of entities that moved or changed mesh, and counts them in
/// [`FrameChanges`]. An entity whose mesh handle is not in the store, or whose transform is
/// invalid, gets empty bounds and is culled.
#[allow(
    clippy::type_complexity,
    reason = "a system's parameters: the two filters it picks from"
)]
pub fn bounds_compute_world(
    store: Res<MeshStore>,
    mut changes: ResMut<FrameChanges>,
    mut queries: ParamSet<(
        Drawables<Or<(Changed<GlobalTransform>, Changed<MeshHandle>)>>,
        Drawables<Changed<MeshHandle>>,
    )>,
) {
    // When propagation moved nothing, only a changed mesh can change bounds: one column of
    // change ticks to scan instead of two.
    changes.bounds_updated = if changes.propagated {
        update(&store, queries.p0().iter_mut())
    } else {
        update(&store, queries.p1().iter_mut())
    };
}

fn update<'a>(store: &MeshStore, items: impl Iterator<Item = BoundsItem<'a>>) -> usize {
    let mut updated = 0;
    for (entity, handle, global, mut bounds) in items {
        updated += 1;
        bounds.0 = match store.get(*handle) {
            Some(mesh) if global.valid => mesh.bounds.transformed(&global.affine),
            Some(_) => Aabb::EMPTY,
            None => {
                tracing::warn!(
                    ?entity,
                    handle = handle.0,
                    "mesh handle not in the mesh store: not drawn"
                );
                Aabb::EMPTY
            }
        };
    }
    updated
}
