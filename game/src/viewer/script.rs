//! Input scripts: frame-numbered key presses, mouse drags, clicks and screenshots, so a test
//! walks through a scene deterministically (scripted frames advance a fixed 1/60 s).
//!
//! One command a line, `#` starts a comment; key names are those of the key table
//! (`keys::BINDINGS`), in any case:
//!
//! ```text
//! 0   key W down          # hold W
//! 30  key W up
//! 31  key 2 press         # down and up: switch to Gouraud
//! 40  drag 120 0          # look: as if dragged 120 pixels right
//! 50  click 640 360       # inspect the pixel under the cursor
//! 60  screenshot walk.png # the window's picture, overlay included (not the lab panel)
//! 61  key P press         # the lighting lab panel
//! 62  set light "spot" cone_degrees 25     # an edit, as the panel makes it
//! 62  set material "ball" shininess 200
//! 63  screenshot lab.png with-panel        # the panel in the picture too
//! 64  save out.ron        # the scene with its edits
//! 65  resize 640 360     # ask the window for this inner size (0 or past the limit: below)
//! 66  minimize            # and `restore`
//! 67  recover             # take up the scene's recovery file (F9); `discard-recovery` (F10)
//! 68  lose-device         # destroy the GPU device: the viewer opens a new one and goes on
//! 68  lose-device no-adapter   # … and finds none: it writes the recovery file and exits
//! 69  quit
//! ```
//!
//! Names with spaces are quoted (`"ball 0 0"`). `set` takes `ambient R G B`,
//! `light NAME PARAM VALUE…`, `material NAME PARAM VALUE…` or `object NAME PARAM VALUE…`; the
//! parameters are those of [`Edit::parse`]. A value the scene file would refuse stops the
//! script with an error naming its line, as a line that does not parse does.
//!
//! `resize W H` asks the window for an inner size (`Window::request_inner_size`); the window
//! system's answer arrives as a resize event, as a drag would give it. A side of 0 cannot be
//! asked of X11 (a zero-sized window is a protocol error), so `resize 0 0` hands the viewer
//! the size a minimised window reports on Windows, as that event would. `minimize` and
//! `restore` call `Window::set_minimized`; a window manager may ignore it (Xvfb has none), so
//! `minimize` also hands the viewer a 0×0 size and `restore` the window's own size again:
//! the path a minimised window takes on every platform is exercised either way.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

use engine::assets::scene_file::edit::Edit;
use winit::keyboard::KeyCode;

use super::keys::{self, Command};

/// Where a script's key names come from and what a key going down or up gives: the viewer's
/// key table ([`VIEWER_KEYS`]) or the snapshot review's (`review::keys`), so that both read
/// one script format.
pub struct KeyTable {
    pub by_name: fn(&str) -> Option<KeyCode>,
    pub commands: fn(KeyCode, bool) -> Vec<Command>,
}

/// The viewer's key table ([`keys::BINDINGS`]).
pub const VIEWER_KEYS: KeyTable = KeyTable {
    by_name: keys::by_name,
    commands: |code, pressed| keys::key_commands(code, pressed).collect(),
};

/// A line's words: separated by spaces, `"…"` quoting a word with spaces.
fn words(line: &str) -> Result<Vec<String>, String> {
    let mut words = Vec::new();
    let mut chars = line.chars().peekable();
    while let Some(&c) = chars.peek() {
        if c.is_whitespace() {
            chars.next();
        } else if c == '"' {
            chars.next();
            let mut word = String::new();
            loop {
                match chars.next() {
                    Some('"') => break,
                    Some(c) => word.push(c),
                    None => return Err("a quote is not closed".into()),
                }
            }
            words.push(word);
        } else {
            let mut word = String::new();
            while let Some(&c) = chars.peek() {
                if c.is_whitespace() {
                    break;
                }
                word.push(c);
                chars.next();
            }
            words.push(word);
        }
    }
    Ok(words)
}

/// A parsed script: commands sorted by frame (a key press is the key down, its command and
/// the key up, as from the keyboard).
#[derive(Debug, Default)]
pub struct Script {
    pub commands: Vec<(u64, Command)>,
}

impl Script {
    pub fn load(path: &Path) -> Result<Self> {
        Self::load_with(path, &VIEWER_KEYS)
    }

    /// [`Script::load`] with the key names of `table`.
    pub fn load_with(path: &Path, table: &KeyTable) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read input script {}", path.display()))?;
        Self::parse_with(&text, path, table)
    }

    pub fn parse(text: &str, path: &Path) -> Result<Self> {
        Self::parse_with(text, path, &VIEWER_KEYS)
    }

    /// [`Script::parse`] with the key names of `table`.
    pub fn parse_with(text: &str, path: &Path, table: &KeyTable) -> Result<Self> {
        let mut commands = Vec::new();
        for (n, line) in text.lines().enumerate() {
            let line = line.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let at = || format!("{}:{}", path.display(), n + 1);
            let owned = words(line).map_err(|e| anyhow::anyhow!("{}: {e}", at()))?;
            let words: Vec<&str> = owned.iter().map(String::as_str).collect();
            let frame: u64 = words[0]
                .parse()
                .with_context(|| format!("{}: {:?} is not a frame number", at(), words[0]))?;
            let number = |i: usize| -> Result<f64> {
                words
                    .get(i)
                    .with_context(|| format!("{}: missing a number", at()))?
                    .parse::<f64>()
                    .with_context(|| format!("{}: bad number", at()))
            };
            let line_commands: Vec<Command> = match words.get(1).copied() {
                Some("key") => {
                    let name = words
                        .get(2)
                        .with_context(|| format!("{}: key needs a name", at()))?;
                    let code = (table.by_name)(name)
                        .with_context(|| format!("{}: unknown key {name:?}", at()))?;
                    let presses: &[bool] = match words.get(3).copied() {
                        Some("down") => &[true],
                        Some("up") => &[false],
                        Some("press") | None => &[true, false],
                        Some(other) => {
                            bail!("{}: key state {other:?} is not down, up or press", at())
                        }
                    };
                    presses
                        .iter()
                        .flat_map(|&pressed| (table.commands)(code, pressed))
                        .collect()
                }
                Some("drag") => vec![Command::Drag(number(2)?, number(3)?)],
                Some("click") => vec![Command::Click(number(2)? as u32, number(3)? as u32)],
                Some("screenshot") => {
                    let file = words
                        .get(2)
                        .with_context(|| format!("{}: screenshot needs a file", at()))?;
                    let with_panel = match words.get(3).copied() {
                        None => false,
                        Some("with-panel") => true,
                        Some(other) => bail!(
                            "{}: screenshot takes a file and optionally with-panel, not {other:?}",
                            at()
                        ),
                    };
                    vec![Command::Screenshot {
                        path: Some(PathBuf::from(file)),
                        with_panel,
                    }]
                }
                Some("set") => {
                    let edit = Edit::parse(&owned[2..])
                        .map_err(|e| anyhow::anyhow!("{}: set: {e}", at()))?;
                    vec![Command::Set {
                        edit,
                        at: Some(at()),
                    }]
                }
                Some("save") => match &words[2..] {
                    [file] => vec![Command::Save {
                        path: PathBuf::from(file),
                        at: Some(at()),
                    }],
                    _ => bail!("{}: save takes one file name", at()),
                },
                Some("resize") => match &words[2..] {
                    [w, h] => {
                        let side = |s: &str| {
                            s.parse::<u32>().with_context(|| {
                                format!("{}: resize: {s:?} is not a size in pixels", at())
                            })
                        };
                        vec![Command::Resize(side(w)?, side(h)?)]
                    }
                    _ => bail!("{}: resize takes a width and a height in pixels", at()),
                },
                Some("minimize") => vec![Command::Minimize(true)],
                Some("restore") => vec![Command::Minimize(false)],
                Some("recover") => vec![Command::Recover],
                Some("discard-recovery") => vec![Command::DiscardRecovery],
                Some("lose-device") => match &words[2..] {
                    [] => vec![Command::LoseDevice { no_adapter: false }],
                    ["no-adapter"] => vec![Command::LoseDevice { no_adapter: true }],
                    _ => bail!("{}: lose-device takes nothing or no-adapter", at()),
                },
                Some("quit") => vec![Command::Quit],
                other => bail!(
                    "{}: unknown command {other:?} (key, drag, click, screenshot, set, save, resize, minimize, restore, quit)",
                    at()
                ),
            };
            commands.extend(line_commands.into_iter().map(|c| (frame, c)));
        }
        let mut frames: Vec<u64> = commands.iter().map(|(f, _)| *f).collect();
        if !frames.is_sorted() {
            frames.sort();
            bail!("{}: frame numbers must not go backwards", path.display());
        }
        Ok(Self { commands })
    }

    /// The commands of frame `frame`.
    pub fn at(&self, frame: u64) -> impl Iterator<Item = &Command> {
        self.commands
            .iter()
            .filter(move |(f, _)| *f == frame)
            .map(|(_, c)| c)
    }

    pub fn last_frame(&self) -> u64 {
        self.commands.last().map_or(0, |(f, _)| *f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scripts_parse_and_bad_lines_name_their_place() {
        let s = Script::parse(
            "0 key W down\n5 drag 10 -2 # look\n6 screenshot a.png\n7 quit\n",
            Path::new("t.txt"),
        )
        .unwrap();
        assert_eq!(s.commands.len(), 4);
        assert_eq!(s.commands[1], (5, Command::Drag(10.0, -2.0)));
        let err = Script::parse("0 key W down\n3 hop\n", Path::new("t.txt"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("t.txt:2") && err.contains("unknown command"),
            "{err}"
        );
        assert!(Script::parse("5 quit\n2 quit\n", Path::new("t.txt")).is_err());
    }

    #[test]
    fn set_save_and_panel_screenshots_parse_with_quoted_names() {
        let s = Script::parse(
            "1 set light \"spot lamp\" cone_degrees 25\n2 save out.ron\n3 screenshot a.png with-panel\n",
            Path::new("t.txt"),
        )
        .unwrap();
        assert!(matches!(
            &s.commands[0].1,
            Command::Set { edit: Edit::Light { name, .. }, at: Some(at) } if name == "spot lamp" && at == "t.txt:1"
        ));
        assert!(
            matches!(&s.commands[1].1, Command::Save { path, .. } if path == Path::new("out.ron"))
        );
        assert!(matches!(
            &s.commands[2].1,
            Command::Screenshot {
                with_panel: true,
                ..
            }
        ));
        let err = |text: &str| {
            Script::parse(text, Path::new("t.txt"))
                .unwrap_err()
                .to_string()
        };
        let e = err("0 quit\n4 set light spot cone 25\n");
        assert!(
            e.contains("t.txt:2") && e.contains("unknown light parameter"),
            "{e}"
        );
        let e = err("4 set light \"spot cone_degrees 25\n");
        assert!(e.contains("t.txt:1") && e.contains("quote"), "{e}");
        assert!(err("4 save\n").contains("save takes one file name"));
        assert!(err("4 screenshot a.png with-overlay\n").contains("with-panel"));
    }

    #[test]
    fn resize_minimize_and_restore_parse_and_a_bad_size_names_its_line() {
        let s = Script::parse(
            "1 resize 640 360\n2 resize 0 0\n3 minimize\n4 restore\n",
            Path::new("t.txt"),
        )
        .unwrap();
        let commands: Vec<&Command> = s.commands.iter().map(|(_, c)| c).collect();
        assert_eq!(
            commands,
            [
                &Command::Resize(640, 360),
                &Command::Resize(0, 0),
                &Command::Minimize(true),
                &Command::Minimize(false)
            ]
        );
        let err = |text: &str| {
            Script::parse(text, Path::new("t.txt"))
                .unwrap_err()
                .to_string()
        };
        let e = err("0 quit\n4 resize 640\n");
        assert!(
            e.contains("t.txt:2") && e.contains("width and a height"),
            "{e}"
        );
        let e = err("4 resize -1 20\n");
        assert!(e.contains("t.txt:1") && e.contains("\"-1\""), "{e}");
    }

    #[test]
    fn a_scripted_key_press_gives_what_the_keyboard_gives() {
        let s = Script::parse("3 key b press\n", Path::new("t.txt")).unwrap();
        let keyboard: Vec<Command> = keys::key_commands(KeyCode::KeyB, true)
            .chain(keys::key_commands(KeyCode::KeyB, false))
            .collect();
        assert_eq!(s.at(3).cloned().collect::<Vec<_>>(), keyboard);
    }
}
