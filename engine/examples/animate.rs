//! A transform animated over frames written as PNGs: a cube turning a full circle under a
//! point light, `FRAMES` frames into `animate/frame_NNN.png` (or the folder given).
//!
//!     cargo run -p engine --example animate [OUT_DIR]
//!
//! Each frame sets the cube's `Transform` and renders: the pipeline schedule propagates it,
//! culls and lights the frame again, so nothing else needs telling.

use std::path::{Path, PathBuf};

use engine::prelude::*;
use engine::render::Renderer;
use engine::scene::{Mesh, new_world};

const FRAMES: u32 = 24;

/// Renders `frames` frames of the turn at `size` into `dir`, returning the files written.
pub fn run(
    renderer: &mut Renderer,
    dir: &Path,
    frames: u32,
    size: glam::UVec2,
) -> Result<Vec<PathBuf>, Box<dyn std::error::Error>> {
    let mut world = new_world();
    let (floor, cube) = {
        let mut meshes = world.resource_mut::<MeshStore>();
        (meshes.add(Mesh::plane(8.0, 4)), meshes.add(Mesh::cube(1.2)))
    };
    world.spawn((
        floor,
        Material::matte(Vec3::splat(0.5)),
        Transform::IDENTITY,
    ));
    let turning = world
        .spawn((
            cube,
            Material::glossy(Vec3::new(0.2, 0.5, 0.8)),
            Transform::from_xyz(0.0, 0.6, 0.0),
        ))
        .id();
    world.spawn((PointLight::default(), Transform::from_xyz(2.0, 3.0, 2.0)));
    world.spawn((
        Camera::default(),
        Transform::from_xyz(0.0, 2.5, 4.5).looking_at(DVec3::new(0.0, 0.5, 0.0), DVec3::Y),
    ));
    std::fs::create_dir_all(dir)?;
    let mut written = Vec::new();
    for frame in 0..frames {
        let angle = std::f64::consts::TAU * frame as f64 / frames as f64;
        let mut transform = world
            .get_mut::<Transform>(turning)
            .expect("the cube has a Transform");
        transform.rotation = DQuat::from_rotation_y(angle);
        let image = renderer.render(&mut world, size)?;
        let path = dir.join(format!("frame_{frame:03}.png"));
        image.save(&path)?;
        written.push(path);
    }
    Ok(written)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args_os()
        .nth(1)
        .map_or_else(|| PathBuf::from("animate"), PathBuf::from);
    let mut renderer = Renderer::new_headless()?;
    let written = run(&mut renderer, &dir, FRAMES, glam::UVec2::new(320, 180))?;
    println!("{} frames written to {}", written.len(), dir.display());
    Ok(())
}
