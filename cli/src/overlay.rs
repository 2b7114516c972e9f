//! Annotated pictures for people: masks tinted over the camera image, points, polygons (the paper's Fig. 3), and text in a built-in bitmap font.

use std::path::Path;
use tuck_api::{Mask, RgbImage};

pub const BLUE: [u8; 3] = [40, 110, 255];
pub const GREEN: [u8; 3] = [40, 220, 90];
pub const RED: [u8; 3] = [255, 40, 40];
pub const YELLOW: [u8; 3] = [255, 230, 0];
pub const CYAN: [u8; 3] = [0, 230, 255];
pub const MAGENTA: [u8; 3] = [255, 0, 220];
pub const WHITE: [u8; 3] = [255, 255, 255];
pub const BLACK: [u8; 3] = [0, 0, 0];

/// Glyph cell of the built-in font, in font pixels: 5×7 glyphs above the baseline and one row below it
/// for the descenders of g, j, p, q and y (without it "ga" reads as "9a"); one column and one row of
/// spacing between cells.
pub const GLYPH_W: u32 = 5;
pub const GLYPH_H: u32 = 8;
const ADVANCE_X: u32 = GLYPH_W + 1;
const ADVANCE_Y: u32 = GLYPH_H + 1;

/// What a character outside printable ASCII draws as: an empty box, so a missing glyph is visible.
const PLACEHOLDER: [u8; 8] = [
    0b11111, 0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b11111,
];

/// Printable ASCII 0x20..=0x7E, one row per byte from the top (the last is below the baseline); bit 4
/// is the leftmost column.
/// Written out here so plots need neither a font crate nor a font file.
#[rustfmt::skip]
const FONT: [[u8; 8]; 95] = [
    [0b00000, 0b00000, 0b00000, 0b00000, 0b00000, 0b00000, 0b00000, 0b00000], // space
    [0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00000, 0b00100, 0b00000], // !
    [0b01010, 0b01010, 0b01010, 0b00000, 0b00000, 0b00000, 0b00000, 0b00000], // "
    [0b01010, 0b01010, 0b11111, 0b01010, 0b11111, 0b01010, 0b01010, 0b00000], // #
    [0b00100, 0b01111, 0b10100, 0b01110, 0b00101, 0b11110, 0b00100, 0b00000], // $
    [0b11000, 0b11001, 0b00010, 0b00100, 0b01000, 0b10011, 0b00011, 0b00000], // %
    [0b01100, 0b10010, 0b10100, 0b01000, 0b10101, 0b10010, 0b01101, 0b00000], // &
    [0b01100, 0b00100, 0b01000, 0b00000, 0b00000, 0b00000, 0b00000, 0b00000], // '
    [0b00010, 0b00100, 0b01000, 0b01000, 0b01000, 0b00100, 0b00010, 0b00000], // (
    [0b01000, 0b00100, 0b00010, 0b00010, 0b00010, 0b00100, 0b01000, 0b00000], // )
    [0b00000, 0b00100, 0b10101, 0b01110, 0b10101, 0b00100, 0b00000, 0b00000], // *
    [0b00000, 0b00100, 0b00100, 0b11111, 0b00100, 0b00100, 0b00000, 0b00000], // +
    [0b00000, 0b00000, 0b00000, 0b00000, 0b01100, 0b00100, 0b01000, 0b00000], // ,
    [0b00000, 0b00000, 0b00000, 0b11111, 0b00000, 0b00000, 0b00000, 0b00000], // -
    [0b00000, 0b00000, 0b00000, 0b00000, 0b00000, 0b01100, 0b01100, 0b00000], // .
    [0b00000, 0b00001, 0b00010, 0b00100, 0b01000, 0b10000, 0b00000, 0b00000], // /
    [0b01110, 0b10001, 0b10011, 0b10101, 0b11001, 0b10001, 0b01110, 0b00000], // 0
    [0b00100, 0b01100, 0b00100, 0b00100, 0b00100, 0b00100, 0b01110, 0b00000], // 1
    [0b01110, 0b10001, 0b00001, 0b00010, 0b00100, 0b01000, 0b11111, 0b00000], // 2
    [0b11111, 0b00010, 0b00100, 0b00010, 0b00001, 0b10001, 0b01110, 0b00000], // 3
    [0b00010, 0b00110, 0b01010, 0b10010, 0b11111, 0b00010, 0b00010, 0b00000], // 4
    [0b11111, 0b10000, 0b11110, 0b00001, 0b00001, 0b10001, 0b01110, 0b00000], // 5
    [0b00110, 0b01000, 0b10000, 0b11110, 0b10001, 0b10001, 0b01110, 0b00000], // 6
    [0b11111, 0b00001, 0b00010, 0b00100, 0b01000, 0b01000, 0b01000, 0b00000], // 7
    [0b01110, 0b10001, 0b10001, 0b01110, 0b10001, 0b10001, 0b01110, 0b00000], // 8
    [0b01110, 0b10001, 0b10001, 0b01111, 0b00001, 0b00010, 0b01100, 0b00000], // 9
    [0b00000, 0b01100, 0b01100, 0b00000, 0b01100, 0b01100, 0b00000, 0b00000], // :
    [0b00000, 0b01100, 0b01100, 0b00000, 0b01100, 0b00100, 0b01000, 0b00000], // ;
    [0b00010, 0b00100, 0b01000, 0b10000, 0b01000, 0b00100, 0b00010, 0b00000], // <
    [0b00000, 0b00000, 0b11111, 0b00000, 0b11111, 0b00000, 0b00000, 0b00000], // =
    [0b01000, 0b00100, 0b00010, 0b00001, 0b00010, 0b00100, 0b01000, 0b00000], // >
    [0b01110, 0b10001, 0b00001, 0b00010, 0b00100, 0b00000, 0b00100, 0b00000], // ?
    [0b01110, 0b10001, 0b00001, 0b01101, 0b10101, 0b10101, 0b01110, 0b00000], // @
    [0b01110, 0b10001, 0b10001, 0b10001, 0b11111, 0b10001, 0b10001, 0b00000], // A
    [0b11110, 0b10001, 0b10001, 0b11110, 0b10001, 0b10001, 0b11110, 0b00000], // B
    [0b01110, 0b10001, 0b10000, 0b10000, 0b10000, 0b10001, 0b01110, 0b00000], // C
    [0b11100, 0b10010, 0b10001, 0b10001, 0b10001, 0b10010, 0b11100, 0b00000], // D
    [0b11111, 0b10000, 0b10000, 0b11110, 0b10000, 0b10000, 0b11111, 0b00000], // E
    [0b11111, 0b10000, 0b10000, 0b11110, 0b10000, 0b10000, 0b10000, 0b00000], // F
    [0b01110, 0b10001, 0b10000, 0b10111, 0b10001, 0b10001, 0b01111, 0b00000], // G
    [0b10001, 0b10001, 0b10001, 0b11111, 0b10001, 0b10001, 0b10001, 0b00000], // H
    [0b01110, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b01110, 0b00000], // I
    [0b00111, 0b00010, 0b00010, 0b00010, 0b00010, 0b10010, 0b01100, 0b00000], // J
    [0b10001, 0b10010, 0b10100, 0b11000, 0b10100, 0b10010, 0b10001, 0b00000], // K
    [0b10000, 0b10000, 0b10000, 0b10000, 0b10000, 0b10000, 0b11111, 0b00000], // L
    [0b10001, 0b11011, 0b10101, 0b10101, 0b10001, 0b10001, 0b10001, 0b00000], // M
    [0b10001, 0b10001, 0b11001, 0b10101, 0b10011, 0b10001, 0b10001, 0b00000], // N
    [0b01110, 0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b01110, 0b00000], // O
    [0b11110, 0b10001, 0b10001, 0b11110, 0b10000, 0b10000, 0b10000, 0b00000], // P
    [0b01110, 0b10001, 0b10001, 0b10001, 0b10101, 0b10010, 0b01101, 0b00000], // Q
    [0b11110, 0b10001, 0b10001, 0b11110, 0b10100, 0b10010, 0b10001, 0b00000], // R
    [0b01111, 0b10000, 0b10000, 0b01110, 0b00001, 0b00001, 0b11110, 0b00000], // S
    [0b11111, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00000], // T
    [0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b01110, 0b00000], // U
    [0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b01010, 0b00100, 0b00000], // V
    [0b10001, 0b10001, 0b10001, 0b10101, 0b10101, 0b10101, 0b01010, 0b00000], // W
    [0b10001, 0b10001, 0b01010, 0b00100, 0b01010, 0b10001, 0b10001, 0b00000], // X
    [0b10001, 0b10001, 0b10001, 0b01010, 0b00100, 0b00100, 0b00100, 0b00000], // Y
    [0b11111, 0b00001, 0b00010, 0b00100, 0b01000, 0b10000, 0b11111, 0b00000], // Z
    [0b01110, 0b01000, 0b01000, 0b01000, 0b01000, 0b01000, 0b01110, 0b00000], // [
    [0b00000, 0b10000, 0b01000, 0b00100, 0b00010, 0b00001, 0b00000, 0b00000], // \
    [0b01110, 0b00010, 0b00010, 0b00010, 0b00010, 0b00010, 0b01110, 0b00000], // ]
    [0b00100, 0b01010, 0b10001, 0b00000, 0b00000, 0b00000, 0b00000, 0b00000], // ^
    [0b00000, 0b00000, 0b00000, 0b00000, 0b00000, 0b00000, 0b11111, 0b00000], // _
    [0b01000, 0b00100, 0b00010, 0b00000, 0b00000, 0b00000, 0b00000, 0b00000], // `
    [0b00000, 0b00000, 0b01110, 0b00001, 0b01111, 0b10001, 0b01111, 0b00000], // a
    [0b10000, 0b10000, 0b10110, 0b11001, 0b10001, 0b10001, 0b11110, 0b00000], // b
    [0b00000, 0b00000, 0b01110, 0b10000, 0b10000, 0b10001, 0b01110, 0b00000], // c
    [0b00001, 0b00001, 0b01101, 0b10011, 0b10001, 0b10001, 0b01111, 0b00000], // d
    [0b00000, 0b00000, 0b01110, 0b10001, 0b11111, 0b10000, 0b01110, 0b00000], // e
    [0b00110, 0b01001, 0b01000, 0b11100, 0b01000, 0b01000, 0b01000, 0b00000], // f
    [0b00000, 0b00000, 0b01111, 0b10001, 0b10001, 0b01111, 0b00001, 0b01110], // g
    [0b10000, 0b10000, 0b10110, 0b11001, 0b10001, 0b10001, 0b10001, 0b00000], // h
    [0b00100, 0b00000, 0b01100, 0b00100, 0b00100, 0b00100, 0b01110, 0b00000], // i
    [0b00010, 0b00000, 0b00110, 0b00010, 0b00010, 0b00010, 0b10010, 0b01100], // j
    [0b10000, 0b10000, 0b10010, 0b10100, 0b11000, 0b10100, 0b10010, 0b00000], // k
    [0b01100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b01110, 0b00000], // l
    [0b00000, 0b00000, 0b11010, 0b10101, 0b10101, 0b10001, 0b10001, 0b00000], // m
    [0b00000, 0b00000, 0b10110, 0b11001, 0b10001, 0b10001, 0b10001, 0b00000], // n
    [0b00000, 0b00000, 0b01110, 0b10001, 0b10001, 0b10001, 0b01110, 0b00000], // o
    [0b00000, 0b00000, 0b11110, 0b10001, 0b10001, 0b11110, 0b10000, 0b10000], // p
    [0b00000, 0b00000, 0b01111, 0b10001, 0b10001, 0b01111, 0b00001, 0b00001], // q
    [0b00000, 0b00000, 0b10110, 0b11001, 0b10000, 0b10000, 0b10000, 0b00000], // r
    [0b00000, 0b00000, 0b01110, 0b10000, 0b01110, 0b00001, 0b11110, 0b00000], // s
    [0b01000, 0b01000, 0b11100, 0b01000, 0b01000, 0b01001, 0b00110, 0b00000], // t
    [0b00000, 0b00000, 0b10001, 0b10001, 0b10001, 0b10011, 0b01101, 0b00000], // u
    [0b00000, 0b00000, 0b10001, 0b10001, 0b10001, 0b01010, 0b00100, 0b00000], // v
    [0b00000, 0b00000, 0b10001, 0b10001, 0b10101, 0b10101, 0b01010, 0b00000], // w
    [0b00000, 0b00000, 0b10001, 0b01010, 0b00100, 0b01010, 0b10001, 0b00000], // x
    [0b00000, 0b00000, 0b10001, 0b10001, 0b10001, 0b01111, 0b00001, 0b01110], // y
    [0b00000, 0b00000, 0b11111, 0b00010, 0b00100, 0b01000, 0b11111, 0b00000], // z
    [0b00010, 0b00100, 0b00100, 0b01000, 0b00100, 0b00100, 0b00010, 0b00000], // {
    [0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00000], // |
    [0b01000, 0b00100, 0b00100, 0b00010, 0b00100, 0b00100, 0b01000, 0b00000], // }
    [0b00000, 0b00000, 0b01000, 0b10101, 0b00010, 0b00000, 0b00000, 0b00000], // ~
];

fn glyph(ch: char) -> &'static [u8; 8] {
    match ch {
        ' '..='~' => &FONT[ch as usize - 0x20],
        _ => &PLACEHOLDER,
    }
}

/// Width and height in pixels that [`Canvas::text`] covers for `s` at `scale` (0 counts as 1):
/// lines split at `\n`, each character one glyph cell, no spacing after the last column or row.
pub fn text_size(s: &str, scale: u32) -> (u32, u32) {
    let scale = u64::from(scale.max(1));
    let lines = s.split('\n');
    let (mut w, mut n) = (0u64, 0u64);
    for line in lines {
        let chars = line.chars().count() as u64;
        w = w.max((chars * u64::from(ADVANCE_X)).saturating_sub(1) * scale);
        n += 1;
    }
    let h = (n * u64::from(ADVANCE_Y) - 1) * scale;
    let clamp = |v: u64| u32::try_from(v).unwrap_or(u32::MAX);
    (clamp(w), clamp(h))
}

/// An RGB canvas the size of the camera image.
pub struct Canvas {
    pub width: u32,
    pub height: u32,
    pub data: Vec<u8>,
}

impl Canvas {
    pub fn from_image(rgb: &RgbImage) -> Canvas {
        Canvas {
            width: rgb.width,
            height: rgb.height,
            data: rgb.data.clone(),
        }
    }

    fn put(&mut self, x: i64, y: i64, colour: [u8; 3], alpha: f32) {
        if x < 0 || y < 0 || x >= i64::from(self.width) || y >= i64::from(self.height) {
            return;
        }
        let i = (y as usize * self.width as usize + x as usize) * 3;
        for (c, &target) in colour.iter().enumerate() {
            let old = f32::from(self.data[i + c]);
            self.data[i + c] = (old + (f32::from(target) - old) * alpha).round() as u8;
        }
    }

    /// A filled rectangle `[x0, x1) × [y0, y1)` blended at `alpha`, clipped to the canvas.
    pub fn rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, colour: [u8; 3], alpha: f32) {
        // Clip first so a huge rectangle costs no more than the canvas.
        let (x0, x1) = (x0.max(0), x1.min(i64::from(self.width)));
        let (y0, y1) = (y0.max(0), y1.min(i64::from(self.height)));
        for y in y0..y1 {
            for x in x0..x1 {
                self.put(x, y, colour, alpha);
            }
        }
    }

    /// A one-pixel rectangle outline around `[x0, x1) × [y0, y1)`.
    pub fn frame(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, colour: [u8; 3]) {
        self.rect(x0, y0, x1, y0 + 1, colour, 1.0);
        self.rect(x0, y1 - 1, x1, y1, colour, 1.0);
        self.rect(x0, y0, x0 + 1, y1, colour, 1.0);
        self.rect(x1 - 1, y0, x1, y1, colour, 1.0);
    }

    /// `s` in the built-in 5×8 font with its top-left corner at `pos`, each font pixel `scale`×`scale`
    /// (0 counts as 1); `\n` starts a new line. Anything off the canvas is clipped; characters outside
    /// printable ASCII draw as a box; a non-finite `pos` draws nothing.
    pub fn text(&mut self, pos: [f64; 2], s: &str, colour: [u8; 3], scale: u32) {
        if !(pos[0].is_finite() && pos[1].is_finite()) {
            return;
        }
        let sc = i64::from(scale.max(1));
        // `as` saturates, and saturating adds below keep far-away positions from overflowing.
        let (left, mut top) = (pos[0].round() as i64, pos[1].round() as i64);
        let (w, h) = (i64::from(self.width), i64::from(self.height));
        for line in s.split('\n') {
            let mut x = left;
            if top >= h {
                break;
            }
            for ch in line.chars() {
                if x >= w {
                    break;
                }
                if x.saturating_add(i64::from(GLYPH_W) * sc) > 0
                    && top.saturating_add(i64::from(GLYPH_H) * sc) > 0
                {
                    for (r, bits) in glyph(ch).iter().enumerate() {
                        for col in 0..GLYPH_W {
                            if bits & (1 << (GLYPH_W - 1 - col)) != 0 {
                                let px = x.saturating_add(i64::from(col) * sc);
                                let py = top.saturating_add(r as i64 * sc);
                                self.rect(
                                    px,
                                    py,
                                    px.saturating_add(sc),
                                    py.saturating_add(sc),
                                    colour,
                                    1.0,
                                );
                            }
                        }
                    }
                }
                x = x.saturating_add(i64::from(ADVANCE_X) * sc);
            }
            top = top.saturating_add(i64::from(ADVANCE_Y) * sc);
        }
    }

    /// Tints the mask's pixels; a mask of another size is skipped.
    pub fn tint(&mut self, mask: &Mask, colour: [u8; 3], alpha: f32) {
        if mask.width != self.width
            || mask.height != self.height
            || mask.data.len() != self.data.len() / 3
        {
            return;
        }
        let w = mask.width as usize;
        for (i, _) in mask.data.iter().enumerate().filter(|(_, &v)| v != 0) {
            self.put((i % w) as i64, (i / w) as i64, colour, alpha);
        }
    }

    /// A filled disc; non-finite centres are skipped.
    pub fn dot(&mut self, p: [f64; 2], radius: f64, colour: [u8; 3]) {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return;
        }
        let r = radius.ceil() as i64;
        let (cx, cy) = (p[0].floor() as i64, p[1].floor() as i64);
        for dy in -r..=r {
            for dx in -r..=r {
                if ((dx * dx + dy * dy) as f64) <= radius * radius {
                    self.put(cx + dx, cy + dy, colour, 1.0);
                }
            }
        }
    }

    pub fn line(&mut self, a: [f64; 2], b: [f64; 2], colour: [u8; 3]) {
        if !(a.iter().chain(&b).all(|v| v.is_finite())) {
            return;
        }
        let steps = (b[0] - a[0])
            .abs()
            .max((b[1] - a[1]).abs())
            .ceil()
            .min(10_000.0) as usize
            + 1;
        for s in 0..=steps {
            let t = s as f64 / steps as f64;
            let x = a[0] + (b[0] - a[0]) * t;
            let y = a[1] + (b[1] - a[1]) * t;
            self.put(x.floor() as i64, y.floor() as i64, colour, 1.0);
            self.put(x.floor() as i64 + 1, y.floor() as i64, colour, 1.0);
        }
    }

    /// A closed polygon outline.
    pub fn polygon(&mut self, points: &[[f64; 2]], colour: [u8; 3]) {
        for (i, &a) in points.iter().enumerate() {
            self.line(a, points[(i + 1) % points.len()], colour);
        }
    }

    pub fn write_png(&self, path: &Path) -> Result<(), String> {
        let file = std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut enc = png::Encoder::new(std::io::BufWriter::new(file), self.width, self.height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.write_header()
            .and_then(|mut w| w.write_image_data(&self.data))
            .map_err(|e| format!("{}: {e}", path.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drawing_stays_inside_the_canvas_and_tints_only_the_mask() {
        let rgb = RgbImage {
            width: 4,
            height: 2,
            data: vec![0; 24],
        };
        let mut c = Canvas::from_image(&rgb);
        c.tint(
            &Mask {
                width: 4,
                height: 2,
                data: vec![1, 0, 0, 0, 0, 0, 0, 0],
            },
            [200, 100, 0],
            0.5,
        );
        assert_eq!(&c.data[..6], &[100, 50, 0, 0, 0, 0]);
        c.dot([-50.0, 1.0], 3.0, WHITE);
        c.line([0.0, 0.0], [f64::NAN, 1.0], WHITE);
        c.line([0.5, 1.5], [100.0, 1.5], WHITE);
        assert_eq!(&c.data[12..15], &[255, 255, 255]);
    }

    fn black(width: u32, height: u32) -> Canvas {
        Canvas::from_image(&RgbImage {
            width,
            height,
            data: vec![0; (width * height * 3) as usize],
        })
    }

    fn lit(c: &Canvas, x: u32, y: u32) -> bool {
        let i = ((y * c.width + x) * 3) as usize;
        c.data[i..i + 3] != [0, 0, 0]
    }

    /// The set pixels, as (x, y).
    fn lit_pixels(c: &Canvas) -> Vec<(u32, u32)> {
        (0..c.height)
            .flat_map(|y| (0..c.width).map(move |x| (x, y)))
            .filter(|&(x, y)| lit(c, x, y))
            .collect()
    }

    #[test]
    fn a_glyph_lands_where_expected_at_every_scale() {
        // 'T': the whole top row, then the middle column down to the bottom.
        let mut c = black(20, 20);
        c.text([3.0, 2.0], "T", WHITE, 1);
        let mut want: Vec<(u32, u32)> = (3..8)
            .map(|x| (x, 2))
            .chain((3..9).map(|y| (5, y)))
            .collect();
        want.sort_by_key(|&(x, y)| (y, x));
        assert_eq!(lit_pixels(&c), want);
        let mut c = black(20, 20);
        c.text([1.0, 1.0], "T", RED, 2);
        // Top row: x 1..11, y 1..3; stem: x 5..7, y 1..15.
        assert!(lit(&c, 1, 1) && lit(&c, 10, 2) && lit(&c, 5, 14) && lit(&c, 6, 14));
        assert!(!lit(&c, 11, 1) && !lit(&c, 4, 14) && !lit(&c, 7, 14) && !lit(&c, 5, 15));
        assert_eq!(lit_pixels(&c).len(), (5 + 6) * 4);
        assert_eq!(&c.data[((c.width + 1) * 3) as usize..][..3], &RED);
        // Descenders go below the baseline, into the cell's last row; other letters stop above it.
        for (ch, below) in [('g', true), ('y', true), ('a', false), ('9', false)] {
            let mut c = black(6, 8);
            c.text([0.0, 0.0], &ch.to_string(), WHITE, 1);
            assert_eq!((0..5).any(|x| lit(&c, x, 7)), below, "{ch:?}");
        }
        // The second character starts one advance (6 font pixels) to the right; a space draws nothing.
        let mut c = black(20, 10);
        c.text([0.0, 0.0], " |", WHITE, 1);
        assert_eq!(lit_pixels(&c), (0..7).map(|y| (8, y)).collect::<Vec<_>>());
    }

    #[test]
    fn every_printable_character_has_a_glyph_and_others_a_box() {
        for ch in '!'..='~' {
            assert!(glyph(ch).iter().any(|&r| r != 0), "{ch:?} is blank");
            assert!(
                glyph(ch).iter().all(|&r| r < 1 << GLYPH_W),
                "{ch:?} is too wide"
            );
        }
        assert_eq!(glyph(' '), &[0; 8]);
        for ch in ['é', '\t', '\u{7f}', '😀'] {
            assert_eq!(glyph(ch), &PLACEHOLDER);
        }
    }

    #[test]
    fn text_is_clipped_at_every_edge_without_panicking() {
        let mut full = black(16, 16);
        full.text([0.0, 0.0], "W", WHITE, 2);
        // The same glyph shifted half off each edge shows exactly the part that is inside.
        for (dx, dy) in [(-5i64, 0i64), (7, 0), (0, -7), (0, 7), (-9, -13), (11, 11)] {
            let mut c = black(12, 12);
            c.text([dx as f64, dy as f64], "W", WHITE, 2);
            for y in 0..12i64 {
                for x in 0..12i64 {
                    let (sx, sy) = (x - dx, y - dy);
                    let want = (0..16).contains(&sx)
                        && (0..16).contains(&sy)
                        && lit(&full, sx as u32, sy as u32);
                    assert_eq!(
                        lit(&c, x as u32, y as u32),
                        want,
                        "offset ({dx}, {dy}) at ({x}, {y})"
                    );
                }
            }
        }
        let mut c = black(8, 8);
        for pos in [
            [-1e300, 0.0],
            [1e300, 1e300],
            [f64::NAN, 0.0],
            [0.0, f64::INFINITY],
            [-3.0, -3.0],
        ] {
            c.text(pos, "clipped", WHITE, 3);
        }
        c.text([0.0, 0.0], "big", WHITE, u32::MAX);
        assert!(
            lit_pixels(&c).len() == 64,
            "a huge scale fills the canvas from 'b''s first column"
        );
    }

    #[test]
    fn non_ascii_text_draws_boxes_and_does_not_panic() {
        let mut c = black(40, 10);
        c.text([0.0, 0.0], "é😀\u{0}\u{10FFFF}", WHITE, 1);
        // Each of the four characters is one placeholder box, 5 + 5 + 8 + 8 - 4 corners = 22 pixels.
        assert_eq!(lit_pixels(&c).len(), 4 * 22);
        assert!(lit(&c, 0, 0) && lit(&c, 4, 7) && !lit(&c, 2, 3) && lit(&c, 18, 0));
        let mut c = black(5, 5);
        c.text([2.0, 2.0], "ünïcødé\n\n\r\0 — ✓", YELLOW, 0);
    }

    #[test]
    fn text_size_matches_what_text_covers() {
        assert_eq!(text_size("", 1), (0, GLYPH_H));
        assert_eq!(text_size("a", 1), (GLYPH_W, GLYPH_H));
        assert_eq!(text_size("score 71.4", 2), ((10 * 6 - 1) * 2, 16));
        assert_eq!(text_size("ab\nabcd", 1), (23, 17));
        assert_eq!(text_size("é", 3), text_size("e", 3));
        assert_eq!(text_size("x", 0), text_size("x", 1));
        for (s, scale) in [("Wy", 1), ("gap 71.4", 2), ("{|#\n@q", 3), ("ÅÅ", 1)] {
            let (w, h) = text_size(s, scale);
            let mut c = black(w + 4, h + 4);
            c.text([2.0, 2.0], s, WHITE, scale);
            let px = lit_pixels(&c);
            // Inside the box, and touching its right and bottom edges (these strings have glyphs that do).
            assert!(
                px.iter()
                    .all(|&(x, y)| (2..2 + w).contains(&x) && (2..2 + h).contains(&y)),
                "{s:?}"
            );
            assert!(px.iter().any(|&(x, _)| x == 1 + w), "{s:?} right edge");
            assert!(px.iter().any(|&(_, y)| y == 1 + h), "{s:?} bottom edge");
        }
    }
}
