//! Reload: what the viewer shows comes from a scene (a file or a built-in name) or a demo file;
//! the files it read are watched, and a reload that fails keeps the last good scene and its
//! error for the overlay.
//!
//! Polling the files' stamps (length, modification time and, on Unix, inode; a few times a
//! second, by the caller) needs no watcher thread or crate, and a scene is a handful of files.
//! A save from the lab panel records the new stamps ([`Reload::saved`]), so that the viewer's
//! own write is not taken for a change (a reload would rebuild the World it has just saved).
//!
//! A file is often written while it is read: an editor saving in pieces, a truncate and
//! rewrite, a copy in progress. A change is reloaded only once a poll finds every watched
//! file's stamp as the poll before found it ([`Reload::poll`]: settled for one poll interval),
//! and a reload whose files' stamps moved while it read them is dropped and tried again after
//! they settle ([`Reloaded::WrittenWhileRead`]). A file that settles broken is a failed
//! reload: the last good scene stays and the overlay shows the error. Nothing half-read is
//! applied: a proper prefix of a RON scene does not parse (its outermost parenthesis is
//! closed last), a truncated image does not decode, and what parses is applied only from
//! files that did not change while read. Rejected: a file-system watcher (inotify; a crate
//! and a thread, and it says that a file changed, not that its writer is done), and reading
//! the files' contents at every poll to compare them (a scene's textures are up to 64 MiB).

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

/// What a poll saw of a file (None: not there, or unreadable).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Stamp {
    len: u64,
    modified: Option<SystemTime>,
    /// A replacement by rename gives another inode, whatever its length and time.
    inode: u64,
}

/// What [`Reload::reload`] did.
pub enum Reloaded {
    /// Loaded; `bytes`: the length of the scene or demo file it parsed.
    Applied {
        loaded: Box<Loaded>,
        bytes: Option<u64>,
    },
    /// Did not load (the error is logged and kept for the overlay); the last good scene
    /// stays.
    Failed { bytes: Option<u64> },
    /// A file changed while it was read: nothing applied, tried again once it settles.
    WrittenWhileRead,
}

pub struct Reload {
    scene: Option<String>,
    demo: Option<PathBuf>,
    /// The files read, with their stamps then.
    watched: Vec<(PathBuf, Option<Stamp>)>,
    /// The stamps the last poll saw where they differed from `watched`: a reload waits until
    /// a poll sees these again.
    settling: Option<Vec<Option<Stamp>>>,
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
            settling: None,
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
                *time = stamp(file);
            }
        }
        self.settling = None;
    }

    /// A look at the watched files: true when they changed since they were read and have
    /// settled (this poll saw what the poll before saw), so that a reload now reads what
    /// their writer finished.
    pub fn poll(&mut self) -> bool {
        let now = self.stamps();
        if self.watched.iter().map(|(_, s)| *s).eq(now.iter().copied()) {
            self.settling = None;
            return false;
        }
        if self.settling.as_ref() == Some(&now) {
            return true;
        }
        self.settling = Some(now);
        false
    }

    /// Loads again: applied, failed (the error is logged and kept for the overlay), or
    /// dropped because a file changed while it was read.
    pub fn reload(&mut self) -> Reloaded {
        self.watch();
        self.settling = None;
        let before = self.stamps();
        let loaded = self.load();
        if self.stamps() != before {
            tracing::info!("a scene file changed while it was read: reloading once it settles");
            return Reloaded::WrittenWhileRead;
        }
        let bytes = before.first().copied().flatten().map(|s| s.len);
        match loaded {
            Ok(loaded) => {
                self.error = None;
                tracing::info!("scene reloaded");
                Reloaded::Applied {
                    loaded: Box::new(loaded),
                    bytes,
                }
            }
            Err(e) => {
                let message = format!("{e:#}");
                tracing::error!("reload failed, keeping the last good scene: {message}");
                self.error = Some(message);
                Reloaded::Failed { bytes }
            }
        }
    }

    /// The watched files' stamps now, in their order.
    fn stamps(&self) -> Vec<Option<Stamp>> {
        self.watched.iter().map(|(f, _)| stamp(f)).collect()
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
                let t = stamp(&f);
                (f, t)
            })
            .collect();
    }
}

fn stamp(path: &Path) -> Option<Stamp> {
    let metadata = std::fs::metadata(path).ok()?;
    #[cfg(unix)]
    let inode = std::os::unix::fs::MetadataExt::ino(&metadata);
    #[cfg(not(unix))]
    let inode = 0;
    Some(Stamp {
        len: metadata.len(),
        modified: metadata.modified().ok(),
        inode,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("reload-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_change_is_reloaded_only_once_a_poll_finds_it_settled() {
        let dir = scratch("settled");
        let path = dir.join("scene.ron");
        let text = engine::scenes::DEFAULT_SCENE_RON;
        std::fs::write(&path, text).unwrap();
        let mut reload = Reload::new(Some(path.display().to_string()), None);
        assert!(!reload.poll(), "nothing changed");
        // Written in pieces: each poll sees it move, none reloads.
        std::fs::write(&path, &text[..100]).unwrap();
        assert!(!reload.poll());
        std::fs::write(&path, &text[..1000]).unwrap();
        assert!(!reload.poll());
        std::fs::write(&path, text).unwrap();
        assert!(!reload.poll());
        // Then left alone for a poll: reloaded, the whole file.
        assert!(reload.poll());
        let Reloaded::Applied { bytes, .. } = reload.reload() else {
            panic!("the whole file loads");
        };
        assert_eq!(bytes, Some(text.len() as u64));
        assert!(!reload.poll(), "what was loaded is not a change");
        // Replaced by rename with the same length: another inode, a change.
        let other = dir.join("scene.ron.tmp");
        std::fs::write(&other, text).unwrap();
        std::fs::rename(&other, &path).unwrap();
        assert!(!reload.poll());
        assert!(reload.poll());
        assert!(matches!(reload.reload(), Reloaded::Applied { .. }));
        // A file that settles broken fails once, keeps its error and is not tried again.
        std::fs::write(&path, &text[..text.len() / 2]).unwrap();
        assert!(!reload.poll());
        assert!(reload.poll());
        assert!(
            matches!(reload.reload(), Reloaded::Failed { bytes: Some(n) } if n == text.len() as u64 / 2)
        );
        assert!(reload.error.as_deref().unwrap().contains("scene.ron:"));
        assert!(!reload.poll() && !reload.poll());
        // A save by the viewer is not a change, even in the middle of one settling.
        std::fs::write(&path, &text[..10]).unwrap();
        assert!(!reload.poll());
        std::fs::write(&path, text).unwrap();
        reload.saved(&path);
        assert!(!reload.poll() && !reload.poll());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_texture_written_while_read_is_applied_only_whole() {
        let dir = scratch("texture");
        let noise = image::RgbaImage::from_fn(64, 64, |x, y| {
            let v = (x * 7919 + y * 104_729) as u8;
            image::Rgba([v, v.wrapping_mul(3), v.wrapping_mul(5), 255])
        });
        let mut png = Vec::new();
        noise
            .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
            .unwrap();
        let texture = dir.join("tex.png");
        std::fs::write(&texture, &png).unwrap();
        let scene = dir.join("scene.ron");
        std::fs::write(
            &scene,
            r#"(
    textures: { "t": (path: "tex.png") },
    materials: { "m": Phong(ka: (1, 1, 1), kd: (0.9, 0.9, 0.9), ks: (0.3, 0.3, 0.3),
        shininess: 40, texture: Some("t")) },
    meshes: { "floor": Plane(size: 2, subdivisions: 1) },
    entities: [ (name: "floor", mesh: Some("floor"), material: Some("m")) ],
)"#,
        )
        .unwrap();
        let mut reload = Reload::new(Some(scene.display().to_string()), None);
        assert!(reload.load().is_ok(), "the scene with its texture loads");
        assert!(!reload.poll());
        // Written in pieces: not reloaded while it moves.
        std::fs::write(&texture, &png[..png.len() / 3]).unwrap();
        assert!(!reload.poll());
        std::fs::write(&texture, &png[..png.len() / 2]).unwrap();
        assert!(!reload.poll());
        // Left half-written: a failed reload naming the texture; nothing applied.
        assert!(reload.poll());
        assert!(matches!(reload.reload(), Reloaded::Failed { .. }));
        let error = reload.error.clone().unwrap();
        assert!(error.contains("tex.png"), "{error}");
        // Then whole: applied once settled.
        std::fs::write(&texture, &png).unwrap();
        assert!(!reload.poll());
        assert!(reload.poll());
        assert!(matches!(reload.reload(), Reloaded::Applied { .. }));
        assert!(reload.error.is_none());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
