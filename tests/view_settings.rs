//! The view settings (what the viewer's view keys choose) are decided by the CPU stages: a
//! frame with a light soloed, Blinn–Phong everywhere, a shading path or shadows switched is
//! the frame that writing the same choice into the scene gave (the viewer's old way), on the
//! GPU and in the f64 reference, while the scene's components and resources stay as the file
//! loaded them.

#[path = "support/scene_state.rs"]
mod scene_state;
#[path = "support/mod.rs"]
mod support;

use scene_state::scene_state;

use std::path::Path;

use bevy_ecs::prelude::*;
use engine::assets::scene_file::{self, edit::entity_named};
use engine::lighting::ShadingMode;
use engine::scene::*;
use glam::UVec2;

fn load() -> World {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/scenes/default.ron");
    scene_file::load_document(&path)
        .unwrap_or_else(|e| panic!("{e}"))
        .0
}

/// The viewer's old way: the same choice written into the scene's components.
fn write_into_the_scene(world: &mut World, view: &ViewSettings) {
    if let Some(solo) = view.solo_light {
        let lights: Vec<Entity> = world
            .query_filtered::<Entity, Or<(
                With<PointLight>,
                With<DirectionalLight>,
                With<SpotLight>,
                With<WarnLight>,
            )>>()
            .iter(world)
            .filter(|&e| e != solo)
            .collect();
        for e in lights {
            world.entity_mut(e).insert(LightDisabled);
        }
    }
    if view.blinn_everywhere {
        for mut m in world.query::<&mut Material>().iter_mut(world) {
            m.specular = SpecularModel::BlinnPhong;
        }
    }
    if let Some(shading) = view.shading {
        for mut camera in world.query::<&mut Camera>().iter_mut(world) {
            camera.shading = shading;
        }
    }
    if view.shadows.is_some() {
        world.resource_mut::<ShadowSettings>().force = view.shadows;
    }
}

#[test]
fn each_view_setting_draws_what_writing_it_into_the_scene_drew_and_leaves_the_scene_alone() {
    let gpu_size = UVec2::new(192, 108);
    let reference_size = UVec2::new(64, 36);
    let mut plain = load();
    let as_loaded = scene_state(&mut plain);
    let plain_gpu = support::render(&mut plain, gpu_size.x, gpu_size.y);
    let spot = entity_named(&mut plain, "spot").expect("the default scene has a spot light");
    let cases = [
        (
            "the spot alone",
            ViewSettings {
                solo_light: Some(spot),
                ..Default::default()
            },
        ),
        (
            "Blinn-Phong everywhere",
            ViewSettings {
                blinn_everywhere: true,
                ..Default::default()
            },
        ),
        (
            "Gouraud",
            ViewSettings {
                shading: Some(Shading::Fixed(ShadingMode::Gouraud)),
                ..Default::default()
            },
        ),
        (
            "auto",
            ViewSettings {
                shading: Some(Shading::AUTO),
                ..Default::default()
            },
        ),
        (
            "shadows from every light",
            ViewSettings {
                shadows: Some(true),
                ..Default::default()
            },
        ),
        (
            "no shadows",
            ViewSettings {
                shadows: Some(false),
                ..Default::default()
            },
        ),
        (
            "all at once",
            ViewSettings {
                solo_light: Some(spot),
                blinn_everywhere: true,
                shading: Some(Shading::Fixed(ShadingMode::Flat)),
                shadows: Some(true),
                msaa: None,
            },
        ),
    ];
    for (what, view) in cases {
        // Loads give the same entities, so `spot` names the spot light in each.
        let mut viewed = load();
        viewed.insert_resource(view);
        let mut written = load();
        write_into_the_scene(&mut written, &view);
        let auto = view.shading.is_some_and(Shading::is_auto);
        if auto {
            for world in [&mut viewed, &mut written] {
                support::renderer()
                    .calibrate_auto_shading(world)
                    .expect("auto shading calibrates");
            }
        }
        let gpu = support::render(&mut viewed, gpu_size.x, gpu_size.y);
        if auto {
            // Auto may well pick Phong everywhere here: that it chose is the change.
            assert!(
                viewed.resource::<DrawList>().auto.is_some(),
                "{what}: auto did not choose"
            );
        } else {
            assert_ne!(gpu, plain_gpu, "{what}: the view setting changed nothing");
        }
        assert!(
            gpu == support::render(&mut written, gpu_size.x, gpu_size.y),
            "{what}: the GPU frame differs from the scene written the old way"
        );
        let reference = |world: &mut World| {
            engine::reference::render_reference(world, reference_size)
                .expect("the reference renders")
                .colour
        };
        assert!(
            reference(&mut viewed) == reference(&mut written),
            "{what}: the reference differs from the scene written the old way"
        );
        assert_eq!(
            scene_state(&mut viewed),
            as_loaded,
            "{what}: the view setting wrote into the scene"
        );
        // Back to the default: the scene's own picture again.
        viewed.insert_resource(ViewSettings::default());
        assert!(
            support::render(&mut viewed, gpu_size.x, gpu_size.y) == plain_gpu,
            "{what}: the default view settings do not give the scene's picture back"
        );
    }
}
