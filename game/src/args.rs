//! Command-line values shared by the commands: parsing, and the checks made before any work.

use anyhow::{Context, Result, bail};
use engine::scene::Shading;
use glam::UVec2;

/// `on` / `off` (also true/false, yes/no, 1/0).
pub(crate) fn parse_switch(s: &str) -> Result<bool, String> {
    match s.to_ascii_lowercase().as_str() {
        "on" | "true" | "yes" | "1" => Ok(true),
        "off" | "false" | "no" | "0" => Ok(false),
        _ => Err(format!("{s:?} is not on or off")),
    }
}

pub(crate) fn parse_shading(s: &str) -> Result<Shading, String> {
    s.parse()
}

pub(crate) fn parse_size(s: &str) -> Result<UVec2, String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("size {s:?} must look like WIDTHxHEIGHT, e.g. 1280x720"))?;
    let parse = |v: &str| {
        v.trim()
            .parse::<u32>()
            .map_err(|e| format!("size {s:?}: {v:?} is not a whole number ({e})"))
    };
    Ok(UVec2::new(parse(w)?, parse(h)?))
}

/// Refuses an output path that cannot be written before any work is done: a directory, a
/// name without the expected extension (the image crate picks the format from it), a folder
/// that does not exist or cannot be written. A file that did not exist is not left behind.
pub(crate) fn check_output(path: &std::path::Path, extension: &str) -> Result<()> {
    let shown = path.display();
    if path.is_dir() {
        bail!("cannot write {shown}: it is a directory; give a file name ending in .{extension}");
    }
    let ok = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case(extension));
    if !ok {
        bail!("cannot write {shown}: the file name must end in .{extension}");
    }
    let existed = path.exists();
    std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(false)
        .open(path)
        .with_context(|| format!("cannot write {shown}"))?;
    if !existed {
        std::fs::remove_file(path).with_context(|| format!("cannot write {shown}"))?;
    }
    Ok(())
}

/// Refuses a render size of 0, or one whose frame (and `references` reference images) would
/// need more memory than [`engine::limits::MAX_FRAME_BYTES`]; the adapter's own limit
/// is checked when the renderer starts.
pub(crate) fn check_size(size: UVec2, references: u64, gpu: bool) -> Result<()> {
    if size.x == 0 || size.y == 0 {
        bail!(
            "render size {}x{} is not allowed: each side must be at least 1",
            size.x,
            size.y
        );
    }
    engine::limits::check_frame_size(size.x, size.y, references, gpu).map_err(anyhow::Error::msg)
}
