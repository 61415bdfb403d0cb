//! The scene a World holds, as a file sets it: every component and resource a scene file
//! sets, per entity, as Debug text. Shared by the tests that hold what a viewer or a frame did
//! to the scene (tests/view_settings.rs, the viewer's key test); included with `#[path]`.

use bevy_ecs::prelude::*;
use engine::scene::{
    AmbientLight, Camera, ClearColour, DirectionalLight, LightCulling, LightDisabled,
    LightShadowQuality, Material, MeshHandle, Msaa, Name, NotShadowCaster, NotShadowReceiver,
    PointLight, ShadingOverride, ShadowSettings, SpotLight, Transform, WarnLight,
};

/// Every component and resource the scene file sets, per entity, as Debug text (Rust's float
/// Debug round-trips, so equal text is equal bits).
pub fn scene_state(world: &mut World) -> Vec<String> {
    let mut lines = vec![
        format!("{:?}", world.resource::<AmbientLight>()),
        format!("{:?}", world.resource::<ClearColour>()),
        format!("{:?}", world.resource::<LightCulling>()),
        format!("{:?}", world.resource::<ShadowSettings>()),
        format!("{:?}", world.get_resource::<Msaa>()),
    ];
    let mut entities: Vec<Entity> = world.iter_entities().map(|e| e.id()).collect();
    entities.sort_by_key(|e| e.index());
    for e in entities {
        let r = world.entity(e);
        let mut line = format!("{e}:");
        macro_rules! part {
            ($($t:ty),*) => {$(
                if let Some(c) = r.get::<$t>() {
                    line += &format!(" {c:?}");
                }
            )*};
        }
        part!(
            Name,
            Transform,
            ChildOf,
            MeshHandle,
            Material,
            ShadingOverride,
            NotShadowCaster,
            NotShadowReceiver,
            PointLight,
            DirectionalLight,
            SpotLight,
            WarnLight,
            LightDisabled,
            LightShadowQuality,
            Camera
        );
        // Entities with none of these are the ECS's own (resources live on entities).
        if !line.ends_with(':') {
            lines.push(line);
        }
    }
    lines
}
