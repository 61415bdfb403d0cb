//! The event record: what the viewer did, as typed events (a key handled, a setting changed,
//! a screenshot or the scene saved, a reload, a refusal, the error that ended it), each with
//! the frame it happened on. `game view --events FILE` writes it as JSON lines while it runs,
//! so tests and scripts read outcomes rather than the log's wording, which is for people and
//! free to change.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use serde::Serialize;

/// Frames between two [`Event::Memory`] samples: a few a minute at a display's 60 frames a
/// second, reading one small file and the device's counters.
pub const MEMORY_SAMPLE_FRAMES: u64 = 250;

/// A setting a key changes: the view's (the engine's `ViewSettings`) or the window's own.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Setting {
    Shading,
    BlinnEverywhere,
    SoloLight,
    Shadows,
    Msaa,
    ShadowDebug,
    Compare,
    Help,
    Panel,
}

/// One thing the viewer did.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum Event {
    /// The window is open: its size, and whether frames can be drawn straight into its
    /// texture (else they are copied in).
    Opened {
        width: u32,
        height: u32,
        direct: bool,
    },
    /// The surface was configured for a new window size; `asked` is the window's size where
    /// a side was past the GPU's largest texture and was clamped.
    Resized {
        width: u32,
        height: u32,
        asked: Option<[u32; 2]>,
    },
    /// The window's size had a side of 0 (minimised): frames are skipped (the clock, the
    /// script and the reload go on) until a size comes back.
    Hidden,
    /// A key of the key table went down (by the keyboard or a script).
    Key {
        key: &'static str,
    },
    /// A setting took a new value, worded as the overlay shows it.
    Setting {
        setting: Setting,
        value: String,
    },
    /// A scene edit (the lab panel's or a script's `set`) applied.
    Edited {
        at: Option<String>,
    },
    /// A command that did not take effect, and why; `at` names the script line it came from.
    Refused {
        command: &'static str,
        at: Option<String>,
        error: String,
    },
    ScreenshotSaved {
        path: PathBuf,
    },
    /// The scene, with its edits, written to `path`.
    Saved {
        path: PathBuf,
    },
    /// A Save failed (a read-only folder, a full disk, a file size limit): the file is as
    /// it was and the edits are still in the viewer.
    SaveFailed {
        path: PathBuf,
        error: String,
    },
    /// The scene was loaded again; `bytes`: the length of the scene or demo file parsed
    /// (None: a built-in scene).
    Reloaded {
        bytes: Option<u64>,
    },
    /// A reload failed; the last good scene stays.
    ReloadFailed {
        error: String,
        bytes: Option<u64>,
    },
    /// A file changed while a reload read it: nothing applied, tried again once it settles.
    ReloadDropped,
    /// Unsaved edits written to the scene's recovery file.
    RecoveryWritten {
        path: PathBuf,
    },
    /// The scene opened with a recovery file newer than it (unsaved edits of an earlier run).
    RecoveryFound {
        path: PathBuf,
    },
    /// The recovery file's edits were taken up (`recover`).
    Recovered {
        path: PathBuf,
    },
    /// The recovery file was deleted (`discard-recovery`, F10).
    RecoveryDiscarded {
        path: PathBuf,
    },
    /// The picture of the inputs (keys going down) of frame `input_frame` was on screen
    /// (its frame's work done) when frame `input_frame + frames` started its render.
    InputShown {
        input_frame: u64,
        frames: u64,
    },
    /// What the process and the GPU device hold (every [`MEMORY_SAMPLE_FRAMES`] frames, and
    /// at the end): the soak's figures.
    Memory {
        #[serde(flatten)]
        figures: engine::memory::MemoryFigures,
    },
    /// The GPU device was lost (wgpu's device-lost callback): `reason` as wgpu gave it.
    DeviceLost {
        reason: String,
    },
    /// A new adapter, device, renderer and surface took over after a lost device.
    DeviceRecreated {
        adapter: String,
    },
    /// The viewer stops: what its frames did.
    Finished {
        /// Frames drawn and presented.
        frames: u64,
        /// Frames that ran (clock, script, reload) but drew nothing: the window hidden, or no
        /// texture to draw into.
        frames_skipped: u64,
        /// Frames drawn straight into the window's texture.
        frames_direct: u64,
        overlay_draws: u64,
        overlay_uploads: u64,
        /// Frames whose render found the frame before it still on the GPU.
        frames_behind: u64,
        /// The most frames found submitted and unfinished when a frame was submitted.
        max_frames_behind: u64,
        /// The largest input-to-screen latency seen, in frames.
        max_input_latency: Option<u64>,
    },
    /// The error that ended the viewer.
    Error {
        message: String,
    },
}

impl Event {
    /// `setting` took the value `value`.
    pub fn setting(setting: Setting, value: impl ToString) -> Self {
        Event::Setting {
            setting,
            value: value.to_string(),
        }
    }
}

#[derive(Serialize)]
struct Record<'a> {
    frame: u64,
    #[serde(flatten)]
    event: &'a Event,
}

/// The record, written to a file as it grows when asked (and kept in memory in unit tests).
pub struct Events {
    /// The frame events are filed under (the viewer's frame count).
    pub frame: u64,
    records: Vec<(u64, Event)>,
    file: Option<(PathBuf, std::fs::File)>,
}

impl Events {
    /// A record that is also written to `path` (created or emptied now), if given.
    pub fn create(path: Option<&Path>) -> Result<Self> {
        let file = path
            .map(|p| {
                std::fs::File::create(p)
                    .map(|f| (p.to_path_buf(), f))
                    .with_context(|| format!("cannot write the event record {}", p.display()))
            })
            .transpose()?;
        Ok(Self {
            frame: 0,
            records: Vec::new(),
            file,
        })
    }

    pub fn record(&mut self, event: Event) {
        if let Some((path, file)) = &mut self.file {
            let line = serde_json::to_string(&Record {
                frame: self.frame,
                event: &event,
            })
            .expect("events serialise: strings, numbers and paths");
            if let Err(e) = writeln!(file, "{line}") {
                // Once: a record that cannot be written is dropped, not retried every event.
                tracing::error!("the event record {} stops: {e}", path.display());
                self.file = None;
            }
        }
        // Kept for the unit tests only: a viewer open for hours would otherwise hold every
        // event it ever had.
        if cfg!(test) {
            self.records.push((self.frame, event));
        }
    }

    /// The events so far, with their frames.
    #[cfg_attr(
        not(test),
        expect(dead_code, reason = "the unit tests read the record")
    )]
    pub fn records(&self) -> &[(u64, Event)] {
        &self.records
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn events_are_written_as_json_lines_with_their_frame() {
        let path = std::env::temp_dir().join(format!("events-{}.jsonl", std::process::id()));
        let mut events = Events::create(Some(&path)).unwrap();
        events.frame = 3;
        events.record(Event::Setting {
            setting: Setting::SoloLight,
            value: "only \"spot\"".into(),
        });
        events.record(Event::Reloaded { bytes: Some(12) });
        let text = std::fs::read_to_string(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        let lines: Vec<serde_json::Value> = text
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(
            lines[0],
            serde_json::json!({"frame": 3, "event": "setting", "setting": "solo_light", "value": "only \"spot\""})
        );
        assert_eq!(
            lines[1],
            serde_json::json!({"frame": 3, "event": "reloaded", "bytes": 12})
        );
        assert_eq!(events.records().len(), 2);
    }

    #[test]
    fn an_event_record_that_cannot_be_created_is_a_clear_error() {
        let e = Events::create(Some(Path::new("/nonexistent-folder/events.jsonl")))
            .err()
            .expect("no such folder");
        assert!(format!("{e:#}").contains("/nonexistent-folder/events.jsonl"));
    }
}
