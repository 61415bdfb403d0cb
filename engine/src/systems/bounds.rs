//! World-space bounds of drawable entities.

use bevy_ecs::prelude::*;

use crate::scene::{Aabb, GlobalTransform, MeshHandle, MeshStore, WorldBounds};

/// Recomputes the world bounds of entities that moved or changed mesh. An entity whose mesh
/// handle is not in the store, or whose transform is invalid, gets empty bounds and is culled.
pub fn bounds_compute_world(
    store: Res<MeshStore>,
    mut query: Query<
        (Entity, &MeshHandle, &GlobalTransform, &mut WorldBounds),
        Or<(Changed<GlobalTransform>, Changed<MeshHandle>)>,
    >,
) {
    for (entity, handle, global, mut bounds) in &mut query {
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
}
