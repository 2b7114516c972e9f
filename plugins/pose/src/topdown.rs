//! The top-down crop: from a person box to the pose model's input, and from the model's
//! input pixels back to image pixels (mmpose / rtmlib `bbox_xyxy2cs`, `top_down_affine`).

use tuck_api::RgbImage;
use tuck_onnx::ndarray::Array4;

use crate::affine::{warp_bilinear, warp_matrix, Affine};
use crate::nms::PersonBox;

/// Width of `dw-ll_ucoco_384`'s input.
pub const POSE_INPUT_WIDTH: usize = 288;
/// Height of `dw-ll_ucoco_384`'s input.
pub const POSE_INPUT_HEIGHT: usize = 384;
/// How much larger than the person box the crop is, so limbs at its edge keep some context.
pub const BOX_PADDING: f32 = 1.25;
/// ImageNet mean in RGB order, on the 0..255 scale.
pub const MEAN_RGB: [f32; 3] = [123.675, 116.28, 103.53];
/// ImageNet standard deviation in RGB order, on the 0..255 scale.
pub const STD_RGB: [f32; 3] = [58.395, 57.12, 57.375];

/// The image region fed to the pose model: `scale` (w, h) image pixels centred on `center`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crop {
    pub center: [f32; 2],
    pub scale: [f32; 2],
}

impl Crop {
    /// The box's centre, its size times `padding`, then grown along one axis to the aspect
    /// ratio `width_over_height` of the model input, so the warp does not distort the person.
    pub fn around(person: &PersonBox, padding: f32, width_over_height: f32) -> Crop {
        let center = [(person.x0 + person.x1) * 0.5, (person.y0 + person.y1) * 0.5];
        let scale = [person.width() * padding, person.height() * padding];
        Crop {
            center,
            scale: fix_aspect_ratio(scale, width_over_height),
        }
    }

    /// The crop for `dw-ll_ucoco_384`: padding 1.25, aspect 288:384.
    pub fn for_pose_model(person: &PersonBox) -> Crop {
        Crop::around(
            person,
            BOX_PADDING,
            POSE_INPUT_WIDTH as f32 / POSE_INPUT_HEIGHT as f32,
        )
    }

    /// Image pixels → model-input pixels for an `input_size` (w, h) input, without rotation;
    /// `None` for an empty or non-finite crop.
    pub fn image_to_input(&self, input_size: [usize; 2]) -> Option<Affine> {
        let valid = self.scale.iter().all(|s| s.is_finite() && *s > 0.0)
            && self.center.iter().all(|c| c.is_finite());
        if !valid {
            return None;
        }
        warp_matrix(self.center, self.scale, 0.0, input_size.map(|s| s as f32))
    }

    /// Model-input pixels → image pixels, as rtmlib back-projects keypoints:
    /// `p / input_size * scale + center - scale / 2`, the inverse of [`Crop::image_to_input`].
    pub fn input_to_image(&self, x: f32, y: f32, input_size: [usize; 2]) -> (f32, f32) {
        let [w, h] = input_size.map(|s| s as f32);
        (
            x / w * self.scale[0] + self.center[0] - self.scale[0] / 2.0,
            y / h * self.scale[1] + self.center[1] - self.scale[1] / 2.0,
        )
    }
}

/// mmpose's `_fix_aspect_ratio`: grows the shorter side (relative to `width_over_height`).
pub fn fix_aspect_ratio(scale: [f32; 2], width_over_height: f32) -> [f32; 2] {
    let [w, h] = scale;
    if w > h * width_over_height {
        [w, w / width_over_height]
    } else {
        [h * width_over_height, h]
    }
}

/// The pose model input for `crop` of `rgb`: 1×3×384×288, RGB, `(value - MEAN_RGB) / STD_RGB`,
/// the crop warped bilinearly with black outside the image (so the padding normalises to
/// `-mean / std`, as in rtmlib). `None` for a degenerate crop.
pub fn pose_input(rgb: &RgbImage, crop: &Crop) -> Option<Array4<f32>> {
    let (w, h) = (POSE_INPUT_WIDTH, POSE_INPUT_HEIGHT);
    let image_to_input = crop.image_to_input([w, h])?;
    let pixels = warp_bilinear(rgb, &image_to_input, w, h)?;
    // Pixels are row-major, so pixel i of channel c sits at c × plane + i in CHW.
    let plane = w * h;
    let mut input = vec![0.0_f32; 3 * plane];
    for (i, p) in pixels.iter().enumerate() {
        for c in 0..3 {
            input[c * plane + i] = (p[c] - MEAN_RGB[c]) / STD_RGB[c];
        }
    }
    Array4::from_shape_vec((1, 3, h, w), input).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    const INPUT: [usize; 2] = [POSE_INPUT_WIDTH, POSE_INPUT_HEIGHT];

    fn person(x0: f32, y0: f32, x1: f32, y1: f32) -> PersonBox {
        PersonBox {
            x0,
            y0,
            x1,
            y1,
            score: 1.0,
        }
    }

    #[test]
    fn crop_pads_the_box_and_fixes_the_aspect_ratio() {
        // 400 × 480 → padded 500 × 600; too wide for 3:4, so the height grows.
        let crop = Crop::for_pose_model(&person(250.0, 80.0, 650.0, 560.0));
        assert_eq!(crop.center, [450.0, 320.0]);
        assert_eq!(crop.scale[0], 500.0);
        assert!((crop.scale[1] - 2000.0 / 3.0).abs() < 1e-3);
        // A tall box grows in width instead.
        assert_eq!(fix_aspect_ratio([100.0, 400.0], 0.75), [300.0, 400.0]);
        assert_eq!(fix_aspect_ratio([300.0, 400.0], 0.75), [300.0, 400.0]);
    }

    #[test]
    fn back_projection_inverts_the_warp() {
        let crop = Crop::for_pose_model(&person(700.0, 300.0, 900.0, 580.0));
        let forward = crop.image_to_input(INPUT).unwrap();
        for (u, v) in [(0.0, 0.0), (144.0, 192.0), (287.5, 383.5), (3.5, 200.0)] {
            let (x, y) = crop.input_to_image(u, v, INPUT);
            let (bu, bv) = forward.apply(x, y);
            assert!((bu - u).abs() < 1e-3 && (bv - v).abs() < 1e-3, "({u}, {v})");
        }
        // The crop's corners are the region's corners.
        let (x, y) = crop.input_to_image(0.0, 0.0, INPUT);
        assert!((x - (800.0 - crop.scale[0] / 2.0)).abs() < 1e-3);
        assert!((y - (440.0 - crop.scale[1] / 2.0)).abs() < 1e-3);
    }

    #[test]
    fn pose_input_is_normalised_rgb_with_black_padding() {
        // A 200×300 image, red-ish on the left half and blue-ish on the right.
        let (w, h) = (200_u32, 300_u32);
        let data = (0..w * h)
            .flat_map(|i| {
                if i % w < w / 2 {
                    [200, 100, 50]
                } else {
                    [10, 20, 250]
                }
            })
            .collect();
        let rgb = RgbImage {
            width: w,
            height: h,
            data,
        };
        // The whole image: padded it overflows the image on every side.
        let crop = Crop::for_pose_model(&person(0.0, 0.0, 200.0, 300.0));
        let input = pose_input(&rgb, &crop).unwrap();
        assert_eq!(input.shape(), &[1, 3, 384, 288]);
        let forward = crop.image_to_input(INPUT).unwrap();
        let at = |x: f32, y: f32| {
            let (u, v) = forward.apply(x, y);
            (v.round() as usize, u.round() as usize)
        };
        let norm = |v: f32, c: usize| (v - MEAN_RGB[c]) / STD_RGB[c];
        let (row, col) = at(50.0, 150.0);
        for (c, v) in [200.0, 100.0, 50.0].into_iter().enumerate() {
            assert!((input[[0, c, row, col]] - norm(v, c)).abs() < 1e-5);
        }
        let (row, col) = at(150.0, 150.0);
        for (c, v) in [10.0, 20.0, 250.0].into_iter().enumerate() {
            assert!((input[[0, c, row, col]] - norm(v, c)).abs() < 1e-5);
        }
        for c in 0..3 {
            assert!((input[[0, c, 0, 0]] - norm(0.0, c)).abs() < 1e-5);
            assert!((input[[0, c, 383, 287]] - norm(0.0, c)).abs() < 1e-5);
        }
    }

    #[test]
    fn degenerate_crops_give_no_input() {
        let rgb = RgbImage {
            width: 4,
            height: 4,
            data: vec![0; 48],
        };
        let flat = Crop::for_pose_model(&person(1.0, 1.0, 1.0, 1.0));
        assert_eq!(pose_input(&rgb, &flat), None);
        let nan = Crop::for_pose_model(&person(f32::NAN, 0.0, 2.0, 2.0));
        assert_eq!(pose_input(&rgb, &nan), None);
    }
}
