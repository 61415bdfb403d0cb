//! World-space bounds of drawable entities.
//!
//! Bounds are written by transform propagation as it writes each world matrix: these stages
//! are bound by memory bandwidth, and reading every moved entity's world matrix back in a
//! second pass costs more than computing its bounds (ARCHITECTURE.md, "World bounds are
//! written by propagation"). This stage handles the rest: entities whose mesh changed (or
//! was added) while they stood still.

use std::collections::HashSet;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

use bevy_ecs::prelude::*;

use crate::scene::{FrameChanges, GlobalTransform, MeshHandle, MeshStore, WorldBounds};

/// Writes world bounds from world matrices, from any thread, and remembers what it did.
pub(crate) struct BoundsWriter<'a> {
    store: &'a MeshStore,
    wrote: AtomicBool,
    /// Entities whose mesh handle is not in the store (rare: a lock is fine).
    missing: Mutex<Vec<(Entity, u32)>>,
}

impl<'a> BoundsWriter<'a> {
    pub(crate) fn new(store: &'a MeshStore) -> Self {
        Self {
            store,
            wrote: AtomicBool::new(false),
            missing: Mutex::new(Vec::new()),
        }
    }

    /// The bounds of `handle`'s mesh under `global`; empty where the transform is invalid or
    /// the handle is not in the store (such entities are culled).
    #[inline(always)]
    pub(crate) fn write(
        &self,
        entity: Entity,
        handle: MeshHandle,
        global: &GlobalTransform,
        bounds: &mut WorldBounds,
    ) {
        // Read first: the flag's cache line stays shared by the threads once written.
        if !self.wrote.load(Ordering::Relaxed) {
            self.wrote.store(true, Ordering::Relaxed);
        }
        *bounds = match self.store.get(handle) {
            Some(mesh) if global.valid => {
                WorldBounds::new(&mesh.bounds.transformed(&global.affine))
            }
            Some(_) => WorldBounds::EMPTY,
            None => {
                self.missing
                    .lock()
                    .expect("no panics while held")
                    .push((entity, handle.0));
                WorldBounds::EMPTY
            }
        };
    }

    /// Whether any bounds were written; warns (once per entity in `warned`) about handles not
    /// in the store.
    pub(crate) fn finish(self, warned: &mut HashSet<Entity>) -> bool {
        let mut missing = self.missing.into_inner().expect("no panics while held");
        missing.sort();
        for (entity, handle) in missing {
            if warned.insert(entity) {
                tracing::warn!(
                    ?entity,
                    handle,
                    "mesh handle not in the mesh store: not drawn"
                );
            }
        }
        self.wrote.into_inner()
    }
}

/// Recomputes the world bounds of entities whose mesh changed (propagation did those that
/// moved), and notes in [`FrameChanges`] whether any bounds or meshes changed this frame.
pub fn bounds_compute_world(
    store: Res<MeshStore>,
    mut changes: ResMut<FrameChanges>,
    mut changed_meshes: Query<
        (Entity, &MeshHandle, &GlobalTransform, &mut WorldBounds),
        Changed<MeshHandle>,
    >,
    mut warned: Local<HashSet<Entity>>,
) {
    let writer = BoundsWriter::new(&store);
    // `for_each` scans table by table (much faster than `next` when nothing matches).
    let mut any = false;
    changed_meshes
        .iter_mut()
        .for_each(|(entity, handle, global, mut bounds)| {
            any = true;
            writer.write(entity, *handle, global, &mut bounds);
        });
    let wrote = writer.finish(&mut warned);
    changes.bounds_changed |= wrote;
    changes.meshes_changed = any;
}
