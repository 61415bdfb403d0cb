//! The review's key table: for every binding its keys (with the names input scripts use),
//! what a press does, its line in the README and its words in the status bar. A test holds
//! the README's review table equal to [`readme_table`], as the viewer's is held to its own.

use winit::keyboard::KeyCode;

use crate::viewer::keys::Command;

/// What the review shows of a case.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    Golden,
    Actual,
    /// The run's heat map (`NAME.diff.png`): yellow within the allowed levels, red past them.
    HeatMap,
    /// Golden and actual in turn, [`super::view::FLICKER_S`] each.
    Flicker,
}

/// What a key press does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    /// The actual picture becomes the golden (written at once), then the next case.
    Accept,
    /// The golden stays (an accepted golden is put back), then the next case.
    Reject,
    Next,
    Previous,
    Show(Mode),
    /// Zoom in around the picked pixel, or back.
    Zoom,
    /// Pick the case's worst pixel again.
    Worst,
    Screenshot,
    Quit,
}

pub struct Binding {
    pub input: &'static str,
    /// Each key's name in scripts and its code.
    pub keys: &'static [(&'static str, KeyCode)],
    /// None: the mouse.
    pub action: Option<Action>,
    /// The README's "does" column.
    #[cfg_attr(
        not(test),
        expect(dead_code, reason = "the README test reads it; the bar shows `help`")
    )]
    pub does: &'static str,
    /// The status bar's words.
    pub help: &'static str,
}

pub static BINDINGS: &[Binding] = &[
    Binding {
        input: "A",
        keys: &[("A", KeyCode::KeyA)],
        action: Some(Action::Accept),
        does: "accept: the actual picture becomes the golden (written at once, atomically), then the next case",
        help: "accept",
    },
    Binding {
        input: "R",
        keys: &[("R", KeyCode::KeyR)],
        action: Some(Action::Reject),
        does: "reject: the golden stays (one accepted before is put back), then the next case",
        help: "reject",
    },
    Binding {
        input: "N or Right",
        keys: &[("N", KeyCode::KeyN), ("Right", KeyCode::ArrowRight)],
        action: Some(Action::Next),
        does: "the next case",
        help: "next",
    },
    Binding {
        input: "P or Left",
        keys: &[("P", KeyCode::KeyP), ("Left", KeyCode::ArrowLeft)],
        action: Some(Action::Previous),
        does: "the previous case",
        help: "previous",
    },
    Binding {
        input: "1",
        keys: &[("1", KeyCode::Digit1)],
        action: Some(Action::Show(Mode::Golden)),
        does: "show the golden",
        help: "golden",
    },
    Binding {
        input: "2",
        keys: &[("2", KeyCode::Digit2)],
        action: Some(Action::Show(Mode::Actual)),
        does: "show the actual picture",
        help: "actual",
    },
    Binding {
        input: "3",
        keys: &[("3", KeyCode::Digit3)],
        action: Some(Action::Show(Mode::HeatMap)),
        does: "show the run's heat map (yellow within the allowed levels, red past them; the first view)",
        help: "heat map",
    },
    Binding {
        input: "4",
        keys: &[("4", KeyCode::Digit4)],
        action: Some(Action::Show(Mode::Flicker)),
        does: "flicker: golden and actual in turn, half a second each",
        help: "flicker",
    },
    Binding {
        input: "click",
        keys: &[],
        action: None,
        does: "pick the pixel: the bar reads its golden and actual values and their difference",
        help: "pick",
    },
    Binding {
        input: "Z",
        keys: &[("Z", KeyCode::KeyZ)],
        action: Some(Action::Zoom),
        does: "zoom in (4× the fitted scale) around the picked pixel, or back",
        help: "zoom",
    },
    Binding {
        input: "W",
        keys: &[("W", KeyCode::KeyW)],
        action: Some(Action::Worst),
        does: "pick the case's worst pixel again (the first pick)",
        help: "worst",
    },
    Binding {
        input: "F12",
        keys: &[("F12", KeyCode::F12)],
        action: Some(Action::Screenshot),
        does: "screenshot PNG of the window",
        help: "screenshot",
    },
    Binding {
        input: "Esc",
        keys: &[("Escape", KeyCode::Escape)],
        action: Some(Action::Quit),
        does: "finish: the summary, and an exit status that fails while a case is rejected or undecided",
        help: "finish",
    },
];

fn all_keys() -> impl Iterator<Item = (&'static str, KeyCode, Option<Action>)> {
    BINDINGS
        .iter()
        .flat_map(|b| b.keys.iter().map(|(name, code)| (*name, *code, b.action)))
}

/// The key a script names (any case).
pub fn by_name(name: &str) -> Option<KeyCode> {
    all_keys()
        .find(|(n, _, _)| n.eq_ignore_ascii_case(name))
        .map(|(_, code, _)| code)
}

/// What pressing `code` does, if the table binds it.
pub fn action(code: KeyCode) -> Option<Action> {
    all_keys().find(|(_, c, _)| *c == code)?.2
}

/// A key going down or up, for the script reader: the key alone (the review looks up its
/// action when it goes down).
pub fn key_commands(code: KeyCode, pressed: bool) -> Vec<Command> {
    vec![Command::Key(code, pressed)]
}

/// The bar's key lines: "input help" entries, as many to a line as `columns` characters
/// hold.
pub fn help_lines(columns: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    for b in BINDINGS {
        let entry = format!("{} {}", b.input, b.help);
        match lines.last_mut() {
            Some(line) if line.len() + 2 + entry.len() <= columns => {
                line.push_str("  ");
                line.push_str(&entry);
            }
            _ => lines.push(entry),
        }
    }
    lines
}

/// The README's review table, header included.
#[cfg(test)]
pub fn readme_table() -> String {
    crate::viewer::keys::markdown_table(BINDINGS.iter().map(|b| (b.input, b.does)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_readme_review_table_is_the_key_table() {
        assert_eq!(
            crate::viewer::keys::readme_table_under("### Reviewing failures"),
            readme_table(),
            "README.md's review table differs from review::keys::BINDINGS; it is:\n{}",
            readme_table()
        );
    }

    #[test]
    fn key_names_and_codes_are_each_bound_once_and_the_help_fits() {
        let keys: Vec<_> = all_keys().collect();
        for (i, a) in keys.iter().enumerate() {
            for b in &keys[i + 1..] {
                assert!(!a.0.eq_ignore_ascii_case(b.0), "{} twice", a.0);
                assert_ne!(a.1, b.1, "{:?} bound twice", a.1);
            }
        }
        assert_eq!(action(KeyCode::KeyA), Some(Action::Accept));
        assert_eq!(by_name("right"), Some(KeyCode::ArrowRight));
        // The narrowest window's bar holds the help (59 characters, 3 lines).
        let help = help_lines(59);
        assert!(
            help.len() <= 3 && help.iter().all(|l| l.len() <= 59),
            "{help:?}"
        );
        for b in BINDINGS {
            assert!(help.join("  ").contains(&format!("{} {}", b.input, b.help)));
        }
    }
}
