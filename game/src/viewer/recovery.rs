//! Unsaved lab edits kept beside the scene, so that a crash, a lost GPU or a killed viewer
//! loses at most a few seconds of a user's tuning.
//!
//! After an accepted edit, the scene file as edited is written to `SCENE.recovery` (atomically:
//! a temporary file renamed over it) once [`RECOVERY_DELAY_S`] of viewer time has passed, so a
//! drag of a slider writes once, not every frame. A Save over the scene removes it. Opening a
//! scene whose recovery file is newer than it says so (the log, the event record, the lab
//! panel's message) and leaves it until the `recover` script command (or a Save) takes it up;
//! nothing is applied without being asked. Rejected: writing on every edit (a slider's drag
//! is sixty a second) and restoring by itself (an old recovery file would undo a newer file
//! written by an editor).

use std::path::{Path, PathBuf};

use engine::assets::scene_file::SceneFile;

/// Viewer seconds after an edit before it is written to the recovery file.
pub const RECOVERY_DELAY_S: f64 = 2.0;

/// Where the recovery file of `scene` is: beside it, named after it.
pub fn recovery_path(scene: &Path) -> PathBuf {
    let mut name = scene.as_os_str().to_owned();
    name.push(".recovery");
    PathBuf::from(name)
}

/// The recovery file of `scene` when it is there and newer than the scene.
pub fn newer_recovery(scene: &Path) -> Option<PathBuf> {
    let path = recovery_path(scene);
    let modified = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
    let (recovery, original) = (modified(&path)?, modified(scene));
    (original.is_none_or(|o| recovery > o) && path.is_file()).then_some(path)
}

/// Edits waiting to be written, and for how long.
#[derive(Default)]
pub struct Recovery {
    waiting: Option<f64>,
}

impl Recovery {
    /// An edit was accepted: it goes to the recovery file once the delay has passed.
    pub fn edited(&mut self) {
        self.waiting.get_or_insert(0.0);
    }

    /// Moves on by `dt` viewer seconds; writes `scene` (read from `from`) to its recovery file
    /// when an edit has waited long enough. The path written, or why it could not be.
    pub fn tick(
        &mut self,
        dt: f64,
        scene: &SceneFile,
        from: &Path,
    ) -> Option<Result<PathBuf, String>> {
        let waited = self.waiting.as_mut()?;
        *waited += dt;
        if *waited < RECOVERY_DELAY_S {
            return None;
        }
        self.waiting = None;
        let path = recovery_path(from);
        Some(
            engine::assets::scene_file::save_as(scene, from, &path)
                .map(|()| path)
                .map_err(|e| e.to_string()),
        )
    }

    /// Writes the waiting edits now, whatever they waited (the device was lost: the viewer may
    /// not come back); None when nothing waits.
    pub fn write_now(&mut self, scene: &SceneFile, from: &Path) -> Option<Result<PathBuf, String>> {
        if let Some(waited) = self.waiting.as_mut() {
            *waited = RECOVERY_DELAY_S;
        }
        self.tick(0.0, scene, from)
    }

    /// The scene was saved over `scene`: nothing waits, and its recovery file goes.
    pub fn saved(&mut self, scene: &Path) {
        self.waiting = None;
        let _ = std::fs::remove_file(recovery_path(scene));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_edit_is_written_after_the_delay_and_a_save_removes_it() {
        let dir = std::env::temp_dir().join(format!("recovery-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let scene_path = dir.join("scene.ron");
        std::fs::write(&scene_path, "(entities: [])").unwrap();
        let (_, scene) =
            engine::assets::scene_file::load_document(&scene_path).expect("the scene loads");
        let mut recovery = Recovery::default();
        assert!(
            recovery.tick(1.0, &scene, &scene_path).is_none(),
            "nothing edited"
        );
        recovery.edited();
        assert!(
            recovery.tick(1.0, &scene, &scene_path).is_none(),
            "too early"
        );
        let written = recovery.tick(1.5, &scene, &scene_path).unwrap().unwrap();
        assert_eq!(written, recovery_path(&scene_path));
        assert!(
            recovery.tick(5.0, &scene, &scene_path).is_none(),
            "written once"
        );
        recovery.saved(&scene_path);
        assert!(!written.exists(), "a save removes the recovery file");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
