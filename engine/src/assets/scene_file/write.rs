//! Writing a scene file: the schema a file was read into (with any edits applied to it)
//! serialized back to RON.
//!
//! Why from the schema and not from the World: a World has lost what the file said, and only
//! the file's words load back to the same World. A mesh is a handle into a store (was it a
//! `Sphere(...)` or a glTF mesh?), a model's imported entities are not written in the file, a
//! material preset became coefficients, a `look_at` became a quaternion, degrees became
//! radians. Rebuilding a description from the World would have to guess each of these, and
//! would round-trip only up to rounding (radians → degrees → radians). Keeping the parsed
//! [`SceneFile`] and editing it beside the World (as the lighting lab's edits do) writes back
//! exactly what loads as the edited World: the untouched parts are the values that were read, the edited
//! parts the values the World was built from.
//!
//! Numbers are exact: every field writes the f64 whose reading gives the same bits in the
//! precision it is used in ([`super::schema::ExactF64`]). The writer is serde's derive on the
//! schema, so a new field of the format (a setting, say) is written by the line that declares
//! it.

use std::path::{Component, Path, PathBuf};

use super::schema::{MeshDef, SceneFile};
use crate::assets::AssetError;

/// The scene as RON text in the scene format: one entity a line, a header saying where it
/// came from.
pub fn scene_to_ron(scene: &SceneFile) -> Result<String, AssetError> {
    let config = ron::ser::PrettyConfig::new()
        .struct_names(false)
        .depth_limit(2)
        .indentor("    ".to_string());
    let body = ron::ser::to_string_pretty(scene, config).map_err(|e| AssetError::Write {
        file: "(the scene being saved)".into(),
        reason: e.to_string(),
    })?;
    Ok(format!(
        "// Written by the viewer's lighting lab (engine::assets::scene_file::write); the format is docs/SCENE_FORMAT.md.\n{body}\n"
    ))
}

/// Writes the scene to `path` (through a file beside it, flushed to the disk and renamed into
/// place, so that a failed write leaves the old file whole). A write that fails part way (a
/// full disk, a file size limit) removes the partial file beside it. The flush is what finds a
/// full disk on file systems that allocate late (ext4, XFS): there `write` succeeds and only
/// `fsync` reports ENOSPC.
pub fn save(scene: &SceneFile, path: &Path) -> Result<(), AssetError> {
    let text = scene_to_ron(scene)?;
    let io = |e: std::io::Error| AssetError::Write {
        file: path.to_path_buf(),
        reason: crate::assets::files::write_error_reason(&e),
    };
    let mut temporary = path.as_os_str().to_owned();
    temporary.push(".saving");
    let temporary = std::path::PathBuf::from(temporary);
    let written = std::fs::File::create(&temporary).and_then(|mut file| {
        std::io::Write::write_all(&mut file, text.as_bytes())?;
        file.sync_all()
    });
    let renamed = written.and_then(|()| std::fs::rename(&temporary, path));
    if renamed.is_err() {
        let _ = std::fs::remove_file(&temporary);
    }
    renamed.map_err(io)
}

/// Saves a scene read from `from` to `to`: its relative paths (textures, glTF meshes, models)
/// rewritten to name the same files from `to`'s folder.
pub fn save_as(scene: &SceneFile, from: &Path, to: &Path) -> Result<(), AssetError> {
    save(&rebased(scene, from, to), to)
}

/// The scene with each relative file path changed so that, read from `to`'s folder, it names
/// the file it named from `from`'s (unchanged when both are in one folder).
pub fn rebased(scene: &SceneFile, from: &Path, to: &Path) -> SceneFile {
    let folder = |p: &Path| {
        let dir = p.parent().filter(|d| !d.as_os_str().is_empty());
        absolute(dir.unwrap_or(Path::new(".")))
    };
    let (from_dir, to_dir) = (folder(from), folder(to));
    let mut scene = scene.clone();
    if from_dir == to_dir {
        return scene;
    }
    let rebase = |p: &mut String| {
        if !Path::new(p.as_str()).is_absolute() {
            let target = absolute(&from_dir.join(&*p));
            *p = relative(&to_dir, &target)
                .to_string_lossy()
                .replace('\\', "/");
        }
    };
    for texture in scene.textures.values_mut() {
        rebase(&mut texture.path);
    }
    for mesh in scene.meshes.values_mut() {
        if let MeshDef::Gltf { path, .. } = mesh {
            rebase(path);
        }
    }
    for entity in &mut scene.entities {
        if let Some(model) = &mut entity.model {
            rebase(&mut model.path);
        }
    }
    scene
}

/// `p` made absolute, symbolic links and `..` resolved where it exists.
fn absolute(p: &Path) -> PathBuf {
    std::fs::canonicalize(p)
        .or_else(|_| std::path::absolute(p))
        .unwrap_or_else(|_| p.to_path_buf())
}

/// The path from folder `base` to `target`, both absolute.
fn relative(base: &Path, target: &Path) -> PathBuf {
    let base: Vec<Component> = base.components().collect();
    let target: Vec<Component> = target.components().collect();
    let common = base.iter().zip(&target).take_while(|(a, b)| a == b).count();
    let mut path = PathBuf::new();
    for _ in common..base.len() {
        path.push("..");
    }
    for c in &target[common..] {
        path.push(c);
    }
    path
}
