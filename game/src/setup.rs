//! What the commands do to a loaded scene before they draw it: loading it, the shading and
//! shadow overrides, calibrating auto shading.

use anyhow::{Context, Result};
use engine::render::Renderer;
use engine::scene::{Camera, Shading};
use engine::scenes;

/// Overrides every light's shadow switch.
pub(crate) fn apply_shadows(world: &mut bevy_ecs::world::World, on: bool) {
    world
        .get_resource_or_init::<engine::scene::ShadowSettings>()
        .force = Some(on);
}

/// Sets every camera's shading (the one setting; objects' overrides still win). A camera
/// that has it already is left untouched: a changed camera makes the draw list build anew,
/// and the viewer and the bench set the shading every frame.
pub(crate) fn apply_shading(world: &mut bevy_ecs::world::World, shading: Shading) {
    for mut camera in world.query::<&mut Camera>().iter_mut(world) {
        if camera.shading != shading {
            camera.shading = shading;
        }
    }
}

/// Whether any camera asks for auto shading (which needs the renderer calibrated first).
pub(crate) fn uses_auto_shading(world: &mut bevy_ecs::world::World) -> bool {
    world
        .query::<&Camera>()
        .iter(world)
        .any(|camera| camera.shading.is_auto())
}

/// Measures auto shading's costs on `renderer`'s adapter when `world` needs them: the explicit
/// step before the first auto frame, logged (by the engine) and timed.
pub(crate) fn calibrate_if_auto(
    renderer: &mut Renderer,
    world: &mut bevy_ecs::world::World,
) -> Result<()> {
    if uses_auto_shading(world) {
        renderer.calibrate_auto_shading(world)?;
    }
    Ok(())
}

/// Loads a scene: a file by its extension, or a built-in scene by name.
pub(crate) fn load_scene(name: &str) -> Result<bevy_ecs::world::World> {
    let path = std::path::Path::new(name);
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match extension.as_deref() {
        Some("ron") => Ok(engine::assets::scene_file::load(path)?),
        Some("gltf" | "glb") => Ok(engine::assets::gltf::load_world(path)?),
        _ => scenes::build(name).with_context(|| {
            let names: Vec<_> = scenes::all_built_in().map(|(n, _)| n).collect();
            format!(
                "unknown scene {name:?}: give a .ron scene file, a .gltf or .glb model, or a built-in scene ({})",
                names.join(", ")
            )
        }),
    }
}

/// A lost GPU device (a driver reset, a GPU switched, a TDR; in tests the viewer's script
/// command `lose-device` or `game demo --lose-device-at`, which destroy it): wgpu's
/// device-lost callback sets this flag, which the viewer looks at before each frame and after
/// a frame that failed (it then opens a new device and carries on), and a headless render
/// after a frame that failed (it then says the device was lost). Rejected: telling a lost
/// device by a failed frame alone, which cannot tell it from a bad scene (the renderer returns
/// both as errors).
#[derive(Clone, Default)]
pub struct LostFlag(std::sync::Arc<std::sync::Mutex<Option<String>>>);

impl LostFlag {
    /// Watches `device`: its loss sets the flag.
    pub fn watch(device: &wgpu::Device) -> Self {
        let flag = Self::default();
        let set = flag.clone();
        device.set_device_lost_callback(move |reason, message| {
            let why = match message.trim() {
                "" => format!("{reason:?}"),
                message => format!("{reason:?}: {message}"),
            };
            if let Ok(mut lost) = set.0.lock() {
                lost.get_or_insert(why);
            }
        });
        flag
    }

    /// Why the device was lost, if it was.
    pub fn lost(&self) -> Option<String> {
        self.0.lock().ok().and_then(|l| l.clone())
    }
}
