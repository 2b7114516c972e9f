//! Camera images and masks.

use serde::{Deserialize, Serialize};

/// An 8-bit RGB image, row-major, 3 bytes per pixel, origin top-left.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RgbImage {
    pub width: u32,
    pub height: u32,
    pub data: Vec<u8>,
}

/// A depth image in metres along the camera axis, row-major; non-finite or ≤ 0 means no reading.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DepthImage {
    pub width: u32,
    pub height: u32,
    pub data: Vec<f32>,
}

/// A binary mask with an image's size, row-major, one byte per pixel (0 or 1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Mask {
    pub width: u32,
    pub height: u32,
    pub data: Vec<u8>,
}

impl Mask {
    /// Whether a pixel of the mask lies within `r` pixels of image point (x, y) (the pixel holding the
    /// point is the centre).
    pub fn any_within(&self, x: f64, y: f64, r: f64) -> bool {
        self.any_where(x, y, r, |dx, dy| dx * dx + dy * dy <= r * r)
    }

    /// Whether a pixel of the mask at offset (dx, dy) from the pixel holding (x, y), both within `r`,
    /// satisfies `keep` (a zone of another shape inside that square).
    pub fn any_where(&self, x: f64, y: f64, r: f64, keep: impl Fn(f64, f64) -> bool) -> bool {
        if !(x.is_finite() && y.is_finite() && r.is_finite()) {
            return false;
        }
        let (w, h) = (i64::from(self.width), i64::from(self.height));
        let (cx, cy, ri) = (x.floor() as i64, y.floor() as i64, r.max(0.0).ceil() as i64);
        (-ri..=ri).any(|dy| {
            (-ri..=ri).any(|dx| {
                let (px, py) = (cx + dx, cy + dy);
                (0..w).contains(&px)
                    && (0..h).contains(&py)
                    && self.data.get((py * w + px) as usize) == Some(&1)
                    && keep(dx as f64, dy as f64)
            })
        })
    }
}
