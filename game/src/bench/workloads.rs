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
