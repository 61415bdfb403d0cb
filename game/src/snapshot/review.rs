//! `game snapshot --review DIR`: the failed cases of a run, reviewed in a window
//! (`crate::viewer::review`), each accepted (its golden becomes the actual picture) or
//! rejected, as `cargo insta review` does for text.
//!
//! The contract on disk is a manifest, `DIR/review.json`, that every comparing run writes
//! into its failures folder (the `--report` folder, else `target/snapshot-failures`) beside
//! the pictures: per failed case its name, the golden it was held to (an absolute path, so
//! that the review may run from any folder), the file names of its three pictures in DIR,
//! and the limits it broke. A run rewrites it whole, so it never lists a case of an older run
//! (a run with no failure empties one that is there). Rejected: finding the cases from the
//! file names in DIR (`NAME.actual.png`…): they do not say where the golden lives, and
//! pictures of older runs and of passing cases (which `--report` writes too) would look like
//! failures.
//!
//! What the review reads is checked before it is used: the manifest and every picture are
//! read as regular files of capped size, every PNG's header is read before it is decoded
//! (a small file declaring a huge picture is refused, not allocated), the three pictures of a
//! case must be of one size, and the manifest's file names must be plain names in DIR. Each
//! failure is an error naming the file.
//!
//! Accepting writes the actual picture's bytes (those shown) over the golden atomically: into
//! a temporary file beside it, then renamed over it. It refuses a golden that changed since
//! the run (it no longer holds the picture the run compared), so that a review never
//! overwrites a newer golden. Rejecting an accepted case puts the old golden back. At the end
//! the manifest keeps the cases not accepted.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};
use engine::assets::files::read_capped;
use engine::limits::{MAX_IMAGE_FILE_BYTES, check_texture_size};
use engine::snapshot::FailureFiles;
use image::RgbaImage;
use serde::{Deserialize, Serialize};

use crate::viewer::review::{self as window, Case, Decision};

/// The manifest's name in the failures folder.
pub const MANIFEST: &str = "review.json";

/// The manifest's format; another is refused.
const VERSION: u32 = 1;

/// A manifest this large is not one a run wrote (a case is a few hundred bytes).
const MAX_MANIFEST_BYTES: u64 = 4 << 20;

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    version: u32,
    cases: Vec<Entry>,
}

/// One failed case in the manifest.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Entry {
    pub name: String,
    /// The golden PNG the case was held to (absolute).
    pub golden: PathBuf,
    /// The pictures the failure wrote, as file names in the manifest's folder.
    pub actual: String,
    pub expected: String,
    pub diff: String,
    /// The limits it broke, one line each.
    pub breaches: Vec<String>,
}

impl Entry {
    /// The entry of a case that failed against `golden`, its pictures in `files`.
    pub fn new(
        name: &str,
        golden: &Path,
        files: &FailureFiles,
        breaches: &[String],
    ) -> Result<Self> {
        let file_name = |path: &Path| {
            path.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .with_context(|| format!("{} has no file name", path.display()))
        };
        Ok(Self {
            name: name.to_string(),
            golden: std::path::absolute(golden)
                .with_context(|| format!("the absolute path of {}", golden.display()))?,
            actual: file_name(&files.actual)?,
            expected: file_name(&files.golden)?,
            diff: file_name(&files.diff)?,
            breaches: breaches.to_vec(),
        })
    }
}

/// Writes `dir/review.json` listing `cases`, atomically; where nothing failed and no manifest
/// is there, writes nothing (a passing run leaves no folder behind). The manifest's path, if
/// written.
pub fn write_manifest(dir: &Path, cases: &[Entry]) -> Result<Option<PathBuf>> {
    let path = dir.join(MANIFEST);
    if cases.is_empty() && !path.exists() {
        return Ok(None);
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let manifest = Manifest {
        version: VERSION,
        cases: cases.to_vec(),
    };
    let text = serde_json::to_string_pretty(&manifest).expect("a manifest serialises");
    write_atomically(&path, text.as_bytes())?;
    Ok(Some(path))
}

/// Writes `bytes` to a temporary file beside `path`, then renames it over `path`: a reader
/// sees the old file or the new one, never a part.
fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let name = path
        .file_name()
        .with_context(|| format!("{} has no file name", path.display()))?;
    let temporary = path.with_file_name(format!(
        ".{}.{}.tmp",
        name.to_string_lossy(),
        std::process::id()
    ));
    let written = (|| -> std::io::Result<()> {
        let mut file = std::fs::File::create(&temporary)?;
        file.write_all(bytes)?;
        file.sync_all()?;
        std::fs::rename(&temporary, path)
    })();
    if let Err(e) = written {
        let _ = std::fs::remove_file(&temporary);
        return Err(anyhow!("cannot write {}: {e}", path.display()));
    }
    Ok(())
}

/// Reads the manifest of `dir`.
fn read_manifest(dir: &Path) -> Result<Vec<Entry>> {
    let path = dir.join(MANIFEST);
    let bytes = read_capped(&path, MAX_MANIFEST_BYTES).map_err(|reason| {
        anyhow!(
            "no review manifest to read: {reason}; a failing `game snapshot` run writes it \
             into its --report folder (else target/snapshot-failures)"
        )
    })?;
    let manifest: Manifest = serde_json::from_slice(&bytes)
        .map_err(|e| anyhow!("{} is not a review manifest: {e}", path.display()))?;
    if manifest.version != VERSION {
        bail!(
            "{} is a review manifest of version {}; this game reads version {VERSION} \
             (run game snapshot again)",
            path.display(),
            manifest.version
        );
    }
    for (i, case) in manifest.cases.iter().enumerate() {
        if manifest.cases[..i].iter().any(|c| c.golden == case.golden) {
            bail!(
                "{}: two cases hold the golden {}",
                path.display(),
                case.golden.display()
            );
        }
        if case.golden.extension().is_none_or(|e| e != "png") {
            bail!(
                "{}: case {:?}: its golden {} is not a .png file",
                path.display(),
                case.name,
                case.golden.display()
            );
        }
    }
    Ok(manifest.cases)
}

/// A file the manifest names in `dir`: a plain file name, nothing that leads out of it.
fn beside(dir: &Path, name: &str, manifest: &Path) -> Result<PathBuf> {
    let plain = Path::new(name)
        .file_name()
        .is_some_and(|n| n == std::ffi::OsStr::new(name));
    if !plain || name.contains('\\') {
        bail!(
            "{}: {name:?} is not a file name in {} (no folders, no ..)",
            manifest.display(),
            dir.display()
        );
    }
    Ok(dir.join(name))
}

/// A PNG file's bytes and its picture: a regular file of at most [`MAX_IMAGE_FILE_BYTES`],
/// the PNG signature, the size in its header checked before decoding, the decoder held to it.
fn read_png(path: &Path) -> Result<(Vec<u8>, RgbaImage)> {
    let bytes = read_capped(path, MAX_IMAGE_FILE_BYTES).map_err(anyhow::Error::msg)?;
    if !bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        bail!("{} is not a PNG file", path.display());
    }
    let bad = |e: &dyn std::fmt::Display| anyhow!("{}: not a readable PNG: {e}", path.display());
    let (width, height) =
        engine::scene::Texture::encoded_dimensions(&bytes).map_err(|e| bad(&e))?;
    check_texture_size(width, height).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(width);
    limits.max_image_height = Some(height);
    // The decoded picture (up to 16 bytes a pixel for 16-bit RGBA) and its RGBA8 copy.
    limits.max_alloc = Some(width as u64 * height as u64 * 20 + (1 << 20));
    let mut reader =
        image::ImageReader::with_format(std::io::Cursor::new(&bytes), image::ImageFormat::Png);
    reader.limits(limits);
    let picture = reader.decode().map_err(|e| bad(&e))?.into_rgba8();
    Ok((bytes, picture))
}

/// A case of the manifest with its pictures, and the actual picture's bytes (what accepting
/// writes).
fn load_case(dir: &Path, entry: &Entry) -> Result<(Case, Vec<u8>)> {
    let manifest = dir.join(MANIFEST);
    let read = |name: &str| read_png(&beside(dir, name, &manifest)?);
    let (actual_bytes, actual) = read(&entry.actual)?;
    let (_, golden) = read(&entry.expected)?;
    let (_, diff) = read(&entry.diff)?;
    for (name, picture) in [(&entry.expected, &golden), (&entry.diff, &diff)] {
        if picture.dimensions() != actual.dimensions() {
            bail!(
                "{} is {}x{}, but {} is {}x{}: the pictures of case {:?} must be of one size",
                dir.join(name).display(),
                picture.width(),
                picture.height(),
                dir.join(&entry.actual).display(),
                actual.width(),
                actual.height(),
                entry.name
            );
        }
    }
    let case = Case {
        name: entry.name.clone(),
        golden,
        actual,
        diff,
        breaches: entry.breaches.clone(),
    };
    Ok((case, actual_bytes))
}

/// The goldens the review writes, and what it did to each.
struct Goldens<'a> {
    dir: &'a Path,
    entries: &'a [Entry],
    actual_bytes: Vec<Vec<u8>>,
    /// The golden's bytes before it was accepted (None: there was none), to put back.
    replaced: Vec<Option<Option<Vec<u8>>>>,
    decided: Vec<Option<Decision>>,
}

impl Goldens<'_> {
    fn decide(
        &mut self,
        i: usize,
        case: &Case,
        decision: Decision,
        before: Option<Decision>,
    ) -> Result<()> {
        let golden = &self.entries[i].golden;
        match (decision, before) {
            (Decision::Accept, _) => {
                let old = self.unchanged_golden(i, case)?;
                write_atomically(golden, &self.actual_bytes[i])?;
                self.replaced[i] = Some(old);
            }
            (Decision::Reject, Some(Decision::Accept)) => match self.replaced[i].take().flatten() {
                Some(old) => write_atomically(golden, &old)?,
                None => std::fs::remove_file(golden)
                    .with_context(|| format!("cannot remove {}", golden.display()))?,
            },
            (Decision::Reject, _) => {}
        }
        self.decided[i] = Some(decision);
        Ok(())
    }

    /// The golden's bytes (None: it is gone), when it still holds the picture the run
    /// compared; an error naming it when it changed since.
    fn unchanged_golden(&self, i: usize, case: &Case) -> Result<Option<Vec<u8>>> {
        let entry = &self.entries[i];
        if !entry.golden.exists() {
            // Removed since the run: the accepted picture is a new golden.
            return Ok(None);
        }
        let changed = match read_png(&entry.golden) {
            Ok((bytes, picture)) if picture == case.golden => return Ok(Some(bytes)),
            Ok(_) => "it holds another picture".to_string(),
            Err(e) => format!("{e:#}"),
        };
        bail!(
            "{}: not written: the golden changed since the run that failed ({changed}, not \
             the one in {}); run game snapshot again",
            entry.golden.display(),
            self.dir.join(&entry.expected).display()
        )
    }
}

/// Reviews the failed cases listed in `dir`'s manifest in a window (or as `script` says);
/// prints what was decided; an error while a case is rejected or left undecided.
pub fn review(dir: &Path, script: Option<&Path>) -> Result<()> {
    let entries = read_manifest(dir)?;
    if entries.is_empty() {
        println!(
            "nothing to review: {} lists no failed case",
            dir.join(MANIFEST).display()
        );
        return Ok(());
    }
    let (cases, actual_bytes): (Vec<Case>, Vec<Vec<u8>>) = entries
        .iter()
        .map(|entry| load_case(dir, entry))
        .collect::<Result<Vec<_>>>()?
        .into_iter()
        .unzip();
    let mut goldens = Goldens {
        dir,
        entries: &entries,
        actual_bytes,
        replaced: vec![None; entries.len()],
        decided: vec![None; entries.len()],
    };
    let ran = window::run(&cases, script, &mut |i, decision, before| {
        goldens.decide(i, &cases[i], decision, before)
    });
    // What was written stands whether or not the window ended well.
    let decided = goldens.decided;
    let count = |d: Option<Decision>| decided.iter().filter(|x| **x == d).count();
    let (accepted, rejected, left) = (
        count(Some(Decision::Accept)),
        count(Some(Decision::Reject)),
        count(None),
    );
    for (entry, decision) in entries.iter().zip(&decided) {
        match decision {
            Some(Decision::Accept) => println!(
                "accepted {}: {} is now its actual picture",
                entry.name,
                entry.golden.display()
            ),
            Some(Decision::Reject) => println!("rejected {}: its golden stays", entry.name),
            None => println!("left     {}: undecided", entry.name),
        }
    }
    println!(
        "review of {}: accepted {accepted}, rejected {rejected}, left {left} of {}",
        dir.display(),
        entries.len()
    );
    let kept: Vec<Entry> = entries
        .iter()
        .zip(&decided)
        .filter(|(_, d)| **d != Some(Decision::Accept))
        .map(|(e, _)| e.clone())
        .collect();
    write_manifest(dir, &kept)?;
    ran?;
    if rejected + left > 0 {
        bail!(
            "{rejected} rejected and {left} left undecided of {} cases: their goldens still fail",
            entries.len()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("review-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn the_manifest_names_only_files_in_its_folder() {
        let d = Path::new("/x");
        let m = Path::new("/x/review.json");
        assert_eq!(
            beside(d, "a.actual.png", m).unwrap(),
            d.join("a.actual.png")
        );
        for bad in [
            "../a.png",
            "/etc/passwd",
            "sub/a.png",
            "..",
            ".",
            "",
            "a\\b.png",
        ] {
            let e = beside(d, bad, m).unwrap_err().to_string();
            assert!(
                e.contains("review.json") && e.contains("not a file name"),
                "{bad}: {e}"
            );
        }
    }

    #[test]
    fn an_atomic_write_replaces_the_file_and_leaves_no_temporary() {
        let d = dir("atomic");
        let path = d.join("g.png");
        std::fs::write(&path, b"old").unwrap();
        write_atomically(&path, b"new").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), 1);
        let e = write_atomically(&d.join("no/such/g.png"), b"x").unwrap_err();
        assert!(e.to_string().contains("no/such/g.png"), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
    }
}
