//! Input scripts: frame-numbered key presses, mouse drags, clicks and screenshots, so a test
//! walks through a scene deterministically (scripted frames advance a fixed 1/60 s).
//!
//! One command a line, `#` starts a comment:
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
use winit::keyboard::KeyCode;

#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    Key(KeyCode, KeyState),
    Drag(f64, f64),
    Click(u32, u32),
    Screenshot(PathBuf),
    Quit,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KeyState {
    Down,
    Up,
    Press,
}

pub fn key_code(name: &str) -> Option<KeyCode> {
    use KeyCode::*;
    Some(match name.to_ascii_uppercase().as_str() {
        "W" => KeyW,
        "A" => KeyA,
        "S" => KeyS,
        "D" => KeyD,
        "Q" => KeyQ,
        "E" => KeyE,
        "B" => KeyB,
        "L" => KeyL,
        "C" => KeyC,
        "R" => KeyR,
        "1" => Digit1,
        "2" => Digit2,
        "3" => Digit3,
        "4" => Digit4,
        "UP" => ArrowUp,
        "DOWN" => ArrowDown,
        "LEFT" => ArrowLeft,
        "RIGHT" => ArrowRight,
        "SHIFT" => ShiftLeft,
        "F1" => F1,
        "F12" => F12,
        "ESCAPE" => Escape,
        "SPACE" => Space,
        _ => return None,
    })
}

/// A parsed script: actions sorted by frame.
#[derive(Debug, Default)]
pub struct Script {
    pub actions: Vec<(u64, Action)>,
}

impl Script {
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read input script {}", path.display()))?;
        Self::parse(&text, path)
    }

    pub fn parse(text: &str, path: &Path) -> Result<Self> {
        let mut actions = Vec::new();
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
            let action = match words.get(1).copied() {
                Some("key") => {
                    let name = words
                        .get(2)
                        .with_context(|| format!("{}: key needs a name", at()))?;
                    let code = key_code(name)
                        .with_context(|| format!("{}: unknown key {name:?}", at()))?;
                    let state = match words.get(3).copied() {
                        Some("down") => KeyState::Down,
                        Some("up") => KeyState::Up,
                        Some("press") | None => KeyState::Press,
                        Some(other) => {
                            bail!("{}: key state {other:?} is not down, up or press", at())
                        }
                    };
                    Action::Key(code, state)
                }
                Some("drag") => Action::Drag(number(2)?, number(3)?),
                Some("click") => Action::Click(number(2)? as u32, number(3)? as u32),
                Some("screenshot") => Action::Screenshot(PathBuf::from(
                    words
                        .get(2)
                        .with_context(|| format!("{}: screenshot needs a file", at()))?,
                )),
                Some("quit") => Action::Quit,
                other => bail!(
                    "{}: unknown command {other:?} (key, drag, click, screenshot, quit)",
                    at()
                ),
            };
            actions.push((frame, action));
        }
        let mut frames: Vec<u64> = actions.iter().map(|(f, _)| *f).collect();
        if !frames.is_sorted() {
            frames.sort();
            bail!("{}: frame numbers must not go backwards", path.display());
        }
        Ok(Self { actions })
    }

    /// The actions of frame `frame`.
    pub fn at(&self, frame: u64) -> impl Iterator<Item = &Action> {
        self.actions
            .iter()
            .filter(move |(f, _)| *f == frame)
            .map(|(_, a)| a)
    }

    pub fn last_frame(&self) -> u64 {
        self.actions.last().map_or(0, |(f, _)| *f)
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
        assert_eq!(s.actions.len(), 4);
        assert_eq!(s.actions[1], (5, Action::Drag(10.0, -2.0)));
        let err = Script::parse("0 key W down\n3 hop\n", Path::new("t.txt"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("t.txt:2") && err.contains("unknown command"),
            "{err}"
        );
        assert!(Script::parse("5 quit\n2 quit\n", Path::new("t.txt")).is_err());
    }
}
