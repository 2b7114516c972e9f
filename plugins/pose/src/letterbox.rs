//! The YOLOX detector's input: the image resized to fit a square, pasted top-left on grey.

use tuck_api::RgbImage;
use tuck_onnx::ndarray::Array4;

/// Side of the square the DWPose detector (`yolox_l.onnx`) takes.
pub const DETECTOR_INPUT_SIZE: usize = 640;
/// Grey of the padding, as in YOLOX's `preproc`.
pub const PAD_VALUE: u8 = 114;

/// How an image was fitted into the detector's square.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Letterbox {
    /// Resized pixels per original pixel, the same along both axes.
    pub ratio: f32,
    pub resized_width: usize,
    pub resized_height: usize,
}

impl Letterbox {
    /// The fit of a `width` × `height` image into a `size` square, keeping its aspect ratio;
    /// `None` for an empty image.
    pub fn fit(width: usize, height: usize, size: usize) -> Option<Letterbox> {
        if width == 0 || height == 0 {
            return None;
        }
        // f64 and truncation as in YOLOX's `int(img.shape[1] * r)`, so sizes match it exactly.
        let ratio = (size as f64 / height as f64).min(size as f64 / width as f64);
        Some(Letterbox {
            ratio: ratio as f32,
            resized_width: ((width as f64 * ratio) as usize).clamp(1, size),
            resized_height: ((height as f64 * ratio) as usize).clamp(1, size),
        })
    }

    /// A detector-input coordinate in original-image pixels (the padding is bottom/right, so
    /// there is no offset to undo).
    pub fn to_image(&self, v: f32) -> f32 {
        v / self.ratio
    }
}

/// The detector input for `rgb`: 1×3×`size`×`size`, **BGR** channel order (YOLOX is trained on
/// OpenCV-loaded images), values 0..255 with no mean/std normalisation, the image resized
/// bilinearly (OpenCV's `INTER_LINEAR` with half-pixel centres) into the top-left corner of a
/// [`PAD_VALUE`] canvas. `None` for an empty image.
///
/// Pixels that `rgb.data` is too short to hold read as black rather than panicking; callers
/// check the length first.
pub fn letterbox_bgr(rgb: &RgbImage, size: usize) -> Option<(Array4<f32>, Letterbox)> {
    let (width, height) = (rgb.width as usize, rgb.height as usize);
    let fit = Letterbox::fit(width, height, size)?;
    // A flat CHW buffer indexed by hand: ndarray indexing per pixel is slow in debug builds.
    let plane = size * size;
    let mut input = vec![f32::from(PAD_VALUE); 3 * plane];
    // OpenCV maps with the exact size ratio of the integer sizes, not with `ratio`.
    let scale_x = width as f32 / fit.resized_width as f32;
    let scale_y = height as f32 / fit.resized_height as f32;
    let columns: Vec<Tap> = (0..fit.resized_width)
        .map(|x| Tap::new(x, scale_x, width))
        .collect();
    for y in 0..fit.resized_height {
        let row = Tap::new(y, scale_y, height);
        for (x, col) in columns.iter().enumerate() {
            let mut rgb_value = [0.0_f32; 3];
            for (sy, wy) in [(row.first, 1.0 - row.weight), (row.second, row.weight)] {
                for (sx, wx) in [(col.first, 1.0 - col.weight), (col.second, col.weight)] {
                    let p = pixel(rgb, sx, sy);
                    for c in 0..3 {
                        rgb_value[c] += wx * wy * f32::from(p[c]);
                    }
                }
            }
            for (c, v) in rgb_value.iter().enumerate() {
                // Rounded like OpenCV's saturate_cast to u8; channel 0 of the input is blue.
                input[(2 - c) * plane + y * size + x] = v.round().clamp(0.0, 255.0);
            }
        }
    }
    let input = Array4::from_shape_vec((1, 3, size, size), input).ok()?;
    Some((input, fit))
}

/// The two source samples and the weight of the second for one destination index.
struct Tap {
    first: usize,
    second: usize,
    weight: f32,
}

impl Tap {
    fn new(dst: usize, scale: f32, len: usize) -> Tap {
        let src = ((dst as f32 + 0.5) * scale - 0.5).max(0.0);
        let first = (src.floor() as usize).min(len - 1);
        let second = (first + 1).min(len - 1);
        let weight = if first == len - 1 {
            0.0
        } else {
            src - first as f32
        };
        Tap {
            first,
            second,
            weight,
        }
    }
}

/// The RGB pixel at (x, y), black if `data` does not reach it.
pub(crate) fn pixel(rgb: &RgbImage, x: usize, y: usize) -> [u8; 3] {
    let i = (y * rgb.width as usize + x) * 3;
    match rgb.data.get(i..i + 3) {
        Some(p) => [p[0], p[1], p[2]],
        None => [0, 0, 0],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(width: u32, height: u32, f: impl Fn(u32, u32) -> [u8; 3]) -> RgbImage {
        let mut data = Vec::with_capacity((width * height * 3) as usize);
        for y in 0..height {
            for x in 0..width {
                data.extend_from_slice(&f(x, y));
            }
        }
        RgbImage {
            width,
            height,
            data,
        }
    }

    #[test]
    fn fit_keeps_the_aspect_ratio_and_truncates_sizes() {
        let wide = Letterbox::fit(1000, 600, 640).unwrap();
        assert_eq!(wide.ratio, 0.64);
        assert_eq!((wide.resized_width, wide.resized_height), (640, 384));
        let tall = Letterbox::fit(333, 1000, 640).unwrap();
        assert_eq!((tall.resized_width, tall.resized_height), (213, 640));
        assert!((tall.to_image(213.12) - 333.0).abs() < 1e-3);
        assert_eq!(Letterbox::fit(0, 10, 640), None);
    }

    #[test]
    fn channels_are_bgr_and_the_padding_is_grey() {
        let rgb = image(100, 50, |_, _| [200, 100, 30]);
        let (input, fit) = letterbox_bgr(&rgb, 640).unwrap();
        assert_eq!(input.shape(), &[1, 3, 640, 640]);
        assert_eq!((fit.resized_width, fit.resized_height), (640, 320));
        assert_eq!(input[[0, 0, 10, 10]], 30.0);
        assert_eq!(input[[0, 1, 10, 10]], 100.0);
        assert_eq!(input[[0, 2, 319, 639]], 200.0);
        for c in 0..3 {
            assert_eq!(input[[0, c, 320, 0]], 114.0);
            assert_eq!(input[[0, c, 639, 639]], 114.0);
        }
    }

    #[test]
    fn an_image_of_the_input_size_is_copied_exactly() {
        let rgb = image(640, 640, |x, y| {
            [(x % 256) as u8, (y % 256) as u8, ((x + y) % 7) as u8]
        });
        let (input, _) = letterbox_bgr(&rgb, 640).unwrap();
        for (x, y) in [(0, 0), (639, 0), (300, 517), (639, 639)] {
            let p = pixel(&rgb, x, y);
            assert_eq!(input[[0, 2, y, x]], f32::from(p[0]));
            assert_eq!(input[[0, 1, y, x]], f32::from(p[1]));
            assert_eq!(input[[0, 0, y, x]], f32::from(p[2]));
        }
    }

    #[test]
    fn resizing_samples_at_half_pixel_centres_and_clamps_at_edges() {
        // 64 → 640: destination column i samples source (i + 0.5) / 10 - 0.5, clamped.
        let rgb = image(64, 64, |x, _| [(4 * x) as u8, 0, 0]);
        let (input, _) = letterbox_bgr(&rgb, 640).unwrap();
        for i in [0_usize, 4, 5, 15, 327, 634, 635, 639] {
            let src = ((i as f32 + 0.5) / 10.0 - 0.5).clamp(0.0, 63.0);
            assert_eq!(input[[0, 2, 100, i]], (4.0 * src).round(), "column {i}");
        }
        // 1280×2 → 640×1, 2× down: each destination pixel averages a 2×2 block.
        let rgb = image(1280, 2, |x, y| [(x % 2 * 100 + y % 2 * 20) as u8, 0, 0]);
        let (input, _) = letterbox_bgr(&rgb, 640).unwrap();
        assert_eq!(input[[0, 2, 0, 411]], 60.0);
        assert_eq!(input[[0, 2, 1, 411]], 114.0);
    }

    #[test]
    fn short_data_reads_black_instead_of_panicking() {
        // 10×5 but only the first two rows present.
        let rgb = RgbImage {
            width: 10,
            height: 5,
            data: vec![255; 3 * 20],
        };
        let (input, _) = letterbox_bgr(&rgb, 640).unwrap();
        assert_eq!(input[[0, 0, 0, 0]], 255.0);
        assert_eq!(input[[0, 0, 300, 0]], 0.0);
        assert_eq!(input[[0, 0, 639, 0]], 114.0);
    }
}
