//! The view keys. Each changes the World's [`ViewSettings`] (the engine's, which light
//! gathering and the draw list read), never a scene component or a resource the scene file
//! owns: the lab panel's document and the World stay one scene, whatever is shown. Beside it,
//! what only the window has: the comparison and the help ([`Display`]).

use anyhow::Result;
use bevy_ecs::prelude::{Entity, With, Without, World};
use engine::assets::scene_file::FileEntities;
use engine::lighting::ShadingMode;
use engine::render::Renderer;
use engine::scene::{
    Camera, LightComponentVisitor, LightDisabled, LightSource, Msaa, Name, Shading, ViewSettings,
    for_each_light_component,
};

use super::events::{Event, Setting};
use super::keys::Command;
use super::present::Compare;

/// What the window shows around the frames: the comparison and the help.
#[derive(Default)]
pub struct Display {
    pub compare: Compare,
    pub help: bool,
}

impl Display {
    pub fn cycle_compare(&mut self) {
        self.compare = match self.compare {
            Compare::Off => Compare::Split,
            Compare::Split => Compare::HeatMap,
            Compare::HeatMap => Compare::Off,
        }
    }

    /// The two shadings a comparison draws (its left, or the heat map's first frame, then the
    /// other), or None when not comparing.
    pub fn compared(&self) -> Option<(Shading, Shading)> {
        (self.compare != Compare::Off).then_some((
            Shading::Fixed(ShadingMode::Phong),
            Shading::Fixed(ShadingMode::Gouraud),
        ))
    }

    /// What the frame-time summary at exit files a frame under.
    pub fn label(&self, world: &mut World) -> String {
        match self.compare {
            Compare::Off => shading_shown(world).name().to_string(),
            Compare::Split => "split".into(),
            Compare::HeatMap => "heat map".into(),
        }
    }
}

/// The view settings of `world` (the default where it has none).
pub fn view(world: &World) -> ViewSettings {
    world
        .get_resource::<ViewSettings>()
        .copied()
        .unwrap_or_default()
}

/// Applies a view key's command to the view settings; the setting it changed, or None when
/// `command` is not a view key's. `msaa` gives the MSAA in use and the counts the adapter has
/// (asked only for [`Command::CycleMsaa`]).
pub fn apply(
    world: &mut World,
    command: &Command,
    msaa: impl FnOnce(&World) -> (Msaa, Vec<u32>),
) -> Option<Event> {
    let mut settings = view(world);
    let (setting, value) = match command {
        Command::SetShading(shading) => {
            settings.shading = Some(*shading);
            (Setting::Shading, shading.name().to_string())
        }
        Command::ToggleBlinn => {
            settings.blinn_everywhere = !settings.blinn_everywhere;
            let value = settings.blinn_everywhere.to_string();
            (Setting::BlinnEverywhere, value)
        }
        Command::CycleLights => {
            // All lights, then each alone, then all again.
            let lights = lights_on(world);
            let at = settings
                .solo_light
                .and_then(|solo| lights.iter().position(|&e| e == solo));
            settings.solo_light = match at {
                None => lights.first().copied(),
                Some(i) => lights.get(i + 1).copied(),
            };
            (Setting::SoloLight, solo_label(world, &settings))
        }
        Command::CycleShadows => {
            // The scene's shadows, then shadows from every light, then from none.
            settings.shadows = match settings.shadows {
                None => Some(true),
                Some(true) => Some(false),
                Some(false) => None,
            };
            (Setting::Shadows, shadows_label(&settings).to_string())
        }
        Command::CycleMsaa => {
            let (now, counts) = msaa(world);
            let next = now.next_of(&counts);
            settings.msaa = Some(next);
            (Setting::Msaa, next.samples().to_string())
        }
        _ => return None,
    };
    world.insert_resource(settings);
    Some(Event::setting(setting, value))
}

/// The shading the frame is drawn with: the view's, else the render camera's.
pub fn shading_shown(world: &mut World) -> Shading {
    let mut cameras = world.query::<(Entity, &Camera)>();
    let own = engine::systems::render_camera(cameras.iter(world))
        .and_then(|e| world.get::<Camera>(e))
        .map_or(Shading::default(), |c| c.shading);
    view(world).shading_of(own)
}

/// What the overlay says of the lights: all, or the one shown alone (by its name in the
/// scene file or its `Name`, else its entity).
pub fn solo_label(world: &World, settings: &ViewSettings) -> String {
    let Some(light) = settings.solo_light else {
        return "all".into();
    };
    let in_file = world
        .get_resource::<FileEntities>()
        .and_then(|file| file.0.iter().find(|&(_, &e)| e == light))
        .map(|(name, _)| name.clone());
    match in_file.or_else(|| world.get::<Name>(light).map(|n| n.0.clone())) {
        Some(name) => format!("only \"{name}\""),
        None => format!("only {light}"),
    }
}

/// What the overlay says of the shadows.
pub fn shadows_label(settings: &ViewSettings) -> &'static str {
    match settings.shadows {
        None => "as the scene has them",
        Some(true) => "from every light",
        Some(false) => "off",
    }
}

/// The view settings a freshly loaded World starts with: the last World's, but for the light
/// shown alone (its entities are gone), so a reload starts again from all lights.
pub fn carry_over(from: &World, to: &mut World) {
    to.insert_resource(ViewSettings {
        solo_light: None,
        ..view(from)
    });
}

/// Measures auto shading's costs (once per adapter) when the frame asks for auto: the view's
/// shading, or a camera's where the view has none.
pub fn calibrate_if_auto(renderer: &mut Renderer, world: &mut World) -> Result<()> {
    let auto = match view(world).shading {
        Some(shading) => shading.is_auto(),
        None => crate::setup::uses_auto_shading(world),
    };
    if auto {
        renderer.calibrate_auto_shading(world)?;
    }
    Ok(())
}

/// The lights the scene has on, in a stable order (by entity): the order the solo counts in.
fn lights_on(world: &mut World) -> Vec<Entity> {
    struct Collect<'w> {
        world: &'w mut World,
        out: Vec<Entity>,
    }
    impl LightComponentVisitor for Collect<'_> {
        fn visit<L: LightSource>(&mut self) {
            let mut lights = self
                .world
                .query_filtered::<Entity, (With<L>, Without<LightDisabled>)>();
            self.out.extend(lights.iter(self.world));
        }
    }
    let mut collect = Collect {
        world,
        out: Vec::new(),
    };
    for_each_light_component(&mut collect);
    let mut out = collect.out;
    out.sort();
    out
}

#[cfg(test)]
#[path = "../../../tests/support/scene_state.rs"]
mod scene_state;

#[cfg(test)]
mod tests {
    use std::path::Path;

    use engine::assets::scene_file::{self, SceneFile};
    use engine::scene::*;

    use super::scene_state::scene_state;
    use super::*;
    use crate::viewer::keys::BINDINGS;

    /// The default scene with its lamp switched off in the file (which the solo must leave
    /// off).
    fn load() -> (World, SceneFile) {
        let text = engine::scenes::DEFAULT_SCENE_RON.replace(
            "attenuation: (1, 0.2, 0.25))",
            "attenuation: (1, 0.2, 0.25), enabled: false)",
        );
        assert_ne!(text, engine::scenes::DEFAULT_SCENE_RON);
        scene_file::load_document_str(&text, Path::new("assets/scenes/default.ron")).unwrap()
    }

    /// What saving `document` writes, loaded again.
    fn saved(document: &SceneFile, name: &str) -> (String, Vec<String>) {
        let path = std::env::temp_dir().join(format!("{name}-{}.ron", std::process::id()));
        scene_file::save_as(document, Path::new("assets/scenes/default.ron"), &path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let (mut world, _) = scene_file::load_document(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        (text, scene_state(&mut world))
    }

    #[test]
    fn every_view_key_leaves_the_scene_as_the_file_has_it() {
        let (mut world, document) = load();
        world.init_resource::<ViewSettings>();
        engine::systems::run_pipeline(&mut world);
        let as_loaded = scene_state(&mut world);
        let (saved_before, _) = saved(&document, "before-keys");
        let msaa = |w: &World| (view(w).msaa.unwrap_or(Msaa::OFF), vec![1, 2, 4, 8]);
        // The view keys: those whose command the view settings take.
        let view_keys: Vec<(&str, Command)> = BINDINGS
            .iter()
            .flat_map(|b| b.keys)
            .filter_map(|k| Some((k.name, k.press.clone()?)))
            .filter(|(_, c)| apply(&mut World::new(), c, msaa).is_some())
            .collect();
        let names: Vec<&str> = view_keys.iter().map(|(n, _)| *n).collect();
        assert_eq!(names, ["1", "2", "3", "4", "B", "L", "H", "X"]);
        let lamp = scene_file::edit::entity_named(&mut world, "lamp").unwrap();
        for (name, command) in &view_keys {
            // Enough presses to go round every cycle (the lights: all, two alone, all).
            let mut seen = vec![view(&world)];
            for _ in 0..4 {
                apply(&mut world, command, msaa).expect("a view key");
                engine::systems::run_pipeline(&mut world);
                let settings = view(&world);
                seen.push(settings);
                if settings.solo_light.is_some() {
                    // One light, and one the file has on.
                    let gathered = &world.resource::<GatheredLights>().lights;
                    assert_eq!(gathered.len(), 1, "{name}: {settings:?}");
                    assert_ne!(settings.solo_light, Some(lamp), "{name}: the lamp is off");
                }
                assert!(
                    scene_state(&mut world) == as_loaded,
                    "{name}: the key wrote into the scene"
                );
            }
            assert!(
                seen.windows(2).any(|w| w[0] != w[1]),
                "{name} changed no view setting"
            );
        }
        // What Save writes is the file as loaded, and loads as the World stands.
        let (saved_after, saved_state) = saved(&document, "after-keys");
        assert_eq!(saved_after, saved_before);
        assert!(saved_state == scene_state(&mut world));
    }
}
