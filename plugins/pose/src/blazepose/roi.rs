//! Regions of interest and the tensors cut from them, in image pixels, as MediaPipe's
//! `ImageToTensorCalculator` (OpenCV path), `AlignmentPointsRectsCalculator` and
//! `RectTransformationCalculator` make them for BlazePose.
//!
//! A region is a rectangle turned by `rotation` about its centre. Its tensor has the
//! rectangle's corners on the tensor's corners: tensor point `(u, v)` in 0..1 across the
//! tensor is image point `center + R(rotation) · ((u − ½)·width, (v − ½)·height)`, where `R`
//! turns image +x toward +y (clockwise on screen, y pointing down). Tensor pixel `(i, j)` samples
//! that map at `(i / size, j / size)`: OpenCV's `warpPerspective` of the corners onto
//! `(0, 0)…(size, size)`, so no half-pixel shift.

use tuck_api::RgbImage;
use tuck_onnx::ndarray::Array4;

use crate::letterbox::pixel;

/// A rotated rectangle of the image, pixels and radians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Roi {
    pub center: [f32; 2],
    pub width: f32,
    pub height: f32,
    /// Radians; positive turns the region's +x toward the image's +y.
    pub rotation: f32,
}

/// How pixels outside the image are sampled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Border {
    /// Black (`BORDER_ZERO`): the detector's letterbox.
    Zero,
    /// The nearest edge pixel (`BORDER_REPLICATE`, the calculator's default): the landmark
    /// crop, which often reaches past the image.
    Replicate,
}

impl Roi {
    /// The whole `width` × `height` image grown to a square about its centre, as
    /// `keep_aspect_ratio` letterboxes it for a square tensor; `None` for an empty image.
    pub fn letterbox(width: u32, height: u32) -> Option<Roi> {
        if width == 0 || height == 0 {
            return None;
        }
        let (w, h) = (width as f32, height as f32);
        let side = w.max(h);
        Some(Roi {
            center: [w / 2.0, h / 2.0],
            width: side,
            height: side,
            rotation: 0.0,
        })
    }

    /// `AlignmentPointsRectsCalculator` + `RectTransformationCalculator` for the pose: a square
    /// centred on `center_point` (the detection's mid-hip), sides `2 · |scale_point −
    /// center_point|` (the whole-body circle's diameter) times `scale`, turned so the vector
    /// from centre to scale point points up in the crop: `rotation = π/2 − atan2(−dy, dx)`,
    /// normalised to [−π, π). `None` when the points coincide or are not finite.
    pub fn from_alignment_points(
        center_point: [f32; 2],
        scale_point: [f32; 2],
        scale: f32,
    ) -> Option<Roi> {
        let (dx, dy) = (
            scale_point[0] - center_point[0],
            scale_point[1] - center_point[1],
        );
        let side = 2.0 * dx.hypot(dy) * scale;
        if !(side.is_finite() && side > 0.0 && center_point.iter().all(|c| c.is_finite())) {
            return None;
        }
        Some(Roi {
            center: center_point,
            width: side,
            height: side,
            rotation: normalize_radians(std::f32::consts::FRAC_PI_2 - (-dy).atan2(dx)),
        })
    }

    /// Tensor coordinates (0..1 across it) → image pixels.
    pub fn tensor_to_image(&self, u: f32, v: f32) -> (f32, f32) {
        let (sin, cos) = self.rotation.sin_cos();
        let (x, y) = ((u - 0.5) * self.width, (v - 0.5) * self.height);
        (
            self.center[0] + cos * x - sin * y,
            self.center[1] + sin * x + cos * y,
        )
    }

    /// Image pixels → tensor coordinates, the inverse of [`Roi::tensor_to_image`].
    pub fn image_to_tensor(&self, x: f32, y: f32) -> (f32, f32) {
        let (sin, cos) = self.rotation.sin_cos();
        let (dx, dy) = (x - self.center[0], y - self.center[1]);
        (
            (cos * dx + sin * dy) / self.width + 0.5,
            (-sin * dx + cos * dy) / self.height + 0.5,
        )
    }

    fn is_valid(&self) -> bool {
        self.width.is_finite()
            && self.height.is_finite()
            && self.width > 0.0
            && self.height > 0.0
            && self.rotation.is_finite()
            && self.center.iter().all(|c| c.is_finite())
    }
}

/// MediaPipe's `NormalizeRadians`: the angle moved into [−π, π).
pub fn normalize_radians(angle: f32) -> f32 {
    use std::f32::consts::PI;
    angle - 2.0 * PI * ((angle + PI) / (2.0 * PI)).floor()
}

/// The `size` × `size` tensor of `roi`: 1 × size × size × 3 (NHWC, RGB), each pixel sampled
/// bilinearly at [`Roi::tensor_to_image`]`(i / size, j / size)` with `border` outside the image,
/// rounded to an integer 0..255 (OpenCV warps into a u8 image before converting), then mapped
/// linearly onto `range` (0 → `range.0`, 255 → `range.1`). `None` for an empty image or a
/// degenerate region.
///
/// OpenCV also quantises sample positions to 1/32 pixel; that is not reproduced (it moves a
/// value by at most a grey level or two on sharp edges).
pub fn tensor(
    rgb: &RgbImage,
    roi: &Roi,
    size: usize,
    range: (f32, f32),
    border: Border,
) -> Option<Array4<f32>> {
    if rgb.width == 0 || rgb.height == 0 || size == 0 || !roi.is_valid() {
        return None;
    }
    let scale = (range.1 - range.0) / 255.0;
    let mut data = Vec::with_capacity(size * size * 3);
    for j in 0..size {
        for i in 0..size {
            let (x, y) = roi.tensor_to_image(i as f32 / size as f32, j as f32 / size as f32);
            for v in sample(rgb, x, y, border) {
                data.push(v.round() * scale + range.0);
            }
        }
    }
    Array4::from_shape_vec((1, size, size, 3), data).ok()
}

/// Bilinear sample at (x, y), pixel centres on integers, as OpenCV's `INTER_LINEAR`.
fn sample(rgb: &RgbImage, x: f32, y: f32, border: Border) -> [f32; 3] {
    let (w, h) = (i64::from(rgb.width), i64::from(rgb.height));
    let (fx, fy) = (x.floor(), y.floor());
    let (ax, ay) = (x - fx, y - fy);
    let mut value = [0.0_f32; 3];
    for (dy, wy) in [(0, 1.0 - ay), (1, ay)] {
        for (dx, wx) in [(0, 1.0 - ax), (1, ax)] {
            // Saturating: a far-off (or NaN, cast to 0) position just lands outside.
            let (px, py) = (
                (fx as i64).saturating_add(dx),
                (fy as i64).saturating_add(dy),
            );
            let inside = (0..w).contains(&px) && (0..h).contains(&py);
            let p = match (inside, border) {
                (true, _) => pixel(rgb, px as usize, py as usize),
                (false, Border::Zero) => continue,
                (false, Border::Replicate) => pixel(
                    rgb,
                    px.clamp(0, w - 1) as usize,
                    py.clamp(0, h - 1) as usize,
                ),
            };
            for c in 0..3 {
                value[c] += wx * wy * f32::from(p[c]);
            }
        }
    }
    value
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::{FRAC_PI_2, PI};

    fn close(a: (f32, f32), b: (f32, f32), tol: f32) -> bool {
        (a.0 - b.0).abs() < tol && (a.1 - b.1).abs() < tol
    }

    fn image(width: u32, height: u32, f: impl Fn(u32, u32) -> [u8; 3]) -> RgbImage {
        let data = (0..height)
            .flat_map(|y| (0..width).map(move |x| (x, y)))
            .flat_map(|(x, y)| f(x, y))
            .collect();
        RgbImage {
            width,
            height,
            data,
        }
    }

    #[test]
    fn normalize_radians_wraps_into_minus_pi_to_pi() {
        assert_eq!(normalize_radians(0.0), 0.0);
        assert!((normalize_radians(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-6);
        assert!((normalize_radians(-3.0 * PI / 2.0) - PI / 2.0).abs() < 1e-6);
        assert!(
            (normalize_radians(PI) + PI).abs() < 1e-6,
            "π itself becomes −π"
        );
        assert!((normalize_radians(7.0) - (7.0 - 2.0 * PI)).abs() < 1e-6);
    }

    #[test]
    fn the_letterbox_centres_the_image_in_a_square() {
        let roi = Roi::letterbox(640, 480).unwrap();
        assert_eq!(
            (roi.center, roi.width, roi.height),
            ([320.0, 240.0], 640.0, 640.0)
        );
        // The tensor's top edge is 80 px above the image; its corners the square's.
        assert_eq!(roi.tensor_to_image(0.0, 0.0), (0.0, -80.0));
        assert_eq!(roi.tensor_to_image(1.0, 1.0), (640.0, 560.0));
        assert_eq!(roi.tensor_to_image(0.5, 0.125), (320.0, 0.0));
        assert_eq!(Roi::letterbox(0, 10), None);
    }

    #[test]
    fn alignment_points_give_size_and_rotation() {
        // Body circle point straight above the hips: upright, no rotation.
        let up = Roi::from_alignment_points([100.0, 200.0], [100.0, 120.0], 1.25).unwrap();
        assert_eq!(up.center, [100.0, 200.0]);
        assert_eq!((up.width, up.height), (200.0, 200.0));
        assert!(up.rotation.abs() < 1e-6);
        // Head to the image's right (person lying, feet left): the crop turns by +90°
        // (clockwise on screen), so its "up" (−v) is image +x.
        let right = Roi::from_alignment_points([100.0, 200.0], [180.0, 200.0], 1.0).unwrap();
        assert!(
            (right.rotation - FRAC_PI_2).abs() < 1e-6,
            "{}",
            right.rotation
        );
        let (x, y) = right.tensor_to_image(0.5, 0.0);
        assert!(close((x, y), (180.0, 200.0), 1e-4), "({x}, {y})");
        // Head down: ±π.
        let down = Roi::from_alignment_points([0.0, 0.0], [0.0, 10.0], 1.0).unwrap();
        assert!((down.rotation.abs() - PI).abs() < 1e-6);
        // Head to the left: −90°.
        let left = Roi::from_alignment_points([0.0, 0.0], [-10.0, 0.0], 1.0).unwrap();
        assert!((left.rotation + FRAC_PI_2).abs() < 1e-6);
        assert_eq!(
            Roi::from_alignment_points([1.0, 1.0], [1.0, 1.0], 1.25),
            None
        );
        assert_eq!(
            Roi::from_alignment_points([f32::NAN, 1.0], [1.0, 5.0], 1.25),
            None
        );
    }

    #[test]
    fn tensor_and_image_coordinates_round_trip_under_rotation() {
        let roi = Roi {
            center: [321.5, 118.25],
            width: 250.0,
            height: 250.0,
            rotation: 0.7,
        };
        for (u, v) in [(0.0, 0.0), (0.5, 0.5), (1.0, 0.25), (0.1, 0.9), (-0.3, 1.4)] {
            let (x, y) = roi.tensor_to_image(u, v);
            assert!(close(roi.image_to_tensor(x, y), (u, v), 1e-5), "({u}, {v})");
        }
        // Distances scale by the side: the tensor's diagonal is the square's.
        let a = roi.tensor_to_image(0.0, 0.0);
        let b = roi.tensor_to_image(1.0, 1.0);
        assert!(((a.0 - b.0).hypot(a.1 - b.1) - 250.0 * 2f32.sqrt()).abs() < 1e-3);
    }

    #[test]
    fn an_axis_aligned_tensor_copies_pixels_and_maps_the_range() {
        let rgb = image(8, 8, |x, y| [(x * 30) as u8, (y * 30) as u8, 255]);
        let roi = Roi {
            center: [4.0, 4.0],
            width: 8.0,
            height: 8.0,
            rotation: 0.0,
        };
        let t = tensor(&rgb, &roi, 8, (-1.0, 1.0), Border::Zero).unwrap();
        assert_eq!(t.shape(), &[1, 8, 8, 3]);
        // Tensor pixel (i, j) samples image (i, j) exactly.
        let to_range = |v: f32| v / 255.0 * 2.0 - 1.0;
        assert_eq!(t[[0, 3, 5, 0]], to_range(150.0));
        assert_eq!(t[[0, 3, 5, 1]], to_range(90.0));
        assert_eq!(t[[0, 7, 0, 2]], 1.0);
        let unit = tensor(&rgb, &roi, 8, (0.0, 1.0), Border::Zero).unwrap();
        assert_eq!(unit[[0, 0, 0, 0]], 0.0);
        assert_eq!(unit[[0, 0, 0, 2]], 1.0);
    }

    #[test]
    fn borders_are_black_or_replicated() {
        let rgb = image(4, 4, |_, _| [200, 100, 50]);
        // Twice the image: the tensor's left and top halves fall outside.
        let roi = Roi {
            center: [0.0, 0.0],
            width: 8.0,
            height: 8.0,
            rotation: 0.0,
        };
        let zero = tensor(&rgb, &roi, 8, (0.0, 255.0), Border::Zero).unwrap();
        let rep = tensor(&rgb, &roi, 8, (0.0, 255.0), Border::Replicate).unwrap();
        assert_eq!(zero[[0, 0, 0, 0]], 0.0);
        assert_eq!(rep[[0, 0, 0, 0]], 200.0);
        // Half a pixel past the edge: blends halfway to black, or stays.
        let half = Roi {
            center: [3.5, 2.0],
            width: 1.0,
            height: 1.0,
            rotation: 0.0,
        };
        let z = tensor(&rgb, &half, 2, (0.0, 255.0), Border::Zero).unwrap();
        let r = tensor(&rgb, &half, 2, (0.0, 255.0), Border::Replicate).unwrap();
        // Tensor pixel (1, 0) samples x = 3.5: half pixel 3, half outside.
        assert_eq!(z[[0, 0, 1, 0]], 100.0);
        assert_eq!(r[[0, 0, 1, 0]], 200.0);
        assert_eq!(z[[0, 0, 0, 0]], 200.0, "x = 3.0, inside");
    }

    #[test]
    fn a_rotated_tensor_puts_the_region_upright() {
        // A vertical bar at x = 10..12 on a 32×32 image; a crop turned 90° shows it horizontal.
        let rgb = image(32, 32, |x, _| {
            if (10..12).contains(&x) {
                [255; 3]
            } else {
                [0; 3]
            }
        });
        let roi = Roi {
            center: [11.0, 16.0],
            width: 16.0,
            height: 16.0,
            rotation: FRAC_PI_2,
        };
        let t = tensor(&rgb, &roi, 16, (0.0, 255.0), Border::Zero).unwrap();
        // Tensor (u, v) ↦ image (11 − (v − ½)·16, 16 + (u − ½)·16): the bar is rows v ≈ ½.
        let row: Vec<f32> = (0..16).map(|i| t[[0, 8, i, 0]]).collect();
        assert!(row.iter().all(|&v| v == 255.0), "{row:?}");
        let col: Vec<f32> = (0..16).map(|j| t[[0, j, 8, 0]]).collect();
        assert_eq!(col.iter().filter(|&&v| v == 255.0).count(), 2, "{col:?}");
    }

    #[test]
    fn degenerate_inputs_give_no_tensor() {
        let rgb = image(4, 4, |_, _| [1, 2, 3]);
        let mut roi = Roi::letterbox(4, 4).unwrap();
        assert!(tensor(&rgb, &roi, 0, (0.0, 1.0), Border::Zero).is_none());
        roi.width = 0.0;
        assert!(tensor(&rgb, &roi, 4, (0.0, 1.0), Border::Zero).is_none());
        roi.width = f32::NAN;
        assert!(tensor(&rgb, &roi, 4, (0.0, 1.0), Border::Zero).is_none());
        let empty = RgbImage {
            width: 0,
            height: 0,
            data: Vec::new(),
        };
        assert!(tensor(
            &empty,
            &Roi::letterbox(4, 4).unwrap(),
            4,
            (0.0, 1.0),
            Border::Zero
        )
        .is_none());
    }
}
