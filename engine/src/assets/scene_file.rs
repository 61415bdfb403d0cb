//! The scene file format: RON (Rusty Object Notation) read with serde, the convention of the
//! Bevy world. RON carries enums with data, optional values and tuples without ceremony, and
//! its parser reports line and column. Every field is documented in docs/SCENE_FORMAT.md.
//!
//! Checks happen in two places. Values are checked as they are read (a NaN, a shininess
//! below 0, an opacity outside [0, 1], a cone angle out of range, attenuation all zero), so
//! the parser's position names the place. References between parts of the file (a parent, a
//! material, a mesh, a texture, a file on disk) are checked after reading, and the message
//! points at where the name is written.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use bevy_ecs::prelude::*;
use glam::{DQuat, DVec3, Vec3};
use serde::de::Error as _;
use serde::{Deserialize, Deserializer};

use super::limits::{self, Budget, written};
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
                // Read in f64 whatever the field's precision, so a value past f32 is reported
                // as written rather than as "inf".
                let v = f64::deserialize(d)?;
                let check: fn(f64) -> bool = $check;
                if !check(v) {
                    return Err(D::Error::custom(format!("{} {}", written(v), $what)));
                }
                let used = v as $ty;
                if !(used as f64).is_finite() {
                    return Err(D::Error::custom(format!(
                        "{} is too large: it is used as a 32-bit float, whose largest value is {:e}",
                        written(v),
                        f32::MAX
                    )));
                }
                if v != 0.0 && used as f64 == 0.0 {
                    return Err(D::Error::custom(format!(
                        "{} is too small: it is used as a 32-bit float, where it becomes 0 (the smallest is {:e})",
                        written(v),
                        f32::from_bits(1)
                    )));
                }
                Ok($name(used))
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
    /// A finite number ≥ 0: intensities, exponents, shininess (used in f32).
    NonNegative, f32, |v| v.is_finite() && v >= 0.0, "must be a finite number ≥ 0"
);
checked_number!(
    /// A finite number > 0: distances and camera sizes (used in f64).
    Positive, f64, |v| v.is_finite() && v > 0.0, "must be a finite number > 0"
);
checked_number!(
    /// A finite number > 0 used in f32: mesh sizes, light ranges. Finite and non-zero in f32.
    Positive32, f32, |v| v.is_finite() && v > 0.0, "must be a finite number > 0"
);
checked_number!(
    /// A cone half-angle in degrees, in (0, 90].
    ConeDegrees, f32, |v| v > 0.0 && v <= 90.0, "is not a cone half-angle in (0°, 90°]"
);
checked_number!(
    /// A vertical field of view in degrees, in [0.01, 180): narrower than a hundredth of a
    /// degree, the projection's scale (1/tan) passes 10⁴ and f32 clip coordinates lose the
    /// picture.
    FovDegrees, f64, |v| (MIN_FOV_DEGREES..180.0).contains(&v), "is not a field of view in [0.01°, 180°)"
);

/// The most segments a built-in primitive may have along one direction (sphere sectors and
/// stacks, plane subdivisions); the vertex and triangle limits per mesh apply as well.
pub const MAX_SEGMENTS: u32 = 4096;

/// A count of segments of at least `MIN` and at most [`MAX_SEGMENTS`], refused where written
/// (it used to be clamped silently).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Segments<const MIN: u32>(pub u32);

impl<'de, const MIN: u32> Deserialize<'de> for Segments<MIN> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = u64::deserialize(d)?;
        if v < MIN as u64 || v > MAX_SEGMENTS as u64 {
            return Err(D::Error::custom(format!(
                "{v} segments: must be {MIN} to {MAX_SEGMENTS}"
            )));
        }
        Ok(Self(v as u32))
    }
}

/// The smallest scale factor magnitude an entity may have.
pub const MIN_SCALE: f64 = 1e-9;
/// The largest scale factor magnitude an entity may have.
pub const MAX_SCALE: f64 = 1e9;

checked_number!(
    /// A scale factor: finite, non-zero, its magnitude in [1e-9, 1e9]. A zero or nearly zero
    /// scale makes the normal matrix (the inverse) overflow f32, and an entity scaled by
    /// (1e-30, 1, 1e30) drew nothing on the GPU while the reference showed it.
    ScaleFactor, f64, |v| (MIN_SCALE..=MAX_SCALE).contains(&v.abs()),
    "is not a scale factor: its magnitude must be in [1e-9, 1e9] (0 is refused; scale a \
     camera or a light by 1)"
);

/// The narrowest field of view a camera may have, in degrees.
pub const MIN_FOV_DEGREES: f64 = 0.01;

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
    pub specular: Option<SpecularModel>,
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

/// A colour texture file (PNG or JPEG, sRGB-encoded), relative to the scene file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TextureDef {
    pub path: String,
    #[serde(default)]
    pub address: AddressMode,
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
        specular: SpecularModel,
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
        size: Positive32,
        #[serde(default = "one_segment")]
        subdivisions: Segments<1>,
    },
    Cube {
        size: Positive32,
    },
    Sphere {
        radius: Positive32,
        sectors: Segments<3>,
        stacks: Segments<2>,
    },
    Gltf {
        path: String,
        #[serde(default)]
        mesh: Option<String>,
    },
}

fn one_segment() -> Segments<1> {
    Segments(1)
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
    pub scale: (ScaleFactor, ScaleFactor, ScaleFactor),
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

fn unit_scale() -> (ScaleFactor, ScaleFactor, ScaleFactor) {
    (ScaleFactor(1.0), ScaleFactor(1.0), ScaleFactor(1.0))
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
            .with_scale(DVec3::new(self.scale.0.0, self.scale.1.0, self.scale.2.0));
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
        range: Option<Positive32>,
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
        range: Option<Positive32>,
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
        range: Option<Positive32>,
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

/// Where `"name"` is written after `key:`, as "line:column"; `None` when it is not.
pub(crate) fn find_place(source: &str, key: &str, name: &str) -> Option<String> {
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
            return Some(format!("{l}:{c}"));
        }
        search = at + quoted.len();
    }
    None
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
    let source = limits::read_text(path)?;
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

/// Reads a scene file into a new World. The file must be a regular file of at most
/// [`limits::MAX_SCENE_FILE_BYTES`], UTF-8 (a leading byte-order mark is allowed).
pub fn load(path: &Path) -> Result<World, AssetError> {
    let source = limits::read_text(path)?;
    load_str(&source, path)
}

/// Builds a World from scene text; relative paths in it are taken from `path`'s folder.
pub fn load_str(source: &str, path: &Path) -> Result<World, AssetError> {
    let source = source.strip_prefix('\u{feff}').unwrap_or(source);
    let scene = parse(source, path)?;
    let base = path.parent().unwrap_or(Path::new(".")).to_path_buf();
    let mut world = Builder {
        source,
        file: path,
        base,
        scene: &scene,
        budget: std::cell::Cell::new(Budget::default()),
    }
    .build()?;
    // What only the whole scene can tell (for example flaps whose min is not below max),
    // placed at the entity's name where the entity is written in this file.
    if let Some((entity, problem)) = crate::scene::scene_problems(&mut world).into_iter().next() {
        let name = world.get::<Name>(entity).map(|n| n.0.clone());
        let place = name
            .as_deref()
            .and_then(|n| find_place(source, "name", n))
            .unwrap_or_else(|| "entities".to_string());
        let label = name.map_or_else(|| format!("entity {entity}"), |n| format!("entity \"{n}\""));
        return Err(AssetError::invalid(
            path,
            place,
            format!("{label}: {problem}"),
        ));
    }
    Ok(world)
}

struct Builder<'a> {
    source: &'a str,
    file: &'a Path,
    base: PathBuf,
    scene: &'a SceneFile,
    /// What the scene has asked for so far, against the limits.
    budget: std::cell::Cell<Budget>,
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
        let bytes = limits::read_capped(path, limits::MAX_IMAGE_FILE_BYTES)?;
        let (w, h) =
            Texture::encoded_dimensions(&bytes).map_err(|e| format!("{}: {e}", path.display()))?;
        self.spend(|b| b.add_texture(w, h))
            .map_err(|e| format!("{}: {e}", path.display()))?;
        Texture::from_encoded(&bytes, path.display().to_string(), address)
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
                    limits::check_regular_file(&file, limits::MAX_GLTF_FILE_BYTES).map_err(
                        |e| self.error("path", path, format!("mesh \"{name}\": glTF file {e}")),
                    )?;
                    let mut budget = self.budget.get();
                    let mesh = super::gltf::load_mesh_limited(&file, mesh.as_deref(), &mut budget)?;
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
            if let Some(light) = &def.light {
                insert_light(&mut entity, light).map_err(|e| {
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
                limits::check_regular_file(&file, limits::MAX_GLTF_FILE_BYTES).map_err(|e| {
                    self.error("path", &model.path, format!("model: glTF file {e}"))
                })?;
                let material = match &model.material {
                    Some(m) => Some(*materials.get(m).ok_or_else(|| {
                        self.unknown("material", "material", m, scene.materials.keys())
                    })?),
                    None => None,
                };
                let mut budget = self.budget.get();
                super::gltf::import_limited(&mut world, &file, Some(id), material, &mut budget)?;
                self.budget.set(budget);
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
                specular: *specular,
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

/// An opaque material samples its texture with alpha 1: the alpha a PNG carries is not
/// opacity for a material that says it is opaque (glTF's OPAQUE mode says the same), and
/// would otherwise write holes into the output image's alpha. The texture is copied once per
/// material that needs it, only when it has a texel that is not opaque.
pub(crate) fn opaque_texture(
    world: &mut World,
    material: &mut Material,
    copies: &mut HashMap<TextureHandle, TextureHandle>,
) {
    if material.opacity < 1.0 || material.alpha_cutoff.is_some() {
        return;
    }
    let Some(handle) = material.texture else {
        return;
    };
    if let Some(copy) = copies.get(&handle) {
        material.texture = Some(*copy);
        return;
    }
    let mut store = world.resource_mut::<TextureStore>();
    let Some(texture) = store.get(handle) else {
        return;
    };
    if texture.is_opaque() {
        return;
    }
    let opaque = texture.with_opaque_alpha();
    let copy = store.add(opaque);
    copies.insert(handle, copy);
    material.texture = Some(copy);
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

fn insert_light(entity: &mut EntityWorldMut, light: &LightDef) -> Result<(), String> {
    let (colour, intensity) = match light {
        LightDef::Point {
            colour, intensity, ..
        }
        | LightDef::Directional { colour, intensity }
        | LightDef::Spot {
            colour, intensity, ..
        }
        | LightDef::Warn {
            colour, intensity, ..
        } => (light_colour(*colour), intensity.0),
    };
    crate::scene::check_light_power(colour, intensity)?;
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
                range: range.map(|r| r.0),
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
                range: range.map(|r| r.0),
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
                range: range.map(|r| r.0),
                concentration: concentration.0,
                flaps: flaps.to_flaps(),
                cone_half_angle: cone_degrees.map(|c| c.0.to_radians()),
            });
        }
    }
    Ok(())
}
