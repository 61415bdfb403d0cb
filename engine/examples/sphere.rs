//! The README's library example: a glossy sphere under a point light, rendered headless to
//! `sphere.png`. `tests/examples.rs` holds the README's snippet equal to this `main`.
//!
//!     cargo run -p engine --example sphere

fn main() -> Result<(), Box<dyn std::error::Error>> {
    use engine::prelude::*;
    use engine::render::Renderer;
    use engine::scene::{Mesh, new_world};

    let mut world = new_world();
    let sphere = world
        .resource_mut::<MeshStore>()
        .add(Mesh::uv_sphere(1.0, 64, 32));
    world.spawn((
        sphere,
        Material::glossy(Vec3::new(0.2, 0.4, 0.9)),
        Transform::IDENTITY,
    ));
    world.spawn((PointLight::default(), Transform::from_xyz(2.0, 3.0, 2.0)));
    world.spawn((
        Camera::default(),
        Transform::from_xyz(0.0, 1.0, 5.0).looking_at(DVec3::ZERO, DVec3::Y),
    ));
    let image = Renderer::new_headless()?.render(&mut world, glam::UVec2::new(640, 360))?;
    image.save("sphere.png")?;
    Ok(())
}
