//! glTF 2.0 import (`.gltf` with external or embedded buffers, and `.glb`) into the World.
//!
//! Buffers and images are loaded here rather than by the gltf crate's importer, so that every
//! declared size is checked against the bytes really there before anything is allocated or
//! read, and every accessor is checked against its buffer view. What the crate would panic on
//! is checked on the JSON first ([`checks`]); files are read only when they are regular files,
//! and at most what their kind may hold ([`super::limits`]). Vertex data that is not finite
//! (a NaN texture coordinate drew a black, transparent triangle on the GPU) is an error naming
//! the accessor and the vertex.
//!
//! Mapping rules (lossy ones are logged per import):
//! - **materials** (metallic-roughness PBR → Phong): kd = baseColor·(1 − metallic),
//!   ks = mix(0.04, baseColor, metallic) (the Fresnel F0 mix), ka = baseColor (ambient stands
//!   for light from everywhere, which a metal reflects in its own colour), and the shininess of
//!   the Blinn–Phong lobe closest to GGX of roughness r: n = 2/α² − 2 with α = r², clamped to
//!   [1, 10⁴]; the material uses Blinn–Phong. The baseColor texture modulates kd and ka.
//!   alphaMode BLEND: opacity = baseColor alpha (times the texture's); MASK: fragments under
//!   alphaCutoff are discarded; doubleSided → two-sided lighting, else back-face culling.
//! - **KHR_lights_punctual**: colour is linear; point and spot intensity (candela) is the
//!   engine intensity with inverse-square attenuation (a0 = a1 = 0, a2 = 1), which is glTF's
//!   own fall-off; directional intensity (lux) is the engine intensity. An absent range is
//!   infinite (the influence radius then culls). A spot's outer cone angle is θc, and αc is
//!   fitted so that cos^αc matches glTF's smooth inner-to-outer fall-off best in the largest
//!   error (logged).
//! - **cameras**: perspective yfov/znear/zfar (absent zfar: infinite reverse-Z);
//!   orthographic height = 2·ymag.

use std::collections::HashMap;
use std::path::Path;

use base64::Engine as _;
use bevy_ecs::prelude::*;
use glam::{DQuat, DVec3, Mat4, Vec3};

mod checks;

use super::AssetError;
use crate::assets::files;
use crate::limits::{self, Budget};
use crate::scene::{
    AddressMode, Attenuation, Camera, DirectionalLight, Material, Mesh, MeshHandle, MeshStore,
    Name, PointLight, Projection, SpecularModel, SpotLight, Texture, TextureHandle, TextureStore,
    Transform,
};

/// A parsed glTF file with its buffers loaded and checked.
struct Source {
    file: std::path::PathBuf,
    document: gltf::Document,
    buffers: Vec<Vec<u8>>,
    /// The JSON as written, for quoting numbers in messages.
    json: Vec<u8>,
}

fn invalid(file: &Path, place: impl Into<String>, message: impl Into<String>) -> AssetError {
    AssetError::invalid(file, place, message)
}

/// The JSON text of a `.gltf` file or of a `.glb` file's first chunk, kept for quoting
/// numbers as they were written (serde has already turned 1e39 into an f32 infinity); parsed
/// only when a message needs it.
fn json_text(bytes: &[u8]) -> Vec<u8> {
    let json = if bytes.starts_with(b"glTF") {
        bytes
            .get(12..16)
            .and_then(|b| b.try_into().ok())
            .map(|b| u32::from_le_bytes(b) as usize)
            .and_then(|length| bytes.get(20..20usize.checked_add(length)?))
            .unwrap_or(&[])
    } else {
        bytes
    };
    json.to_vec()
}

/// The number at a JSON `path` (keys and indices, separated by dots) as written, or
/// `fallback`.
fn as_written(json: &[u8], path: &str, fallback: f32) -> String {
    let parsed = serde_json::from_slice::<serde_json::Value>(json).ok();
    let mut v = parsed.as_ref();
    for key in path.split('.') {
        v = v.and_then(|v| match key.parse::<usize>() {
            Ok(i) => v.get(i),
            Err(_) => v.get(key),
        });
    }
    match v {
        Some(serde_json::Value::Number(n)) => n
            .as_f64()
            .map_or_else(|| n.to_string(), crate::scene::written),
        _ => crate::scene::written32(fallback),
    }
}

/// Decodes a `data:` URI's payload, refusing one smaller than `declared` before decoding.
fn data_uri(uri: &str, declared: usize) -> Result<Vec<u8>, String> {
    let payload = uri
        .split_once(";base64,")
        .map(|(_, p)| p)
        .ok_or("only base64 data URIs are supported")?;
    if payload.len() / 4 * 3 + 3 < declared {
        return Err(format!(
            "declares {declared} bytes but its data URI holds at most {}",
            payload.len() / 4 * 3
        ));
    }
    base64::engine::general_purpose::STANDARD
        .decode(payload)
        .map_err(|e| format!("bad base64: {e}"))
}

fn percent_decode(uri: &str) -> String {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = |b: u8| (b as char).to_digit(16);
        // Byte-wise, so a '%' before a multi-byte character cannot split it.
        if bytes[i] == b'%'
            && i + 2 < bytes.len()
            && let (Some(hi), Some(lo)) = (hex(bytes[i + 1]), hex(bytes[i + 2]))
        {
            out.push((hi * 16 + lo) as u8);
            i += 3;
            continue;
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

impl Source {
    fn open(file: &Path) -> Result<Self, AssetError> {
        let bytes = files::read_file(file, limits::MAX_GLTF_FILE_BYTES)?;
        Self::from_bytes(&bytes, file)
    }

    fn from_bytes(bytes: &[u8], file: &Path) -> Result<Self, AssetError> {
        let json_len = if bytes.starts_with(b"glTF") {
            bytes
                .get(12..16)
                .map_or(0, |b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as u64)
        } else {
            bytes.len() as u64
        };
        if json_len > limits::MAX_GLTF_JSON_BYTES {
            return Err(invalid(
                file,
                "document",
                format!(
                    "its JSON is {json_len} bytes; the limit is {}",
                    limits::MAX_GLTF_JSON_BYTES
                ),
            ));
        }
        let mut gltf = gltf::Gltf::from_slice_without_validation(bytes)
            .map_err(|e| invalid(file, "document", e.to_string()))?;
        // The gltf crate's own validation indexes accessors before checking them; check the
        // references it would trip on first, then let it validate the rest.
        let root = gltf.document.clone().into_json();
        checks::check_root(&root).map_err(|(place, message)| invalid(file, place, message))?;
        gltf.document = gltf::Document::from_json(root)
            .map_err(|e| invalid(file, "document", e.to_string()))?;
        let base = file.parent().unwrap_or(Path::new("."));
        let mut buffers = Vec::new();
        let mut total = 0u64;
        for buffer in gltf.document.buffers() {
            let place = format!("buffers[{}]", buffer.index());
            let declared = buffer.length();
            total = total.saturating_add(declared as u64);
            if total > limits::MAX_GLTF_BUFFER_BYTES {
                return Err(invalid(
                    file,
                    &place,
                    format!(
                        "declares {declared} bytes ({total} with the buffers before it); the \
                         limit for all the buffers of a file is {}",
                        limits::MAX_GLTF_BUFFER_BYTES
                    ),
                ));
            }
            let data = match buffer.source() {
                gltf::buffer::Source::Bin => {
                    let blob = gltf.blob.as_deref().ok_or_else(|| {
                        invalid(file, &place, "refers to a GLB binary chunk the file lacks")
                    })?;
                    if blob.len() < declared {
                        return Err(invalid(
                            file,
                            &place,
                            format!(
                                "declares {declared} bytes but the binary chunk holds {}",
                                blob.len()
                            ),
                        ));
                    }
                    blob[..declared].to_vec()
                }
                gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => {
                    data_uri(uri, declared).map_err(|e| invalid(file, &place, e))?
                }
                gltf::buffer::Source::Uri(uri) => {
                    let path = base.join(percent_decode(uri));
                    let size = files::check_regular_file(&path, u64::MAX)
                        .map_err(|e| invalid(file, &place, format!("buffer file {e}")))?;
                    if size < declared as u64 {
                        return Err(invalid(
                            file,
                            &place,
                            format!(
                                "declares {declared} bytes but {} has {size}",
                                path.display()
                            ),
                        ));
                    }
                    // Only the declared bytes are read: the rest of the file is not the buffer's.
                    let data = files::read_prefix(&path, declared as u64)
                        .map_err(|e| invalid(file, &place, format!("buffer file {e}")))?;
                    if data.starts_with(b"version https://git-lfs") {
                        return Err(invalid(
                            file,
                            &place,
                            format!(
                                "{} is a Git LFS pointer, not the buffer's data",
                                path.display()
                            ),
                        ));
                    }
                    data
                }
            };
            if data.len() < declared {
                return Err(invalid(
                    file,
                    &place,
                    format!("declares {declared} bytes but holds {}", data.len()),
                ));
            }
            buffers.push(data);
        }
        Ok(Self {
            file: file.into(),
            document: gltf.document,
            buffers,
            json: json_text(bytes),
        })
    }

    /// Checks that an accessor's elements lie inside its view and the view inside its buffer.
    fn check_accessor(&self, accessor: &gltf::Accessor, place: &str) -> Result<(), AssetError> {
        let place = format!("{place} (accessors[{}])", accessor.index());
        if accessor.sparse().is_some() {
            return Err(invalid(
                &self.file,
                place,
                "sparse accessors are not supported",
            ));
        }
        let view = accessor
            .view()
            .ok_or_else(|| invalid(&self.file, &place, "has no buffer view"))?;
        let buffer_len = self.buffers[view.buffer().index()].len();
        if view
            .offset()
            .checked_add(view.length())
            .is_none_or(|end| end > buffer_len)
        {
            return Err(invalid(
                &self.file,
                &place,
                format!(
                    "its buffer view runs past the end of buffer {}",
                    view.buffer().index()
                ),
            ));
        }
        if accessor.count() == 0 {
            return Err(invalid(&self.file, place, "has no elements"));
        }
        let element = accessor.size();
        let stride = view.stride().unwrap_or(element);
        let end = accessor
            .offset()
            .checked_add(stride.saturating_mul(accessor.count() - 1))
            .and_then(|v| v.checked_add(element));
        if end.is_none_or(|end| end > view.length()) {
            return Err(invalid(
                &self.file,
                place,
                format!(
                    "{} elements of {element} bytes overrun the buffer view",
                    accessor.count()
                ),
            ));
        }
        Ok(())
    }

    fn expect_type(
        &self,
        accessor: &gltf::Accessor,
        place: &str,
        dimensions: gltf::accessor::Dimensions,
        types: &[gltf::accessor::DataType],
    ) -> Result<(), AssetError> {
        if accessor.dimensions() != dimensions || !types.contains(&accessor.data_type()) {
            return Err(invalid(
                &self.file,
                format!("{place} (accessors[{}])", accessor.index()),
                format!(
                    "is {:?} {:?}; expected {dimensions:?} of {types:?}",
                    accessor.dimensions(),
                    accessor.data_type()
                ),
            ));
        }
        self.check_accessor(accessor, place)
    }

    /// One primitive as an engine mesh (positions; normals, generated when missing; uvs;
    /// indices of any width, or none).
    fn primitive_mesh(
        &self,
        primitive: &gltf::Primitive,
        place: &str,
        budget: &mut Budget,
    ) -> Result<Mesh, AssetError> {
        use gltf::accessor::{DataType, Dimensions};
        let positions = primitive
            .get(&gltf::Semantic::Positions)
            .ok_or_else(|| invalid(&self.file, place, "has no POSITION attribute"))?;
        let vertices = positions.count() as u64;
        let triangles = primitive.indices().map_or(vertices, |i| i.count() as u64) / 3;
        budget
            .add_mesh(vertices, triangles)
            .map_err(|e| invalid(&self.file, place, e))?;
        let position_place = format!("{place} POSITION (accessors[{}])", positions.index());
        self.expect_type(
            &positions,
            &format!("{place} POSITION"),
            Dimensions::Vec3,
            &[DataType::F32],
        )?;
        if let Some(n) = primitive.get(&gltf::Semantic::Normals) {
            self.expect_type(
                &n,
                &format!("{place} NORMAL"),
                Dimensions::Vec3,
                &[DataType::F32],
            )?;
        }
        if let Some(uv) = primitive.get(&gltf::Semantic::TexCoords(0)) {
            self.expect_type(
                &uv,
                &format!("{place} TEXCOORD_0"),
                Dimensions::Vec2,
                &[DataType::F32, DataType::U8, DataType::U16],
            )?;
        }
        if let Some(i) = primitive.indices() {
            self.expect_type(
                &i,
                &format!("{place} indices"),
                Dimensions::Scalar,
                &[DataType::U8, DataType::U16, DataType::U32],
            )?;
        }
        let reader = primitive.reader(|b| self.buffers.get(b.index()).map(|v| v.as_slice()));
        let positions: Vec<Vec3> = reader
            .read_positions()
            .ok_or_else(|| invalid(&self.file, place, "POSITION could not be read"))?
            .map(Vec3::from_array)
            .collect();
        self.check_finite(
            &position_place,
            positions.iter().map(|p| p.to_array().to_vec()),
        )?;
        let indices: Vec<u32> = match reader.read_indices() {
            Some(i) => i.into_u32().collect(),
            None => (0..positions.len() as u32).collect(),
        };
        if let Some(bad) = indices.iter().find(|&&i| i as usize >= positions.len()) {
            return Err(invalid(
                &self.file,
                format!("{place} indices"),
                format!(
                    "index {bad} is out of range for {} vertices",
                    positions.len()
                ),
            ));
        }
        let indices: Vec<u32> = indices[..indices.len() / 3 * 3].to_vec();
        let normals: Vec<Vec3> = match reader.read_normals() {
            Some(n) => n.map(Vec3::from_array).collect(),
            None => generated_normals(&positions, &indices),
        };
        if let Some(n) = primitive.get(&gltf::Semantic::Normals) {
            let place = format!("{place} NORMAL (accessors[{}])", n.index());
            self.check_finite(&place, normals.iter().map(|n| n.to_array().to_vec()))?;
        }
        let uvs: Vec<[f32; 2]> = match reader.read_tex_coords(0) {
            Some(uv) => uv.into_f32().collect(),
            None => vec![[0.0, 0.0]; positions.len()],
        };
        if let Some(uv) = primitive.get(&gltf::Semantic::TexCoords(0)) {
            let place = format!("{place} TEXCOORD_0 (accessors[{}])", uv.index());
            self.check_finite(&place, uvs.iter().map(|uv| uv.to_vec()))?;
        }
        if normals.len() != positions.len() || uvs.len() != positions.len() {
            return Err(invalid(
                &self.file,
                place,
                "attribute counts differ from POSITION's",
            ));
        }
        Mesh::new(positions, normals, uvs, indices).map_err(|e| invalid(&self.file, place, e))
    }

    /// Every vertex of an attribute finite: NaN or infinite data is an error naming the first
    /// bad vertex (the GPU drew such triangles black and transparent, the reference lit them).
    fn check_finite(
        &self,
        place: &str,
        values: impl Iterator<Item = Vec<f32>>,
    ) -> Result<(), AssetError> {
        for (i, v) in values.enumerate() {
            if v.iter().any(|x| !x.is_finite()) {
                return Err(invalid(
                    &self.file,
                    place,
                    format!("vertex {i} is {v:?}: vertex data must be finite"),
                ));
            }
        }
        Ok(())
    }

    /// A mesh's triangle primitives merged (for a scene file's `Gltf` mesh).
    fn merged_mesh(&self, mesh: &gltf::Mesh, budget: &mut Budget) -> Result<Mesh, AssetError> {
        let (mut positions, mut normals, mut uvs, mut indices) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for primitive in mesh
            .primitives()
            .filter(|p| p.mode() == gltf::mesh::Mode::Triangles)
        {
            let place = format!("meshes[{}].primitives[{}]", mesh.index(), primitive.index());
            let part = self.primitive_mesh(&primitive, &place, budget)?;
            let base = positions.len() as u32;
            indices.extend(part.indices.iter().map(|i| i + base));
            positions.extend(part.positions);
            normals.extend(part.normals);
            uvs.extend(part.uvs);
        }
        if positions.len() as u64 > limits::MAX_VERTICES_PER_MESH
            || indices.len() as u64 / 3 > limits::MAX_TRIANGLES_PER_MESH
        {
            return Err(invalid(
                &self.file,
                format!("meshes[{}]", mesh.index()),
                format!(
                    "its primitives merged hold {} vertices and {} triangles; the limits per mesh \
                     are {} and {}",
                    positions.len(),
                    indices.len() / 3,
                    limits::MAX_VERTICES_PER_MESH,
                    limits::MAX_TRIANGLES_PER_MESH
                ),
            ));
        }
        Mesh::new(positions, normals, uvs, indices)
            .map_err(|e| invalid(&self.file, format!("meshes[{}]", mesh.index()), e))
    }
}

/// Area-weighted vertex normals, for meshes that come without.
fn generated_normals(positions: &[Vec3], indices: &[u32]) -> Vec<Vec3> {
    let mut normals = vec![Vec3::ZERO; positions.len()];
    for t in indices.chunks_exact(3) {
        let [a, b, c] = [0, 1, 2].map(|k| positions[t[k] as usize]);
        let n = (b - a).cross(c - a);
        for &i in t {
            normals[i as usize] += n;
        }
    }
    normals.iter().map(|n| n.normalize_or_zero()).collect()
}

/// The glTF mesh called `name` (or the first) from `file`, its primitives merged.
pub fn load_mesh(file: &Path, name: Option<&str>) -> Result<Mesh, AssetError> {
    load_mesh_limited(file, name, &mut Budget::default())
}

/// [`load_mesh`], spending from a scene's `budget`.
pub fn load_mesh_limited(
    file: &Path,
    name: Option<&str>,
    budget: &mut Budget,
) -> Result<Mesh, AssetError> {
    let source = Source::open(file)?;
    let mesh = match name {
        Some(name) => source
            .document
            .meshes()
            .find(|m| m.name() == Some(name))
            .ok_or_else(|| {
                let names: Vec<_> = source
                    .document
                    .meshes()
                    .filter_map(|m| m.name().map(str::to_string))
                    .collect();
                invalid(
                    file,
                    "meshes",
                    format!("no mesh named \"{name}\" (the file has {names:?})"),
                )
            })?,
        None => source
            .document
            .meshes()
            .next()
            .ok_or_else(|| invalid(file, "meshes", "the file has no mesh"))?,
    };
    source.merged_mesh(&mesh, budget)
}

/// What an import could not carry over.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct ImportReport {
    pub entities: usize,
    pub warnings: Vec<String>,
}

/// Checks and parses `bytes` as a glTF or GLB file named `file`, without spawning anything:
/// every mesh primitive is read. For fuzzing and validation.
pub fn check_bytes(bytes: &[u8], file: &Path) -> Result<(), AssetError> {
    let source = Source::from_bytes(bytes, file)?;
    let mut budget = Budget::default();
    for mesh in source.document.meshes() {
        source.merged_mesh(&mesh, &mut budget)?;
    }
    Ok(())
}

/// Spawns the default scene of `file` into `world`, under `parent` when given. With
/// `material_override`, every primitive gets that material instead of its own.
pub fn import_into(
    world: &mut World,
    file: &Path,
    parent: Option<Entity>,
    material_override: Option<Material>,
) -> Result<ImportReport, AssetError> {
    import_limited(
        world,
        file,
        parent,
        material_override,
        &mut Budget::default(),
    )
}

/// [`import_into`], spending from a scene's `budget` (entities, vertices, textures).
pub fn import_limited(
    world: &mut World,
    file: &Path,
    parent: Option<Entity>,
    material_override: Option<Material>,
    budget: &mut Budget,
) -> Result<ImportReport, AssetError> {
    let source = Source::open(file)?;
    let mut importer = Importer {
        source: &source,
        report: ImportReport::default(),
        materials: Vec::new(),
        meshes: HashMap::new(),
        opaque_copies: HashMap::new(),
        budget,
    };
    importer.import(world, parent, material_override)?;
    for warning in &importer.report.warnings {
        tracing::warn!(file = %file.display(), "glTF import: {warning}");
    }
    Ok(importer.report)
}

/// A World holding just the model in `file`; a camera framing it and a light are added when
/// the file has none, so that `game render model.glb` shows something.
pub fn load_world(file: &Path) -> Result<World, AssetError> {
    let mut world = crate::scene::new_world();
    import_into(&mut world, file, None, None)?;
    if world.query::<&Camera>().iter(&world).next().is_none() {
        crate::systems::run_pipeline(&mut world);
        let mut bounds = world.query::<&crate::scene::WorldBounds>();
        let (min, max) = bounds
            .iter(&world)
            .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), b| {
                (lo.min(b.aabb().min), hi.max(b.aabb().max))
            });
        let (center, radius) = if min.is_finite() {
            ((min + max) / 2.0, ((max - min).length() / 2.0).max(1e-3))
        } else {
            (DVec3::ZERO, 1.0)
        };
        let eye = center + DVec3::new(0.6, 0.5, 1.0).normalize() * radius * 2.8;
        world.spawn((
            Camera {
                projection: Projection::Perspective {
                    fov_y: 45f64.to_radians(),
                    near: radius * 0.01,
                    far: None,
                },
                ..Default::default()
            },
            Transform::from_translation(eye).looking_at(center, DVec3::Y),
        ));
        tracing::info!(file = %file.display(), "the model has no camera: added one framing it");
    }
    let has_light = world.query::<&PointLight>().iter(&world).next().is_some()
        || world.query::<&SpotLight>().iter(&world).next().is_some()
        || world
            .query::<&DirectionalLight>()
            .iter(&world)
            .next()
            .is_some();
    if !has_light {
        world.spawn((
            DirectionalLight::default(),
            Transform::IDENTITY.looking_at(DVec3::new(-0.5, -1.0, -0.7), DVec3::Y),
        ));
        tracing::info!(file = %file.display(), "the model has no light: added a directional light");
    }
    Ok(world)
}

struct Importer<'a> {
    source: &'a Source,
    report: ImportReport,
    /// glTF material index → engine material, converted once.
    materials: Vec<Option<Material>>,
    /// (mesh, primitive) → the engine mesh, read once however many nodes use it.
    meshes: HashMap<(usize, usize), MeshHandle>,
    /// Textures with their alpha made opaque, for OPAQUE materials.
    opaque_copies: HashMap<TextureHandle, TextureHandle>,
    budget: &'a mut Budget,
}

impl Importer<'_> {
    fn warn(&mut self, message: String) {
        if !self.report.warnings.contains(&message) {
            self.report.warnings.push(message);
        }
    }

    fn import(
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
        self.budget
            .add_entities(entities)
            .map_err(|e| invalid(&self.source.file, "nodes", e))?;
        // The graph is acyclic and its spawn count within the limit: a plain walk terminates.
        let mut stack: Vec<(gltf::Node, Option<Entity>)> =
            scene.nodes().map(|n| (n, parent)).collect();
        while let Some((node, parent)) = stack.pop() {
            let entity = self.spawn_node(world, &node, parent, material_override)?;
            stack.extend(node.children().map(|c| (c, Some(entity))));
        }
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
        let transform = match node.transform() {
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
        };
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
            .find(|s| **s != 0.0 && !(limits::MIN_SCALE..=limits::MAX_SCALE).contains(&s.abs()))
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
                world.spawn((
                    Name(format!(
                        "{} primitive {}",
                        mesh.name().unwrap_or("mesh"),
                        primitive.index()
                    )),
                    Transform::IDENTITY,
                    handle,
                    material,
                    ChildOf(id),
                ));
                self.report.entities += 1;
            }
        }
        Ok(id)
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
        };
        let mut result = result;
        crate::assets::textures::opaque_texture(world, &mut result, &mut self.opaque_copies);
        self.materials[index] = Some(result);
        Ok(result)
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
        let base = self.source.file.parent().unwrap_or(Path::new("."));
        let bytes: Result<Vec<u8>, String> = match image.source() {
            gltf::image::Source::View { view, .. } => {
                let buffer = &self.source.buffers[view.buffer().index()];
                view.offset()
                    .checked_add(view.length())
                    .and_then(|end| buffer.get(view.offset()..end))
                    .map(<[u8]>::to_vec)
                    .ok_or_else(|| "its buffer view is out of range".to_string())
            }
            gltf::image::Source::Uri { uri, .. } if uri.starts_with("data:") => data_uri(uri, 0),
            gltf::image::Source::Uri { uri, .. } => {
                let path = base.join(percent_decode(uri));
                files::read_capped(&path, limits::MAX_IMAGE_FILE_BYTES)
            }
        };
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

    #[test]
    fn percent_decoding_handles_escapes_and_plain_text() {
        assert_eq!(percent_decode("a%20b.bin"), "a b.bin");
        assert_eq!(percent_decode("plain.bin"), "plain.bin");
        assert_eq!(percent_decode("bad%2"), "bad%2");
        assert_eq!(
            percent_decode("%é%zz"),
            "%é%zz",
            "no panic on a multi-byte character"
        );
    }
}
