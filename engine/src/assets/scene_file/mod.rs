//! The scene file format: RON (Rusty Object Notation) read with serde, the convention of the
//! Bevy world. RON carries enums with data, optional values and tuples without ceremony, and
//! its parser reports line and column. Every field is documented in docs/SCENE_FORMAT.md.
//!
//! Checks happen in two places. Values are checked as they are read (a NaN, a shininess
//! below 0, an opacity outside [0, 1], a cone angle out of range, attenuation all zero), so
//! the parser's position names the place. References between parts of the file (a parent, a
//! material, a mesh, a texture, a file on disk) are checked after reading, and the message
//! points at where the name is written.
//!
//! `schema` is what may be written; `build` turns it into a World; `edit` changes a loaded
//! scene and its World together; `write` saves the schema back to RON; this file parses,
//! places errors and loads.

mod build;
pub mod edit;
mod places;
mod schema;
mod write;

pub use build::FileEntities;
pub use schema::*;
pub use write::{rebased, save, save_as, scene_to_ron};

use std::path::{Path, PathBuf};

use bevy_ecs::prelude::*;

use super::{AssetError, did_you_mean, ron_options};
use crate::assets::files;
use crate::limits::Budget;
use crate::scene::Name;

use build::Builder;
pub(crate) use places::{find_place, place_of};

/// Parses scene text; `file` names it in messages.
pub fn parse(source: &str, file: &Path) -> Result<SceneFile, AssetError> {
    ron_options().from_str::<SceneFile>(source).map_err(|e| {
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
    let source = files::read_text(path)?;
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
/// [`crate::limits::MAX_SCENE_FILE_BYTES`], UTF-8 (a leading byte-order mark is allowed).
pub fn load(path: &Path) -> Result<World, AssetError> {
    let source = files::read_text(path)?;
    load_str(&source, path)
}

/// Builds a World from scene text; relative paths in it are taken from `path`'s folder.
pub fn load_str(source: &str, path: &Path) -> Result<World, AssetError> {
    load_document_str(source, path).map(|(world, _)| world)
}

/// Reads a scene file into a new World and keeps what the file said, for [`edit`] and
/// [`save`].
pub fn load_document(path: &Path) -> Result<(World, SceneFile), AssetError> {
    let source = files::read_text(path)?;
    load_document_str(&source, path)
}

/// [`load_str`], keeping the parsed file beside the World.
pub fn load_document_str(source: &str, path: &Path) -> Result<(World, SceneFile), AssetError> {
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
    Ok((world, scene))
}
