//! What the review shows, as pure functions of its state: the case's picture in the display
//! mode (golden, actual, heat map, or a flicker between golden and actual), fitted to the
//! window at a whole scale or zoomed around the picked pixel, and the status bar's lines
//! (the case, its decision, the pixel's readout, the keys). No GPU here: `app` uploads the
//! picture and draws the lines with the overlay, and the tests below check the pictures on
//! the CPU.
//!
//! The picture is composed on the CPU, nearest-neighbour, and only when what it shows
//! changes (a key, a click, the flicker's turn): the review's pictures are still, so a
//! composition per change costs less than a zoom in the present pass would cost to keep
//! (a second sampling path in present.wgsl and its uniform). Rejected: scaling on the GPU
//! with a filtering sampler, which blurs the very pixels a reviewer zooms in to see.

use glam::{IVec2, UVec2};
use image::{Rgba, RgbaImage};

use super::keys::Mode;
use crate::viewer::overlay::{GREEN, GREY, LINE_HEIGHT, RED, WHITE, YELLOW};

/// One failed case as the review shows it: the run's golden, actual picture and heat map,
/// all of one size, and what the run said about it.
pub struct Case {
    pub name: String,
    pub golden: RgbaImage,
    pub actual: RgbaImage,
    pub diff: RgbaImage,
    /// The limits the case broke, one line each.
    pub breaches: Vec<String>,
}

impl Case {
    pub fn size(&self) -> UVec2 {
        UVec2::new(self.golden.width(), self.golden.height())
    }

    /// The first pixel (row by row) whose largest channel difference is the largest: where
    /// the review starts looking.
    pub fn worst_pixel(&self) -> UVec2 {
        let mut worst = (0u8, UVec2::ZERO);
        for (x, y, g) in self.golden.enumerate_pixels() {
            let a = self.actual.get_pixel(x, y);
            let d = (0..3).map(|c| a[c].abs_diff(g[c])).max().unwrap_or(0);
            if d > worst.0 {
                worst = (d, UVec2::new(x, y));
            }
        }
        worst.1
    }
}

/// A reviewer's decision on a case.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Decision {
    /// The actual picture is right: it becomes the golden.
    Accept,
    /// The golden is right: it stays, and the case still fails.
    Reject,
}

/// Seconds each picture of the flicker stays (a scripted frame is 1/60 s: 30 frames).
pub const FLICKER_S: f64 = 0.5;

/// Zoomed, a pixel is this many times the fitted scale.
pub const ZOOM: u32 = 4;

/// The status bar under the picture: its lines of text.
pub const BAR_LINES: u32 = 8;
pub const BAR: u32 = BAR_LINES * LINE_HEIGHT + 8;

/// The window the review asks for holds the largest picture at a whole scale within this.
const MAX_WINDOW: UVec2 = UVec2::new(1280, 720);
/// …and is at least this wide, for the status bar's lines.
const MIN_WIDTH: u32 = 960;

/// The background where the window shows no picture pixel (beside it, or zoomed past its
/// edge), apart from the picture's own black.
const OUTSIDE: [u8; 4] = [40, 40, 48, 255];

/// The scale the picture of `picture` pixels takes in a window of `window`: the largest whole
/// number that fits above the status bar, at least 1.
pub fn fit_scale(picture: UVec2, window: UVec2) -> u32 {
    let area = UVec2::new(window.x, window.y.saturating_sub(BAR));
    (area.x / picture.x.max(1))
        .min(area.y / picture.y.max(1))
        .max(1)
}

/// The window for pictures of at most `picture` pixels: the picture at its fitted scale in
/// [`MAX_WINDOW`] at the top left, and the status bar under it.
pub fn window_for(picture: UVec2) -> UVec2 {
    let scale = fit_scale(picture, MAX_WINDOW);
    UVec2::new((picture.x * scale).max(MIN_WIDTH), picture.y * scale + BAR)
}

/// Where the review is.
pub struct Review {
    pub current: usize,
    pub mode: Mode,
    pub zoom: bool,
    /// The picked pixel of each case (its worst pixel to begin with).
    pub picked: Vec<UVec2>,
    pub decisions: Vec<Option<Decision>>,
    /// The last thing said (an error when true).
    pub message: Option<(String, bool)>,
}

/// How the picture maps onto the window: a picture pixel is a `cell` × `cell` square, the
/// pixel (0, 0) at `origin`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Placement {
    pub cell: u32,
    pub origin: IVec2,
}

impl Placement {
    /// The picture pixel under the window pixel `at`, if the window shows one there.
    pub fn pixel_at(&self, at: UVec2, picture: UVec2, window: UVec2) -> Option<UVec2> {
        if at.y >= window.y.saturating_sub(BAR) || at.x >= window.x {
            return None;
        }
        let p = (at.as_ivec2() - self.origin).div_euclid(IVec2::splat(self.cell as i32));
        (p.cmpge(IVec2::ZERO).all() && p.cmplt(picture.as_ivec2()).all()).then(|| p.as_uvec2())
    }
}

impl Review {
    pub fn new(cases: &[Case]) -> Self {
        Self {
            current: 0,
            mode: Mode::HeatMap,
            zoom: false,
            picked: cases.iter().map(Case::worst_pixel).collect(),
            decisions: vec![None; cases.len()],
            message: None,
        }
    }

    /// Moves by `step` cases (clamped to the first and the last).
    pub fn go(&mut self, step: isize, cases: usize) {
        let to = self.current.saturating_add_signed(step).min(cases - 1);
        self.message = (to == self.current).then(|| {
            let end = if step > 0 { "last" } else { "first" };
            (format!("this is the {end} case"), false)
        });
        self.current = to;
    }

    /// Where the current case's picture goes in `window`.
    pub fn placement(&self, case: &Case, window: UVec2) -> Placement {
        let scale = fit_scale(case.size(), window);
        if !self.zoom {
            return Placement {
                cell: scale,
                origin: IVec2::ZERO,
            };
        }
        let cell = scale * ZOOM;
        let centre = IVec2::new(window.x as i32, window.y.saturating_sub(BAR) as i32) / 2;
        let picked = self.picked[self.current].as_ivec2();
        Placement {
            cell,
            origin: centre - picked * cell as i32 - IVec2::splat(cell as i32 / 2),
        }
    }

    /// Picks the pixel under the window pixel `at`, if there is one.
    pub fn click(&mut self, case: &Case, at: UVec2, window: UVec2) {
        if let Some(p) = self
            .placement(case, window)
            .pixel_at(at, case.size(), window)
        {
            self.picked[self.current] = p;
            self.message = None;
        }
    }

    /// The picture the mode shows at `time` seconds, and the mode's name for the bar.
    pub fn shown<'c>(&self, case: &'c Case, time: f64) -> (&'c RgbaImage, &'static str) {
        match self.mode {
            Mode::Golden => (&case.golden, "golden"),
            Mode::Actual => (&case.actual, "actual"),
            Mode::HeatMap => (&case.diff, "heat map"),
            Mode::Flicker if flicker_shows_actual(time) => (&case.actual, "flicker: actual"),
            Mode::Flicker => (&case.golden, "flicker: golden"),
        }
    }

    /// The window's picture: the shown image placed, the picked pixel outlined, the status
    /// bar's band black (the overlay writes its lines there).
    pub fn compose(&self, case: &Case, window: UVec2, time: f64) -> RgbaImage {
        let (image, _) = self.shown(case, time);
        let place = self.placement(case, window);
        let size = case.size();
        let mut out = RgbaImage::from_fn(window.x, window.y, |x, y| {
            let at = UVec2::new(x, y);
            if y >= window.y.saturating_sub(BAR) {
                return Rgba([0, 0, 0, 255]);
            }
            match place.pixel_at(at, size, window) {
                Some(p) => {
                    let mut c = *image.get_pixel(p.x, p.y);
                    c[3] = 255;
                    c
                }
                None => Rgba(OUTSIDE),
            }
        });
        outline(&mut out, place, self.picked[self.current], window);
        out
    }

    /// The status bar's lines: the case and its decision, what it broke, the picked pixel's
    /// readout, the last message, and the keys.
    pub fn lines(
        &self,
        cases: &[Case],
        window: UVec2,
        time: f64,
        help: &[String],
    ) -> Vec<(String, [u8; 4])> {
        let case = &cases[self.current];
        let (_, mode) = self.shown(case, time);
        let (decision, colour) = match self.decisions[self.current] {
            None => ("undecided", WHITE),
            Some(Decision::Accept) => ("ACCEPTED", GREEN),
            Some(Decision::Reject) => ("REJECTED", RED),
        };
        let zoom = if self.zoom { ", zoomed" } else { "" };
        let columns = (window.x / (crate::viewer::overlay::GLYPH * crate::viewer::overlay::SCALE))
            .saturating_sub(1) as usize;
        let cut = |s: String| s.chars().take(columns).collect::<String>();
        let mut lines = vec![
            (
                cut(format!(
                    "{}/{} {}  [{mode}{zoom}]  {decision}",
                    self.current + 1,
                    cases.len(),
                    case.name
                )),
                colour,
            ),
            (
                cut(case.breaches.first().cloned().unwrap_or_default()),
                GREY,
            ),
        ];
        lines.extend(
            readout(case, self.picked[self.current])
                .into_iter()
                .map(|l| (cut(l), YELLOW)),
        );
        lines.push(match &self.message {
            Some((text, true)) => (cut(text.clone()), RED),
            Some((text, false)) => (cut(text.clone()), GREEN),
            None => (String::new(), WHITE),
        });
        lines.extend(help.iter().map(|l| (cut(l.clone()), GREY)));
        lines.truncate(BAR_LINES as usize);
        lines
    }
}

/// Whether the flicker shows the actual picture at `time` seconds (else the golden): each
/// for [`FLICKER_S`], the golden first.
pub fn flicker_shows_actual(time: f64) -> bool {
    (time / FLICKER_S).floor() as u64 % 2 == 1
}

/// The picked pixel's values in both pictures, then their difference (actual − golden) and
/// the heat map's colour there, per channel in 8-bit sRGB levels: the inspector's readout
/// for a review, two lines.
pub fn readout(case: &Case, p: UVec2) -> [String; 2] {
    let g = case.golden.get_pixel(p.x, p.y);
    let a = case.actual.get_pixel(p.x, p.y);
    let h = case.diff.get_pixel(p.x, p.y);
    let d: Vec<String> = (0..3)
        .map(|c| format!("{:+}", a[c] as i32 - g[c] as i32))
        .collect();
    [
        format!(
            "({}, {}) golden {} {} {}  actual {} {} {}",
            p.x, p.y, g[0], g[1], g[2], a[0], a[1], a[2]
        ),
        format!(
            "actual - golden {}  heat map {} {} {}",
            d.join(" "),
            h[0],
            h[1],
            h[2]
        ),
    ]
}

/// A white and a black frame just inside the picked pixel's cell (around it where the cell
/// is too small to hold them), clipped to the picture's area.
fn outline(out: &mut RgbaImage, place: Placement, picked: UVec2, window: UVec2) {
    let cell = place.cell as i32;
    let min = place.origin + picked.as_ivec2() * cell;
    let (min, max) = if cell >= 6 {
        (min, min + IVec2::splat(cell - 1))
    } else {
        (min - IVec2::splat(2), min + IVec2::splat(cell + 1))
    };
    let area = IVec2::new(window.x as i32, window.y.saturating_sub(BAR) as i32);
    let mut put = |x: i32, y: i32, c: [u8; 4]| {
        if x >= 0 && y >= 0 && x < area.x && y < area.y {
            out.put_pixel(x as u32, y as u32, Rgba(c));
        }
    };
    for (inset, colour) in [(0, [255, 255, 255, 255]), (1, [0, 0, 0, 255])] {
        let (a, b) = (min + IVec2::splat(inset), max - IVec2::splat(inset));
        for x in a.x..=b.x {
            put(x, a.y, colour);
            put(x, b.y, colour);
        }
        for y in a.y..=b.y {
            put(a.x, y, colour);
            put(b.x, y, colour);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 16×9 golden of a gradient, an actual with one pixel far off, and a heat map.
    fn case() -> Case {
        let golden = RgbaImage::from_fn(16, 9, |x, y| Rgba([x as u8 * 10, y as u8 * 20, 50, 255]));
        let mut actual = golden.clone();
        actual.put_pixel(11, 4, Rgba([250, 0, 50, 255]));
        actual.put_pixel(3, 2, Rgba([31, 40, 50, 255]));
        let diff = RgbaImage::from_fn(16, 9, |x, y| {
            let v = if (x, y) == (11, 4) { 255 } else { 0 };
            Rgba([v, 0, 0, 255])
        });
        Case {
            name: "case".into(),
            golden,
            actual,
            diff,
            breaches: vec!["pixels: max 140 levels at (11, 4), allowed 2".into()],
        }
    }

    #[test]
    fn the_window_fits_the_picture_at_a_whole_scale_above_the_bar() {
        assert_eq!(
            fit_scale(UVec2::new(96, 54), window_for(UVec2::new(96, 54))),
            10
        );
        assert_eq!(window_for(UVec2::new(96, 54)), UVec2::new(960, 540 + BAR));
        assert_eq!(window_for(UVec2::new(320, 180)).x, 960);
        // A picture larger than the screen: scale 1, never 0.
        assert_eq!(fit_scale(UVec2::new(4000, 3000), MAX_WINDOW), 1);
        assert_eq!(window_for(UVec2::new(8, 8)).x, MIN_WIDTH);
    }

    #[test]
    fn each_mode_shows_its_picture_and_the_flicker_alternates() {
        let case = case();
        let window = window_for(case.size());
        let mut review = Review::new(std::slice::from_ref(&case));
        assert_eq!(
            review.picked[0],
            UVec2::new(11, 4),
            "starts at the worst pixel"
        );
        let s = fit_scale(case.size(), window);
        // The centre of each cell is the picture's pixel (the outline is at the cell's rim).
        let at = |image: &RgbaImage, x: u32, y: u32| *image.get_pixel(x * s + s / 2, y * s + s / 2);
        for (mode, picture) in [
            (Mode::Golden, &case.golden),
            (Mode::Actual, &case.actual),
            (Mode::HeatMap, &case.diff),
        ] {
            review.mode = mode;
            let shown = review.compose(&case, window, 0.0);
            for (x, y) in [(0, 0), (11, 4), (15, 8), (3, 2)] {
                assert_eq!(
                    at(&shown, x, y),
                    *picture.get_pixel(x, y),
                    "{mode:?} ({x}, {y})"
                );
            }
            assert_eq!(*shown.get_pixel(11 * s, 4 * s), Rgba([255; 4]), "outlined");
        }
        review.mode = Mode::Flicker;
        let golden_turn = review.compose(&case, window, 0.1);
        let actual_turn = review.compose(&case, window, FLICKER_S + 0.1);
        assert_eq!(at(&golden_turn, 11, 4), *case.golden.get_pixel(11, 4));
        assert_eq!(at(&actual_turn, 11, 4), *case.actual.get_pixel(11, 4));
        assert_eq!(
            review.compose(&case, window, 2.0 * FLICKER_S + 0.1),
            golden_turn
        );
    }

    #[test]
    fn zoom_centres_the_picked_pixel_and_a_click_picks_what_it_shows() {
        let case = case();
        let window = window_for(case.size());
        let mut review = Review::new(std::slice::from_ref(&case));
        let s = fit_scale(case.size(), window);
        review.click(&case, UVec2::new(3 * s + s / 2, 2 * s + s / 2), window);
        assert_eq!(review.picked[0], UVec2::new(3, 2));
        review.zoom = true;
        let place = review.placement(&case, window);
        assert_eq!(place.cell, s * ZOOM);
        let centre = UVec2::new(window.x / 2, (window.y - BAR) / 2);
        assert_eq!(
            place.pixel_at(centre, case.size(), window),
            Some(UVec2::new(3, 2))
        );
        // One cell to the right of the centre is the next pixel; the bar picks nothing.
        review.click(&case, centre + UVec2::new(place.cell, 0), window);
        assert_eq!(review.picked[0], UVec2::new(4, 2));
        review.click(&case, UVec2::new(10, window.y - 5), window);
        assert_eq!(review.picked[0], UVec2::new(4, 2));
        // Past the picture's edge the window shows the background, not a clamped pixel.
        review.picked[0] = UVec2::new(0, 0);
        let shown = review.compose(&case, window, 0.0);
        assert_eq!(shown.get_pixel(2, 2).0, OUTSIDE);
    }

    #[test]
    fn the_readout_gives_both_values_and_the_signed_difference() {
        let case = case();
        assert_eq!(
            readout(&case, UVec2::new(3, 2)),
            [
                "(3, 2) golden 30 40 50  actual 31 40 50",
                "actual - golden +1 +0 +0  heat map 0 0 0"
            ]
        );
        let review = Review::new(std::slice::from_ref(&case));
        let lines = review.lines(
            std::slice::from_ref(&case),
            window_for(case.size()),
            0.0,
            &[],
        );
        assert!(
            lines[0].0.starts_with("1/1 case  [heat map]  undecided"),
            "{lines:?}"
        );
        assert_eq!(lines[2].0, "(11, 4) golden 110 80 50  actual 250 0 50");
        assert_eq!(lines[3].0, "actual - golden +140 -80 +0  heat map 255 0 0");
        assert_eq!(
            lines.len(),
            BAR_LINES as usize - 3,
            "the keys' lines go under them"
        );
    }

    #[test]
    fn moving_stops_at_the_first_and_the_last_case() {
        let cases = [case(), case()];
        let mut review = Review::new(&cases);
        review.go(-1, 2);
        assert_eq!(review.current, 0);
        assert!(review.message.is_some());
        review.go(1, 2);
        assert_eq!((review.current, review.message.as_ref()), (1, None));
        review.go(1, 2);
        assert_eq!(review.current, 1);
    }
}
