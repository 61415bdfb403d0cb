//! The auto shading mode against measurement: its predicted error must bound what Gouraud and
//! flat shading really do against the f64 Phong reference, and the pictures it draws must stay
//! within its budget.

mod support;

use bevy_ecs::world::World;
use engine::lighting::ShadingMode;
use engine::metrics::{Masks, compare_linear};
use engine::scene::Camera;
use engine::scene::Shading;
use engine::scenes::{self, LightKind};
use engine::systems::auto_shading;
use glam::UVec2;

const SIZE: UVec2 = UVec2::new(240, 180);

fn set_mode(world: &mut World, mode: ShadingMode) {
    for mut camera in world.query::<&mut Camera>().iter_mut(world) {
        camera.shading = mode.into();
    }
}

/// The scenes: one sphere from coarse to fine at three shininesses under a near point light,
/// under a directional light and under a spot whose cone edge crosses it; the highlight quad;
/// the spot-lit plane; the small standard spheres scene.
fn scenes() -> Vec<(String, World)> {
    let mut out = Vec::new();
    for segments in [16, 64, 256] {
        for n in [8.0, 64.0, 512.0] {
            out.push((
                format!("sphere {segments} n={n}"),
                scenes::sphere_scene(LightKind::Point, segments, n),
            ));
        }
    }
    out.push((
        "sphere-directional 128 n=8".into(),
        scenes::sphere_scene(LightKind::Directional, 128, 8.0),
    ));
    out.push((
        "sphere-spot 128 n=8".into(),
        scenes::sphere_scene(LightKind::Spot, 128, 8.0),
    ));
    out.push(("highlight".into(), scenes::highlight_scene()));
    out.push(("plane-spot".into(), scenes::plane_spot_scene()));
    out.push(("spheres 4×4 K=2".into(), scenes::spheres_scene(4, 2)));
    out
}

/// The interior max error of `mode` against the Phong reference.
fn measured(
    world: &mut World,
    mode: ShadingMode,
    reference: &engine::reference::ReferenceImage,
) -> f64 {
    set_mode(world, mode);
    let linear = support::renderer()
        .render_linear(world, SIZE)
        .expect("renders");
    compare_linear(&linear, reference, &Masks::from_reference(reference))
        .interior
        .max_linear
}

#[test]
fn predicted_error_bounds_the_measured_error() {
    let mut failures = Vec::new();
    for (name, mut world) in scenes() {
        set_mode(&mut world, ShadingMode::Phong);
        let reference = engine::reference::render_reference(&mut world, SIZE).expect("reference");
        let predicted = auto_shading::predictions(&mut world).expect("predictions");
        for mode in [ShadingMode::Gouraud, ShadingMode::Flat] {
            let bound = predicted
                .iter()
                .map(|(_, p)| p[mode.index()])
                .fold(0.0, f64::max);
            let error = measured(&mut world, mode, &reference);
            eprintln!("{name:28} {mode:8} measured {error:.2e} predicted {bound:.2e}");
            // 1e-4: the GPU's f32 against the f64 reference, measured at under 5e-5.
            if error > bound + 1e-4 {
                failures.push(format!(
                    "{name} {mode}: measured {error:.3e} > predicted {bound:.3e}"
                ));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "the prediction fell short:\n{}",
        failures.join("\n")
    );
}

/// A matte floor without highlight under a directional light (every path is exact there) and a
/// glossy sphere under a near point light (only Phong is).
fn mixed_scene() -> World {
    use engine::scene::{
        DirectionalLight, Material, Mesh, MeshStore, PointLight, Transform, new_world,
    };
    use glam::{DVec3, Vec3};
    let mut world = new_world();
    let (floor, ball) = {
        let mut store = world.resource_mut::<MeshStore>();
        (
            store.add(Mesh::plane(20.0, 4)),
            store.add(Mesh::uv_sphere(1.0, 48, 24)),
        )
    };
    world.spawn((
        floor,
        Material {
            ks: Vec3::ZERO,
            ..Material::matte(Vec3::new(0.3, 0.5, 0.3))
        },
        Transform::from_xyz(0.0, -1.0, 0.0),
    ));
    world.spawn((
        ball,
        Material::glossy(Vec3::new(0.7, 0.3, 0.2)),
        Transform::IDENTITY,
    ));
    world.spawn((
        DirectionalLight {
            colour: Vec3::ONE,
            intensity: 0.6,
            ..Default::default()
        },
        Transform::IDENTITY.looking_at(DVec3::new(0.3, -1.0, -0.4), DVec3::Y),
    ));
    // Its range keeps it off the floor (3 below it).
    world.spawn((
        PointLight {
            range: Some(2.5),
            ..Default::default()
        },
        Transform::from_xyz(1.5, 2.0, 2.0),
    ));
    world.spawn((
        Camera::default(),
        Transform::from_xyz(0.0, 3.0, 6.0).looking_at(DVec3::ZERO, DVec3::Y),
    ));
    world
}

#[test]
fn auto_stays_within_its_budget_and_takes_the_cheaper_path_where_it_is_exact() {
    let budget = Shading::DEFAULT_AUTO_BUDGET;
    let mut cases = vec![("mixed".to_string(), mixed_scene())];
    cases.extend(scenes().into_iter().filter(|(name, _)| {
        name.starts_with("spheres") || name.starts_with("sphere 256") || name == "plane-spot"
    }));
    for (name, mut world) in cases {
        set_mode(&mut world, ShadingMode::Phong);
        let reference = engine::reference::render_reference(&mut world, SIZE).expect("reference");
        for mut camera in world
            .query::<&mut engine::scene::Camera>()
            .iter_mut(&mut world)
        {
            camera.shading = Shading::AUTO;
        }
        let mut renderer = support::renderer();
        renderer
            .calibrate_auto_shading(&mut world)
            .expect("calibrates");
        let linear = renderer.render_linear(&mut world, SIZE).expect("renders");
        let chose = renderer.stats.auto.expect("auto was on");
        drop(renderer);
        let error = compare_linear(&linear, &reference, &Masks::from_reference(&reference))
            .interior
            .max_linear;
        eprintln!("{name:28} auto {chose:?}: measured {error:.2e}");
        assert!(
            error <= budget,
            "{name}: auto's error {error:.3e} is over its budget {budget:.3e} ({chose:?})"
        );
        if name == "mixed" {
            assert_eq!(
                chose.objects[0], 1,
                "the glossy sphere needs Phong: {chose:?}"
            );
            assert_eq!(
                chose.objects[1] + chose.objects[2],
                1,
                "the matte floor is exact with the cheaper paths: {chose:?}"
            );
        }
    }
}
