//! `game view --measure-frames N` (hidden): plays each shading mode for N frames (after a few
//! of warm-up) and prints, at exit, each mode's frame rate and where its frame time went,
//! beside the headless frame of the same scene (`Renderer::render_timed`: submitted and waited
//! for, no readback) rendered by the same renderer in the same process: blocks of
//! [`BLOCK`] headless frames alternate with blocks of [`BLOCK`] window frames, so that the
//! load of a shared machine weighs on both alike. `scripts/viewer_ratio.sh` runs it per backend
//! (docs/PERFORMANCE.md, "The viewer against headless").
//!
//! Rejected: comparing with `game bench` run before or after in another process: on a
//! machine shared with other builds the two runs saw different loads, and the same binary's
//! ratio moved by more than the differences it was to show (docs/PERFORMANCE.md); the script
//! still prints the bench's figure beside, as a cross-check.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use engine::lighting::ShadingMode;

/// Frames of each mode left out of its figures: the first compiles the mode's pipelines.
pub const WARMUP: u32 = 5;

/// Frame periods kept a mode: a `--measure-frames` run measures hundreds; a viewer left open
/// for hours (every window frame is filed here) keeps its first ones rather than a list that
/// grows by 16 bytes a frame (3.5 MB an hour at 60 frames a second).
const KEPT_PERIODS: usize = 10_000;

/// Headless frames, then window frames, in each alternating block.
pub const BLOCK: u32 = 10;

/// The modes measured, with the key that selects each.
const MODES: [(ShadingMode, &str); 3] = [
    (ShadingMode::Phong, "1"),
    (ShadingMode::Gouraud, "2"),
    (ShadingMode::Flat, "3"),
];

/// The input script that plays each mode for `frames` measured frames, then quits.
pub fn script(frames: u32) -> String {
    let per_mode = per_mode(frames);
    let mut text = String::new();
    for (i, (_, key)) in MODES.iter().enumerate() {
        text += &format!("{} key {key} press\n", i as u32 * per_mode);
    }
    text += &format!("{} quit\n", MODES.len() as u32 * per_mode);
    text
}

fn per_mode(frames: u32) -> u32 {
    frames + WARMUP
}

/// Whether a block of headless frames goes before window frame `frame` of a measurement of
/// `frames` frames per mode: after each mode's warm-up, every [`BLOCK`] frames.
pub fn headless_before(frames: u32, frame: u64) -> bool {
    let within = (frame % per_mode(frames) as u64) as u32;
    frame < (MODES.len() as u32 * per_mode(frames)) as u64
        && within >= WARMUP
        && (within - WARMUP).is_multiple_of(BLOCK)
}

/// Where a frame's wall time went, in the order the frame does it.
#[derive(Clone, Copy, Default)]
pub struct Split {
    /// The renderer's frame, to its submit (with the wait for the frame before the last).
    pub render: Duration,
    /// The overlay's lines, drawing and upload (when they changed).
    pub overlay: Duration,
    /// Getting the surface's texture (waits while the swapchain has none free).
    pub acquire: Duration,
    /// Recording the present pass and the lab panel, and submitting them.
    pub compose: Duration,
    /// Handing the texture to the window system.
    pub present: Duration,
}

impl Split {
    const NAMES: [&str; 5] = ["render", "overlay", "acquire", "compose", "present"];

    fn parts(&self) -> [Duration; 5] {
        [
            self.render,
            self.overlay,
            self.acquire,
            self.compose,
            self.present,
        ]
    }
}

#[derive(Default)]
struct ModeTotals {
    /// Frames seen, warm-up included.
    seen: u32,
    frames: u32,
    /// Each measured frame's period.
    periods: Vec<Duration>,
    parts: [Duration; 5],
    /// The headless frames' times.
    headless: Vec<Duration>,
}

/// Frame periods and splits per mode.
#[derive(Default)]
pub struct Measurements {
    last: Option<Instant>,
    per_mode: BTreeMap<String, ModeTotals>,
}

impl Measurements {
    /// Files headless frame times under `mode`; the next window frame's period starts anew.
    pub fn record_headless(&mut self, mode: &str, times: &[Duration]) {
        let totals = self.per_mode.entry(mode.to_string()).or_default();
        totals.headless.extend_from_slice(times);
        self.last = None;
    }

    /// Files a frame that just ended under `mode`: its period (from the end of the frame
    /// before) and its split.
    pub fn record(&mut self, mode: &str, split: Split) {
        let now = Instant::now();
        let period = self.last.map(|last| now - last);
        self.last = Some(now);
        let totals = self.per_mode.entry(mode.to_string()).or_default();
        totals.seen += 1;
        // The first frame after a headless block has no period: the block was in between.
        let Some(period) = period else {
            return;
        };
        if totals.seen > WARMUP {
            totals.frames += 1;
            if totals.periods.len() < KEPT_PERIODS {
                totals.periods.push(period);
            }
            for (sum, part) in totals.parts.iter_mut().zip(split.parts()) {
                *sum += part;
            }
        }
    }

    /// One line a mode: `measure MODE frames N median_ms M mean_ms A fps F headless_frames
    /// H headless_median_ms HM headless_fps HF ratio R render R overlay O ...`: the window
    /// frame period's median and mean, the rate from the median (as the benchmark's), the
    /// same for the headless frames, the window's rate over the headless rate, then each part
    /// of the window frame's mean, in milliseconds per frame (what the script parses).
    pub fn lines(&self) -> Vec<String> {
        let ms = |d: Duration, n: u32| d.as_secs_f64() * 1e3 / n.max(1) as f64;
        self.per_mode
            .iter()
            .filter(|(_, t)| t.frames > 0)
            .map(|(mode, t)| {
                let mut periods = t.periods.clone();
                periods.sort();
                let median = periods[periods.len() / 2].as_secs_f64() * 1e3;
                let mean = ms(periods.iter().sum(), periods.len() as u32);
                let mut headless = t.headless.clone();
                headless.sort();
                let headless_median = headless
                    .get(headless.len() / 2)
                    .map_or(f64::NAN, |d| d.as_secs_f64() * 1e3);
                let mut line = format!(
                    "measure {mode} frames {} median_ms {median:.2} mean_ms {mean:.2} fps {:.2} headless_frames {} headless_median_ms {headless_median:.2} headless_fps {:.2} ratio {:.3}",
                    t.frames,
                    1e3 / median,
                    headless.len(),
                    1e3 / headless_median,
                    headless_median / median,
                );
                for (name, part) in Split::NAMES.iter().zip(t.parts) {
                    line += &format!(" {name} {:.2}", ms(part, t.frames));
                }
                line
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_script_plays_each_mode_for_its_frames_and_quits() {
        let script = script(10);
        assert_eq!(
            script,
            "0 key 1 press\n15 key 2 press\n30 key 3 press\n45 quit\n"
        );
        // Each key is the one the key table binds to its mode.
        for (mode, key) in MODES {
            let code = crate::viewer::keys::by_name(key).unwrap();
            let command = crate::viewer::keys::key_commands(code, true).nth(1);
            assert_eq!(
                command,
                Some(crate::viewer::keys::Command::SetShading(mode.into()))
            );
        }
    }

    #[test]
    fn headless_blocks_come_after_each_warm_up_every_block() {
        let frames = 2 * BLOCK;
        let before: Vec<u64> = (0..200).filter(|&f| headless_before(frames, f)).collect();
        let w = WARMUP as u64;
        let (b, m) = (BLOCK as u64, (frames + WARMUP) as u64);
        assert_eq!(
            before,
            [w, w + b, m + w, m + w + b, 2 * m + w, 2 * m + w + b]
        );
    }

    #[test]
    fn warm_up_frames_are_left_out() {
        let mut m = Measurements::default();
        for _ in 0..(WARMUP + 3) {
            m.record(ShadingMode::Phong.name(), Split::default());
        }
        let lines = m.lines();
        assert_eq!(lines.len(), 1);
        assert!(lines[0].starts_with("measure phong frames 3 "), "{lines:?}");
    }
}
