//! The on-screen text and the inspector's vectors, drawn on the CPU into an RGBA image that
//! the present pass lays over the frame. An 8×8 bitmap font (font8x8, public domain) drawn at
//! twice its size needs no system fonts and no text-layout crate.
//!
//! The canvas keeps the box of what was drawn since it was cleared ([`Canvas::drawn`]): only
//! that box is cleared again, uploaded and drawn (as a quad) by the present pass: the whole
//! window's image would be uploaded and fetched per pixel every frame, where the statistics'
//! box is a small part of the window (docs/PERFORMANCE.md, "The viewer against headless").

use font8x8::UnicodeFonts;

pub const GLYPH: u32 = 8;
pub const SCALE: u32 = 2;
pub const LINE_HEIGHT: u32 = GLYPH * SCALE + 4;

pub struct Canvas {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<[u8; 4]>,
    drawn: Option<Rect>,
}

/// A box of pixels: `min` included, `max` excluded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rect {
    pub min: glam::UVec2,
    pub max: glam::UVec2,
}

impl Rect {
    pub fn size(&self) -> glam::UVec2 {
        self.max - self.min
    }

    fn union(self, other: Rect) -> Rect {
        Rect {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }
}

impl Canvas {
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            pixels: vec![[0; 4]; (width * height) as usize],
            drawn: None,
        }
    }

    /// The box holding every pixel drawn since the last clear (None: nothing drawn).
    pub fn drawn(&self) -> Option<Rect> {
        self.drawn
    }

    /// Clears what was drawn (only its box: the rest is clear already).
    pub fn clear(&mut self) {
        if let Some(r) = self.drawn.take() {
            for y in r.min.y..r.max.y {
                let row = (y * self.width) as usize;
                self.pixels[row + r.min.x as usize..row + r.max.x as usize].fill([0; 4]);
            }
        }
    }

    fn mark(&mut self, min: glam::UVec2, max: glam::UVec2) {
        let r = Rect { min, max };
        self.drawn = Some(self.drawn.map_or(r, |d| d.union(r)));
    }

    fn put(&mut self, x: i64, y: i64, colour: [u8; 4]) {
        if x >= 0 && y >= 0 && (x as u32) < self.width && (y as u32) < self.height {
            let (x, y) = (x as u32, y as u32);
            self.pixels[(y * self.width + x) as usize] = colour;
            self.mark(glam::UVec2::new(x, y), glam::UVec2::new(x + 1, y + 1));
        }
    }

    /// A translucent dark box behind text, so it reads over any scene.
    pub fn panel(&mut self, x: u32, y: u32, w: u32, h: u32) {
        let (x1, y1) = ((x + w).min(self.width), (y + h).min(self.height));
        for py in y..y1 {
            for px in x..x1 {
                self.pixels[(py * self.width + px) as usize] = [0, 0, 0, 160];
            }
        }
        if x < x1 && y < y1 {
            self.mark(glam::UVec2::new(x, y), glam::UVec2::new(x1, y1));
        }
    }

    /// Draws `text` with its top-left corner at (x, y); returns the width drawn.
    pub fn text(&mut self, x: u32, y: u32, text: &str, colour: [u8; 4]) -> u32 {
        let mut cx = x;
        for ch in text.chars() {
            let glyph = font8x8::BASIC_FONTS
                .get(ch)
                .or_else(|| font8x8::LATIN_FONTS.get(ch))
                .or_else(|| font8x8::GREEK_FONTS.get(ch))
                .unwrap_or([0; 8]);
            for (row, bits) in glyph.iter().enumerate() {
                for col in 0..8 {
                    if bits & (1 << col) != 0 {
                        for sy in 0..SCALE {
                            for sx in 0..SCALE {
                                self.put(
                                    (cx + col * SCALE + sx) as i64,
                                    (y + row as u32 * SCALE + sy) as i64,
                                    colour,
                                );
                            }
                        }
                    }
                }
            }
            cx += GLYPH * SCALE;
        }
        cx - x
    }

    /// Lines of text in a panel at (x, y).
    pub fn text_block(&mut self, x: u32, y: u32, lines: &[(String, [u8; 4])]) {
        let w = lines
            .iter()
            .map(|(l, _)| l.chars().count() as u32)
            .max()
            .unwrap_or(0)
            * GLYPH
            * SCALE
            + 12;
        self.panel(x, y, w, lines.len() as u32 * LINE_HEIGHT + 8);
        for (i, (line, colour)) in lines.iter().enumerate() {
            self.text(x + 6, y + 6 + i as u32 * LINE_HEIGHT, line, *colour);
        }
    }

    /// A line three pixels wide from a to b.
    pub fn line(&mut self, a: (f64, f64), b: (f64, f64), colour: [u8; 4]) {
        let steps = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).clamp(1, 8192);
        for i in 0..=steps {
            let t = i as f64 / steps as f64;
            let (x, y) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
            for d in [(-1, 0), (1, 0), (0, -1), (0, 1), (0, 0)] {
                self.put(x.round() as i64 + d.0, y.round() as i64 + d.1, colour);
            }
        }
    }
}

pub const WHITE: [u8; 4] = [255, 255, 255, 255];
pub const GREY: [u8; 4] = [190, 190, 190, 255];
pub const RED: [u8; 4] = [255, 90, 80, 255];
pub const YELLOW: [u8; 4] = [255, 220, 60, 255];
pub const GREEN: [u8; 4] = [90, 255, 120, 255];
pub const CYAN: [u8; 4] = [80, 220, 255, 255];
pub const MAGENTA: [u8; 4] = [255, 100, 255, 255];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_drawn_box_holds_every_pixel_drawn_and_clear_leaves_none() {
        let mut canvas = Canvas::new(64, 48);
        assert_eq!(canvas.drawn(), None);
        canvas.text_block(4, 6, &[("ab".into(), WHITE)]);
        canvas.line((40.0, 40.0), (50.0, 30.0), RED);
        let r = canvas.drawn().expect("something drawn");
        for y in 0..canvas.height {
            for x in 0..canvas.width {
                let inside = x >= r.min.x && x < r.max.x && y >= r.min.y && y < r.max.y;
                let drawn = canvas.pixels[(y * canvas.width + x) as usize] != [0; 4];
                assert!(inside || !drawn, "({x}, {y}) drawn outside {r:?}");
            }
        }
        canvas.clear();
        assert_eq!(canvas.drawn(), None);
        assert!(canvas.pixels.iter().all(|p| *p == [0; 4]));
    }
}
