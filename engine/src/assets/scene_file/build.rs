//! Building a World from a parsed scene file: references between its parts (parents,
//! materials, meshes, textures, files on disk) checked and placed where the name is written,
//! what the file asks for counted against the limits, then the entities spawned.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use bevy_ecs::prelude::*;

use crate::assets::files;
use crate::assets::textures::opaque_texture;
use crate::assets::{AssetError, did_you_mean};
use crate::limits::{self, Budget};
use crate::scene::{
    AddressMode, AmbientLight, Camera, ClearColour, DirectionalLight, LightComponentVisitor,
    LightCulling, LightDisabled, LightShadowQuality, LightSource, Material, Mesh, MeshHandle,
    MeshStore, Name, NotShadowCaster, NotShadowReceiver, PointLight, Projection, Shading,
    ShadingOverride, ShadowQuality, ShadowSettings, SpotLight, Texture, TextureHandle,
    TextureStore, WarnLight, for_each_light_component, new_world,
};

use super::schema::*;
use crate::assets::scene_file::places::{line_column, place_of};

/// Which World entity each of the file's entities became, by its name: what an edit of
/// "lamp" changes (a glTF model's imported entities may repeat a file entity's name).
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct FileEntities(pub HashMap<String, Entity>);

pub(super) struct Builder<'a> {
    pub(super) source: &'a str,
    pub(super) file: &'a Path,
    pub(super) base: PathBuf,
    pub(super) scene: &'a SceneFile,
    /// What the scene has asked for so far, against the limits.
    pub(super) budget: std::cell::Cell<Budget>,
}

impl Builder<'_> {
    /// The player a model's `animation` asks for: its clips found by name or number on the
    /// model's entity `owner` (an error names the clip written and lists the clips there are).
    fn animation_player(
        &self,
        world: &World,
        owner: Entity,
        def: &AnimationDef,
    ) -> Result<crate::scene::AnimationPlayer, AssetError> {
        let Some(clips) = world.get::<crate::scene::AnimationClips>(owner) else {
            return Err(self.error(
                "clip",
                &def.clip,
                format!(
                    "animation: the model has no animation clips, so \"{}\" cannot play",
                    def.clip
                ),
            ));
        };
        let find = |name: &str| {
            clips.find(name).ok_or_else(|| {
                let names: Vec<String> = clips.clips.iter().map(|c| format!("\"{}\"", c.name)).collect();
                self.error(
                    "clip",
                    name,
                    format!(
                        "animation: the model has no clip \"{name}\"; its clips are {} (or their numbers from 0)",
                        names.join(", ")
                    ),
                )
            })
        };
        let blend = match &def.blend {
            Some(b) => Some(crate::scene::Blend {
                clip: find(&b.clip)?,
                start: b.start.map_or(0.0, |t| t.0),
                weight: b.weight.0 as f64,
                fade: b.fade.map(|f| crate::scene::Fade {
                    seconds: f.0,
                    from_clock: 0.0,
                }),
            }),
            None => None,
        };
        Ok(crate::scene::AnimationPlayer {
            clip: find(&def.clip)?,
            start: def.start.map_or(0.0, |t| t.0),
            clock: 0.0,
            speed: def.speed.map_or(1.0, |s| s.0),
            mode: def.mode.map_or(crate::scene::LoopMode::Loop, Into::into),
            playing: def.playing.unwrap_or(true),
            blend,
        })
    }

    fn error(&self, key: &str, name: &str, message: String) -> AssetError {
        AssetError::invalid(self.file, place_of(self.source, key, name), message)
    }

    fn unknown<'k>(
        &self,
        key: &str,
        kind: &str,
        name: &str,
        known: impl Iterator<Item = &'k String>,
    ) -> AssetError {
        let known: Vec<&str> = known.map(|s| s.as_str()).collect();
        let hint = did_you_mean(name, known.iter().copied())
            .map_or(String::new(), |h| format!(" (did you mean \"{h}\"?)"));
        self.error(key, name, format!("no {kind} named \"{name}\"{hint}"))
    }

    fn resolve(&self, relative: &str) -> PathBuf {
        self.base.join(relative)
    }

    /// Spends from the scene's budget; the error says which limit.
    fn spend(&self, f: impl FnOnce(&mut Budget) -> Result<(), String>) -> Result<(), String> {
        let mut budget = self.budget.get();
        f(&mut budget)?;
        self.budget.set(budget);
        Ok(())
    }

    /// A texture file: a regular file of at most [`limits::MAX_IMAGE_FILE_BYTES`], its size
    /// checked from its header (and against the scene's texture budget) before decoding.
    fn texture(&self, path: &Path, address: AddressMode) -> Result<Texture, String> {
        let bytes = files::read_capped(path, limits::MAX_IMAGE_FILE_BYTES)?;
        let (w, h) =
            Texture::encoded_dimensions(&bytes).map_err(|e| format!("{}: {e}", path.display()))?;
        self.spend(|b| b.add_texture(w, h))
            .map_err(|e| format!("{}: {e}", path.display()))?;
        Texture::from_encoded(&bytes, path.display().to_string(), address)
    }

    pub(super) fn build(&self) -> Result<World, AssetError> {
        let scene = self.scene;
        self.check_hierarchy()?;
        let mut world = new_world();
        world.insert_resource(AmbientLight(light_colour(scene.ambient)));
        world.insert_resource(ClearColour(coefficients(scene.settings.clear_colour)));
        world.insert_resource(LightCulling(scene.settings.light_culling));
        // A refused setting, placed at its key (`shadows: (`: a light's is `shadows: true`).
        let settings_error = |key: &str, e: String| {
            let at = self.source.find(key).unwrap_or(0);
            let (line, column) = line_column(self.source, at);
            AssetError::invalid(
                self.file,
                format!("{line}:{column}"),
                format!("settings: {e}"),
            )
        };
        let shadow_quality = scene
            .settings
            .shadows
            .over(ShadowQuality::default())
            .map_err(|e| settings_error("shadows: (", e))?;
        world.insert_resource(ShadowSettings {
            quality: shadow_quality,
            force: None,
        });
        if let Some(samples) = scene.settings.msaa {
            let msaa = crate::scene::Msaa::new(samples).map_err(|e| settings_error("msaa:", e))?;
            world.insert_resource(msaa);
        }
        let optics = scene.settings.optics.settings();
        world.insert_resource(optics);
        // Auto shading, where the settings ask for it, is every camera's setting.
        let auto = scene
            .settings
            .auto_shading
            .map(|Unit(budget)| Shading::Auto {
                budget: budget as f64,
            });

        let mut textures = HashMap::new();
        for (name, def) in &scene.textures {
            let path = self.resolve(&def.path);
            let address = def.address;
            let texture = self
                .texture(&path, address)
                .map_err(|e| self.error("path", &def.path, format!("texture \"{name}\": {e}")))?;
            textures.insert(
                name.clone(),
                world.resource_mut::<TextureStore>().add(texture),
            );
        }
        let mut materials = HashMap::new();
        let mut opaque_copies = HashMap::new();
        for (name, def) in &scene.materials {
            let mut material = self.material(def, &textures)?;
            if optics.energy_conservation {
                material.check_energy().map_err(|e| {
                    AssetError::invalid(
                        self.file,
                        key_place(self.source, name),
                        format!("material \"{name}\": {e}"),
                    )
                })?;
            }
            opaque_texture(&mut world, &mut material, &mut opaque_copies);
            materials.insert(name.clone(), material);
        }
        let mut meshes: HashMap<String, MeshHandle> = HashMap::new();
        for (name, def) in &scene.meshes {
            let too_big = |e: String| {
                AssetError::invalid(
                    self.file,
                    key_place(self.source, name),
                    format!("mesh \"{name}\": {e}"),
                )
            };
            let mesh = match def {
                MeshDef::Plane { size, subdivisions } => {
                    let (v, t) = Mesh::plane_size(subdivisions.0);
                    self.spend(|b| b.add_mesh(v, t)).map_err(too_big)?;
                    Mesh::plane(size.0, subdivisions.0)
                }
                MeshDef::Cube { size } => {
                    self.spend(|b| b.add_mesh(24, 12)).map_err(too_big)?;
                    Mesh::cube(size.0)
                }
                MeshDef::Sphere {
                    radius,
                    sectors,
                    stacks,
                } => {
                    let (v, t) = Mesh::uv_sphere_size(sectors.0, stacks.0);
                    self.spend(|b| b.add_mesh(v, t)).map_err(too_big)?;
                    Mesh::uv_sphere(radius.0, sectors.0, stacks.0)
                }
                MeshDef::Gltf { path, mesh } => {
                    let file = self.resolve(path);
                    files::check_regular_file(&file, limits::MAX_GLTF_FILE_BYTES).map_err(|e| {
                        self.error("path", path, format!("mesh \"{name}\": glTF file {e}"))
                    })?;
                    let mut budget = self.budget.get();
                    let mesh = crate::assets::gltf::load_mesh_limited(
                        &file,
                        mesh.as_deref(),
                        &mut budget,
                    )?;
                    self.budget.set(budget);
                    mesh
                }
            };
            meshes.insert(name.clone(), world.resource_mut::<MeshStore>().add(mesh));
        }
        self.spend(|b| b.add_entities(scene.entities.len() as u64))
            .map_err(|e| AssetError::invalid(self.file, "entities", e))?;

        let mut entities: HashMap<&str, Entity> = HashMap::new();
        for def in &scene.entities {
            let mut entity = world.spawn((Name(def.name.clone()), def.transform.to_transform()));
            let id = entity.id();
            if let Some(mesh) = &def.mesh {
                let handle = *meshes
                    .get(mesh)
                    .ok_or_else(|| self.unknown("mesh", "mesh", mesh, scene.meshes.keys()))?;
                let material = match &def.material {
                    Some(m) => *materials.get(m).ok_or_else(|| {
                        self.unknown("material", "material", m, scene.materials.keys())
                    })?,
                    None => Material::default(),
                };
                entity.insert((handle, material));
            } else if let Some(m) = &def.material
                && def.model.is_none()
            {
                return Err(self.error(
                    "material",
                    m,
                    format!("entity \"{}\" has a material but no mesh", def.name),
                ));
            }
            if let Some(shading) = def.shading {
                entity.insert(ShadingOverride(shading));
            }
            // On a drawable; a model's switches go to its objects (`mark_imported`).
            if def.mesh.is_some() && !def.casts_shadows {
                entity.insert(NotShadowCaster);
            }
            if def.mesh.is_some() && !def.receives_shadows {
                entity.insert(NotShadowReceiver);
            }
            if let Some(light) = &def.light {
                insert_light(&mut entity, light, shadow_quality).map_err(|e| {
                    self.error("name", &def.name, format!("light of \"{}\": {e}", def.name))
                })?;
            }
            if let Some(camera) = &def.camera {
                entity.insert(Camera {
                    projection: match camera.projection {
                        ProjectionDef::Perspective {
                            fov_y_degrees,
                            near,
                            far,
                        } => Projection::Perspective {
                            fov_y: fov_y_degrees.0.to_radians(),
                            near: near.0,
                            far: far.map(|f| f.0),
                        },
                        ProjectionDef::Orthographic { height, near, far } => {
                            Projection::Orthographic {
                                height: height.0,
                                near: near.0,
                                far: far.0,
                            }
                        }
                    },
                    shading: auto.unwrap_or(Shading::Fixed(
                        camera.shading.unwrap_or(scene.settings.shading),
                    )),
                    active: camera.active,
                    order: 0,
                });
                let projection = world.get::<Camera>(id).expect("just inserted").projection;
                crate::scene::check_projection(&projection).map_err(|e| {
                    self.error("name", &def.name, format!("camera \"{}\": {e}", def.name))
                })?;
            }
            entities.insert(&def.name, id);
            if let Some(model) = &def.model {
                let file = self.resolve(&model.path);
                files::check_regular_file(&file, limits::MAX_GLTF_FILE_BYTES).map_err(|e| {
                    self.error("path", &model.path, format!("model: glTF file {e}"))
                })?;
                let material = match &model.material {
                    Some(m) => Some(*materials.get(m).ok_or_else(|| {
                        self.unknown("material", "material", m, scene.materials.keys())
                    })?),
                    None => None,
                };
                let mut budget = self.budget.get();
                let before: HashSet<Entity> = world.iter_entities().map(|e| e.id()).collect();
                crate::assets::gltf::import_limited(
                    &mut world,
                    &file,
                    Some(id),
                    material,
                    &mut budget,
                )?;
                self.budget.set(budget);
                let imported: Vec<Entity> = world
                    .iter_entities()
                    .map(|e| e.id())
                    .filter(|e| !before.contains(e))
                    .collect();
                mark_imported(
                    &mut world,
                    &imported,
                    scene.settings.gltf_light_shadows,
                    def,
                );
                if let Some(animation) = &model.animation {
                    let player = self.animation_player(&world, id, animation)?;
                    world.entity_mut(id).insert(player);
                }
            }
        }
        world.insert_resource(FileEntities(
            entities
                .iter()
                .map(|(name, e)| (name.to_string(), *e))
                .collect(),
        ));
        for def in &scene.entities {
            if let Some(parent) = &def.parent {
                let parent = entities[parent.as_str()];
                world
                    .entity_mut(entities[def.name.as_str()])
                    .insert(ChildOf(parent));
            }
        }
        if let Some(specular) = scene.settings.specular {
            let mut query = world.query::<&mut Material>();
            for mut m in query.iter_mut(&mut world) {
                m.specular = specular;
            }
        }
        Ok(world)
    }

    fn material(
        &self,
        def: &MaterialDef,
        textures: &HashMap<String, TextureHandle>,
    ) -> Result<Material, AssetError> {
        Ok(match def {
            MaterialDef::Matte(c) => Material::matte(coefficients(*c)),
            MaterialDef::Glossy(c) => Material::glossy(coefficients(*c)),
            MaterialDef::MirrorLike(c) => Material::mirror_like(coefficients(*c)),
            MaterialDef::Transparent { colour, opacity } => {
                Material::transparent(coefficients(*colour), opacity.0)
            }
            MaterialDef::Phong(phong) => {
                let texture = match &phong.texture {
                    Some(t) => Some(*textures.get(t).ok_or_else(|| {
                        self.unknown("texture", "texture", t, self.scene.textures.keys())
                    })?),
                    None => None,
                };
                let mut material = Material {
                    texture,
                    ..Material::BASE
                };
                phong.set_coefficients(&mut material);
                material
            }
        })
    }

    /// Unique names, parents that exist, no cycles, at most [`limits::MAX_HIERARCHY_DEPTH`]
    /// levels. Linear in the number of entities: each entity's depth is found once, walking up
    /// only to the first ancestor whose depth is known (100 000 entities in one chain: one
    /// walk).
    fn check_hierarchy(&self) -> Result<(), AssetError> {
        let entities = &self.scene.entities;
        let mut index: HashMap<&str, usize> = HashMap::with_capacity(entities.len());
        for (i, e) in entities.iter().enumerate() {
            if index.insert(e.name.as_str(), i).is_some() {
                return Err(self.error(
                    "name",
                    &e.name,
                    format!("two entities are named \"{}\"", e.name),
                ));
            }
        }
        let mut parent = Vec::with_capacity(entities.len());
        for e in entities {
            parent.push(match &e.parent {
                None => None,
                Some(p) => match index.get(p.as_str()) {
                    Some(&i) => Some(i),
                    None => {
                        let known = entities.iter().map(|e| &e.name);
                        return Err(self
                            .unknown("parent", "entity", p, known)
                            .with_context(&format!("parent of \"{}\"", e.name)));
                    }
                },
            });
        }
        // 0: not yet known; u64::MAX: on the walk now; else the depth (a root is 1).
        const ON_WALK: u64 = u64::MAX;
        let mut depth = vec![0u64; entities.len()];
        let mut walk: Vec<usize> = Vec::new();
        for start in 0..entities.len() {
            if depth[start] != 0 {
                continue;
            }
            walk.clear();
            let mut current = start;
            let base = loop {
                if depth[current] == ON_WALK {
                    let mut names: Vec<&str> =
                        walk.iter().map(|&w| entities[w].name.as_str()).collect();
                    names.push(entities[current].name.as_str());
                    if names.len() > 12 {
                        let tail = names.len() - 5;
                        names = [&names[..5], &["…"][..], &names[tail..]].concat();
                    }
                    // Placed where the repeated entity is written as a parent.
                    let repeated = entities[current].name.as_str();
                    return Err(self.error(
                        "parent",
                        repeated,
                        format!("the hierarchy has a cycle: {}", names.join(" → ")),
                    ));
                }
                if depth[current] != 0 {
                    break depth[current];
                }
                depth[current] = ON_WALK;
                walk.push(current);
                match parent[current] {
                    Some(p) => current = p,
                    None => break 0,
                }
            };
            for (k, &w) in walk.iter().rev().enumerate() {
                depth[w] = base + k as u64 + 1;
            }
            if let Some(&deepest) = walk.first()
                && depth[deepest] > limits::MAX_HIERARCHY_DEPTH
            {
                let name = &entities[deepest].name;
                return Err(self.error(
                    "name",
                    name,
                    format!(
                        "entity \"{name}\" is {} levels deep in the hierarchy; the limit is {}",
                        depth[deepest],
                        limits::MAX_HIERARCHY_DEPTH
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// Where the map key `"name":` is written, as "line:column" (the start of the file when not).
fn key_place(source: &str, name: &str) -> String {
    let quoted = format!("\"{name}\"");
    let mut search = 0;
    while let Some(found) = source[search..].find(&quoted) {
        let at = search + found;
        if source[at + quoted.len()..].trim_start().starts_with(':') {
            let (l, c) = line_column(source, at);
            return format!("{l}:{c}");
        }
        search = at + quoted.len();
    }
    "1:1".to_string()
}

trait WithContext {
    fn with_context(self, context: &str) -> Self;
}

impl WithContext for AssetError {
    fn with_context(self, context: &str) -> Self {
        match self {
            AssetError::Invalid {
                file,
                place,
                message,
            } => AssetError::Invalid {
                file,
                place,
                message: format!("{context}: {message}"),
            },
            other => other,
        }
    }
}

/// What a model's entities take from the scene file: its lights cast shadows when the
/// settings say glTF lights do (glTF has no such switch), and its objects take the
/// entity's casts/receives switches.
fn mark_imported(world: &mut World, imported: &[Entity], gltf_shadows: bool, def: &EntityDef) {
    struct SwitchOn<'a> {
        world: &'a mut World,
        imported: &'a [Entity],
    }
    impl LightComponentVisitor for SwitchOn<'_> {
        fn visit<L: LightSource>(&mut self) {
            for &e in self.imported {
                if let Some(mut light) = self.world.get_mut::<L>(e) {
                    *light.shadows_mut() = true;
                }
            }
        }
    }
    if gltf_shadows {
        for_each_light_component(&mut SwitchOn { world, imported });
    }
    for &e in imported {
        if world.get::<MeshHandle>(e).is_some() {
            if !def.casts_shadows {
                world.entity_mut(e).insert(NotShadowCaster);
            }
            if !def.receives_shadows {
                world.entity_mut(e).insert(NotShadowReceiver);
            }
        }
    }
}

/// Inserts the light `light` describes (replacing one of the same kind); shared by the
/// loader and by edits, so that an edited light is the light its saved file loads as.
pub(crate) fn insert_light(
    entity: &mut EntityWorldMut,
    light: &LightDef,
    scene_quality: ShadowQuality,
) -> Result<(), String> {
    let common = &light.common;
    let (colour, intensity, shadows) = (
        light_colour(common.colour),
        common.intensity.0,
        common.shadows,
    );
    crate::scene::check_light_power(colour, intensity)?;
    match &light.kind {
        LightKindDef::Point { falloff } => {
            entity.insert(PointLight {
                colour,
                intensity,
                attenuation: falloff.attenuation.0,
                range: falloff.range.map(|r| r.0),
                shadows,
            });
        }
        LightKindDef::Directional => {
            entity.insert(DirectionalLight {
                colour,
                intensity,
                shadows,
            });
        }
        LightKindDef::Spot {
            falloff,
            cone_degrees,
            exponent,
        } => {
            entity.insert(SpotLight {
                colour,
                intensity,
                attenuation: falloff.attenuation.0,
                range: falloff.range.map(|r| r.0),
                cone_half_angle: cone_degrees.0.to_radians(),
                exponent: exponent.map_or(SpotLight::default().exponent, |e| e.0),
                shadows,
            });
        }
        LightKindDef::Warn {
            falloff,
            concentration,
            flaps,
            cone_degrees,
        } => {
            entity.insert(WarnLight {
                colour,
                intensity,
                attenuation: falloff.attenuation.0,
                range: falloff.range.map(|r| r.0),
                concentration: concentration.0,
                flaps: flaps.to_flaps(),
                cone_half_angle: cone_degrees.map(|c| c.0.to_radians()),
                shadows,
            });
        }
    }
    if let Some(quality) = &common.shadow {
        entity.insert(LightShadowQuality(quality.over(scene_quality)?));
    }
    if common.enabled {
        entity.remove::<LightDisabled>();
    } else {
        entity.insert(LightDisabled);
    }
    Ok(())
}
