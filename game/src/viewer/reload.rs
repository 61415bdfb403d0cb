//! Reload: what the viewer shows comes from a scene (a file or a built-in name) or a demo file;
//! the files it read are watched, and a reload that fails keeps the last good scene and its
//! error for the overlay.
//!
//! Polling modification times (twice a second, by the caller) needs no watcher thread or
//! crate, and a scene is a handful of files. A save from the lab panel records the new times
//! ([`Reload::saved`]), so that the viewer's own write is not taken for a change (a reload
//! would rebuild the World it has just saved).

use std::path::{Path, PathBuf};
use std::time::SystemTime;

use anyhow::Result;
use bevy_ecs::world::World;
use engine::assets::scene_file::SceneFile;
use engine::assets::timeline::Timeline;

/// A World; for a demo, its timeline; for a scene file, what the file said (which the lab
/// panel edits and saves) and the file's path (None: the embedded default scene).
pub struct Loaded {
    pub world: World,
    pub timeline: Option<Timeline>,
    pub document: Option<(SceneFile, Option<PathBuf>)>,
}

pub struct Reload {
    scene: Option<String>,
    demo: Option<PathBuf>,
    /// The files read, with their modification times then.
    watched: Vec<(PathBuf, Option<SystemTime>)>,
    /// Why the last reload failed, until one succeeds.
    pub error: Option<String>,
}

impl Reload {
    /// What to show: a demo file, else a scene (None: the default scene).
    pub fn new(scene: Option<String>, demo: Option<PathBuf>) -> Self {
        let mut reload = Self {
            scene,
            demo,
            watched: Vec::new(),
            error: None,
        };
        reload.watch();
        reload
    }

    pub fn load(&self) -> Result<Loaded> {
        if let Some(path) = &self.demo {
            let (world, timeline) = engine::assets::timeline::load(path)?;
            return Ok(Loaded {
                world,
                timeline: Some(timeline),
                document: None,
            });
        }
        let name = self.scene.as_deref().unwrap_or("default");
        let path = Path::new(name);
        let (world, document) = if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("ron"))
        {
            let (world, scene) = engine::assets::scene_file::load_document(path)?;
            (world, Some((scene, Some(path.to_path_buf()))))
        } else if name == "default" {
            let (world, scene) = engine::assets::scene_file::load_document_str(
                engine::scenes::DEFAULT_SCENE_RON,
                Path::new("assets/scenes/default.ron"),
            )?;
            (world, Some((scene, None)))
        } else {
            (crate::setup::load_scene(name)?, None)
        };
        Ok(Loaded {
            world,
            timeline: None,
            document,
        })
    }

    /// The viewer wrote `path` (a save from the lab): when it is a watched file, what is there
    /// now is what the viewer shows, not a change to reload.
    pub fn saved(&mut self, path: &Path) {
        let written = std::fs::canonicalize(path).ok();
        for (file, time) in &mut self.watched {
            if std::fs::canonicalize(&*file).ok() == written {
                *time = modified(file);
            }
        }
    }

    /// Whether a watched file changed since it was read.
    pub fn changed(&self) -> bool {
        self.watched.iter().any(|(f, t)| modified(f) != *t)
    }

    /// Loads again; `None` when that failed (the error is logged and kept for the overlay).
    pub fn reload(&mut self) -> Option<Loaded> {
        self.watch();
        match self.load() {
            Ok(loaded) => {
                self.error = None;
                tracing::info!("scene reloaded");
                Some(loaded)
            }
            Err(e) => {
                let message = format!("{e:#}");
                tracing::error!("reload failed, keeping the last good scene: {message}");
                self.error = Some(message);
                None
            }
        }
    }

    /// The scene or demo file and everything it refers to, with their modification times.
    fn watch(&mut self) {
        let source = match &self.demo {
            Some(demo) => Some(demo.clone()),
            None => self.scene.as_ref().map(PathBuf::from),
        };
        self.watched.clear();
        let Some(source) = source.filter(|p| p.is_file()) else {
            return;
        };
        let mut files = vec![source.clone()];
        if source.extension().is_some_and(|e| e == "ron") {
            files.extend(engine::assets::scene_file::referenced_files(&source).unwrap_or_default());
        }
        self.watched = files
            .into_iter()
            .map(|f| {
                let t = modified(&f);
                (f, t)
            })
            .collect();
    }
}

fn modified(path: &Path) -> Option<SystemTime> {
    std::fs::metadata(path).and_then(|m| m.modified()).ok()
}
