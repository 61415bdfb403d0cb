//! Built-in mirror and glass scenes: each a case where an approximation of Whitted's kr·I_r and
//! kt·I_t goes wrong in a known way, with the exact answer from the reference's rays to
//! measure it against (tests/optics.rs, docs/ACCURACY.md "Mirrors and glass").

use bevy_ecs::prelude::*;
use glam::{DQuat, DVec3, Vec3};

use crate::scene::{
    AmbientLight, Attenuation, ClearColour, DirectionalLight, Material, Mesh, MeshStore,
    OpticsSettings, PointLight, RoomBox, Transform, new_world,
};
use crate::scenes::camera::camera_looking;

/// The mirror and glass scenes' names and what each shows (see `scenes::all_built_in`).
pub const OPTICS_SCENES: &[(&str, &str)] = &[
    (
        "mirror-plane",
        "a sphere and a cube in front of a floor mirror: a planar reflection, exact up to rasterisation",
    ),
    (
        "mirror-facing",
        "a sphere between two facing mirrors: a corridor of images, as deep as the scene's optics depth",
    ),
    (
        "chrome-sphere",
        "a curved mirror with objects close around it: where an environment map's parallax shows",
    ),
    (
        "glass-sphere",
        "a glass sphere of index 1.5 before a checker wall: two refractions, the image turned over",
    ),
    (
        "chrome-room",
        "a chrome sphere in a closed room of coloured walls, the room's box given: the probe parallax-corrected against it",
    ),
    (
        "glass-slab",
        "a thick glass slab over a checker floor, seen at grazing angles: the shift and total internal reflection",
    ),
];

/// Builds a mirror or glass scene by name.
pub fn build(name: &str) -> Option<World> {
    let world = match name {
        "mirror-plane" => mirror_plane(),
        "mirror-facing" => mirror_facing(),
        "chrome-sphere" => chrome_sphere(),
        "glass-sphere" => glass_sphere(),
        "glass-slab" => glass_slab(),
        "chrome-room" => chrome_room(),
        _ => return None,
    };
    Some(world)
}

/// A sky-blue background (what a mirror shows where it sees nothing), an ambient term, a sun
/// and a point light.
fn stage() -> World {
    let mut world = new_world();
    world.insert_resource(AmbientLight(Vec3::splat(0.1)));
    world.insert_resource(ClearColour(Vec3::new(0.3, 0.4, 0.55)));
    world.spawn((
        DirectionalLight {
            intensity: 0.5,
            ..Default::default()
        },
        Transform::IDENTITY.looking_at(DVec3::new(0.4, -1.0, -0.6), DVec3::Y),
    ));
    world.spawn((
        PointLight {
            intensity: 1.2,
            attenuation: Attenuation {
                a0: 1.0,
                a1: 0.05,
                a2: 0.02,
            },
            ..Default::default()
        },
        Transform::from_xyz(-2.0, 4.0, 3.0),
    ));
    world
}

fn spawn_mesh(world: &mut World, mesh: Mesh, material: Material, transform: Transform) {
    let handle = world.resource_mut::<MeshStore>().add(mesh);
    world.spawn((handle, material, transform));
}

/// A red sphere and a blue cube: what the mirrors show.
fn props(world: &mut World, sphere_at: DVec3, cube_at: DVec3) {
    spawn_mesh(
        world,
        Mesh::uv_sphere(0.6, 48, 24),
        Material::glossy(Vec3::new(0.8, 0.2, 0.15)),
        Transform::from_translation(sphere_at),
    );
    spawn_mesh(
        world,
        Mesh::cube(0.8),
        Material::matte(Vec3::new(0.2, 0.35, 0.8)),
        Transform::from_translation(cube_at).with_rotation(DQuat::from_rotation_y(0.5)),
    );
}

/// A `cells × cells` checkerboard of side `size`, its centre at `transform`'s origin, in the
/// XZ plane (facing +Y) before `transform`: squares of two matte greys, one entity each.
fn checker(world: &mut World, size: f32, cells: u32, transform: Transform) {
    let cell = size / cells as f32;
    let quad = world.resource_mut::<MeshStore>().add(Mesh::plane(cell, 1));
    let light = Material::matte(Vec3::splat(0.8));
    let dark = Material::matte(Vec3::new(0.1, 0.12, 0.1));
    let parent = transform.to_affine();
    for i in 0..cells {
        for j in 0..cells {
            let offset = |k: u32| ((k as f32 + 0.5) * cell - size / 2.0) as f64;
            let local = DVec3::new(offset(i), 0.0, offset(j));
            let at = parent.transform_point3(local);
            let material = if (i + j) % 2 == 0 { light } else { dark };
            world.spawn((
                quad,
                material,
                Transform {
                    translation: at,
                    ..transform
                },
            ));
        }
    }
}

/// A 6 × 6 floor mirror (kr 0.8) with a sphere and a cube standing over it, a matte wall
/// behind; seen from above the front edge.
fn mirror_plane() -> World {
    let mut world = stage();
    spawn_mesh(
        &mut world,
        Mesh::plane(6.0, 1),
        Material::mirror(0.8),
        Transform::IDENTITY,
    );
    spawn_mesh(
        &mut world,
        Mesh::plane(6.0, 1),
        Material::matte(Vec3::new(0.55, 0.6, 0.5)),
        Transform::from_xyz(0.0, 3.0, -3.0)
            .with_rotation(DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2)),
    );
    props(
        &mut world,
        DVec3::new(-0.6, 0.9, 0.0),
        DVec3::new(1.0, 0.6, -0.5),
    );
    world.spawn(camera_looking(
        DVec3::new(0.0, 2.2, 5.0),
        DVec3::new(0.0, 0.3, 0.0),
        50.0,
    ));
    world
}

/// Two 6 × 6 mirrors (kr 0.85) facing each other 4 apart across a matte floor, a sphere and
/// a cube between them; the camera stands between them and looks at one at a slant, so each
/// image of the sphere lies one bounce deeper than the last.
fn mirror_facing() -> World {
    let mut world = stage();
    spawn_mesh(
        &mut world,
        Mesh::plane(8.0, 1),
        Material::matte(Vec3::new(0.6, 0.58, 0.5)),
        Transform::IDENTITY,
    );
    for side in [-1.0, 1.0] {
        // A plane faces +Y; turned about Z by ∓90° it faces ±X inwards.
        spawn_mesh(
            &mut world,
            Mesh::plane(6.0, 1),
            Material::mirror(0.85),
            Transform::from_xyz(2.0 * side, 2.0, 0.0)
                .with_rotation(DQuat::from_rotation_z(side * std::f64::consts::FRAC_PI_2)),
        );
    }
    props(
        &mut world,
        DVec3::new(0.0, 1.0, 0.0),
        DVec3::new(0.6, 0.4, 1.0),
    );
    world.spawn(camera_looking(
        DVec3::new(-1.4, 1.5, 2.2),
        DVec3::new(2.0, 1.0, -0.6),
        60.0,
    ));
    world
}

/// A chrome sphere (kr 0.9) on a matte floor, with a sphere and a cube close to it (less
/// than its radius away): an environment map taken from its centre sees them from the wrong
/// place.
fn chrome_sphere() -> World {
    let mut world = stage();
    spawn_mesh(
        &mut world,
        Mesh::plane(8.0, 4),
        Material::matte(Vec3::new(0.55, 0.55, 0.5)),
        Transform::IDENTITY,
    );
    spawn_mesh(
        &mut world,
        Mesh::uv_sphere(1.0, 64, 32),
        Material::mirror(0.9),
        Transform::from_xyz(0.0, 1.0, 0.0),
    );
    props(
        &mut world,
        DVec3::new(-1.5, 0.6, 0.6),
        DVec3::new(1.4, 0.4, 0.9),
    );
    world.spawn(camera_looking(
        DVec3::new(0.0, 1.8, 4.5),
        DVec3::new(0.0, 0.9, 0.0),
        45.0,
    ));
    world
}

/// A glass sphere (index 1.5, Fresnel) of radius 1, 4 m before a 16 × 16 checker wall of
/// 0.5 m squares (past the sphere's focal length, 1.5 m from its centre), with a red sphere
/// beside it: through the glass the checker shows small and upside down, bent twice. The
/// scene's optics give the box the wall and the floor bound, for the GPU's probe.
fn glass_sphere() -> World {
    let mut world = stage();
    checker(
        &mut world,
        8.0,
        16,
        Transform::from_xyz(0.0, 3.0, -4.0)
            .with_rotation(DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2)),
    );
    spawn_mesh(
        &mut world,
        Mesh::plane(8.0, 1),
        Material::matte(Vec3::new(0.5, 0.5, 0.45)),
        Transform::from_xyz(0.0, -0.5, 0.0),
    );
    spawn_mesh(
        &mut world,
        Mesh::uv_sphere(1.0, 64, 32),
        Material::glass(1.5),
        Transform::from_xyz(0.0, 1.5, 0.0),
    );
    spawn_mesh(
        &mut world,
        Mesh::uv_sphere(0.4, 32, 16),
        Material::glossy(Vec3::new(0.8, 0.2, 0.15)),
        Transform::from_xyz(1.6, 0.5, 0.6),
    );
    world.insert_resource(OpticsSettings {
        room: Some(RoomBox {
            min: DVec3::new(-4.0, -0.5, -4.0),
            max: DVec3::new(4.0, 7.0, 8.0),
        }),
        ..OpticsSettings::default()
    });
    world.spawn(camera_looking(
        DVec3::new(0.0, 1.6, 4.5),
        DVec3::new(0.0, 1.4, 0.0),
        45.0,
    ));
    world
}

/// A glass slab (index 1.5, 3 × 0.5 × 2, Fresnel) on legs of air 0.3 over a checker floor,
/// seen from low at its long side: through its top the squares shift, and along its inner
/// faces at grazing angles the light is totally reflected.
fn glass_slab() -> World {
    let mut world = stage();
    checker(&mut world, 6.0, 12, Transform::IDENTITY);
    spawn_mesh(
        &mut world,
        Mesh::cube(1.0),
        Material::glass(1.5),
        Transform::from_xyz(0.0, 0.55, 0.0)
            .with_rotation(DQuat::from_rotation_y(0.3))
            .with_scale(DVec3::new(3.0, 0.5, 2.0)),
    );
    world.spawn(camera_looking(
        DVec3::new(0.3, 1.8, 3.4),
        DVec3::new(0.0, 0.3, 0.0),
        50.0,
    ));
    world
}

/// A chrome sphere (kr 0.9, radius 0.8) off the centre of a closed 6 × 3 × 6 room: a checker
/// floor, walls of four colours and a white ceiling, lit by a lamp under the ceiling; the
/// camera inside, so the wall behind it (which it culls) shows only in the sphere. The
/// scene's optics give the room's box: everything the sphere sees lies on the box, so a
/// parallax-corrected probe is exact up to its texels, and one read as if at infinity is off
/// by the distance between each point and the sphere's centre.
fn chrome_room() -> World {
    use std::f64::consts::FRAC_PI_2;
    let mut world = new_world();
    world.insert_resource(AmbientLight(Vec3::splat(0.15)));
    world.insert_resource(ClearColour(Vec3::new(0.3, 0.4, 0.55)));
    world.spawn((
        PointLight {
            intensity: 1.0,
            attenuation: Attenuation {
                a0: 1.0,
                a1: 0.05,
                a2: 0.03,
            },
            ..Default::default()
        },
        Transform::from_xyz(0.5, 2.7, 0.8),
    ));
    world.insert_resource(OpticsSettings {
        room: Some(RoomBox {
            min: DVec3::new(-3.0, 0.0, -3.0),
            max: DVec3::new(3.0, 3.0, 3.0),
        }),
        ..OpticsSettings::default()
    });
    checker(&mut world, 6.0, 6, Transform::IDENTITY);
    let walls = [
        // (centre, rotation turning the plane's +Y inwards, colour)
        (
            DVec3::new(0.0, 1.5, -3.0),
            DQuat::from_rotation_x(FRAC_PI_2),
            Vec3::new(0.75, 0.3, 0.25),
        ),
        (
            DVec3::new(0.0, 1.5, 3.0),
            DQuat::from_rotation_x(-FRAC_PI_2),
            Vec3::new(0.8, 0.7, 0.25),
        ),
        (
            DVec3::new(-3.0, 1.5, 0.0),
            DQuat::from_rotation_z(-FRAC_PI_2),
            Vec3::new(0.3, 0.65, 0.3),
        ),
        (
            DVec3::new(3.0, 1.5, 0.0),
            DQuat::from_rotation_z(FRAC_PI_2),
            Vec3::new(0.3, 0.4, 0.8),
        ),
        (
            DVec3::new(0.0, 3.0, 0.0),
            DQuat::from_rotation_x(std::f64::consts::PI),
            Vec3::splat(0.85),
        ),
    ];
    for (centre, rotation, colour) in walls {
        // 6 × 3 for the side walls: a 6 × 6 plane scaled in its local z (which the
        // rotation about x or z turns upright).
        let tall = (centre.y - 1.5).abs() < 1e-9;
        let scale = if tall && rotation.to_axis_angle().0.x.abs() > 0.5 {
            DVec3::new(1.0, 1.0, 0.5)
        } else if tall {
            DVec3::new(0.5, 1.0, 1.0)
        } else {
            DVec3::ONE
        };
        spawn_mesh(
            &mut world,
            Mesh::plane(6.0, 4),
            Material::matte(colour),
            Transform::from_translation(centre)
                .with_rotation(rotation)
                .with_scale(scale),
        );
    }
    spawn_mesh(
        &mut world,
        Mesh::uv_sphere(0.8, 64, 32),
        Material::mirror(0.9),
        Transform::from_xyz(0.4, 0.8, -0.4),
    );
    world.spawn(camera_looking(
        DVec3::new(-0.6, 1.7, 2.4),
        DVec3::new(0.4, 0.8, -0.4),
        55.0,
    ));
    world
}
