//! The importer: a glTF file's default scene spawned into the World, node by node, with its
//! meshes (each read once however many nodes use it), materials mapped to Phong, textures,
//! KHR_lights_punctual lights and cameras. What cannot be carried over is reported.

use std::collections::HashMap;
use std::sync::Arc;

use bevy_ecs::prelude::*;
use glam::{DAffine3, DQuat, Mat4, Vec3};

use super::checks;
use super::source::{Source, as_written, invalid};
use crate::assets::AssetError;
use crate::limits::{self, Budget};
use crate::scene::{
    AddressMode, AnimationClips, AnimationPlayer, Attenuation, Camera, Deform, DeformData,
    DirectionalLight, Material, MeshHandle, MeshStore, MorphWeights, Name, PointLight, Projection,
    SkinBinding, SpecularModel, SpotLight, Texture, TextureHandle, TextureStore, Transform,
};

/// What an import could not carry over.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct ImportReport {
    pub entities: usize,
    pub warnings: Vec<String>,
    /// Per clip: its name, duration in seconds and channel count.
    pub clips: Vec<(String, f64, usize)>,
    /// Per skin: its joints and the most joints moving one vertex of the meshes it skins.
    pub skins: Vec<(usize, usize)>,
    /// Deformed primitives with morph targets: the target count of each.
    pub morph_targets: Vec<usize>,
}

pub(super) struct Importer<'a> {
    pub(super) source: &'a Source,
    pub(super) report: ImportReport,
    /// glTF material index → engine material, converted once.
    pub(super) materials: Vec<Option<Material>>,
    /// (mesh, primitive) → the engine mesh, read once however many nodes use it.
    pub(super) meshes: HashMap<(usize, usize), MeshHandle>,
    /// Textures with their alpha made opaque, for OPAQUE materials.
    pub(super) opaque_copies: HashMap<TextureHandle, TextureHandle>,
    pub(super) budget: &'a mut Budget,
    pub(super) motion: Motion,
}

/// What the importer gathers for skins and animation while it spawns the nodes.
#[derive(Default)]
pub(super) struct Motion {
    /// Per glTF node, the entity spawned for it first, and how often it was spawned.
    nodes: Vec<(Option<Entity>, u32)>,
    /// (mesh, primitive, skin) → the primitive's deform data (`None`: it has none).
    deform: HashMap<(usize, usize, Option<usize>), Option<Arc<DeformData>>>,
    /// Skin index → its joints (node indices) and inverse bind matrices.
    skins: HashMap<usize, (Vec<usize>, Arc<[DAffine3]>)>,
    /// Deformed entities whose skin is resolved once every node is spawned.
    pending_skins: Vec<(Entity, usize)>,
}

impl Importer<'_> {
    fn warn(&mut self, message: String) {
        if !self.report.warnings.contains(&message) {
            self.report.warnings.push(message);
        }
    }

    pub(super) fn import(
        &mut self,
        world: &mut World,
        parent: Option<Entity>,
        material_override: Option<Material>,
    ) -> Result<(), AssetError> {
        let document = &self.source.document;
        for extension in document.extensions_used() {
            if extension != "KHR_lights_punctual" {
                self.warn(format!(
                    "extension {extension} is not supported and was ignored"
                ));
            }
        }
        self.materials = vec![None; document.materials().len()];
        let scene = document
            .default_scene()
            .or_else(|| document.scenes().next());
        let Some(scene) = scene else {
            return Err(invalid(
                &self.source.file,
                "scenes",
                "the file has no scene",
            ));
        };
        let roots: Vec<usize> = scene.nodes().map(|n| n.index()).collect();
        let root_json = document.as_json();
        let (entities, _depth) = checks::check_node_graph(root_json, &roots)
            .map_err(|(place, message)| invalid(&self.source.file, place, message))?;
        let animated = document.animations().next().is_some();
        self.budget
            .add_entities(entities + u64::from(animated && parent.is_none()))
            .map_err(|e| invalid(&self.source.file, "nodes", e))?;
        self.motion.nodes = vec![(None, 0); document.nodes().len()];
        // The clips play on the model's own entity: the one it is placed under, or a root
        // made for it.
        let parent = match (parent, animated) {
            (None, true) => {
                let stem = self
                    .source
                    .file
                    .file_stem()
                    .map_or_else(|| "model".to_string(), |s| s.to_string_lossy().into_owned());
                self.report.entities += 1;
                Some(world.spawn((Name(stem), Transform::IDENTITY)).id())
            }
            _ => parent,
        };
        // The graph is acyclic and its spawn count within the limit: a plain walk terminates.
        let mut stack: Vec<(gltf::Node, Option<Entity>)> =
            scene.nodes().map(|n| (n, parent)).collect();
        while let Some((node, parent)) = stack.pop() {
            let entity = self.spawn_node(world, &node, parent, material_override)?;
            let slot = &mut self.motion.nodes[node.index()];
            slot.0.get_or_insert(entity);
            slot.1 += 1;
            stack.extend(node.children().map(|c| (c, Some(entity))));
        }
        self.resolve_skins(world)?;
        self.report.skins = self.skin_summary();
        if animated && let Some(owner) = parent {
            self.insert_clips(world, owner)?;
        }
        Ok(())
    }

    /// The entity spawned for node `n` (the first, where a node is reached by several paths:
    /// a warning says so), or an error naming `place`.
    fn node_entity(&mut self, n: usize, place: &str, role: &str) -> Result<Entity, AssetError> {
        match self.motion.nodes.get(n).copied() {
            Some((Some(e), count)) => {
                if count > 1 {
                    self.warn(format!(
                        "{place}: nodes[{n}] is spawned {count} times; as {role} it drives the first"
                    ));
                }
                Ok(e)
            }
            _ => Err(invalid(
                &self.source.file,
                place,
                format!("{role} nodes[{n}] is not in the scene that was imported"),
            )),
        }
    }

    /// Per skin read, in file order: its joints and the most joints moving one vertex.
    fn skin_summary(&self) -> Vec<(usize, usize)> {
        let mut skins: Vec<(usize, usize)> = self
            .motion
            .skins
            .iter()
            .map(|(&s, (joints, _))| (s, joints.len()))
            .collect();
        skins.sort();
        skins
            .into_iter()
            .map(|(s, joints)| {
                let influences = self
                    .motion
                    .deform
                    .iter()
                    .filter(|(key, _)| key.2 == Some(s))
                    .filter_map(|(_, data)| data.as_ref())
                    .flat_map(|d| {
                        d.weights
                            .iter()
                            .map(|w| w.iter().filter(|&&w| w > 0.0).count())
                    })
                    .max()
                    .unwrap_or(0);
                (joints, influences)
            })
            .collect()
    }

    /// Gives each skinned entity its joints' entities.
    fn resolve_skins(&mut self, world: &mut World) -> Result<(), AssetError> {
        for (entity, skin) in std::mem::take(&mut self.motion.pending_skins) {
            let (joints, inverse_bind) = self.motion.skins[&skin].clone();
            let mut entities = Vec::with_capacity(joints.len());
            for (k, &n) in joints.iter().enumerate() {
                entities.push(self.node_entity(
                    n,
                    &format!("skins[{skin}].joints[{k}]"),
                    "joint",
                )?);
            }
            if let Some(mut deform) = world.get_mut::<Deform>(entity) {
                deform.skin = Some(SkinBinding {
                    joints: entities,
                    inverse_bind,
                });
            }
        }
        Ok(())
    }

    /// The file's clips on `owner`, with a player on the first clip.
    fn insert_clips(&mut self, world: &mut World, owner: Entity) -> Result<(), AssetError> {
        let mut warnings = Vec::new();
        let clips = self.source.clips(&mut warnings)?;
        for w in warnings {
            self.warn(w);
        }
        let document = &self.source.document;
        let mut targets = Vec::with_capacity(self.motion.nodes.len());
        let mut rest = Vec::with_capacity(self.motion.nodes.len());
        let mut rest_weights = Vec::with_capacity(self.motion.nodes.len());
        for node in document.nodes() {
            let entity = self.motion.nodes[node.index()].0;
            targets.push(entity.unwrap_or(Entity::PLACEHOLDER));
            rest.push(local_transform(&node));
            rest_weights.push(
                entity
                    .and_then(|e| world.get::<MorphWeights>(e))
                    .map(|w| w.0.clone()),
            );
        }
        for clip in &clips {
            for channel in &clip.channels {
                let n = channel.target;
                if self.motion.nodes[n].0.is_none() {
                    self.warn(format!(
                        "{}: a channel animates nodes[{n}], which is not in the imported scene",
                        clip.name
                    ));
                } else if self.motion.nodes[n].1 > 1 {
                    self.node_entity(n, &clip.name, "an animated target")?;
                }
            }
        }
        self.report.clips = clips
            .iter()
            .map(|c| (c.name.clone(), c.duration, c.channels.len()))
            .collect();
        world.entity_mut(owner).insert((
            AnimationClips {
                clips: clips.into(),
                targets,
                rest,
                rest_weights,
            },
            AnimationPlayer::default(),
        ));
        Ok(())
    }

    fn spawn_node(
        &mut self,
        world: &mut World,
        node: &gltf::Node,
        parent: Option<Entity>,
        material_override: Option<Material>,
    ) -> Result<Entity, AssetError> {
        let place = format!("nodes[{}]", node.index());
        let transform = local_transform(node);
        if !transform.is_finite() {
            return Err(invalid(
                &self.source.file,
                place,
                "its transform is not finite",
            ));
        }
        // A factor of exactly 0 hides a node (a common use); one outside the scene format's
        // range otherwise, like (1e-30, 1, 1e30), drew nothing on the GPU while the reference
        // showed it.
        let scale = transform.scale.to_array();
        if let Some(bad) = scale
            .iter()
            .find(|s| **s != 0.0 && !limits::is_scale_factor(**s))
        {
            return Err(invalid(
                &self.source.file,
                place,
                format!(
                    "its scale ({}) has a factor of {}: the magnitude of each must be 0 or in \
                     [1e-9, 1e9]",
                    scale.map(|s| crate::scene::written32(s as f32)).join(", "),
                    crate::scene::written32(*bad as f32)
                ),
            ));
        }
        let name = node
            .name()
            .map_or_else(|| format!("node {}", node.index()), str::to_string);
        let mut entity = world.spawn((Name(name), transform));
        if let Some(parent) = parent {
            entity.insert(ChildOf(parent));
        }
        let id = entity.id();
        self.report.entities += 1;
        if let Some(light) = node.light() {
            self.insert_light(world, id, &light).map_err(|e| {
                invalid(
                    &self.source.file,
                    checks::light_place(light.index()),
                    format!("(the light of nodes[{}]) {e}", node.index()),
                )
            })?;
        }
        if let Some(camera) = node.camera() {
            let projection = match camera.projection() {
                gltf::camera::Projection::Perspective(p) => Projection::Perspective {
                    fov_y: p.yfov() as f64,
                    near: p.znear() as f64,
                    far: p.zfar().map(|f| f as f64),
                },
                gltf::camera::Projection::Orthographic(o) => Projection::Orthographic {
                    height: 2.0 * o.ymag() as f64,
                    near: o.znear() as f64,
                    far: o.zfar() as f64,
                },
            };
            crate::scene::check_projection(&projection).map_err(|e| {
                invalid(
                    &self.source.file,
                    format!("cameras[{}]", camera.index()),
                    format!("(the camera of nodes[{}]) {e}", node.index()),
                )
            })?;
            let active = !world.query::<&Camera>().iter(world).any(|c| c.active);
            world.entity_mut(id).insert(Camera {
                projection,
                active,
                ..Default::default()
            });
        }
        if let Some(mesh) = node.mesh() {
            let targets = mesh
                .primitives()
                .map(|p| p.morph_targets().len())
                .max()
                .unwrap_or(0);
            if targets > 0 {
                let defaults = node.weights().or(mesh.weights()).unwrap_or(&[]);
                let weights = (0..targets)
                    .map(|t| defaults.get(t).copied().unwrap_or(0.0))
                    .collect();
                world.entity_mut(id).insert(MorphWeights(weights));
            }
            let skin = match node.skin() {
                Some(skin) => Some(self.skin(&skin)?),
                None => None,
            };
            for primitive in mesh.primitives() {
                let place = format!("meshes[{}].primitives[{}]", mesh.index(), primitive.index());
                if primitive.mode() != gltf::mesh::Mode::Triangles {
                    self.warn(format!(
                        "{place}: {:?} primitives are not supported and were skipped",
                        primitive.mode()
                    ));
                    continue;
                }
                let key = (mesh.index(), primitive.index());
                let handle = match self.meshes.get(&key) {
                    Some(&handle) => handle,
                    None => {
                        let geometry =
                            self.source
                                .primitive_mesh(&primitive, &place, self.budget)?;
                        let handle = world.resource_mut::<MeshStore>().add(geometry);
                        self.meshes.insert(key, handle);
                        handle
                    }
                };
                let material = match material_override {
                    Some(m) => m,
                    None => self.material(world, &primitive.material())?,
                };
                let deform = self.deform_data(world, &mesh, &primitive, &place, handle, skin)?;
                let spawned = world
                    .spawn((
                        Name(format!(
                            "{} primitive {}",
                            mesh.name().unwrap_or("mesh"),
                            primitive.index()
                        )),
                        Transform::IDENTITY,
                        handle,
                        material,
                        ChildOf(id),
                    ))
                    .id();
                if let Some(data) = deform {
                    // Its own copy of the mesh, which the posing stage rewrites.
                    let bind = world.resource::<MeshStore>().get(handle).cloned();
                    let bind = bind.expect("the handle was just added");
                    self.budget
                        .add_mesh(bind.positions.len() as u64, bind.triangle_count() as u64)
                        .map_err(|e| invalid(&self.source.file, &place, e))?;
                    let posed = world.resource_mut::<MeshStore>().add(bind);
                    let skinned = !data.joints.is_empty();
                    let morphed = !data.morph_positions.is_empty();
                    world.entity_mut(spawned).insert((
                        posed,
                        Deform {
                            bind: handle,
                            data,
                            skin: None,
                            weights_from: morphed.then_some(id),
                            posed_from: None,
                        },
                    ));
                    if let (true, Some(s)) = (skinned, node.skin()) {
                        self.motion.pending_skins.push((spawned, s.index()));
                    }
                }
                self.report.entities += 1;
            }
        }
        Ok(id)
    }

    /// A skin's joints and matrices, read once per skin.
    fn skin(&mut self, skin: &gltf::Skin) -> Result<usize, AssetError> {
        if !self.motion.skins.contains_key(&skin.index()) {
            let (joints, matrices) = self.source.skin(skin)?;
            self.motion
                .skins
                .insert(skin.index(), (joints, matrices.into()));
        }
        Ok(skin.index())
    }

    /// A primitive's skin and morph data, read once per (mesh, primitive, skin).
    fn deform_data(
        &mut self,
        world: &World,
        mesh: &gltf::Mesh,
        primitive: &gltf::Primitive,
        place: &str,
        handle: MeshHandle,
        skin: Option<usize>,
    ) -> Result<Option<Arc<DeformData>>, AssetError> {
        let key = (mesh.index(), primitive.index(), skin);
        if let Some(data) = self.motion.deform.get(&key) {
            return Ok(data.clone());
        }
        let vertices = world
            .resource::<MeshStore>()
            .get(handle)
            .map_or(0, |m| m.positions.len());
        let joint_count = skin.map(|s| self.motion.skins[&s].0.len());
        let mut warnings = Vec::new();
        let data = self.source.deform_data(
            mesh,
            primitive,
            place,
            vertices,
            joint_count,
            &mut warnings,
        )?;
        for w in warnings {
            self.warn(w);
        }
        if let Some(data) = &data
            && !data.morph_positions.is_empty()
        {
            self.report.morph_targets.push(data.morph_positions.len());
        }
        let data = data.map(Arc::new);
        self.motion.deform.insert(key, data.clone());
        Ok(data)
    }

    fn insert_light(
        &mut self,
        world: &mut World,
        id: Entity,
        light: &gltf::khr_lights_punctual::Light,
    ) -> Result<(), String> {
        use gltf::khr_lights_punctual::Kind;
        let colour = Vec3::from_array(light.color());
        let intensity = light.intensity();
        let j = light.index();
        let json = &self.source.json[..];
        let at = |key: &str| format!("extensions.KHR_lights_punctual.lights.{j}.{key}");
        if !(intensity.is_finite() && intensity >= 0.0) {
            return Err(format!(
                "intensity {} must be a finite number ≥ 0 in 32-bit floats",
                as_written(json, &at("intensity"), intensity)
            ));
        }
        for (k, c) in colour.to_array().into_iter().enumerate() {
            if !(c.is_finite() && c >= 0.0) {
                return Err(format!(
                    "color[{k}] = {} must be a finite number ≥ 0 in 32-bit floats",
                    as_written(json, &at(&format!("color.{k}")), c)
                ));
            }
        }
        crate::scene::check_light_power(colour, intensity)?;
        if let Some(range) = light.range()
            && !(range.is_finite() && range > 0.0)
        {
            return Err(format!(
                "range {} must be a finite number > 0 in 32-bit floats",
                as_written(json, &at("range"), range)
            ));
        }
        if let Kind::Spot {
            inner_cone_angle,
            outer_cone_angle,
        } = light.kind()
            && !(inner_cone_angle.is_finite()
                && outer_cone_angle.is_finite()
                && inner_cone_angle >= 0.0
                && outer_cone_angle > 0.0)
        {
            return Err(format!(
                "spot cone angles (inner {}, outer {}) must be finite, inner ≥ 0 and outer > 0",
                as_written(json, &at("spot.innerConeAngle"), inner_cone_angle),
                as_written(json, &at("spot.outerConeAngle"), outer_cone_angle)
            ));
        }
        let inverse_square = Attenuation {
            a0: 0.0,
            a1: 0.0,
            a2: 1.0,
        };
        let range = light.range();
        match light.kind() {
            Kind::Directional => {
                world.entity_mut(id).insert(DirectionalLight {
                    colour,
                    intensity,
                    shadows: false,
                });
            }
            Kind::Point => {
                world.entity_mut(id).insert(PointLight {
                    colour,
                    intensity,
                    attenuation: inverse_square,
                    range,
                    shadows: false,
                });
            }
            Kind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            } => {
                let outer = outer_cone_angle.clamp(1e-3, limits::MAX_CONE_DEGREES.to_radians());
                let (exponent, error) =
                    fit_spot_exponent(inner_cone_angle.min(outer) as f64, outer as f64);
                self.warn(format!(
                    "spot light {}: glTF cone {:.1}°–{:.1}° fitted as cos^{exponent:.2} within {:.1}°; largest fall-off error {error:.3}",
                    light.index(),
                    inner_cone_angle.to_degrees(),
                    outer.to_degrees(),
                    outer.to_degrees()
                ));
                world.entity_mut(id).insert(SpotLight {
                    colour,
                    intensity,
                    attenuation: inverse_square,
                    range,
                    cone_half_angle: outer,
                    exponent: exponent as f32,
                    shadows: false,
                });
            }
        }
        Ok(())
    }

    fn material(
        &mut self,
        world: &mut World,
        material: &gltf::Material,
    ) -> Result<Material, AssetError> {
        let Some(index) = material.index() else {
            return Ok(Material::default()); // glTF's default material
        };
        if let Some(m) = self.materials.get(index).copied().flatten() {
            return Ok(m);
        }
        let pbr = material.pbr_metallic_roughness();
        let [r, g, b, alpha] = pbr.base_color_factor();
        let base = Vec3::new(r, g, b);
        let metallic = pbr.metallic_factor().clamp(0.0, 1.0);
        let roughness = pbr.roughness_factor().clamp(0.0, 1.0);
        let alpha_g = (roughness * roughness).max(1e-4);
        let shininess = (2.0 / (alpha_g * alpha_g) - 2.0).clamp(1.0, 10_000.0);
        let kd = (base * (1.0 - metallic)).clamp(Vec3::ZERO, Vec3::ONE);
        let ks = Vec3::splat(0.04)
            .lerp(base, metallic)
            .clamp(Vec3::ZERO, Vec3::ONE);
        let name = material
            .name()
            .map_or_else(|| format!("material {index}"), str::to_string);
        self.warn(format!(
            "{name}: metallic-roughness PBR approximated by Blinn–Phong (n = {shininess:.0})"
        ));
        if pbr.metallic_roughness_texture().is_some()
            || material.normal_texture().is_some()
            || material.occlusion_texture().is_some()
            || material.emissive_texture().is_some()
        {
            self.warn(format!("{name}: metallic-roughness, normal, occlusion and emissive textures are not supported"));
        }
        if material.emissive_factor() != [0.0; 3] {
            self.warn(format!(
                "{name}: emission is not part of the Phong model and was dropped"
            ));
        }
        let texture = match pbr.base_color_texture() {
            Some(info) => Some(self.texture(world, &info.texture(), &name)?),
            None => None,
        };
        let (opacity, alpha_cutoff) = match material.alpha_mode() {
            gltf::material::AlphaMode::Opaque => (1.0, None),
            gltf::material::AlphaMode::Blend => (alpha.clamp(0.0, 1.0), None),
            gltf::material::AlphaMode::Mask => (
                1.0,
                Some(material.alpha_cutoff().unwrap_or(0.5).clamp(0.0, 1.0)),
            ),
        };
        let result = Material {
            ka: base.clamp(Vec3::ZERO, Vec3::ONE),
            kd,
            ks,
            shininess,
            opacity,
            specular: SpecularModel::BlinnPhong,
            two_sided: material.double_sided(),
            texture,
            alpha_cutoff,
            ..Material::BASE
        };
        let mut result = result;
        self.optics(material, &name, metallic, roughness, &mut result);
        crate::assets::textures::opaque_texture(world, &mut result, &mut self.opaque_copies);
        self.materials[index] = Some(result);
        Ok(result)
    }

    /// The mirror and glass terms nearest to the material's: KHR_materials_transmission's
    /// factor as kt (the diffuse it replaces taken out of kd and ka), split by Schlick's Fresnel
    /// from KHR_materials_ior's index (1.5 when absent, as glTF's default), and a smooth metal
    /// (metallic above 0.5, roughness below 0.2) as a mirror whose kr falls from its
    /// metalness at roughness 0 to 0 at roughness 0.2. Each approximation is logged.
    fn optics(
        &mut self,
        material: &gltf::Material,
        name: &str,
        metallic: f32,
        roughness: f32,
        result: &mut Material,
    ) {
        let ior = match material.ior() {
            Some(ior) if ior.is_finite() && (1.0..=10.0).contains(&ior) => ior,
            Some(ior) => {
                self.warn(format!(
                    "{name}: index of refraction {ior} is outside [1, 10]; 1.5 used"
                ));
                1.5
            }
            None => 1.5,
        };
        if let Some(transmission) = material.transmission() {
            let factor = transmission.transmission_factor();
            let factor = if factor.is_finite() {
                factor.clamp(0.0, 1.0)
            } else {
                0.0
            };
            if factor > 0.0 {
                result.kt = factor * (1.0 - metallic);
                result.kd *= 1.0 - factor;
                result.ka *= 1.0 - factor;
                result.ior = ior;
                result.fresnel = true;
                self.warn(format!(
                    "{name}: transmission {factor} approximated by kt = {} with Schlick's Fresnel at index {ior} (no volume, no roughness)",
                    result.kt
                ));
            }
            if transmission.transmission_texture().is_some() {
                self.warn(format!("{name}: transmission textures are not supported"));
            }
        }
        if metallic > 0.5 && roughness < 0.2 {
            result.kr = (metallic * (1.0 - roughness / 0.2)).clamp(0.0, 1.0);
            self.warn(format!(
                "{name}: a smooth metal (metallic {metallic}, roughness {roughness}) approximated by a mirror of kr = {}",
                result.kr
            ));
        }
    }

    /// Loads a texture's image; a missing or broken one becomes a magenta checker (visible,
    /// and warned about) rather than failing the whole model.
    fn texture(
        &mut self,
        world: &mut World,
        texture: &gltf::Texture,
        material: &str,
    ) -> Result<TextureHandle, AssetError> {
        let sampler = texture.sampler();
        let address = match (sampler.wrap_s(), sampler.wrap_t()) {
            (
                gltf::texture::WrappingMode::ClampToEdge,
                gltf::texture::WrappingMode::ClampToEdge,
            ) => AddressMode::Clamp,
            (gltf::texture::WrappingMode::Repeat, gltf::texture::WrappingMode::Repeat) => {
                AddressMode::Repeat
            }
            _ => {
                self.warn(format!(
                    "{material}: mirrored or mixed texture wrapping is approximated by repeat"
                ));
                AddressMode::Repeat
            }
        };
        let image = texture.source();
        let bytes = self.source.image_bytes(&image);
        // A size past the limits is an error (the file asks for too much); an image that
        // cannot be read or decoded is a visible placeholder with a warning.
        if let Ok(b) = &bytes
            && let Ok((w, h)) = Texture::encoded_dimensions(b)
        {
            self.budget.add_texture(w, h).map_err(|e| {
                invalid(
                    &self.source.file,
                    format!("images[{}]", image.index()),
                    format!("(the base colour texture of {material}) {e}"),
                )
            })?;
        }
        let decoded = bytes.and_then(|b| {
            Texture::from_encoded(
                &b,
                format!("{} image {}", self.source.file.display(), image.index()),
                address,
            )
        });
        let texture = decoded.unwrap_or_else(|reason| {
            self.warn(format!(
                "{material}: image {} could not be loaded ({reason}); a magenta checker stands in",
                image.index()
            ));
            Texture::checker(8, 4, [255, 0, 255, 255], [0, 0, 0, 255])
        });
        Ok(world.resource_mut::<TextureStore>().add(texture))
    }
}

/// A node's local transform as the file writes it (a matrix decomposed).
fn local_transform(node: &gltf::Node) -> Transform {
    match node.transform() {
        gltf::scene::Transform::Decomposed {
            translation,
            rotation,
            scale,
        } => Transform {
            translation: Vec3::from_array(translation).as_dvec3(),
            rotation: DQuat::from_xyzw(
                rotation[0] as f64,
                rotation[1] as f64,
                rotation[2] as f64,
                rotation[3] as f64,
            )
            .normalize(),
            scale: Vec3::from_array(scale).as_dvec3(),
        },
        gltf::scene::Transform::Matrix { matrix } => {
            let (scale, rotation, translation) =
                Mat4::from_cols_array_2d(&matrix).to_scale_rotation_translation();
            Transform {
                translation: translation.as_dvec3(),
                rotation: rotation.as_dquat().normalize(),
                scale: scale.as_dvec3(),
            }
        }
    }
}

/// The spot exponent αc for which cos^αc(θ) best matches glTF's fall-off between the inner
/// and outer cone (1 inside the inner cone, t² with t linear in cos θ between them), in the
/// largest absolute error over [0, outer]; returns (αc, that error).
pub fn fit_spot_exponent(inner: f64, outer: f64) -> (f64, f64) {
    let (cos_inner, cos_outer) = (inner.cos(), outer.cos());
    let gltf = |theta: f64| {
        let t = if cos_inner > cos_outer {
            ((theta.cos() - cos_outer) / (cos_inner - cos_outer)).clamp(0.0, 1.0)
        } else {
            1.0
        };
        t * t
    };
    let error = |alpha: f64| {
        (0..=200)
            .map(|i| outer * i as f64 / 200.0)
            .map(|theta| (theta.cos().powf(alpha) - gltf(theta)).abs())
            .fold(0.0, f64::max)
    };
    // The error is unimodal in log αc over the range that matters: golden-section search.
    let (mut lo, mut hi) = (-4.0f64, 12.0f64); // αc from 2⁻⁴ to 2¹²
    let ratio = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..80 {
        let a = hi - ratio * (hi - lo);
        let b = lo + ratio * (hi - lo);
        if error(a.exp2()) < error(b.exp2()) {
            hi = b;
        } else {
            lo = a;
        }
    }
    let alpha = ((lo + hi) / 2.0).exp2();
    (alpha, error(alpha))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spot_fit_is_exact_for_a_hard_cone_and_bounded_for_a_soft_one() {
        // Inner = outer: glTF lights the whole cone at 1; cos^αc → 1 needs αc → 0.
        let (alpha, error) = fit_spot_exponent(0.5, 0.5);
        assert!(alpha < 0.1 && error < 0.15, "{alpha} {error}");
        let (alpha, error) = fit_spot_exponent(0.0, 0.6);
        assert!(alpha > 1.0 && error < 0.2, "{alpha} {error}");
    }
}
