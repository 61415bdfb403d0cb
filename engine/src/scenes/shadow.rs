//! Built-in shadow scenes: each one a case where shadow maps go wrong in a known way, with the
//! exact answer from the reference's shadow rays to measure them against (tests/shadows.rs,
//! docs/ACCURACY.md "Shadows").

use bevy_ecs::prelude::*;
use glam::{DQuat, DVec3, Vec3};

use crate::scene::{
    AmbientLight, Attenuation, DirectionalLight, Flaps, Material, Mesh, MeshStore, PointLight,
    SpotLight, Transform, WarnLight, new_world,
};
use crate::scenes::camera::camera_looking;

/// The shadow scenes' names and what each shows (see `scenes::all_built_in`).
pub const SHADOW_SCENES: &[(&str, &str)] = &[
    (
        "shadow-point",
        "a sphere over a plane, shadowed by a point light (a cube map)",
    ),
    (
        "shadow-directional",
        "a sphere over a plane, shadowed by a directional light (cascades)",
    ),
    (
        "shadow-spot",
        "a sphere over a plane, shadowed by a spot light (one map over its cone)",
    ),
    (
        "shadow-warn",
        "a sphere over a plane, shadowed by a Warn light with flaps (one map over the flaps' window)",
    ),
    (
        "shadow-grazing",
        "boxes on a plane under a sun 8° above the horizon: where acne grows",
    ),
    (
        "shadow-contact",
        "a cube resting on the floor, lit from the side: where shadows detach (peter-panning)",
    ),
    (
        "shadow-thin-wall",
        "a wall 2 cm thick between a point light and the floor behind it: where light leaks",
    ),
    (
        "shadow-cascades",
        "a long road of posts under the sun, seen from its start: a receiver across every cascade",
    ),
    (
        "shadow-point-walls",
        "a point light between two walls, with boxes and a sphere: cube faces and their seams",
    ),
];

/// Builds a shadow scene by name.
pub fn build(name: &str) -> Option<World> {
    let world = match name {
        "shadow-point" => sphere_over_plane(Light::Point),
        "shadow-directional" => sphere_over_plane(Light::Directional),
        "shadow-spot" => sphere_over_plane(Light::Spot),
        "shadow-warn" => sphere_over_plane(Light::Warn),
        "shadow-grazing" => grazing(),
        "shadow-contact" => contact(),
        "shadow-thin-wall" => thin_wall(),
        "shadow-cascades" => cascades(),
        "shadow-point-walls" => point_between_walls(),
        _ => return None,
    };
    Some(world)
}

#[derive(Clone, Copy)]
enum Light {
    Point,
    Directional,
    Spot,
    Warn,
}

fn stage() -> World {
    let mut world = new_world();
    world.insert_resource(AmbientLight(Vec3::splat(0.08)));
    world
}

fn floor(world: &mut World, size: f32) {
    let plane = world.resource_mut::<MeshStore>().add(Mesh::plane(size, 4));
    world.spawn((
        plane,
        Material::matte(Vec3::new(0.6, 0.6, 0.58)),
        Transform::IDENTITY,
    ));
}

fn falloff() -> Attenuation {
    Attenuation {
        a0: 1.0,
        a1: 0.05,
        a2: 0.02,
    }
}

fn sphere_over_plane(light: Light) -> World {
    let mut world = stage();
    floor(&mut world, 8.0);
    let ball = world
        .resource_mut::<MeshStore>()
        .add(Mesh::uv_sphere(0.6, 48, 24));
    world.spawn((
        ball,
        Material::glossy(Vec3::new(0.3, 0.45, 0.8)),
        Transform::from_xyz(0.0, 1.0, 0.0),
    ));
    let above = DVec3::new(-1.5, 4.0, 1.0);
    let aimed = Transform::from_translation(above).looking_at(DVec3::new(0.3, 0.0, -0.2), DVec3::Y);
    match light {
        Light::Point => world.spawn((
            PointLight {
                intensity: 1.6,
                attenuation: falloff(),
                shadows: true,
                ..Default::default()
            },
            Transform::from_translation(above),
        )),
        Light::Directional => world.spawn((
            DirectionalLight {
                intensity: 0.9,
                shadows: true,
                ..Default::default()
            },
            Transform::IDENTITY.looking_at(-above, DVec3::Y),
        )),
        Light::Spot => world.spawn((
            SpotLight {
                intensity: 1.8,
                attenuation: falloff(),
                cone_half_angle: 35f32.to_radians(),
                exponent: 2.0,
                shadows: true,
                ..Default::default()
            },
            aimed,
        )),
        Light::Warn => world.spawn((
            WarnLight {
                intensity: 1.8,
                attenuation: falloff(),
                concentration: 2.0,
                // Off-centre in x, bounded from 2 m in front: one map over the window the flaps
                // leave (tangents −0.75 … 1.5 across, ±1.25 up).
                flaps: Flaps {
                    min: [Some(-1.5), Some(-2.5), Some(2.0)],
                    max: [Some(3.0), Some(2.5), None],
                },
                shadows: true,
                ..Default::default()
            },
            aimed,
        )),
    };
    world.spawn(camera_looking(
        DVec3::new(0.0, 4.5, 6.0),
        DVec3::new(0.0, 0.3, 0.0),
        45.0,
    ));
    world
}

fn boxes(world: &mut World, size: f32, places: &[(f64, f64, f64)]) {
    let cube = world.resource_mut::<MeshStore>().add(Mesh::cube(size));
    for &(x, z, turn) in places {
        world.spawn((
            cube,
            Material::matte(Vec3::new(0.75, 0.4, 0.3)),
            Transform::from_xyz(x, size as f64 / 2.0, z)
                .with_rotation(DQuat::from_rotation_y(turn.to_radians())),
        ));
    }
}

fn grazing() -> World {
    let mut world = stage();
    floor(&mut world, 12.0);
    boxes(&mut world, 0.8, &[(-1.5, 0.5, 20.0), (1.0, -1.0, -10.0)]);
    // 8° above the horizon: N·L ≈ 0.14 on the floor, each map texel stretched 7× along it.
    let elevation = 8f64.to_radians();
    let towards = DVec3::new(-elevation.cos(), -elevation.sin(), -0.3).normalize();
    world.spawn((
        DirectionalLight {
            intensity: 1.2,
            shadows: true,
            ..Default::default()
        },
        Transform::IDENTITY.looking_at(towards, DVec3::Y),
    ));
    world.spawn(camera_looking(DVec3::new(0.0, 5.0, 7.0), DVec3::ZERO, 50.0));
    world
}

fn contact() -> World {
    let mut world = stage();
    floor(&mut world, 8.0);
    // Resting exactly on the floor: its bottom face and the floor share y = 0.
    boxes(&mut world, 1.0, &[(0.0, 0.0, 25.0)]);
    world.spawn((
        SpotLight {
            intensity: 2.0,
            attenuation: falloff(),
            cone_half_angle: 40f32.to_radians(),
            exponent: 1.0,
            shadows: true,
            ..Default::default()
        },
        Transform::from_xyz(-3.0, 2.0, 1.0).looking_at(DVec3::new(0.5, 0.0, 0.0), DVec3::Y),
    ));
    world.spawn(camera_looking(
        DVec3::new(1.5, 3.0, 4.0),
        DVec3::new(0.5, 0.3, 0.0),
        45.0,
    ));
    world
}

fn thin_wall() -> World {
    let mut world = stage();
    floor(&mut world, 10.0);
    let slab = world.resource_mut::<MeshStore>().add(Mesh::cube(1.0));
    world.spawn((
        slab,
        Material::matte(Vec3::new(0.5, 0.55, 0.7)),
        Transform::from_xyz(0.0, 0.75, 0.0).with_scale(DVec3::new(0.02, 1.5, 4.0)),
    ));
    world.spawn((
        PointLight {
            intensity: 2.0,
            attenuation: falloff(),
            shadows: true,
            ..Default::default()
        },
        Transform::from_xyz(-1.0, 1.2, 0.0),
    ));
    // Behind the wall, looking at the floor it should keep dark.
    world.spawn(camera_looking(
        DVec3::new(4.0, 3.0, 3.0),
        DVec3::new(1.0, 0.0, 0.0),
        50.0,
    ));
    world
}

fn cascades() -> World {
    let mut world = stage();
    let road = world.resource_mut::<MeshStore>().add(Mesh::plane(1.0, 1));
    world.spawn((
        road,
        Material::matte(Vec3::splat(0.55)),
        Transform::from_xyz(0.0, 0.0, -100.0).with_scale(DVec3::new(12.0, 1.0, 210.0)),
    ));
    let posts: Vec<(f64, f64, f64)> = (0..40)
        .flat_map(|i| {
            let z = -5.0 * i as f64;
            [(-3.0, z, 0.0), (3.0, z - 2.5, 0.0)]
        })
        .collect();
    boxes(&mut world, 0.6, &posts);
    world.spawn((
        DirectionalLight {
            intensity: 1.0,
            shadows: true,
            ..Default::default()
        },
        Transform::IDENTITY.looking_at(DVec3::new(0.6, -0.7, 0.35), DVec3::Y),
    ));
    world.spawn(camera_looking(
        DVec3::new(0.0, 2.5, 6.0),
        DVec3::new(0.0, 0.5, -20.0),
        60.0,
    ));
    world
}

fn point_between_walls() -> World {
    let mut world = stage();
    floor(&mut world, 8.0);
    let slab = world.resource_mut::<MeshStore>().add(Mesh::cube(1.0));
    for x in [-2.5, 2.5] {
        world.spawn((
            slab,
            Material::matte(Vec3::new(0.7, 0.7, 0.65)),
            Transform::from_xyz(x, 1.5, 0.0).with_scale(DVec3::new(0.2, 3.0, 6.0)),
        ));
    }
    boxes(
        &mut world,
        0.6,
        &[(-1.2, 0.8, 15.0), (1.3, -0.6, -30.0), (0.6, 1.4, 40.0)],
    );
    let ball = world
        .resource_mut::<MeshStore>()
        .add(Mesh::uv_sphere(0.35, 32, 16));
    world.spawn((
        ball,
        Material::glossy(Vec3::new(0.3, 0.6, 0.4)),
        Transform::from_xyz(-0.6, 1.0, -0.9),
    ));
    world.spawn((
        PointLight {
            intensity: 2.0,
            attenuation: falloff(),
            shadows: true,
            ..Default::default()
        },
        Transform::from_xyz(0.2, 1.8, 0.1),
    ));
    world.spawn(camera_looking(
        DVec3::new(0.0, 3.5, 6.5),
        DVec3::new(0.0, 0.8, 0.0),
        60.0,
    ));
    world
}
