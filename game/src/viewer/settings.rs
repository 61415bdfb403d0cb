//! The view settings: how the scene is shown (shading, Blinn–Phong, which lights, the
//! comparison, the help), and how each is put into the World.

use anyhow::Result;
use bevy_ecs::prelude::{Component, Entity, With, World};
use engine::lighting::ShadingMode;
use engine::render::Renderer;
use engine::scene::{
    Camera, LightComponentVisitor, LightDisabled, LightSource, Material, Shading, SpecularModel,
    for_each_light_component,
};

use super::present::Compare;

/// How the scene is shown: commands change it, each frame reads it.
pub struct ViewSettings {
    pub shading: Shading,
    pub blinn: bool,
    /// None: all lights; Some(i): only light i.
    pub solo: Option<usize>,
    pub compare: Compare,
    pub help: bool,
    /// None: each light's own shadow switch; Some(on): every light's.
    pub shadows: Option<bool>,
}

impl ViewSettings {
    /// The scene's own shading (its render camera's), everything else off.
    pub fn from_world(world: &mut World) -> Self {
        let mut cameras = world.query::<(Entity, &Camera)>();
        let shading = engine::systems::render_camera(cameras.iter(world))
            .and_then(|e| world.get::<Camera>(e))
            .map_or(Shading::default(), |c| c.shading);
        Self {
            shading,
            blinn: false,
            solo: None,
            compare: Compare::Off,
            help: false,
            shadows: None,
        }
    }

    /// The scene's own shadows, then shadows from every light, then from none.
    pub fn cycle_shadows(&mut self, world: &mut World) {
        self.shadows = match self.shadows {
            None => Some(true),
            Some(true) => Some(false),
            Some(false) => None,
        };
        apply_shadow_switch(world, self.shadows);
    }

    /// What the overlay says of the shadows.
    pub fn shadows_label(&self) -> &'static str {
        match self.shadows {
            None => "as the scene has them",
            Some(true) => "from every light",
            Some(false) => "off",
        }
    }

    pub fn toggle_blinn(&mut self, world: &mut World) {
        self.blinn = !self.blinn;
        apply_blinn(world, self.blinn);
    }

    /// All lights, then each alone, then all again.
    pub fn cycle_lights(&mut self, world: &mut World) {
        let lights = light_entities(world);
        self.solo = match self.solo {
            None if !lights.is_empty() => Some(0),
            Some(i) if i + 1 < lights.len() => Some(i + 1),
            _ => None,
        };
        apply_solo(world, self.solo);
    }

    pub fn cycle_compare(&mut self) {
        self.compare = match self.compare {
            Compare::Off => Compare::Split,
            Compare::Split => Compare::HeatMap,
            Compare::HeatMap => Compare::Off,
        }
    }

    /// Puts the settings into a freshly loaded World: the shading and Blinn–Phong carry
    /// over, the light solo starts again from all lights.
    pub fn reloaded(&mut self, renderer: &mut Renderer, world: &mut World) {
        if let Err(error) = set_shading(renderer, world, self.shading) {
            tracing::warn!("reload: keeping the scene's own shading: {error:#}");
        }
        apply_blinn(world, self.blinn);
        apply_shadow_switch(world, self.shadows);
        self.solo = None;
    }

    /// The shading of the frame shown and, when comparing, of the second frame.
    pub fn passes(&self) -> (Shading, Option<Shading>) {
        match self.compare {
            Compare::Off => (self.shading, None),
            _ => (
                Shading::Fixed(ShadingMode::Phong),
                Some(Shading::Fixed(ShadingMode::Gouraud)),
            ),
        }
    }

    /// What the frame-time summary at exit files a frame under.
    pub fn label(&self) -> String {
        match self.compare {
            Compare::Off => self.shading.name().to_string(),
            Compare::Split => "split".into(),
            Compare::HeatMap => "heat map".into(),
        }
    }
}

/// Sets every camera's shading; auto's costs are measured (once per adapter) before its
/// first frame.
pub fn set_shading(renderer: &mut Renderer, world: &mut World, shading: Shading) -> Result<()> {
    crate::setup::apply_shading(world, shading);
    crate::setup::calibrate_if_auto(renderer, world)
}

/// The lights in a stable order (by entity), the order the solo counts in.
fn light_entities(world: &mut World) -> Vec<Entity> {
    struct Collect<'w> {
        world: &'w mut World,
        out: Vec<Entity>,
    }
    impl LightComponentVisitor for Collect<'_> {
        fn visit<L: LightSource>(&mut self) {
            let mut lights = self.world.query_filtered::<Entity, With<L>>();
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

fn apply_shadow_switch(world: &mut World, force: Option<bool>) {
    let mut settings = world.get_resource_or_init::<engine::scene::ShadowSettings>();
    if settings.force != force {
        settings.force = force;
    }
}

fn apply_blinn(world: &mut World, on: bool) {
    /// The material's own model, to go back to.
    #[derive(Component)]
    struct OriginalSpecular(SpecularModel);
    let entities: Vec<(Entity, Material, Option<SpecularModel>)> = world
        .query::<(Entity, &Material, Option<&OriginalSpecular>)>()
        .iter(world)
        .map(|(e, m, o)| (e, *m, o.map(|o| o.0)))
        .collect();
    for (e, mut m, original) in entities {
        let original = original.unwrap_or(m.specular);
        m.specular = if on {
            SpecularModel::BlinnPhong
        } else {
            original
        };
        world.entity_mut(e).insert((m, OriginalSpecular(original)));
    }
}

fn apply_solo(world: &mut World, solo: Option<usize>) {
    for (i, e) in light_entities(world).into_iter().enumerate() {
        if solo.is_none_or(|s| s == i) {
            world.entity_mut(e).remove::<LightDisabled>();
        } else {
            world.entity_mut(e).insert(LightDisabled);
        }
    }
}
