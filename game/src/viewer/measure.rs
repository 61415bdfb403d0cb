//! `game view --measure-frames N` (hidden): plays each shading mode for N frames (after a few
//! of warm-up) and prints, at exit, each mode's frame rate and where its frame time went, so
//! that `scripts/viewer_ratio.sh` can set the viewer beside the headless frame of the same
//! scene in the same run (docs/PERFORMANCE.md, "The viewer against headless").

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// Frames of each mode left out of its figures: the first compiles the mode's pipelines.
pub const WARMUP: u32 = 5;

/// The modes measured, with the key that selects each.
const MODES: [(&str, &str); 3] = [("phong", "1"), ("gouraud", "2"), ("flat", "3")];

/// The input script that plays each mode for `frames` measured frames, then quits.
pub fn script(frames: u32) -> String {
    let per_mode = frames + WARMUP;
    let mut text = String::new();
    for (i, (_, key)) in MODES.iter().enumerate() {
        text += &format!("{} key {key} press\n", i as u32 * per_mode);
    }
    text += &format!("{} quit\n", MODES.len() as u32 * per_mode);
    text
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
}

/// Frame periods and splits per mode.
#[derive(Default)]
pub struct Measurements {
    last: Option<Instant>,
    per_mode: BTreeMap<String, ModeTotals>,
}

impl Measurements {
    /// Files a frame that just ended under `mode`: its period (from the end of the frame
    /// before) and its split.
    pub fn record(&mut self, mode: &str, split: Split) {
        let now = Instant::now();
        let period = self.last.map(|last| now - last);
        self.last = Some(now);
        let totals = self.per_mode.entry(mode.to_string()).or_default();
        totals.seen += 1;
        let Some(period) = period else {
            return;
        };
        if totals.seen > WARMUP {
            totals.frames += 1;
            totals.periods.push(period);
            for (sum, part) in totals.parts.iter_mut().zip(split.parts()) {
                *sum += part;
            }
        }
    }

    /// One line a mode: `measure MODE frames N median_ms M mean_ms A fps F render R
    /// overlay O ...`: the frame period's median and mean, the rate from the median (as the
    /// benchmark's), then each part's mean, in milliseconds per frame (what the script
    /// parses).
    pub fn lines(&self) -> Vec<String> {
        let ms = |d: Duration, n: u32| d.as_secs_f64() * 1e3 / n.max(1) as f64;
        self.per_mode
            .iter()
            .filter(|(_, t)| t.frames > 0)
            .map(|(mode, t)| {
                let mut periods = t.periods.clone();
                periods.sort();
                let median = periods[periods.len() / 2].as_secs_f64() * 1e3;
                let mean = ms(periods.iter().sum(), t.frames);
                let mut line = format!(
                    "measure {mode} frames {} median_ms {median:.2} mean_ms {mean:.2} fps {:.2}",
                    t.frames,
                    1e3 / median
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
    }

    #[test]
    fn warm_up_frames_are_left_out() {
        let mut m = Measurements::default();
        for _ in 0..(WARMUP + 3) {
            m.record("phong", Split::default());
        }
        let lines = m.lines();
        assert_eq!(lines.len(), 1);
        assert!(lines[0].starts_with("measure phong frames 3 "), "{lines:?}");
    }
}
