//! Loading scenes from files: the engine's RON scene format and glTF 2.0 models.
//!
//! Every failure is an [`AssetError`] naming the file and the place in it (line and column
//! for scene files, the JSON path for glTF), never a panic.
//!
//! The files, each importing only those below it: `timeline` (demo files) over `scene_file`
//! (RON scenes) over `gltf` (models), which share `textures` (what an importer does with a
//! material's texture) and `files` (regular files read within their limits). The limits
//! themselves are [`crate::limits`].

pub mod files;
pub mod gltf;
pub mod scene_file;
mod textures;
pub mod timeline;

use std::path::PathBuf;

/// What went wrong loading an asset, and where.
#[derive(Debug, thiserror::Error)]
pub enum AssetError {
    /// A file could not be read.
    #[error("{file}: cannot read: {reason}")]
    Read { file: PathBuf, reason: String },
    /// A file could not be written (a scene being saved).
    #[error("{file}: cannot write: {reason}")]
    Write { file: PathBuf, reason: String },
    /// The file was read but is not valid; `place` says where (line and column, or the part
    /// of a glTF file).
    #[error("{file}:{place}: {message}")]
    Invalid {
        file: PathBuf,
        place: String,
        message: String,
    },
}

impl AssetError {
    pub(crate) fn invalid(
        file: impl Into<PathBuf>,
        place: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        AssetError::Invalid {
            file: file.into(),
            place: place.into(),
            message: message.into(),
        }
    }
}

/// How the engine reads RON (scene and demo files): an optional value may be written as
/// `Some(v)` or as the plain `v` (RON's `implicit_some`), one convention for every optional
/// field. Files written either way before still read as they did.
pub(crate) fn ron_options() -> ron::Options {
    ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
}

/// The edit distance between two short strings, for "did you mean" hints.
pub(crate) fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut previous = row[0];
        row[0] = i + 1;
        for j in 0..b.len() {
            let current = row[j + 1];
            row[j + 1] = if ca == b[j] {
                previous
            } else {
                1 + previous.min(row[j]).min(row[j + 1])
            };
            previous = current;
        }
    }
    row[b.len()]
}

/// The closest of `candidates` to `found`, when it is close enough to be a typo.
pub(crate) fn did_you_mean<'a>(
    found: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<&'a str> {
    candidates
        .into_iter()
        .map(|c| (edit_distance(found, c), c))
        .filter(|(d, c)| *d <= (c.len() / 3).max(2))
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}
