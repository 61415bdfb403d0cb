//! The scene file format: RON (Rusty Object Notation) read with serde, the convention of the
//! Bevy world. RON carries enums with data, optional values and tuples without ceremony, and
//! its parser reports line and column. Every field is documented in docs/SCENE_FORMAT.md.
//!
//! Checks happen in two places. Values are checked as they are read (a NaN, a shininess
//! below 0, an opacity outside [0, 1], a cone angle out of range, attenuation all zero), so
//! the parser's position names the place. References between parts of the file (a parent, a
//! material, a mesh, a texture, a file on disk) are checked after reading, and the message
//! points at where the name is written.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::{Path, PathBuf};

use bevy_ecs::prelude::*;
use glam::{DQuat, DVec3, Vec3};
use serde::de::Error as _;
use serde::{Deserialize, Deserializer};

use super::{AssetError, did_you_mean};
use crate::lighting::ShadingMode;
use crate::scene::{
    AddressMode, AmbientLight, Attenuation, Camera, ClearColour, DirectionalLight, Flaps,
    LightCulling, Material, Mesh, MeshHandle, MeshStore, Name, PointLight, Projection, Shading,
    ShadingOverride, SpecularModel, SpotLight, Texture, TextureHandle, TextureStore, Transform,
    WarnLight, new_world,
};

macro_rules! checked_number {
    ($(#[$doc:meta])* $name:ident, $ty:ty, $check:expr, $what:literal) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, PartialOrd)]
        pub struct $name(pub $ty);

        impl<'de> Deserialize<'de> for $name {
            fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let v = <$ty>::deserialize(d)?;
                let check: fn($ty) -> bool = $check;
                if check(v) {
                    Ok($name(v))
                } else {
                    Err(D::Error::custom(format!("{v} {}", $what)))
                }
            }
        }
    };
}

checked_number!(
    /// A finite number (NaN and infinities are refused).
    Finite, f64, |v| v.is_finite(), "is not a finite number"
);
checked_number!(
    /// A number in [0, 1]: reflection coefficients, opacity.
    Unit, f32, |v| (0.0..=1.0).contains(&v), "must be a number in [0, 1]"
);
checked_number!(
    /// A finite number ≥ 0: intensities, exponents, shininess.
    NonNegative, f32, |v| v.is_finite() && v >= 0.0, "must be a finite number ≥ 0"
);
checked_number!(
    /// A finite number > 0: sizes, ranges, distances.
    Positive, f64, |v| v.is_finite() && v > 0.0, "must be a finite number > 0"
);
checked_number!(
    /// A cone half-angle in degrees, in (0, 90].
    ConeDegrees, f32, |v| v > 0.0 && v <= 90.0, "is not a cone half-angle in (0°, 90°]"
);
checked_number!(
    /// A vertical field of view in degrees, in (0, 180).
    FovDegrees, f64, |v| v > 0.0 && v < 180.0, "is not a field of view in (0°, 180°)"
);

/// Three finite numbers.
pub type Vector = (Finite, Finite, Finite);
/// A reflection coefficient per channel, each in [0, 1].
pub type Coefficients = (Unit, Unit, Unit);
/// A light colour per channel, each ≥ 0 (linear RGB).
pub type LightColour = (NonNegative, NonNegative, NonNegative);

fn vector(v: Vector) -> DVec3 {
    DVec3::new(v.0.0, v.1.0, v.2.0)
}

fn coefficients(c: Coefficients) -> Vec3 {
    Vec3::new(c.0.0, c.1.0, c.2.0)
}

fn light_colour(c: LightColour) -> Vec3 {
    Vec3::new(c.0.0, c.1.0, c.2.0)
}

fn white() -> LightColour {
    (NonNegative(1.0), NonNegative(1.0), NonNegative(1.0))
}

fn one() -> NonNegative {
    NonNegative(1.0)
}

/// A whole scene file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    #[serde(default)]
    pub settings: Settings,
    /// Ia, the ambient intensity (linear RGB).
    #[serde(default = "default_ambient")]
    pub ambient: LightColour,
    #[serde(default)]
    pub textures: BTreeMap<String, TextureDef>,
    #[serde(default)]
    pub materials: BTreeMap<String, MaterialDef>,
    #[serde(default)]
    pub meshes: BTreeMap<String, MeshDef>,
    pub entities: Vec<EntityDef>,
}

fn default_ambient() -> LightColour {
    (NonNegative(0.1), NonNegative(0.1), NonNegative(0.1))
}

/// Render settings.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Settings {
    /// The shading path for cameras that do not name one.
    #[serde(default)]
    pub shading: ShadingMode,
    /// When set, every material uses this highlight model.
    #[serde(default)]
    pub specular: Option<SpecularDef>,
    #[serde(default = "default_clear")]
    pub clear_colour: Coefficients,
    /// Objects evaluate only the lights that reach them.
    #[serde(default = "yes")]
    pub light_culling: bool,
    /// When set, objects without their own shading get the cheapest path whose predicted
    /// interior error against Phong is within this budget (linear colour, 0–1); cameras'
    /// modes are then not used for them.
    #[serde(default)]
    pub auto_shading: Option<Unit>,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            shading: ShadingMode::Phong,
            specular: None,
            clear_colour: default_clear(),
            light_culling: true,
            auto_shading: None,
        }
    }
}

fn default_clear() -> Coefficients {
    (Unit(0.02), Unit(0.02), Unit(0.03))
}

fn yes() -> bool {
    true
}

#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
pub enum SpecularDef {
    #[default]
    Phong,
    BlinnPhong,
}

impl From<SpecularDef> for SpecularModel {
    fn from(s: SpecularDef) -> Self {
        match s {
            SpecularDef::Phong => SpecularModel::Phong,
            SpecularDef::BlinnPhong => SpecularModel::BlinnPhong,
        }
    }
}

/// A colour texture file (PNG or JPEG, sRGB-encoded), relative to the scene file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TextureDef {
    pub path: String,
    #[serde(default)]
    pub address: AddressDef,
}

#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
pub enum AddressDef {
    #[default]
    Repeat,
    Clamp,
}

/// A material: one of the presets, or every coefficient.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum MaterialDef {
    Matte(Coefficients),
    Glossy(Coefficients),
    MirrorLike(Coefficients),
    Transparent {
        colour: Coefficients,
        opacity: Unit,
    },
    Phong {
        ka: Coefficients,
        kd: Coefficients,
        ks: Coefficients,
        shininess: NonNegative,
        #[serde(default = "opaque")]
        opacity: Unit,
        #[serde(default)]
        specular: SpecularDef,
        #[serde(default)]
        two_sided: bool,
        #[serde(default)]
        texture: Option<String>,
    },
}

fn opaque() -> Unit {
    Unit(1.0)
}

/// A mesh: a built-in primitive, or a mesh of a glTF file (the first when `mesh` is absent).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum MeshDef {
    Plane {
        size: Positive,
        #[serde(default = "one_u32")]
        subdivisions: u32,
    },
    Cube {
        size: Positive,
    },
    Sphere {
        radius: Positive,
        sectors: u32,
        stacks: u32,
    },
    Gltf {
        path: String,
        #[serde(default)]
        mesh: Option<String>,
    },
}

fn one_u32() -> u32 {
    1
}

/// Position, rotation (Euler angles in degrees, applied X then Y then Z, or aimed with
/// `look_at`) and scale, relative to the parent.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransformDef {
    #[serde(default = "origin")]
    pub translation: Vector,
    #[serde(default = "origin")]
    pub rotation: Vector,
    /// Turns the entity so its −Z axis points here (cameras and lights look down −Z).
    #[serde(default)]
    pub look_at: Option<Vector>,
    #[serde(default = "unit_scale")]
    pub scale: Vector,
}

impl Default for TransformDef {
    fn default() -> Self {
        Self {
            translation: origin(),
            rotation: origin(),
            look_at: None,
            scale: unit_scale(),
        }
    }
}

fn origin() -> Vector {
    (Finite(0.0), Finite(0.0), Finite(0.0))
}

fn unit_scale() -> Vector {
    (Finite(1.0), Finite(1.0), Finite(1.0))
}

impl TransformDef {
    fn to_transform(&self) -> Transform {
        let r = vector(self.rotation);
        let rotation = DQuat::from_euler(
            glam::EulerRot::ZYX,
            r.z.to_radians(),
            r.y.to_radians(),
            r.x.to_radians(),
        );
        let t = Transform::from_translation(vector(self.translation))
            .with_rotation(rotation)
            .with_scale(vector(self.scale));
        match self.look_at {
            Some(target) => t.looking_at(vector(target), DVec3::Y),
            None => t,
        }
    }
}

/// `f_att(d) = 1 / (a0 + a1·d + a2·d²)`; all three zero is refused.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttenuationDef(pub Attenuation);

impl<'de> Deserialize<'de> for AttenuationDef {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let (a0, a1, a2) = <(NonNegative, NonNegative, NonNegative)>::deserialize(d)?;
        let a = Attenuation {
            a0: a0.0,
            a1: a1.0,
            a2: a2.0,
        };
        a.validate().map_err(D::Error::custom)?;
        Ok(Self(a))
    }
}

fn no_attenuation() -> AttenuationDef {
    AttenuationDef(Attenuation::NONE)
}

/// A light source. Direction (directional, spot, Warn) comes from the entity's rotation: the
/// light shines down its local −Z, so `look_at` aims it.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum LightDef {
    Point {
        #[serde(default = "white")]
        colour: LightColour,
        #[serde(default = "one")]
        intensity: NonNegative,
        #[serde(default = "no_attenuation")]
        attenuation: AttenuationDef,
        #[serde(default)]
        range: Option<Positive>,
    },
    Directional {
        #[serde(default = "white")]
        colour: LightColour,
        #[serde(default = "one")]
        intensity: NonNegative,
    },
    Spot {
        #[serde(default = "white")]
        colour: LightColour,
        #[serde(default = "one")]
        intensity: NonNegative,
        #[serde(default = "no_attenuation")]
        attenuation: AttenuationDef,
        #[serde(default)]
        range: Option<Positive>,
        cone_degrees: ConeDegrees,
        #[serde(default)]
        exponent: Option<NonNegative>,
    },
    Warn {
        #[serde(default = "white")]
        colour: LightColour,
        #[serde(default = "one")]
        intensity: NonNegative,
        #[serde(default = "no_attenuation")]
        attenuation: AttenuationDef,
        #[serde(default)]
        range: Option<Positive>,
        concentration: NonNegative,
        #[serde(default)]
        flaps: FlapsDef,
        #[serde(default)]
        cone_degrees: Option<ConeDegrees>,
    },
}

/// Bounds on the light-space x, y and z of lit points, each `(min, max)` with either optional.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlapsDef {
    #[serde(default)]
    pub x: (Option<Finite>, Option<Finite>),
    #[serde(default)]
    pub y: (Option<Finite>, Option<Finite>),
    #[serde(default)]
    pub z: (Option<Finite>, Option<Finite>),
}

impl FlapsDef {
    fn to_flaps(&self) -> Flaps {
        let f = |b: Option<Finite>| b.map(|v| v.0 as f32);
        Flaps {
            min: [f(self.x.0), f(self.y.0), f(self.z.0)],
            max: [f(self.x.1), f(self.y.1), f(self.z.1)],
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum ProjectionDef {
    Perspective {
        fov_y_degrees: FovDegrees,
        near: Positive,
        #[serde(default)]
        far: Option<Positive>,
    },
    Orthographic {
        height: Positive,
        near: Positive,
        far: Positive,
    },
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraDef {
    pub projection: ProjectionDef,
    /// Overrides the settings' shading for this camera.
    #[serde(default)]
    pub shading: Option<ShadingMode>,
    #[serde(default = "yes")]
    pub active: bool,
}

/// A glTF model placed under this entity: its node hierarchy, meshes, materials, lights and
/// cameras, relative to the scene file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelDef {
    pub path: String,
    /// Replaces every material of the model with this one from `materials`.
    #[serde(default)]
    pub material: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EntityDef {
    pub name: String,
    #[serde(default)]
    pub parent: Option<String>,
    #[serde(default)]
    pub transform: TransformDef,
    #[serde(default)]
    pub mesh: Option<String>,
    #[serde(default)]
    pub material: Option<String>,
    /// Overrides the camera's shading mode for this object.
    #[serde(default)]
    pub shading: Option<ShadingMode>,
    #[serde(default)]
    pub light: Option<LightDef>,
    #[serde(default)]
    pub camera: Option<CameraDef>,
    #[serde(default)]
    pub model: Option<ModelDef>,
}

/// Line and column (1-based) of byte `offset` in `source`.
fn line_column(source: &str, offset: usize) -> (usize, usize) {
    let before = &source[..offset.min(source.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// Where `"name"` first appears after `key:` in the source (for reference errors), as
/// "line:column"; the start of the file when it cannot be found.
pub(crate) fn place_of(source: &str, key: &str, name: &str) -> String {
    let quoted = format!("\"{name}\"");
    let mut search = 0;
    while let Some(found) = source[search..].find(&quoted) {
        let at = search + found;
        let before = source[..at].trim_end();
        let before = before
            .strip_suffix("Some(")
            .map_or(before, |b| b.trim_end());
        if before.ends_with(&format!("{key}:")) {
            let (l, c) = line_column(source, at);
            return format!("{l}:{c}");
        }
        search = at + quoted.len();
    }
    let fallback = source.find(&quoted).unwrap_or(0);
    let (l, c) = line_column(source, fallback);
    format!("{l}:{c}")
}

/// Parses scene text; `file` names it in messages.
pub fn parse(source: &str, file: &Path) -> Result<SceneFile, AssetError> {
    ron::Options::default()
        .from_str::<SceneFile>(source)
        .map_err(|e| {
            let place = format!("{}:{}", e.span.start.line, e.span.start.col);
            let mut message = e.code.to_string();
            if let ron::Error::NoSuchStructField {
                expected, found, ..
            } = &e.code
                && let Some(hint) = did_you_mean(found, expected.iter().copied())
            {
                message += &format!(" (did you mean `{hint}`?)");
            }
            if let ron::Error::NoSuchEnumVariant {
                expected, found, ..
            } = &e.code
                && let Some(hint) = did_you_mean(found, expected.iter().copied())
            {
                message += &format!(" (did you mean `{hint}`?)");
            }
            AssetError::invalid(file, place, message)
        })
}

/// The files a scene file refers to (textures, glTF meshes and models), resolved against its
/// folder: what a viewer watches for changes besides the scene file itself.
pub fn referenced_files(path: &Path) -> Result<Vec<PathBuf>, AssetError> {
    let source = std::fs::read_to_string(path).map_err(|e| AssetError::Read {
        file: path.into(),
        reason: e.to_string(),
    })?;
    let scene = parse(&source, path)?;
    let base = path.parent().unwrap_or(Path::new("."));
    let mut files: Vec<PathBuf> = scene
        .textures
        .values()
        .map(|t| base.join(&t.path))
        .collect();
    for mesh in scene.meshes.values() {
        if let MeshDef::Gltf { path, .. } = mesh {
            files.push(base.join(path));
        }
    }
    files.extend(
        scene
            .entities
            .iter()
            .filter_map(|e| e.model.as_ref())
            .map(|m| base.join(&m.path)),
    );
    Ok(files)
}

/// Reads a scene file into a new World.
pub fn load(path: &Path) -> Result<World, AssetError> {
    let source = std::fs::read_to_string(path).map_err(|e| AssetError::Read {
        file: path.into(),
        reason: e.to_string(),
    })?;
    load_str(&source, path)
}

/// Builds a World from scene text; relative paths in it are taken from `path`'s folder.
pub fn load_str(source: &str, path: &Path) -> Result<World, AssetError> {
    let scene = parse(source, path)?;
    let base = path.parent().unwrap_or(Path::new(".")).to_path_buf();
    let mut world = Builder {
        source,
        file: path,
        base,
        scene: &scene,
    }
    .build()?;
    // What only the whole scene can tell (for example flaps whose min is not below max).
    crate::scene::validate_scene(&mut world)
        .map_err(|e| AssetError::invalid(path, "entities", e.to_string()))?;
    Ok(world)
}

struct Builder<'a> {
    source: &'a str,
    file: &'a Path,
    base: PathBuf,
    scene: &'a SceneFile,
}

impl Builder<'_> {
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

    fn build(&self) -> Result<World, AssetError> {
        let scene = self.scene;
        self.check_hierarchy()?;
        let mut world = new_world();
        world.insert_resource(AmbientLight(light_colour(scene.ambient)));
        world.insert_resource(ClearColour(coefficients(scene.settings.clear_colour)));
        world.insert_resource(LightCulling(scene.settings.light_culling));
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
            if !path.is_file() {
                return Err(self.error(
                    "path",
                    &def.path,
                    format!("texture \"{name}\": file {} does not exist", path.display()),
                ));
            }
            let address = match def.address {
                AddressDef::Repeat => AddressMode::Repeat,
                AddressDef::Clamp => AddressMode::Clamp,
            };
            let texture =
                Texture::load(&path, address).map_err(|e| self.error("path", &def.path, e))?;
            textures.insert(
                name.clone(),
                world.resource_mut::<TextureStore>().add(texture),
            );
        }
        let mut materials = HashMap::new();
        for (name, def) in &scene.materials {
            materials.insert(name.clone(), self.material(def, &textures)?);
        }
        let mut meshes: HashMap<String, MeshHandle> = HashMap::new();
        for (name, def) in &scene.meshes {
            let mesh = match def {
                MeshDef::Plane { size, subdivisions } => {
                    Mesh::plane(size.0 as f32, (*subdivisions).clamp(1, 4096))
                }
                MeshDef::Cube { size } => Mesh::cube(size.0 as f32),
                MeshDef::Sphere {
                    radius,
                    sectors,
                    stacks,
                } => Mesh::uv_sphere(
                    radius.0 as f32,
                    (*sectors).clamp(3, 4096),
                    (*stacks).clamp(2, 4096),
                ),
                MeshDef::Gltf { path, mesh } => {
                    let file = self.resolve(path);
                    if !file.is_file() {
                        return Err(self.error(
                            "path",
                            path,
                            format!(
                                "mesh \"{name}\": glTF file {} does not exist",
                                file.display()
                            ),
                        ));
                    }
                    super::gltf::load_mesh(&file, mesh.as_deref())?
                }
            };
            meshes.insert(name.clone(), world.resource_mut::<MeshStore>().add(mesh));
        }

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
            if let Some(light) = &def.light {
                insert_light(&mut entity, light);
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
                projection.validate().map_err(|e| {
                    self.error("name", &def.name, format!("camera \"{}\": {e}", def.name))
                })?;
            }
            entities.insert(&def.name, id);
            if let Some(model) = &def.model {
                let file = self.resolve(&model.path);
                if !file.is_file() {
                    return Err(self.error(
                        "path",
                        &model.path,
                        format!("model: glTF file {} does not exist", file.display()),
                    ));
                }
                let material = match &model.material {
                    Some(m) => Some(*materials.get(m).ok_or_else(|| {
                        self.unknown("material", "material", m, scene.materials.keys())
                    })?),
                    None => None,
                };
                super::gltf::import_into(&mut world, &file, Some(id), material)?;
            }
        }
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
                m.specular = specular.into();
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
            MaterialDef::Phong {
                ka,
                kd,
                ks,
                shininess,
                opacity,
                specular,
                two_sided,
                texture,
            } => Material {
                ka: coefficients(*ka),
                kd: coefficients(*kd),
                ks: coefficients(*ks),
                shininess: shininess.0,
                opacity: opacity.0,
                specular: (*specular).into(),
                two_sided: *two_sided,
                texture: match texture {
                    Some(t) => Some(*textures.get(t).ok_or_else(|| {
                        self.unknown("texture", "texture", t, self.scene.textures.keys())
                    })?),
                    None => None,
                },
                ..Material::BASE
            },
        })
    }

    /// Unique names, parents that exist, no cycles.
    fn check_hierarchy(&self) -> Result<(), AssetError> {
        let entities = &self.scene.entities;
        let mut names = HashSet::new();
        for e in entities {
            if !names.insert(e.name.as_str()) {
                return Err(self.error(
                    "name",
                    &e.name,
                    format!("two entities are named \"{}\"", e.name),
                ));
            }
        }
        let parents: HashMap<&str, &str> = entities
            .iter()
            .filter_map(|e| e.parent.as_deref().map(|p| (e.name.as_str(), p)))
            .collect();
        for (child, parent) in &parents {
            if !names.contains(parent) {
                let known = entities.iter().map(|e| &e.name);
                return Err(self
                    .unknown("parent", "entity", parent, known)
                    .with_context(&format!("parent of \"{child}\"")));
            }
        }
        for e in entities {
            let mut seen = vec![e.name.as_str()];
            let mut current = e.name.as_str();
            while let Some(parent) = parents.get(current) {
                if seen.contains(parent) {
                    seen.push(parent);
                    return Err(self.error(
                        "parent",
                        parent,
                        format!("the hierarchy has a cycle: {}", seen.join(" → ")),
                    ));
                }
                seen.push(parent);
                current = parent;
            }
        }
        Ok(())
    }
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

fn insert_light(entity: &mut EntityWorldMut, light: &LightDef) {
    match light {
        LightDef::Point {
            colour,
            intensity,
            attenuation,
            range,
        } => {
            entity.insert(PointLight {
                colour: light_colour(*colour),
                intensity: intensity.0,
                attenuation: attenuation.0,
                range: range.map(|r| r.0 as f32),
            });
        }
        LightDef::Directional { colour, intensity } => {
            entity.insert(DirectionalLight {
                colour: light_colour(*colour),
                intensity: intensity.0,
            });
        }
        LightDef::Spot {
            colour,
            intensity,
            attenuation,
            range,
            cone_degrees,
            exponent,
        } => {
            entity.insert(SpotLight {
                colour: light_colour(*colour),
                intensity: intensity.0,
                attenuation: attenuation.0,
                range: range.map(|r| r.0 as f32),
                cone_half_angle: cone_degrees.0.to_radians(),
                exponent: exponent.map_or(SpotLight::default().exponent, |e| e.0),
            });
        }
        LightDef::Warn {
            colour,
            intensity,
            attenuation,
            range,
            concentration,
            flaps,
            cone_degrees,
        } => {
            entity.insert(WarnLight {
                colour: light_colour(*colour),
                intensity: intensity.0,
                attenuation: attenuation.0,
                range: range.map(|r| r.0 as f32),
                concentration: concentration.0,
                flaps: flaps.to_flaps(),
                cone_half_angle: cone_degrees.map(|c| c.0.to_radians()),
            });
        }
    }
}
