//! The matrix's scenes and how their cells are labelled.

use std::path::Path;

use anyhow::Result;
use bevy_ecs::world::World;
use engine::scene::DirectionalLight;
use engine::scenes::{self, LightKind};

/// A scene of the matrix and how to label its cells.
pub(crate) struct Scene {
    pub(crate) group: &'static str,
    pub(crate) label: String,
    pub(crate) n: Option<usize>,
    pub(crate) k: Option<usize>,
    pub(crate) segments: Option<u32>,
    pub(crate) shininess: Option<f32>,
    pub(crate) world: World,
}

/// The spheres scene with only its directional light casting shadows.
pub(crate) fn spheres_with_sun_shadows(n: usize, k: usize) -> Scene {
    let mut scene = spheres(n, k);
    scene.group = "shadows";
    scene.label = format!("spheres N={n} K={k}, sun casting");
    let mut suns = scene.world.query::<&mut DirectionalLight>();
    for mut sun in suns.iter_mut(&mut scene.world) {
        sun.shadows = true;
    }
    scene
}

/// A point light between two walls, casting (a cube map).
pub(crate) fn point_light_shadows() -> Scene {
    Scene {
        group: "shadows",
        label: "shadow-point-walls".into(),
        n: None,
        k: Some(1),
        segments: None,
        shininess: None,
        world: scenes::build("shadow-point-walls").expect("a built-in scene"),
    }
}

/// A demo's scene at `at` seconds of its timeline (camera, intensities and shading as the
/// timeline sets them there): the light_kinds rows, where a lavapipe slowdown hid
/// (docs/PERFORMANCE.md, "The lavapipe slowdown in light_kinds").
pub(crate) fn demo_scene(path: &Path, at: f64) -> Result<Scene> {
    let (mut world, timeline) = engine::assets::timeline::load(path)?;
    timeline.apply(&mut world, at);
    let name = path.file_stem().map_or_else(
        || path.display().to_string(),
        |s| s.to_string_lossy().into_owned(),
    );
    Ok(Scene {
        group: "scene",
        label: format!("{name} @{at} s"),
        n: None,
        k: None,
        segments: None,
        shininess: None,
        world,
    })
}

/// `n` instances of an animated model in a grid (spacing 2 model heights), each playing its
/// "Run" clip, else its first, from its own time; one directional light; a camera over the
/// grid. A model is scaled to stand one unit tall (the Fox is 0.01 of its file's units, as in
/// Bevy's `many_foxes`).
pub(crate) fn animated(n: usize, model: Option<&Path>) -> Result<Scene> {
    use engine::scene::{AnimationClips, AnimationPlayer, Camera, Transform, WorldBounds};
    use glam::DVec3;
    let default_model =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/models/animated_arm.gltf");
    let path = model.unwrap_or(&default_model);
    // The model's height, from a world holding it alone.
    let mut probe = engine::scene::new_world();
    engine::assets::gltf::import_into(&mut probe, path, None, None)?;
    engine::systems::run_pipeline(&mut probe);
    let (lo, hi) = probe
        .query::<&WorldBounds>()
        .iter(&probe)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), b| {
            (lo.min(b.aabb().min.y), hi.max(b.aabb().max.y))
        });
    let scale = if hi > lo { 1.0 / (hi - lo) } else { 1.0 };
    let mut world = engine::scene::new_world();
    let side = (n as f64).sqrt().ceil() as usize;
    for i in 0..n {
        let (x, z) = ((i % side) as f64 * 2.0, (i / side) as f64 * 2.0);
        let root = world
            .spawn(Transform::from_xyz(x, 0.0, z).with_scale(DVec3::splat(scale)))
            .id();
        engine::assets::gltf::import_into(&mut world, path, Some(root), None)?;
        let clips = world
            .get::<AnimationClips>(root)
            .map(|c| c.find("Run").unwrap_or(0));
        anyhow::ensure!(
            clips.is_some(),
            "{}: the model has no animation clips",
            path.display()
        );
        if let Some(mut player) = world.get_mut::<AnimationPlayer>(root) {
            player.clip = clips.unwrap_or(0);
            player.start = 0.137 * i as f64;
        }
    }
    let extent = side as f64 * 2.0;
    world.spawn((
        DirectionalLight::default(),
        Transform::IDENTITY.looking_at(DVec3::new(-0.5, -1.0, -0.7), DVec3::Y),
    ));
    world.spawn((
        Camera::default(),
        Transform::from_xyz(extent / 2.0, extent * 0.6 + 1.0, extent * 1.3 + 2.0)
            .looking_at(DVec3::new(extent / 2.0, 0.0, extent / 2.0), DVec3::Y),
    ));
    let name = path
        .file_stem()
        .map_or_else(|| "model".into(), |s| s.to_string_lossy().into_owned());
    Ok(Scene {
        group: "animated",
        label: format!("{n} × {name}"),
        n: Some(n),
        k: None,
        segments: None,
        shininess: None,
        world,
    })
}

pub(crate) fn spheres(n: usize, k: usize) -> Scene {
    Scene {
        group: "spheres",
        label: format!("spheres N={n} K={k}"),
        n: Some(n),
        k: Some(k),
        segments: None,
        shininess: None,
        world: scenes::spheres_scene(n, k),
    }
}

pub(crate) fn tessellation(segments: u32, shininess: f32) -> Scene {
    Scene {
        group: "tessellation",
        label: format!("sphere {segments}×{} n={shininess}", segments / 2),
        n: None,
        k: None,
        segments: Some(segments),
        shininess: Some(shininess),
        world: scenes::sphere_scene(LightKind::Point, segments, shininess),
    }
}
