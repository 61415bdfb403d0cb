//! `game demo DEMO`: play a demo timeline in the window, or render its frames headless to PNG
//! files (and an animated GIF) with a progress bar.
//!
//! The GIF is encoded frame by frame as the frames are rendered, so memory stays at one frame
//! whatever the demo's length (holding every frame would take 1.2 MB a frame at 640×480,
//! 2.9 GB for 2 400 frames), and its path and the output folder are checked before the first
//! frame.
//!
//! PNG and GIF encoding happen on a thread of their own ([`FrameWriter`]) while the next frame
//! renders; a bounded queue of [`QUEUED_FRAMES`] frames between the two keeps memory bounded
//! when encoding is the slower side. The files are those the renderer's thread wrote before:
//! the same images through the same encoders, in the same order.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use engine::assets::timeline;
use engine::render::Renderer;
use glam::UVec2;

use crate::shard::Shard;

/// An animated GIF written a frame at a time, so that memory stays at one frame whatever the
/// number of frames: `game demo --gif` and `game gif` both write through it, so a GIF
/// assembled from PNG frames is the file the demo would have written.
pub struct GifWriter {
    encoder: image::codecs::gif::GifEncoder<std::io::BufWriter<std::fs::File>>,
    delay: image::Delay,
    path: PathBuf,
}

impl GifWriter {
    /// Creates `path`, a GIF that loops forever at `fps` frames a second.
    pub fn create(path: &Path, fps: u32) -> Result<Self> {
        let file = std::fs::File::create(path)
            .with_context(|| format!("cannot write {}", path.display()))?;
        let mut encoder =
            image::codecs::gif::GifEncoder::new_with_speed(std::io::BufWriter::new(file), 10);
        encoder
            .set_repeat(image::codecs::gif::Repeat::Infinite)
            .with_context(|| format!("writing {}", path.display()))?;
        Ok(Self {
            encoder,
            delay: image::Delay::from_numer_denom_ms(1000, fps),
            path: path.to_owned(),
        })
    }

    /// Encodes the next frame.
    pub fn push(&mut self, image: image::RgbaImage) -> Result<()> {
        self.encoder
            .encode_frame(image::Frame::from_parts(image, 0, 0, self.delay))
            .with_context(|| format!("writing {}", self.path.display()))
    }
}

/// Writes `out/frame_NNNNN.png` through a hidden file renamed into place, so that a render
/// killed mid-write (a preempted batch pod) leaves no truncated frame for `game gif` to find.
fn save_frame(image: &image::RgbaImage, out: &Path, frame: u32) -> Result<()> {
    let name = format!("frame_{frame:05}.png");
    let (partial, path) = (out.join(format!(".{name}.partial")), out.join(&name));
    image
        .save_with_format(&partial, image::ImageFormat::Png)
        .and_then(|()| std::fs::rename(&partial, &path).map_err(image::ImageError::IoError))
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Frames rendered but not yet written that the renderer may get ahead by (3.7 MB each at
/// 1280×720) before it waits for the writer.
const QUEUED_FRAMES: usize = 2;

/// Writes frames (PNG files and the GIF) on its own thread, in the order they are sent.
/// The first write that fails stops the thread; the next [`FrameWriter::send`] or
/// [`FrameWriter::finish`] returns its error, naming the file.
struct FrameWriter {
    sender: Option<std::sync::mpsc::SyncSender<(u32, image::RgbaImage)>>,
    thread: Option<std::thread::JoinHandle<Result<()>>>,
}

impl FrameWriter {
    fn start(out: Option<PathBuf>, mut gif: Option<GifWriter>) -> Result<Self> {
        let (sender, receiver) =
            std::sync::mpsc::sync_channel::<(u32, image::RgbaImage)>(QUEUED_FRAMES);
        let thread = std::thread::Builder::new()
            .name("frame writer".into())
            .spawn(move || -> Result<()> {
                for (frame, image) in receiver {
                    if let Some(out) = &out {
                        save_frame(&image, out, frame)?;
                    }
                    if let Some(gif) = &mut gif {
                        gif.push(image)?;
                    }
                }
                Ok(())
            })
            .context("cannot start the thread that writes the frames")?;
        Ok(Self {
            sender: Some(sender),
            thread: Some(thread),
        })
    }

    /// Queues a frame (waits while [`QUEUED_FRAMES`] are queued); the writer's error if it
    /// stopped.
    fn send(&mut self, frame: u32, image: image::RgbaImage) -> Result<()> {
        let sender = self.sender.as_ref().expect("not finished");
        if sender.send((frame, image)).is_err() {
            // The writer hung up: it failed, and joining it gives its error.
            return self.finish();
        }
        Ok(())
    }

    /// Waits for every queued frame to be written; the first error.
    fn finish(&mut self) -> Result<()> {
        self.sender = None;
        match self.thread.take() {
            Some(thread) => match thread.join() {
                Ok(result) => result,
                Err(_) => bail!("the thread that writes the frames panicked"),
            },
            None => Ok(()),
        }
    }
}

/// A frame range `A..B` (B excluded) of a demo.
pub fn parse_frames(s: &str) -> Result<std::ops::Range<u32>, String> {
    let (a, b) = s
        .split_once("..")
        .ok_or_else(|| format!("frames {s:?} must look like A..B, e.g. 0..30"))?;
    let parse = |v: &str| {
        v.trim()
            .parse::<u32>()
            .map_err(|e| format!("frames {s:?}: {v:?}: {e}"))
    };
    let (a, b) = (parse(a)?, parse(b)?);
    if a >= b {
        return Err(format!("frames {s:?}: the range is empty"));
    }
    Ok(a..b)
}

/// Renders frames `frames` (all when `None`) of `demo`, or the part of them that `shard`
/// names, to `out/frame_NNNNN.png` (NNNNN the frame's number in the whole demo, so shards
/// written into one folder make the files of a whole render), and to `gif`.
///
/// Each frame is the timeline applied at its own time (`frame / fps`), and everything a
/// timeline animates is set at every frame, so frame k is the same picture whatever was
/// rendered before it in this process: a shard that starts at k renders what a whole run
/// renders there (tests/demos.rs holds the files byte-identical).
pub fn render_headless(
    demo: &Path,
    out: Option<&Path>,
    frames: Option<std::ops::Range<u32>>,
    shard: Option<Shard>,
    gif: Option<&Path>,
    size: UVec2,
    mode: Option<engine::scene::Shading>,
    msaa: Option<engine::scene::Msaa>,
) -> Result<()> {
    // Output paths, the size and the shard first: nothing is rendered for an output that
    // would fail.
    crate::args::check_size(size, 0, true)?;
    let shard = shard
        .map(|shard| shard.resolve(|name| std::env::var(name).ok()))
        .transpose()?;
    if let Some(gif) = gif {
        crate::args::check_output(gif, "gif")?;
    }
    if let Some(out) = out {
        if out.exists() && !out.is_dir() {
            bail!(
                "cannot write frames to {}: it is not a directory",
                out.display()
            );
        }
        std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    }
    let (mut world, timeline) = timeline::load(demo)?;
    let count = timeline.frame_count();
    let frames = frames.unwrap_or(0..count);
    if frames.end > count {
        bail!(
            "{}: frames {}..{} asked for, but the demo has {count} ({} s at {} fps)",
            demo.display(),
            frames.start,
            frames.end,
            timeline.duration,
            timeline.fps
        );
    }
    let frames = match shard {
        Some((index, count)) => {
            let part = crate::shard::split(frames.clone(), index, count);
            tracing::info!(
                "shard {index} of {count} renders frames {}..{} of {}..{}",
                part.start,
                part.end,
                frames.start,
                frames.end
            );
            part
        }
        None => frames,
    };
    let encoder = gif
        .map(|gif| GifWriter::create(gif, timeline.fps))
        .transpose()?;
    let mut writer = FrameWriter::start(out.map(Path::to_owned), encoder)?;
    let mut renderer = Renderer::new_headless()?;
    renderer.settings.msaa_override = msaa;
    let bar = indicatif::ProgressBar::new(frames.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg} [{bar:40}] {pos}/{len} frames, {per_sec}, {eta} left",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    bar.set_message(demo.display().to_string());
    let started = std::time::Instant::now();
    for frame in frames.clone() {
        timeline.apply(&mut world, frame as f64 / timeline.fps as f64);
        if let Some(shading) = mode {
            crate::setup::apply_shading(&mut world, shading);
        }
        crate::setup::calibrate_if_auto(&mut renderer, &mut world)?;
        let image = renderer.render(&mut world, size)?;
        writer.send(frame, image)?;
        bar.inc(1);
    }
    writer.finish()?;
    bar.finish();
    let seconds = started.elapsed().as_secs_f64();
    tracing::info!(
        frames = frames.len(),
        fps = frames.len() as f64 / seconds,
        adapter = %renderer.gpu.describe(),
        "rendered {} at {}x{}",
        demo.display(),
        size.x,
        size.y
    );
    Ok(())
}

#[derive(clap::Args)]
pub struct DemoArgs {
    /// A demo file (.ron), e.g. assets/demos/light_kinds.ron.
    pub demo: PathBuf,
    /// Render the frames to files instead of playing them in a window.
    #[arg(long)]
    pub headless: bool,
    /// Where headless frames go (frame_NNNNN.png).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Only frames A..B (B excluded), so that a long demo can be split across machines.
    #[arg(long, value_parser = parse_frames)]
    pub frames: Option<std::ops::Range<u32>>,
    /// Only the I-th (0-based) of N contiguous parts of the frames (of --frames where given):
    /// each part has len/N frames, the first len%N one more. `auto/N` reads I from
    /// JOB_COMPLETION_INDEX (a Kubernetes Indexed Job) or SLURM_ARRAY_TASK_ID (a Slurm job
    /// array submitted as --array=0-(N-1)). Assemble the GIF afterwards with `game gif`.
    #[arg(long, value_parser = crate::shard::parse_shard, requires = "out", conflicts_with = "gif")]
    pub shard: Option<Shard>,
    /// Also write the frames as an animated GIF.
    #[arg(long)]
    pub gif: Option<PathBuf>,
    /// Frame size as WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x720", value_parser = crate::args::parse_size)]
    pub size: UVec2,
    /// Shading path for cameras (objects with their own keep it), overriding the demo's.
    #[arg(long, value_parser = crate::args::parse_shading)]
    pub mode: Option<engine::scene::Shading>,
    /// Play an input script in the window (see `game view --script`).
    #[arg(long)]
    pub script: Option<PathBuf>,
    /// MSAA samples per pixel for headless frames (1, 2, 4 or 8, as the adapter has them),
    /// over the scene's setting.
    #[arg(long)]
    pub msaa: Option<engine::scene::Msaa>,
}

pub fn run(args: DemoArgs) -> Result<()> {
    if args.headless || args.out.is_some() || args.gif.is_some() {
        if args.out.is_none() && args.gif.is_none() {
            bail!("--headless needs --out DIR (and/or --gif FILE)");
        }
        return render_headless(
            &args.demo,
            args.out.as_deref(),
            args.frames,
            args.shard,
            args.gif.as_deref(),
            args.size,
            args.mode,
            args.msaa,
        );
    }
    crate::viewer::run(crate::viewer::ViewerOptions {
        scene: None,
        demo: Some(args.demo),
        vsync: true,
        script: args.script,
        size: args.size,
        measure_frames: None,
        events: None,
    })
}
