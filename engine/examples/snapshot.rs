//! A snapshot test of one's own scene: built in code, rendered at 160×90 and held to
//! `examples/goldens/own_scene.png` under the lit tolerance. A failure exits non-zero and
//! names the actual, golden and diff pictures it wrote under `target/snapshot-failures/`;
//! `UPDATE_GOLDENS=1` writes the golden instead (look at it, then commit it).
//!
//!     cargo run -p engine --example snapshot
//!
//! In a crate of one's own the same lines go in a `#[test]` (one renderer for all of them:
//! opening a device costs seconds on a CPU rasteriser).

use engine::prelude::*;
use engine::scene::{Mesh, new_world};
use engine::snapshot::{Outcome, Snapshot, SnapshotError, Tolerance, default_renderer};

/// A red cube on a grey floor under a warm point light.
fn own_scene() -> World {
    let mut world = new_world();
    let (floor, cube) = {
        let mut meshes = world.resource_mut::<MeshStore>();
        (meshes.add(Mesh::plane(8.0, 4)), meshes.add(Mesh::cube(1.0)))
    };
    world.spawn((
        floor,
        Material::matte(Vec3::splat(0.5)),
        Transform::IDENTITY,
    ));
    world.spawn((
        cube,
        Material::glossy(Vec3::new(0.8, 0.15, 0.1)),
        Transform::from_xyz(0.0, 0.5, 0.0),
    ));
    world.spawn((PointLight::default(), Transform::from_xyz(1.5, 3.0, 2.0)));
    world.spawn((
        Camera::default(),
        Transform::from_xyz(2.5, 2.0, 4.0).looking_at(DVec3::new(0.0, 0.4, 0.0), DVec3::Y),
    ));
    world
}

/// Holds [`own_scene`] to its golden on `renderer` (`tests/examples.rs` runs this too).
pub fn check(renderer: &mut engine::render::Renderer) -> Result<Outcome, SnapshotError> {
    let golden = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/goldens/own_scene.png"
    );
    Snapshot::new(golden)
        .size(160, 90)
        .tolerance(Tolerance::LIT)
        .assert_world(renderer, &mut own_scene())
}

fn main() -> std::process::ExitCode {
    let result = default_renderer()
        .map_err(SnapshotError::from)
        .and_then(|mut renderer| check(&mut renderer));
    match result {
        Ok(outcome) => {
            println!("{outcome}");
            std::process::ExitCode::SUCCESS
        }
        Err(error) => {
            eprintln!("error: {error}");
            std::process::ExitCode::FAILURE
        }
    }
}
