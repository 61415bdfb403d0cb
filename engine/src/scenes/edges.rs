//! Built-in edge scenes: each one an edge that one sample per pixel draws as a staircase,
//! to measure anti-aliasing against the supersampled reference (tests/msaa.rs,
//! docs/ACCURACY.md "Anti-aliasing").

use bevy_ecs::prelude::*;
use glam::{DQuat, DVec3, Vec3};

use crate::scene::{
    AddressMode, AmbientLight, ClearColour, DirectionalLight, Material, Mesh, MeshStore, Texture,
    TextureStore, Transform, new_world,
};
use crate::scenes::camera::camera_looking;

/// The edge scenes' names and what each shows (see `scenes::all_built_in`).
pub const EDGE_SCENES: &[(&str, &str)] = &[
    (
        "edge-sphere",
        "a bright sphere on a dark background: a curved silhouette",
    ),
    (
        "edge-cube",
        "a turned and tilted cube: three creases between faces of different brightness",
    ),
    (
        "edge-pole",
        "a leaning pole 2 cm thick in front of a lit wall: a sub-pixel-wide object",
    ),
    (
        "edge-fence",
        "a textured fence of alpha-tested (MASK) slats at an angle, over a lit floor",
    ),
    (
        "edge-pane",
        "a half-transparent pane over the edge of a box: blending across a silhouette",
    ),
];

/// Builds an edge scene by name.
pub fn build(name: &str) -> Option<World> {
    let world = match name {
        "edge-sphere" => sphere(),
        "edge-cube" => cube(),
        "edge-pole" => pole(),
        "edge-fence" => fence(),
        "edge-pane" => pane(),
        _ => return None,
    };
    Some(world)
}

/// A dark stage under one sun from the upper left front.
fn stage() -> World {
    let mut world = new_world();
    world.insert_resource(AmbientLight(Vec3::splat(0.08)));
    world.insert_resource(ClearColour(Vec3::new(0.01, 0.01, 0.02)));
    world.spawn((
        DirectionalLight {
            intensity: 1.0,
            ..Default::default()
        },
        Transform::IDENTITY.looking_at(DVec3::new(0.5, -0.8, -0.6), DVec3::Y),
    ));
    world
}

fn add_mesh(world: &mut World, mesh: Mesh) -> crate::scene::MeshHandle {
    world.resource_mut::<MeshStore>().add(mesh)
}

fn sphere() -> World {
    let mut world = stage();
    let ball = add_mesh(&mut world, Mesh::uv_sphere(1.0, 64, 32));
    world.spawn((
        ball,
        Material::glossy(Vec3::new(0.9, 0.8, 0.6)),
        Transform::IDENTITY,
    ));
    world.spawn(camera_looking(DVec3::new(0.0, 0.4, 3.6), DVec3::ZERO, 45.0));
    world
}

fn cube() -> World {
    let mut world = stage();
    let cube = add_mesh(&mut world, Mesh::cube(1.4));
    world.spawn((
        cube,
        Material::matte(Vec3::new(0.7, 0.75, 0.8)),
        Transform {
            rotation: DQuat::from_rotation_y(0.5) * DQuat::from_rotation_x(0.35),
            ..Transform::IDENTITY
        },
    ));
    world.spawn(camera_looking(DVec3::new(0.0, 0.8, 3.5), DVec3::ZERO, 45.0));
    world
}

fn pole() -> World {
    let mut world = stage();
    let wall = add_mesh(&mut world, Mesh::plane(6.0, 1));
    world.spawn((
        wall,
        Material::matte(Vec3::new(0.5, 0.55, 0.6)),
        Transform {
            translation: DVec3::new(0.0, 0.0, -1.0),
            rotation: DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2),
            ..Transform::IDENTITY
        },
    ));
    let pole = add_mesh(&mut world, Mesh::cube(1.0));
    world.spawn((
        pole,
        Material::matte(Vec3::new(0.05, 0.04, 0.03)),
        Transform {
            translation: DVec3::new(0.1, 0.0, 0.0),
            rotation: DQuat::from_rotation_z(0.2),
            scale: DVec3::new(0.02, 3.0, 0.02),
        },
    ));
    world.spawn(camera_looking(DVec3::new(0.0, 0.0, 3.0), DVec3::ZERO, 45.0));
    world
}

/// Slats: columns of opaque wood and fully transparent gaps, 16 texels a period.
fn slat_texture() -> Texture {
    let side = 64u32;
    let texels = (0..side * side)
        .map(|i| {
            if (i % side) % 16 < 9 {
                [170, 120, 80, 255]
            } else {
                [0, 0, 0, 0]
            }
        })
        .collect();
    Texture::from_rgba8("slats", side, side, texels, AddressMode::Repeat).expect("consistent")
}

fn fence() -> World {
    let mut world = stage();
    let floor = add_mesh(&mut world, Mesh::plane(8.0, 1));
    world.spawn((
        floor,
        Material::matte(Vec3::new(0.45, 0.5, 0.4)),
        Transform::from_xyz(0.0, -1.0, 0.0),
    ));
    let texture = world.resource_mut::<TextureStore>().add(slat_texture());
    let fence = add_mesh(&mut world, Mesh::plane(2.0, 1));
    world.spawn((
        fence,
        Material {
            texture: Some(texture),
            alpha_cutoff: Some(0.5),
            two_sided: true,
            ..Material::matte(Vec3::ONE)
        },
        Transform {
            rotation: DQuat::from_rotation_y(0.6) * DQuat::from_rotation_x(1.3),
            ..Transform::IDENTITY
        },
    ));
    world.spawn(camera_looking(DVec3::new(0.0, 0.5, 3.0), DVec3::ZERO, 45.0));
    world
}

fn pane() -> World {
    let mut world = stage();
    let block = add_mesh(&mut world, Mesh::cube(1.2));
    world.spawn((
        block,
        Material::matte(Vec3::new(0.8, 0.5, 0.3)),
        Transform {
            translation: DVec3::new(-0.5, 0.0, -0.5),
            rotation: DQuat::from_rotation_y(0.4),
            ..Transform::IDENTITY
        },
    ));
    let pane = add_mesh(&mut world, Mesh::plane(1.4, 1));
    world.spawn((
        pane,
        Material {
            opacity: 0.5,
            two_sided: true,
            ..Material::matte(Vec3::new(0.3, 0.6, 0.9))
        },
        Transform {
            translation: DVec3::new(0.3, 0.1, 0.4),
            rotation: DQuat::from_rotation_z(0.3) * DQuat::from_rotation_x(1.45),
            ..Transform::IDENTITY
        },
    ));
    world.spawn(camera_looking(DVec3::new(0.0, 0.3, 3.2), DVec3::ZERO, 45.0));
    world
}
