//! The image encoder's input: what `SamPredictor.set_image` feeds `Sam.image_encoder`.
//!
//! The image (RGB, SAM's `image_format`) resized so its long side is [`IMAGE_SIZE`] ([`super::resize`]),
//! normalised per channel with SAM's `pixel_mean` / `pixel_std`, zero-padded at the bottom and right to a
//! square and laid out NCHW. The padding is zero *after* normalisation (`Sam.preprocess` pads last), i.e.
//! the mean colour, not black.

use tuck_api::RgbImage;
use tuck_onnx::ndarray::Array4;

use super::resize::{preprocess_size, resize_bilinear};

/// Side of the square the image encoder takes (`image_encoder.img_size`).
pub const IMAGE_SIZE: usize = 1024;
/// `Sam.pixel_mean`, RGB, on the 0..255 scale.
pub const PIXEL_MEAN: [f32; 3] = [123.675, 116.28, 103.53];
/// `Sam.pixel_std`, RGB, on the 0..255 scale.
pub const PIXEL_STD: [f32; 3] = [58.395, 57.12, 57.375];

/// How an image was fitted into the encoder's square: its resized size (the rest is padding).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Resized {
    pub width: usize,
    pub height: usize,
}

/// The encoder input for `rgb`, 1×3×[`IMAGE_SIZE`]×[`IMAGE_SIZE`], and the resized size. `None` for an
/// empty image, one whose buffer does not hold width × height RGB pixels, or one too elongated to resize
/// (see [`preprocess_size`]).
pub fn encoder_input(rgb: &RgbImage) -> Option<(Array4<f32>, Resized)> {
    let (new_width, new_height) = preprocess_size(rgb.width, rgb.height, IMAGE_SIZE)?;
    let resized = resize_bilinear(
        &rgb.data,
        rgb.width as usize,
        rgb.height as usize,
        new_width,
        new_height,
    )?;
    // A flat CHW buffer filled by hand: per-element ndarray indexing is slow in unoptimised builds.
    let plane = IMAGE_SIZE * IMAGE_SIZE;
    let mut input = vec![0.0_f32; 3 * plane];
    for (y, row) in resized.chunks_exact(new_width * 3).enumerate() {
        for (x, pixel) in row.chunks_exact(3).enumerate() {
            for c in 0..3 {
                input[c * plane + y * IMAGE_SIZE + x] =
                    (f32::from(pixel[c]) - PIXEL_MEAN[c]) / PIXEL_STD[c];
            }
        }
    }
    let input = Array4::from_shape_vec((1, 3, IMAGE_SIZE, IMAGE_SIZE), input).ok()?;
    Some((
        input,
        Resized {
            width: new_width,
            height: new_height,
        },
    ))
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

    fn normalised(rgb: [u8; 3]) -> [f32; 3] {
        [0, 1, 2].map(|c| (f32::from(rgb[c]) - PIXEL_MEAN[c]) / PIXEL_STD[c])
    }

    #[test]
    fn normalised_rgb_planes_with_zero_padding_bottom_right() {
        let colour = [200, 100, 30];
        let (input, resized) = encoder_input(&image(600, 401, |_, _| colour)).unwrap();
        assert_eq!(input.shape(), &[1, 3, 1024, 1024]);
        assert_eq!(
            resized,
            Resized {
                width: 1024,
                height: 684
            }
        );
        let want = normalised(colour);
        for c in 0..3 {
            for (y, x) in [(0, 0), (683, 1023), (300, 517)] {
                assert_eq!(input[[0, c, y, x]], want[c], "channel {c} ({x}, {y})");
            }
            for (y, x) in [(684, 0), (1023, 1023), (700, 3)] {
                assert_eq!(input[[0, c, y, x]], 0.0, "padding, channel {c} ({x}, {y})");
            }
        }
        // Red, green, blue in that order: the first plane is the red one.
        assert!((input[[0, 0, 0, 0]] - (200.0 - 123.675) / 58.395).abs() < 1e-6);
        assert!((input[[0, 2, 0, 0]] - (30.0 - 103.53) / 57.375).abs() < 1e-6);
    }

    #[test]
    fn a_tall_image_pads_on_the_right_and_x_is_the_column() {
        // Left third black, the rest white: the edge lands at column 400 × 1024/600 ≈ 227.
        let rgb = image(401, 600, |x, _| if x < 133 { [0; 3] } else { [255; 3] });
        let (input, resized) = encoder_input(&rgb).unwrap();
        assert_eq!((resized.width, resized.height), (684, 1024));
        let (black, white) = (normalised([0; 3]), normalised([255; 3]));
        for y in [0, 511, 1023] {
            assert_eq!(input[[0, 1, y, 10]], black[1]);
            assert_eq!(input[[0, 1, y, 400]], white[1]);
            assert_eq!(input[[0, 1, y, 683]], white[1]);
            assert_eq!(input[[0, 1, y, 684]], 0.0);
        }
    }

    #[test]
    fn unusable_images_are_none() {
        let empty = RgbImage {
            width: 0,
            height: 0,
            data: vec![],
        };
        assert!(encoder_input(&empty).is_none());
        let short = RgbImage {
            width: 4,
            height: 4,
            data: vec![0; 47],
        };
        assert!(encoder_input(&short).is_none());
        let sliver = image(3000, 1, |_, _| [0; 3]);
        assert!(encoder_input(&sliver).is_none());
    }
}
