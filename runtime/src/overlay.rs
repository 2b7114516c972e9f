//! Annotated pictures for people: masks tinted over the camera image, points, polygons (the paper's Fig. 3).

use std::path::Path;
use tuck_api::{Mask, RgbImage};

pub const BLUE: [u8; 3] = [40, 110, 255];
pub const GREEN: [u8; 3] = [40, 220, 90];
pub const RED: [u8; 3] = [255, 40, 40];
pub const YELLOW: [u8; 3] = [255, 230, 0];
pub const CYAN: [u8; 3] = [0, 230, 255];
pub const MAGENTA: [u8; 3] = [255, 0, 220];
pub const WHITE: [u8; 3] = [255, 255, 255];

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
}
