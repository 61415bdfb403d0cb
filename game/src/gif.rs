//! `game gif DIR --out FILE.gif`: an animated GIF of the frames `game demo --headless` wrote
//! into DIR, wherever they were rendered (the shards of a batch job, see docs/BATCH.md).
//!
//! Every frame file is checked before the first is decoded, so a folder that would fail
//! fails at once and leaves no partial GIF: the frames are the files named
//! `frame_NNNNN.png`; their numbers must run without a gap; each must be a regular file of at
//! most [`MAX_IMAGE_FILE_BYTES`] whose header says PNG, with the size of the first and a size
//! the renderer could have made ([`check_frame_size`]). The sizes come from the headers, so a
//! small file that declares a huge image is refused before anything is allocated. Other files
//! are left alone (a volume's `lost+found`, logs), except names that start `frame_` without
//! being a frame's, which are most likely a mistake.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};
use engine::assets::files::{check_regular_file, read_prefix};
use engine::limits::{MAX_DEMO_FRAMES, MAX_FPS, MAX_IMAGE_FILE_BYTES, check_frame_size};

use crate::demo::GifWriter;

#[derive(clap::Args)]
pub struct GifArgs {
    /// The folder of frame_NNNNN.png files (from `game demo --headless --out DIR`).
    pub dir: PathBuf,
    /// The GIF to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Frames a second (the demo's `fps`; demos default to 30).
    #[arg(long, default_value_t = 30, conflicts_with = "demo")]
    pub fps: u32,
    /// The demo the frames are of: its frame rate, and the frames must be all of its frames,
    /// 0 to its last (so a batch job that lost a shard fails here, naming the first missing).
    #[arg(long)]
    pub demo: Option<PathBuf>,
}

/// The frame number of a file named `frame_NNNNN.png`, as `game demo` writes it (at least five
/// digits, no extra leading zeros); `Err` for other names that start `frame_`, `Ok(None)` for
/// the rest.
fn frame_number(name: &str) -> Result<Option<u32>, String> {
    let Some(rest) = name.strip_prefix("frame_") else {
        return Ok(None);
    };
    let why = || {
        format!("{name} is not a frame's name: frames are frame_NNNNN.png (game demo writes them)")
    };
    let digits = rest.strip_suffix(".png").ok_or_else(why)?;
    if !digits.bytes().all(|b| b.is_ascii_digit()) {
        return Err(why());
    }
    let number: u32 = digits.parse().map_err(|_| why())?;
    if format!("{number:05}") != digits {
        return Err(why());
    }
    Ok(Some(number))
}

/// The frames in `dir`, by number, each checked as the module docs say: the first's number,
/// their paths and the size they share.
fn list_frames(dir: &Path) -> Result<(u32, Vec<PathBuf>, (u32, u32))> {
    let entries =
        std::fs::read_dir(dir).with_context(|| format!("cannot read {}", dir.display()))?;
    let mut frames = BTreeMap::new();
    for entry in entries {
        let entry = entry.with_context(|| format!("cannot read {}", dir.display()))?;
        let name = entry.file_name();
        let Some(name) = name.to_str() else {
            continue;
        };
        if let Some(number) = frame_number(name).map_err(|e| anyhow!("{}: {e}", dir.display()))? {
            if frames.len() as u64 >= MAX_DEMO_FRAMES {
                bail!(
                    "{} holds more than {MAX_DEMO_FRAMES} frames, the most a demo has",
                    dir.display()
                );
            }
            frames.insert(number, entry.path());
        }
    }
    let (Some(&first), Some(&last)) = (frames.keys().next(), frames.keys().next_back()) else {
        bail!(
            "{} holds no frames (frame_NNNNN.png files from game demo --headless --out)",
            dir.display()
        );
    };
    if let Some(missing) = (first..=last).find(|n| !frames.contains_key(n)) {
        bail!(
            "{}: frame_{missing:05}.png is missing (frames {first} to {last} are there otherwise); \
             render it (game demo … --frames {missing}..{}) or rerun the shard that has it",
            dir.display(),
            missing + 1
        );
    }
    let mut size = None;
    for path in frames.values() {
        let here = png_size(path)?;
        let expected = *size.get_or_insert(here);
        if here != expected {
            bail!(
                "{} is {}x{}, but the frames before it are {}x{}: mixed sizes cannot make one GIF",
                path.display(),
                here.0,
                here.1,
                expected.0,
                expected.1
            );
        }
    }
    let size = size.expect("at least one frame");
    Ok((first, frames.into_values().collect(), size))
}

/// The size a PNG file declares, from its header; refuses a file that is not a regular file,
/// too large, not a PNG, or of a size the renderer would not have made.
fn png_size(path: &Path) -> Result<(u32, u32)> {
    check_regular_file(path, MAX_IMAGE_FILE_BYTES).map_err(anyhow::Error::msg)?;
    // The signature, not the name: the image crate would go by the `.png` extension.
    let signature = read_prefix(path, 8).map_err(anyhow::Error::msg)?;
    if signature != b"\x89PNG\r\n\x1a\n" {
        bail!("{} is not a PNG file", path.display());
    }
    let mut reader = image::ImageReader::open(path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    reader.set_format(image::ImageFormat::Png);
    let (width, height) = reader
        .into_dimensions()
        .with_context(|| format!("{}: not a readable PNG", path.display()))?;
    check_frame_size(width, height, 0, true).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    Ok((width, height))
}

/// Decodes one checked frame, with the decoder held to the size its header declared.
fn decode(path: &Path, (width, height): (u32, u32)) -> Result<image::RgbaImage> {
    let mut reader = image::ImageReader::open(path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    reader.set_format(image::ImageFormat::Png);
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(width);
    limits.max_image_height = Some(height);
    // The RGBA8 image and the decoder's rows, at 16-bit RGBA and twice over.
    limits.max_alloc = Some(width as u64 * height as u64 * 16 + (1 << 20));
    reader.limits(limits);
    let image = reader
        .decode()
        .with_context(|| format!("{}: not a readable PNG", path.display()))?;
    Ok(image.into_rgba8())
}

/// Writes the frames of `args.dir` in order into `args.out`; the number of frames written.
/// A failure after the GIF was started removes it rather than leave a short one.
pub fn run(args: &GifArgs) -> Result<usize> {
    crate::args::check_output(&args.out, "gif")?;
    if !args.dir.is_dir() {
        bail!("{} is not a folder of frames", args.dir.display());
    }
    let (fps, expected) = match &args.demo {
        Some(demo) => {
            let (_, timeline) = engine::assets::timeline::load(demo)?;
            (timeline.fps, Some((demo, timeline.frame_count())))
        }
        None => (args.fps, None),
    };
    if fps == 0 || fps > MAX_FPS {
        bail!("--fps {fps} is not a frame rate: it must be 1 to {MAX_FPS}");
    }
    let (first, frames, size) = list_frames(&args.dir)?;
    if let Some((demo, count)) = expected {
        let last = first + frames.len() as u32 - 1;
        if first != 0 || last + 1 != count {
            let missing = if first != 0 { 0 } else { last + 1 };
            bail!(
                "{}: frames {first} to {last} are there, but {} has frames 0 to {}{}",
                args.dir.display(),
                demo.display(),
                count - 1,
                if missing < count {
                    format!(": frame_{missing:05}.png is missing")
                } else {
                    String::new()
                }
            );
        }
    }
    let mut gif = GifWriter::create(&args.out, fps)?;
    let written = frames
        .iter()
        .try_for_each(|path| gif.push(decode(path, size)?));
    drop(gif);
    if let Err(error) = written {
        let _ = std::fs::remove_file(&args.out);
        return Err(error);
    }
    tracing::info!(
        frames = frames.len(),
        "wrote {} ({}x{}, {fps} fps)",
        args.out.display(),
        size.0,
        size.1,
    );
    Ok(frames.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_names_game_demo_writes_are_frames() {
        assert_eq!(frame_number("frame_00000.png"), Ok(Some(0)));
        assert_eq!(frame_number("frame_99999.png"), Ok(Some(99_999)));
        assert_eq!(frame_number("frame_123456.png"), Ok(Some(123_456)));
        assert_eq!(frame_number("lost+found"), Ok(None));
        assert_eq!(frame_number("notes.txt"), Ok(None));
        for bad in [
            "frame_00001.jpg",
            "frame_1.png",
            "frame_000001.png",
            "frame_0000x.png",
            "frame_+0001.png",
            "frame_00001.PNG",
            "frame_99999999999.png",
        ] {
            assert!(frame_number(bad).is_err(), "{bad} was taken for a frame");
        }
    }
}
