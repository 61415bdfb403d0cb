//! The one key table: for every binding its keys (with the names input scripts use), the
//! [`Command`] a press gives, its line in the README and its line in the help overlay.
//!
//! Keyboard events and script lines both become [`Command`]s through this table, the help
//! overlay is [`help_lines`], and a test holds the README's viewer table equal to
//! [`readme_table`]. Rejected: a `match` on key codes beside a help array, a README table and
//! the script's own list of key names (the key map was written four times, and the copies
//! drifted).

use std::path::PathBuf;

use engine::assets::scene_file::edit::Edit;
use engine::lighting::ShadingMode;
use engine::scene::Shading;
use winit::keyboard::KeyCode;

/// Everything the viewer can be told to do, by the keyboard, the mouse or a script line.
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    /// A key went down (true) or up; held keys move the camera and scrub a demo.
    Key(KeyCode, bool),
    SetShading(Shading),
    /// Blinn–Phong on every material, or back to each material's own model.
    ToggleBlinn,
    /// All lights, then each alone.
    CycleLights,
    /// Shadows as the scene has them, from every light, from none.
    CycleShadows,
    /// The shadow debug view: the first shadow-casting light's visibility, its cascades
    /// tinted.
    ToggleShadowDebug,
    /// MSAA: the next sample count the adapter has (1×, 2×, 4×, 8×, then 1× again).
    CycleMsaa,
    /// Off, split Phong | Gouraud, heat map.
    CycleCompare,
    ToggleHelp,
    /// The window's picture to a PNG; `None` numbers it `screenshot-NNN.png`. The lab panel
    /// is left out unless `with_panel`.
    Screenshot {
        path: Option<PathBuf>,
        with_panel: bool,
    },
    /// Shows or hides the lighting lab panel.
    TogglePanel,
    /// An edit of the scene (the lab's); `at` names the script line it came from (None: the
    /// panel, which shows a refusal instead of stopping).
    Set {
        edit: Edit,
        at: Option<String>,
    },
    /// Saves the scene, with its edits, to this RON file.
    Save {
        path: PathBuf,
        at: Option<String>,
    },
    Reload,
    /// Takes up the scene's recovery file (the unsaved edits of an earlier run).
    Recover,
    /// Deletes the scene's recovery file: its edits are not wanted.
    DiscardRecovery,
    /// Destroys the GPU device, as a driver reset would lose it (scripts' `lose-device`);
    /// with `no_adapter`, no adapter is found to replace it (`lose-device no-adapter`).
    LoseDevice {
        no_adapter: bool,
    },
    /// Pauses or resumes a demo.
    TogglePause,
    /// Plays or pauses every model's animation.
    ToggleAnimation,
    /// Moves the animation clocks by this many seconds (a frame, when paused).
    StepAnimation(f64),
    /// Cross-fades every model to its next clip.
    NextClip,
    /// Multiplies the animations' speed.
    AnimationSpeed(f64),
    Quit,
    /// Inspects the lighting at a window pixel.
    Click(u32, u32),
    /// Looks around, as if dragged by (dx, dy) pixels.
    Drag(f64, f64),
    /// Wheel notches: the movement speed.
    Wheel(f64),
    /// Asks the window for this inner size in pixels (scripts' `resize W H`); a side of 0 is
    /// the size a minimised window reports.
    Resize(u32, u32),
    /// Minimises the window (true) or restores it (scripts' `minimize`, `restore`).
    Minimize(bool),
}

/// A key: its name in scripts, its code, and what a press does beyond being held.
pub struct Key {
    pub name: &'static str,
    pub code: KeyCode,
    pub press: Option<Command>,
}

/// One row of the table.
pub struct Binding {
    /// The README's "input" column and the start of the help line.
    pub input: &'static str,
    /// Empty for the mouse.
    pub keys: &'static [Key],
    /// The README's "does" column (Markdown).
    #[cfg_attr(
        not(test),
        expect(
            dead_code,
            reason = "the README test reads it; the binary shows `help`"
        )
    )]
    pub does: &'static str,
    /// The help overlay's words (the 8×8 font has ASCII only).
    pub help: &'static str,
}

/// A key that only matters while held.
const fn held(name: &'static str, code: KeyCode) -> Key {
    Key {
        name,
        code,
        press: None,
    }
}

const fn press(name: &'static str, code: KeyCode, command: Command) -> Key {
    Key {
        name,
        code,
        press: Some(command),
    }
}

pub static BINDINGS: &[Binding] = &[
    Binding {
        input: "W A S D or arrows",
        keys: &[
            held("W", KeyCode::KeyW),
            held("A", KeyCode::KeyA),
            held("S", KeyCode::KeyS),
            held("D", KeyCode::KeyD),
            held("Up", KeyCode::ArrowUp),
            held("Down", KeyCode::ArrowDown),
            held("Left", KeyCode::ArrowLeft),
            held("Right", KeyCode::ArrowRight),
        ],
        does: "move (per second, whatever the frame rate)",
        help: "move",
    },
    Binding {
        input: "Q / E",
        keys: &[held("Q", KeyCode::KeyQ), held("E", KeyCode::KeyE)],
        does: "down / up",
        help: "down, up",
    },
    Binding {
        input: "Shift",
        keys: &[
            held("Shift", KeyCode::ShiftLeft),
            held("RightShift", KeyCode::ShiftRight),
        ],
        does: "four times faster",
        help: "faster",
    },
    Binding {
        input: "wheel",
        keys: &[],
        does: "movement speed",
        help: "speed",
    },
    Binding {
        input: "drag (left button)",
        keys: &[],
        does: "look",
        help: "look",
    },
    Binding {
        input: "click",
        keys: &[],
        does: "the lighting inspector: ka·Ia and, per light, f_att, f_dir, kd(N·L), ks(R·V)^n and its share, with N, V, L and R drawn at the point; at a mirror or glass, w_r·I_r and w_t·I_t traced exactly, with the reflected (white) and refracted (red) rays drawn on through the surfaces they meet",
        help: "inspect a pixel",
    },
    Binding {
        input: "1 / 2 / 3 / 4",
        keys: &[
            press(
                "1",
                KeyCode::Digit1,
                Command::SetShading(Shading::Fixed(ShadingMode::Phong)),
            ),
            press(
                "2",
                KeyCode::Digit2,
                Command::SetShading(Shading::Fixed(ShadingMode::Gouraud)),
            ),
            press(
                "3",
                KeyCode::Digit3,
                Command::SetShading(Shading::Fixed(ShadingMode::Flat)),
            ),
            press("4", KeyCode::Digit4, Command::SetShading(Shading::AUTO)),
        ],
        does: "Phong / Gouraud / flat / auto (per object, the cheapest path within 2/255 of Phong)",
        help: "phong, gouraud, flat, auto",
    },
    Binding {
        input: "B",
        keys: &[press("B", KeyCode::KeyB, Command::ToggleBlinn)],
        does: "Blinn–Phong on every material (again: back)",
        help: "blinn-phong",
    },
    Binding {
        input: "L",
        keys: &[press("L", KeyCode::KeyL, Command::CycleLights)],
        does: "lights: all, then each alone",
        help: "lights: all, each alone",
    },
    Binding {
        input: "H",
        keys: &[press("H", KeyCode::KeyH, Command::CycleShadows)],
        does: "shadows: as the scene has them, from every light, from none",
        help: "shadows: scene, all, none",
    },
    Binding {
        input: "M",
        keys: &[press("M", KeyCode::KeyM, Command::ToggleShadowDebug)],
        does: "shadow debug view: the first shadow-casting light's visibility S as grey, a directional light's cascades tinted red, green, blue, yellow from the nearest (with L, the light shown alone)",
        help: "shadow debug view",
    },
    Binding {
        input: "X",
        keys: &[press("X", KeyCode::KeyX, Command::CycleMsaa)],
        does: "MSAA: the next sample count the adapter has (1×, 2×, 4×, 8×), over the scene's; the overlay shows it",
        help: "MSAA samples per pixel",
    },
    Binding {
        input: "C",
        keys: &[press("C", KeyCode::KeyC, Command::CycleCompare)],
        does: r"comparison: split Phong \| Gouraud, then a heat map of \|Phong − Gouraud\| ×8",
        help: "compare: split, heat map",
    },
    Binding {
        input: "F12",
        keys: &[press(
            "F12",
            KeyCode::F12,
            Command::Screenshot {
                path: None,
                with_panel: false,
            },
        )],
        does: "screenshot PNG of the window (without the lab panel)",
        help: "screenshot",
    },
    Binding {
        input: "R",
        keys: &[press("R", KeyCode::KeyR, Command::Reload)],
        does: "reload the scene (it also reloads by itself when the file, or a texture or glTF it uses, changes; a broken file shows its error and keeps the last good scene)",
        help: "reload",
    },
    Binding {
        input: "P",
        keys: &[press("P", KeyCode::KeyP, Command::TogglePanel)],
        does: "the lighting lab panel: edit Ia, the selected object's material, shading and transform, every light's values, and save the scene ([below](#the-lighting-lab))",
        help: "lighting lab panel",
    },
    Binding {
        input: "F1",
        keys: &[press("F1", KeyCode::F1, Command::ToggleHelp)],
        does: "help",
        help: "help",
    },
    Binding {
        input: "Space",
        keys: &[press("Space", KeyCode::Space, Command::TogglePause)],
        does: "a demo: pause and resume (Left / Right scrub it)",
        help: "pause a demo",
    },
    Binding {
        input: "K",
        keys: &[press("K", KeyCode::KeyK, Command::ToggleAnimation)],
        does: "animation: play / pause every model's clip (the overlay shows the clip and its time)",
        help: "animation: play, pause",
    },
    Binding {
        input: ", / .",
        keys: &[
            press("Comma", KeyCode::Comma, Command::StepAnimation(-1.0 / 60.0)),
            press(
                "Period",
                KeyCode::Period,
                Command::StepAnimation(1.0 / 60.0),
            ),
        ],
        does: "animation: a frame (1/60 s) back / on",
        help: "animation: step a frame",
    },
    Binding {
        input: "N",
        keys: &[press("N", KeyCode::KeyN, Command::NextClip)],
        does: "animation: the next clip, cross-faded over 0.25 s",
        help: "animation: next clip",
    },
    Binding {
        input: "[ / ]",
        keys: &[
            press(
                "BracketLeft",
                KeyCode::BracketLeft,
                Command::AnimationSpeed(0.5),
            ),
            press(
                "BracketRight",
                KeyCode::BracketRight,
                Command::AnimationSpeed(2.0),
            ),
        ],
        does: "animation: half / twice the speed",
        help: "animation speed",
    },
    Binding {
        input: "Esc",
        keys: &[press("Escape", KeyCode::Escape, Command::Quit)],
        does: "quit",
        help: "quit",
    },
    Binding {
        input: "F9 / F10",
        keys: &[
            press("F9", KeyCode::F9, Command::Recover),
            press("F10", KeyCode::F10, Command::DiscardRecovery),
        ],
        does: "a newer recovery file (`SCENE.recovery`, the unsaved edits of an earlier run, offered when the scene opens): take its edits up / delete it",
        help: "recovery: yes, no",
    },
];

fn all_keys() -> impl Iterator<Item = &'static Key> {
    BINDINGS.iter().flat_map(|b| b.keys)
}

/// The key a script names (any case), e.g. `W`, `Up`, `F12`, `Escape`.
pub fn by_name(name: &str) -> Option<KeyCode> {
    all_keys()
        .find(|k| k.name.eq_ignore_ascii_case(name))
        .map(|k| k.code)
}

/// The name scripts give the key `code`, if the table has it.
pub fn name_of(code: KeyCode) -> Option<&'static str> {
    all_keys().find(|k| k.code == code).map(|k| k.name)
}

/// The commands of a key going down or up: the key itself (for the held set) and, on a
/// press, what the table binds to it.
pub fn key_commands(code: KeyCode, pressed: bool) -> impl Iterator<Item = Command> {
    let bound = pressed
        .then(|| all_keys().find(|k| k.code == code)?.press.clone())
        .flatten();
    std::iter::once(Command::Key(code, pressed)).chain(bound)
}

/// Help entries up to this many characters share a line, two columns, so that the help
/// stays about as tall as the statistics panel.
const HELP_COLUMN: usize = 28;

/// The help overlay: "input  help" per binding, two short ones to a line.
pub fn help_lines() -> Vec<String> {
    let mut lines = Vec::new();
    // A short entry waiting for a second one to share its line.
    let mut left: Option<String> = None;
    for b in BINDINGS {
        let entry = format!("{}  {}", b.input, b.help);
        let short = entry.len() <= HELP_COLUMN;
        match left.take() {
            Some(l) if short => lines.push(format!("{l:<width$}{entry}", width = HELP_COLUMN + 2)),
            Some(l) => lines.extend([l, entry]),
            None if short => left = Some(entry),
            None => lines.push(entry),
        }
    }
    lines.extend(left);
    lines
}

/// The README's viewer table, header included.
#[cfg(test)]
pub fn readme_table() -> String {
    markdown_table(BINDINGS.iter().map(|b| (b.input, b.does)))
}

/// A key table as the README writes it: the header, then an `| input | does |` row each.
#[cfg(test)]
pub fn markdown_table<'a>(rows: impl Iterator<Item = (&'a str, &'a str)>) -> String {
    let mut table = String::from("| input | does |\n|---|---|\n");
    for (input, does) in rows {
        table += &format!("| {input} | {does} |\n");
    }
    table
}

/// The first key table (`| input | does |`) of the README's section under `heading` (a
/// whole heading line, `## The viewer`).
#[cfg(test)]
pub fn readme_table_under(heading: &str) -> String {
    let readme = include_str!("../../../README.md");
    let section = readme
        .split(&format!("\n{heading}\n"))
        .nth(1)
        .unwrap_or_else(|| panic!("README.md has a {heading:?} section"));
    section
        .lines()
        .skip_while(|l| !l.starts_with("| input | does |"))
        .take_while(|l| l.starts_with('|'))
        .map(|l| format!("{l}\n"))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_readme_viewer_table_is_the_key_table() {
        assert_eq!(
            readme_table_under("## The viewer"),
            readme_table(),
            "README.md's viewer table differs from keys::BINDINGS; the table from BINDINGS is:\n{}",
            readme_table()
        );
    }

    #[test]
    fn the_help_names_every_binding_in_two_columns() {
        let help = help_lines().join("\n");
        for b in BINDINGS {
            assert!(help.contains(&format!("{}  {}", b.input, b.help)), "{help}");
        }
        assert!(
            help_lines().len() <= BINDINGS.len().div_ceil(2) + 1,
            "{help}"
        );
    }

    #[test]
    fn key_names_and_codes_are_each_bound_once() {
        let keys: Vec<&Key> = all_keys().collect();
        for (i, a) in keys.iter().enumerate() {
            for b in &keys[i + 1..] {
                assert!(!a.name.eq_ignore_ascii_case(b.name), "{} twice", a.name);
                assert_ne!(a.code, b.code, "{:?} bound twice", a.code);
            }
        }
    }

    #[test]
    fn every_key_the_walk_reads_is_in_the_table() {
        for code in crate::viewer::walk::KEYS.iter().flat_map(|k| k.iter()) {
            assert!(
                all_keys().any(|k| k.code == *code),
                "{code:?} is not in BINDINGS"
            );
        }
    }

    #[test]
    fn a_press_gives_the_key_then_its_command_and_a_release_only_the_key() {
        let down: Vec<_> = key_commands(KeyCode::Digit2, true).collect();
        assert_eq!(
            down,
            [
                Command::Key(KeyCode::Digit2, true),
                Command::SetShading(Shading::Fixed(ShadingMode::Gouraud))
            ]
        );
        let up: Vec<_> = key_commands(KeyCode::Digit2, false).collect();
        assert_eq!(up, [Command::Key(KeyCode::Digit2, false)]);
        assert_eq!(by_name("escape"), Some(KeyCode::Escape));
        assert_eq!(by_name("UP"), Some(KeyCode::ArrowUp));
    }
}
