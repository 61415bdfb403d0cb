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
//! 60  screenshot walk.png # the window's picture, overlay included
//! 61  quit
//! ```

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

use super::keys::{self, Command};

/// A parsed script: commands sorted by frame (a key press is the key down, its command and
/// the key up, as from the keyboard).
#[derive(Debug, Default)]
pub struct Script {
    pub commands: Vec<(u64, Command)>,
}

impl Script {
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read input script {}", path.display()))?;
        Self::parse(&text, path)
    }

    pub fn parse(text: &str, path: &Path) -> Result<Self> {
        let mut commands = Vec::new();
        for (n, line) in text.lines().enumerate() {
            let line = line.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let at = || format!("{}:{}", path.display(), n + 1);
            let words: Vec<&str> = line.split_whitespace().collect();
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
                    let code = keys::by_name(name)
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
                        .flat_map(|&pressed| keys::key_commands(code, pressed))
                        .collect()
                }
                Some("drag") => vec![Command::Drag(number(2)?, number(3)?)],
                Some("click") => vec![Command::Click(number(2)? as u32, number(3)? as u32)],
                Some("screenshot") => vec![Command::Screenshot(Some(PathBuf::from(
                    words
                        .get(2)
                        .with_context(|| format!("{}: screenshot needs a file", at()))?,
                )))],
                Some("quit") => vec![Command::Quit],
                other => bail!(
                    "{}: unknown command {other:?} (key, drag, click, screenshot, quit)",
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
    fn a_scripted_key_press_gives_what_the_keyboard_gives() {
        use winit::keyboard::KeyCode;
        let s = Script::parse("3 key b press\n", Path::new("t.txt")).unwrap();
        let keyboard: Vec<Command> = keys::key_commands(KeyCode::KeyB, true)
            .chain(keys::key_commands(KeyCode::KeyB, false))
            .collect();
        assert_eq!(s.at(3).cloned().collect::<Vec<_>>(), keyboard);
    }
}
