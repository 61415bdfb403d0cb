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

/// Writes `out/frame_NNNNN.png` through a hidden file flushed to the disk and renamed into
/// place, so that a render killed mid-write (a preempted batch pod) or a disk that fills leaves
/// no truncated frame for `game gif` to find. The flush is what finds a full disk where the
/// file system allocates late (ext4, XFS: `write` succeeds, `fsync` fails with ENOSPC).
fn save_frame(image: &image::RgbaImage, out: &Path, frame: u32) -> Result<()> {
    let (partial, path) = (out.join(partial_name(frame)), frame_path(out, frame));
    let written = (|| -> std::result::Result<(), image::ImageError> {
        let file = std::fs::File::create(&partial)?;
        let mut buffered = std::io::BufWriter::new(file);
        image.write_to(&mut buffered, image::ImageFormat::Png)?;
        let file = buffered
            .into_inner()
            .map_err(|e| image::ImageError::IoError(e.into_error()))?;
        file.sync_all()?;
        std::fs::rename(&partial, &path)?;
        Ok(())
    })();
    written.map_err(|e| {
        // Only complete frames have names: the half-written file goes.
        let _ = std::fs::remove_file(&partial);
        let reason = match &e {
            image::ImageError::IoError(io) => engine::assets::files::write_error_reason(io),
            other => other.to_string(),
        };
        anyhow::anyhow!("cannot write {}: {reason}", path.display())
    })
}

fn frame_path(out: &Path, frame: u32) -> PathBuf {
    out.join(format!("frame_{frame:05}.png"))
}

/// A frame being written, named for its process: shards share a folder.
fn partial_name(frame: u32) -> String {
    format!(".frame_{frame:05}.png.{}.partial", std::process::id())
}

/// Whether a partial file was left by a process that is gone (on Linux; elsewhere none is
/// taken to be, and the file stays).
fn left_by_a_dead_process(name: &str) -> bool {
    let pid = name
        .strip_suffix(".partial")
        .and_then(|n| n.rsplit('.').next())
        .and_then(|pid| pid.parse::<u32>().ok());
    match pid {
        Some(pid) => {
            Path::new("/proc/self").exists() && !Path::new("/proc").join(pid.to_string()).exists()
        }
        None => false,
    }
}

/// Whether `path` is a whole PNG file: its signature first and its IEND chunk last (what a
/// write cut short by a kill or a full disk lacks).
fn is_complete_png(path: &Path) -> bool {
    use std::io::{Read, Seek, SeekFrom};
    const SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1a, b'\n'];
    const IEND: [u8; 12] = [0, 0, 0, 0, b'I', b'E', b'N', b'D', 0xae, 0x42, 0x60, 0x82];
    let read = || -> std::io::Result<bool> {
        // Checked before opening: opening a FIFO named like a frame would block.
        if !std::fs::metadata(path)?.is_file() {
            return Ok(false);
        }
        let mut file = std::fs::File::open(path)?;
        let (mut head, mut tail) = ([0u8; 8], [0u8; 12]);
        file.read_exact(&mut head)?;
        file.seek(SeekFrom::End(-12))?;
        file.read_exact(&mut tail)?;
        Ok(head == SIGNATURE && tail == IEND)
    };
    read().unwrap_or(false)
}

/// The name of the file in a frame folder that says which render its frames belong to.
const RENDER_KEY_FILE: &str = ".render";

/// Prepares `out` for the frames of the render `key` names, and returns the frames already
/// there whole (which a rerun skips: a preempted job restarted, another shard of the same
/// render). Frames of another render (another demo, size, mode or MSAA) are an error unless
/// `overwrite`; half-written frames of a killed run are removed.
fn resume_frames(
    out: &Path,
    key: &str,
    overwrite: bool,
) -> Result<std::collections::BTreeSet<u32>> {
    let key_path = out.join(RENDER_KEY_FILE);
    let mut present = std::collections::BTreeSet::new();
    let entries =
        std::fs::read_dir(out).with_context(|| format!("cannot read {}", out.display()))?;
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with(".frame_") && name.ends_with(".partial") {
            if left_by_a_dead_process(&name) {
                let _ = std::fs::remove_file(entry.path());
            }
        } else if let Some(number) = name
            .strip_prefix("frame_")
            .and_then(|n| n.strip_suffix(".png"))
            && let Ok(frame) = number.parse::<u32>()
            && is_complete_png(&entry.path())
        {
            present.insert(frame);
        }
    }
    // A regular file of a few lines, read capped (not a FIFO, not /dev/zero).
    let written = key_path
        .exists()
        .then(|| engine::assets::files::read_capped(&key_path, 4096))
        .transpose()
        .map_err(anyhow::Error::msg)?
        .map(|bytes| String::from_utf8_lossy(&bytes).into_owned());
    match written {
        Some(written) if written == key && !overwrite => return Ok(present),
        Some(written) if !overwrite && !present.is_empty() => bail!(
            "{} holds frames of another render ({}); give --overwrite to render them again, \
             or another folder",
            out.display(),
            written.trim()
        ),
        None if !overwrite && !present.is_empty() => bail!(
            "{} holds frames that no render of this engine claims; give --overwrite to render \
             them again, or another folder",
            out.display()
        ),
        _ => {}
    }
    let partial = out.join(format!("{RENDER_KEY_FILE}.{}.partial", std::process::id()));
    std::fs::write(&partial, key)
        .and_then(|()| std::fs::rename(&partial, &key_path))
        .with_context(|| format!("cannot write {}", key_path.display()))?;
    Ok(std::collections::BTreeSet::new())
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
                let mut written = 0u32;
                for (frame, image) in receiver {
                    if let Some(out) = &out {
                        save_frame(&image, out, frame).with_context(|| {
                            format!(
                                "the render stopped at frame {frame}: the {written} frames \
                                 written before it in this run are whole; with space freed, \
                                 the same command renders the rest"
                            )
                        })?;
                        written += 1;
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
///
/// Frames already in `out` from an earlier run of the same render are skipped (unless
/// `--overwrite`, or a GIF is written, which needs every frame). SIGINT or SIGTERM stops the
/// run after the frame in hand: the frames written are whole, and the error says how far it
/// got (a second SIGINT exits at once).
pub fn render_headless(args: &DemoArgs) -> Result<()> {
    let DemoArgs {
        demo,
        out,
        frames,
        shard,
        gif,
        size,
        mode,
        msaa,
        overwrite,
        ..
    } = args;
    let (demo, out, gif) = (demo.as_path(), out.as_deref(), gif.as_deref());
    let (frames, shard, size, mode, msaa) = (frames.clone(), *shard, *size, *mode, *msaa);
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
    let stop = stop_on_signals()?;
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
    let key = format!(
        "demo {} at {}x{}, mode {}, msaa {}\n",
        std::fs::canonicalize(demo)
            .unwrap_or(demo.to_path_buf())
            .display(),
        size.x,
        size.y,
        mode.map_or("as the demo sets".to_string(), |m| format!("{m:?}")),
        msaa.map_or("as the scene sets".to_string(), |m| m.samples().to_string()),
    );
    let done = match out {
        Some(out) if gif.is_none() => resume_frames(out, &key, *overwrite)?,
        Some(out) => resume_frames(out, &key, true)?,
        None => Default::default(),
    };
    let skipped = frames.clone().filter(|f| done.contains(f)).count();
    if skipped > 0 {
        tracing::info!(
            "{skipped} frames already written by an earlier run of this render: skipped"
        );
    }
    let encoder = gif
        .map(|gif| GifWriter::create(gif, timeline.fps))
        .transpose()?;
    let mut writer = FrameWriter::start(out.map(Path::to_owned), encoder)?;
    let mut renderer = Renderer::new_headless()?;
    renderer.settings.msaa_override = msaa;
    let lost = crate::setup::LostFlag::watch(&renderer.gpu.device);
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
    let mut rendered = 0usize;
    let mut stopped = false;
    for frame in frames.clone() {
        if stop.load(std::sync::atomic::Ordering::Relaxed) {
            stopped = true;
            break;
        }
        if done.contains(&frame) {
            bar.inc(1);
            continue;
        }
        timeline.apply(&mut world, frame as f64 / timeline.fps as f64);
        if let Some(shading) = mode {
            crate::setup::apply_shading(&mut world, shading);
        }
        if args.lose_device_at == Some(frame) {
            renderer.gpu.device.destroy();
        }
        let image = crate::setup::calibrate_if_auto(&mut renderer, &mut world)
            .and_then(|()| Ok(renderer.render(&mut world, size)?));
        let image = match (image, lost.lost()) {
            (Ok(image), _) => image,
            // A lost device is no fault of the demo's: said as such, with how far it got.
            (Err(e), Some(why)) => {
                tracing::debug!("the frame on the lost device: {e:#}");
                writer.finish()?;
                bail!(
                    "the GPU device was lost at frame {frame} ({why}): {} of {} frames are \
                     written, each whole; running the same command again renders the rest",
                    skipped + rendered,
                    frames.len()
                );
            }
            (Err(e), None) => return Err(e),
        };
        writer.send(frame, image)?;
        rendered += 1;
        bar.inc(1);
    }
    writer.finish()?;
    bar.finish();
    if stopped {
        bail!(
            "stopped by a signal: {} of {} frames are written ({rendered} this run); every \
             file written is whole, and running the same command again renders the rest",
            skipped + rendered,
            frames.len()
        );
    }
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
    /// Destroys the GPU device before this frame (tests: a headless render that loses its
    /// device says so and exits non-zero).
    #[arg(long, hide = true)]
    pub lose_device_at: Option<u32>,
    /// The viewer's event record, as JSON lines (see `game view --events`).
    #[arg(long, conflicts_with = "headless")]
    pub events: Option<PathBuf>,
    /// Render every frame again, also those an earlier run of the same render (or of another
    /// one) left in --out. Without it a rerun skips the frames already there.
    #[arg(long)]
    pub overwrite: bool,
}

/// A flag SIGINT and SIGTERM set (a batch render checks it between frames); a second SIGINT
/// exits at once.
fn stop_on_signals() -> Result<std::sync::Arc<std::sync::atomic::AtomicBool>> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let register = || -> std::io::Result<()> {
        signal_hook::flag::register_conditional_shutdown(
            SIGINT,
            130,
            std::sync::Arc::clone(&stop),
        )?;
        signal_hook::flag::register(SIGINT, std::sync::Arc::clone(&stop))?;
        signal_hook::flag::register(SIGTERM, std::sync::Arc::clone(&stop))?;
        Ok(())
    };
    register().context("cannot listen for SIGINT and SIGTERM")?;
    Ok(stop)
}

pub fn run(args: DemoArgs) -> Result<()> {
    if args.headless || args.out.is_some() || args.gif.is_some() {
        if args.out.is_none() && args.gif.is_none() {
            bail!("--headless needs --out DIR (and/or --gif FILE)");
        }
        return render_headless(&args);
    }
    crate::viewer::run(crate::viewer::ViewerOptions {
        scene: None,
        demo: Some(args.demo),
        vsync: true,
        script: args.script,
        size: args.size,
        measure_frames: None,
        events: args.events,
    })
}
