//! Built-in scenes, shared by the CLI, the tests and the docs: one scene library feeds them all.

mod camera;
pub mod edges;
pub mod optics;
pub mod shadow;

pub use camera::camera_looking;

use bevy_ecs::prelude::*;
use glam::{DVec3, Vec3};

use crate::scene::{
    AmbientLight, Attenuation, DirectionalLight, Material, Mesh, MeshStore, PointLight, SpotLight,
    Transform, new_world,
};

/// The names `game render` accepts, with what each shows.
pub const BUILT_IN: &[(&str, &str)] = &[
    (
        "default",
        "a floor, three spheres and a cube of different materials under a point, a directional and a spot light",
    ),
    (
        "highlight",
        "a large quad under a point light close above its centre: a highlight Gouraud misses",
    ),
    (
        "many-lights",
        "a 16 × 16 grid of spheres under 256 small point lights, one above each",
    ),
    ("sphere-point", "one glossy sphere under a point light"),
    (
        "sphere-directional",
        "one glossy sphere under a directional light",
    ),
    (
        "sphere-spot",
        "one glossy sphere under a spot light whose cone edge crosses it",
    ),
    (
        "plane-spot",
        "a tessellated plane under a spot light: the cone's ellipse and its fall-off",
    ),
];

/// The kinds of light the single-light test scenes use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LightKind {
    Point,
    Directional,
    Spot,
}

/// Every built-in scene's name and what it shows: [`BUILT_IN`], then the shadow scenes, the
/// edge scenes and the mirror and glass scenes.
pub fn all_built_in() -> impl Iterator<Item = (&'static str, &'static str)> {
    BUILT_IN
        .iter()
        .chain(shadow::SHADOW_SCENES)
        .chain(edges::EDGE_SCENES)
        .chain(optics::OPTICS_SCENES)
        .copied()
}

/// Builds a built-in scene by name.
pub fn build(name: &str) -> Option<World> {
    if let Some(world) = (shadow::build(name))
        .or_else(|| edges::build(name))
        .or_else(|| optics::build(name))
    {
        return Some(world);
    }
    match name {
        "default" => Some(default_scene()),
        "highlight" => Some(highlight_scene()),
        "many-lights" => Some(many_lights_scene(16)),
        "sphere-point" => Some(sphere_scene(LightKind::Point, 64, 64.0)),
        "sphere-directional" => Some(sphere_scene(LightKind::Directional, 64, 64.0)),
        "sphere-spot" => Some(sphere_scene(LightKind::Spot, 64, 64.0)),
        "plane-spot" => Some(plane_spot_scene()),
        _ => None,
    }
}

/// The default scene's file, embedded in the binary.
pub const DEFAULT_SCENE_RON: &str = include_str!("../../assets/scenes/default.ron");

/// The default scene: a floor, a matte, a glossy and a mirror-like sphere and a cube, lit by
/// a point, a directional and a spot light over a little ambient light. Read from
/// `assets/scenes/default.ron`, embedded at build time.
pub fn default_scene() -> World {
    crate::assets::scene_file::load_str(
        DEFAULT_SCENE_RON,
        std::path::Path::new("assets/scenes/default.ron"),
    )
    .expect("the embedded default scene is valid (a test checks it)")
}

/// A 10 × 10 quad of two triangles, a point light 0.5 above its centre, shininess 200, seen
/// from straight above: under Phong the centre carries a bright highlight; under Gouraud the
/// four corner vertices see almost none of it, so the centre stays dark.
pub fn highlight_scene() -> World {
    let mut world = new_world();
    world.insert_resource(AmbientLight(Vec3::splat(0.02)));
    let quad = world.resource_mut::<MeshStore>().add(Mesh::plane(10.0, 1));
    world.spawn((
        quad,
        Material {
            ka: Vec3::splat(0.2),
            kd: Vec3::splat(0.15),
            ks: Vec3::splat(0.9),
            shininess: 200.0,
            opacity: 1.0,
            ..Material::BASE
        },
        Transform::IDENTITY,
    ));
    world.spawn((
        PointLight {
            intensity: 1.0,
            ..Default::default()
        },
        Transform::from_xyz(0.0, 0.5, 0.0),
    ));
    world.spawn(camera_looking(
        DVec3::new(0.0, 6.0, 0.001),
        DVec3::ZERO,
        60.0,
    ));
    world
}

/// The material of the single-sphere scenes: with their lights' intensities, ambient, diffuse
/// and highlight together stay under 1, so nothing clamps and the highlight's peak is
/// measurable.
pub fn sphere_material(shininess: f32) -> Material {
    Material {
        ka: Vec3::new(0.3, 0.35, 0.6),
        kd: Vec3::new(0.3, 0.35, 0.6),
        ks: Vec3::splat(0.55),
        shininess,
        opacity: 1.0,
        ..Material::BASE
    }
}

/// A unit sphere of `segments` sectors (and half as many stacks) at the origin, seen from
/// (0, 0.5, 4), lit by one light of `kind` from the upper left front.
pub fn sphere_scene(kind: LightKind, segments: u32, shininess: f32) -> World {
    let mut world = new_world();
    world.insert_resource(AmbientLight(Vec3::splat(0.05)));
    let sphere = world.resource_mut::<MeshStore>().add(Mesh::uv_sphere(
        1.0,
        segments,
        (segments / 2).max(2),
    ));
    world.spawn((sphere, sphere_material(shininess), Transform::IDENTITY));
    let position = DVec3::new(-2.0, 2.5, 3.0);
    match kind {
        LightKind::Point => world.spawn((
            PointLight {
                intensity: 0.7,
                attenuation: Attenuation {
                    a0: 0.5,
                    a1: 0.05,
                    a2: 0.02,
                },
                ..Default::default()
            },
            Transform::from_translation(position),
        )),
        LightKind::Directional => world.spawn((
            DirectionalLight {
                colour: Vec3::ONE,
                intensity: 0.75,
                ..Default::default()
            },
            Transform::IDENTITY.looking_at(-position, DVec3::Y),
        )),
        LightKind::Spot => world.spawn((
            SpotLight {
                intensity: 0.7,
                attenuation: Attenuation {
                    a0: 0.5,
                    a1: 0.05,
                    a2: 0.02,
                },
                cone_half_angle: 12f32.to_radians(),
                exponent: 4.0,
                ..Default::default()
            },
            // Aimed off centre, so the cone's edge crosses the sphere.
            Transform::from_translation(position).looking_at(DVec3::new(0.3, 0.2, 0.0), DVec3::Y),
        )),
    };
    world.spawn(camera_looking(DVec3::new(0.0, 0.5, 4.0), DVec3::ZERO, 40.0));
    world
}

/// A 6 × 6 plane of 32 × 32 quads under a spot light, seen from above at an angle.
pub fn plane_spot_scene() -> World {
    let mut world = new_world();
    world.insert_resource(AmbientLight(Vec3::splat(0.05)));
    let plane = world.resource_mut::<MeshStore>().add(Mesh::plane(6.0, 32));
    world.spawn((
        plane,
        Material::glossy(Vec3::new(0.7, 0.7, 0.65)),
        Transform::IDENTITY,
    ));
    world.spawn((
        SpotLight {
            intensity: 1.5,
            attenuation: Attenuation {
                a0: 1.0,
                a1: 0.0,
                a2: 0.05,
            },
            cone_half_angle: 25f32.to_radians(),
            exponent: 10.0,
            ..Default::default()
        },
        Transform::from_xyz(-1.0, 3.0, 1.0).looking_at(DVec3::new(0.5, 0.0, -0.5), DVec3::Y),
    ));
    world.spawn(camera_looking(DVec3::new(0.0, 4.0, 4.5), DVec3::ZERO, 50.0));
    world
}

/// A `side × side` grid of small spheres, each with its own short-range point light above it:
/// `side²` lights, of which only a handful reach any one sphere.
pub fn many_lights_scene(side: usize) -> World {
    let mut world = new_world();
    world.insert_resource(AmbientLight(Vec3::splat(0.05)));
    let sphere = world
        .resource_mut::<MeshStore>()
        .add(Mesh::uv_sphere(0.4, 16, 8));
    let half = (side as f64 - 1.0) / 2.0;
    for i in 0..side * side {
        let (x, z) = ((i % side) as f64 - half, (i / side) as f64 - half);
        world.spawn((
            sphere,
            Material::glossy(Vec3::new(0.6, 0.5, 0.4)),
            Transform::from_xyz(x, 0.0, z),
        ));
        world.spawn((
            PointLight {
                intensity: 0.8,
                range: Some(1.2),
                attenuation: Attenuation {
                    a0: 1.0,
                    a1: 0.0,
                    a2: 1.0,
                },
                ..Default::default()
            },
            Transform::from_xyz(x + 0.3, 0.8, z + 0.2),
        ));
    }
    let height = side as f64 * 0.9;
    world.spawn(camera_looking(
        DVec3::new(0.0, height, height * 0.85),
        DVec3::ZERO,
        60.0,
    ));
    world
}

/// The benchmark's standard scene "spheres": an `n × n` grid of UV spheres (32 × 16, radius
/// 0.4, spacing 1) centred on the origin at y = 0, a 40 × 40 ground at y = −0.5, one
/// directional light and `k` point lights (range 10) evenly on a circle of radius n/2 at height
/// 2; the camera at (0, 0.8·n, 1.2·n) looking at the origin with a 60° vertical field of view.
/// `assets/scenes/spheres.ron` is this scene at n = 10, k = 8.
pub fn spheres_scene(n: usize, k: usize) -> World {
    let mut world = new_world();
    world.insert_resource(AmbientLight(Vec3::splat(0.05)));
    let (ground, ball) = {
        let mut store = world.resource_mut::<MeshStore>();
        (
            store.add(Mesh::plane(40.0, 1)),
            store.add(Mesh::uv_sphere(0.4, 32, 16)),
        )
    };
    world.spawn((
        ground,
        Material::matte(Vec3::splat(0.4)),
        Transform::from_xyz(0.0, -0.5, 0.0),
    ));
    let half = (n as f64 - 1.0) / 2.0;
    for i in 0..n * n {
        let (x, z) = ((i % n) as f64 - half, (i / n) as f64 - half);
        world.spawn((
            ball,
            Material::glossy(Vec3::new(0.7, 0.3, 0.2)),
            Transform::from_xyz(x, 0.0, z),
        ));
    }
    world.spawn((
        DirectionalLight {
            colour: Vec3::ONE,
            intensity: 0.5,
            ..Default::default()
        },
        Transform::IDENTITY.looking_at(DVec3::new(-0.3, -1.0, -0.5), DVec3::Y),
    ));
    let radius = n as f64 / 2.0;
    for m in 0..k {
        let angle = std::f64::consts::TAU * m as f64 / k as f64;
        world.spawn((
            PointLight {
                intensity: 1.0,
                attenuation: Attenuation {
                    a0: 1.0,
                    a1: 0.2,
                    a2: 0.1,
                },
                range: Some(10.0),
                ..Default::default()
            },
            Transform::from_xyz(radius * angle.cos(), 2.0, radius * angle.sin()),
        ));
    }
    let n = n as f64;
    world.spawn(camera_looking(
        DVec3::new(0.0, 0.8 * n, 1.2 * n),
        DVec3::ZERO,
        60.0,
    ));
    world
}
