//! 2×3 affine transforms: mmpose's `get_warp_matrix` and an OpenCV-style bilinear `warpAffine`.

use tuck_api::RgbImage;

use crate::letterbox::pixel;

/// `(x, y) ↦ (m[0][0]·x + m[0][1]·y + m[0][2], m[1][0]·x + m[1][1]·y + m[1][2])`, the layout of
/// OpenCV's 2×3 matrices.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Affine {
    pub m: [[f32; 3]; 2],
}

impl Affine {
    pub fn apply(&self, x: f32, y: f32) -> (f32, f32) {
        let m = &self.m;
        (
            m[0][0] * x + m[0][1] * y + m[0][2],
            m[1][0] * x + m[1][1] * y + m[1][2],
        )
    }

    /// The inverse transform; `None` when this one is singular or not finite.
    pub fn inverse(&self) -> Option<Affine> {
        let m = self.m.map(|row| row.map(f64::from));
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        if !(det.is_finite() && det.abs() > 1e-12) {
            return None;
        }
        let a = m[1][1] / det;
        let b = -m[0][1] / det;
        let c = -m[1][0] / det;
        let d = m[0][0] / det;
        let inverse = [
            [a, b, -(a * m[0][2] + b * m[1][2])],
            [c, d, -(c * m[0][2] + d * m[1][2])],
        ];
        finite(inverse)
    }

    /// The transform taking each `src[i]` to `dst[i]`, like `cv2.getAffineTransform`; `None`
    /// when the source points are collinear.
    pub fn from_points(src: [[f64; 2]; 3], dst: [[f64; 2]; 3]) -> Option<Affine> {
        // Each output row r solves [x y 1]·m_r = dst_r over the three points (Cramer's rule).
        let det3 = |c: [[f64; 3]; 3]| {
            c[0][0] * (c[1][1] * c[2][2] - c[1][2] * c[2][1])
                - c[0][1] * (c[1][0] * c[2][2] - c[1][2] * c[2][0])
                + c[0][2] * (c[1][0] * c[2][1] - c[1][1] * c[2][0])
        };
        let rows = src.map(|[x, y]| [x, y, 1.0]);
        let det = det3(rows);
        if !(det.is_finite() && det.abs() > 1e-12) {
            return None;
        }
        let mut m = [[0.0_f64; 3]; 2];
        for (r, out_row) in m.iter_mut().enumerate() {
            for (col, out) in out_row.iter_mut().enumerate() {
                let mut replaced = rows;
                for (i, row) in replaced.iter_mut().enumerate() {
                    row[col] = dst[i][r];
                }
                *out = det3(replaced) / det;
            }
        }
        finite(m)
    }
}

fn finite(m: [[f64; 3]; 2]) -> Option<Affine> {
    let m = m.map(|row| row.map(|v| v as f32));
    m.iter()
        .flatten()
        .all(|v| v.is_finite())
        .then_some(Affine { m })
}

/// mmpose's `get_warp_matrix(center, scale, rot, output_size)` (no shift): maps the region of
/// the image of width `scale[0]` centred on `center`, rotated by `rotation_deg`, onto an
/// `output_size` (w, h) image. Only `scale[0]` is used, as in mmpose; the caller fixes the
/// aspect ratio first. `None` for a degenerate scale.
pub fn warp_matrix(
    center: [f32; 2],
    scale: [f32; 2],
    rotation_deg: f32,
    output_size: [f32; 2],
) -> Option<Affine> {
    let center = center.map(f64::from);
    let src_w = f64::from(scale[0]);
    let [dst_w, dst_h] = output_size.map(f64::from);
    let (sin, cos) = f64::from(rotation_deg).to_radians().sin_cos();
    // The point half a width "up" from the centre, rotated, goes to half an output width up.
    let up = [0.0, -0.5 * src_w];
    let src_dir = [up[0] * cos - up[1] * sin, up[0] * sin + up[1] * cos];
    let src0 = center;
    let src1 = [center[0] + src_dir[0], center[1] + src_dir[1]];
    let dst0 = [0.5 * dst_w, 0.5 * dst_h];
    let dst1 = [dst0[0], dst0[1] - 0.5 * dst_w];
    Affine::from_points(
        [src0, src1, third_point(src0, src1)],
        [dst0, dst1, third_point(dst0, dst1)],
    )
}

/// mmpose's `_get_3rd_point`: `b` plus `a - b` turned by 90°, fixing a right angle.
fn third_point(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    let d = [a[0] - b[0], a[1] - b[1]];
    [b[0] - d[1], b[1] + d[0]]
}

/// `cv2.warpAffine(image, image_to_output, (width, height), INTER_LINEAR)` with the default
/// constant-zero border: each output pixel samples the image bilinearly at the inverse-mapped
/// position, neighbours outside the image counting as black. Returns row-major RGB values
/// 0..255, or `None` when the transform is singular.
pub fn warp_bilinear(
    rgb: &RgbImage,
    image_to_output: &Affine,
    width: usize,
    height: usize,
) -> Option<Vec<[f32; 3]>> {
    let output_to_image = image_to_output.inverse()?;
    let (w, h) = (i64::from(rgb.width), i64::from(rgb.height));
    let mut out = Vec::with_capacity(width * height);
    for v in 0..height {
        for u in 0..width {
            let (sx, sy) = output_to_image.apply(u as f32, v as f32);
            let (fx, fy) = (sx.floor(), sy.floor());
            let (ax, ay) = (sx - fx, sy - fy);
            let mut value = [0.0_f32; 3];
            for (dy, wy) in [(0, 1.0 - ay), (1, ay)] {
                for (dx, wx) in [(0, 1.0 - ax), (1, ax)] {
                    // Saturating casts: a far-off (or NaN) position just lands outside.
                    let (x, y) = (
                        (fx as i64).saturating_add(dx),
                        (fy as i64).saturating_add(dy),
                    );
                    if (0..w).contains(&x) && (0..h).contains(&y) {
                        let p = pixel(rgb, x as usize, y as usize);
                        for c in 0..3 {
                            value[c] += wx * wy * f32::from(p[c]);
                        }
                    }
                }
            }
            out.push(value);
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: (f32, f32), b: (f32, f32)) -> bool {
        (a.0 - b.0).abs() < 1e-3 && (a.1 - b.1).abs() < 1e-3
    }

    #[test]
    fn warp_matrix_without_rotation_scales_about_the_centre() {
        let (center, scale, out) = ([450.0, 320.0], [500.0, 666.0], [288.0, 384.0]);
        let m = warp_matrix(center, scale, 0.0, out).unwrap();
        let s = 288.0 / 500.0;
        for (x, y) in [(450.0, 320.0), (0.0, 0.0), (200.0, 70.0), (1000.0, 600.0)] {
            let want = (s * (x - 450.0) + 144.0, s * (y - 320.0) + 192.0);
            assert!(close(m.apply(x, y), want), "({x}, {y})");
        }
        // The crop's top-left corner is the region's: centre minus half the (fixed) scale.
        assert!(close(
            m.apply(200.0, 320.0 - 250.0 * 384.0 / 288.0),
            (0.0, 0.0)
        ));
    }

    #[test]
    fn rotation_turns_the_region_about_its_centre() {
        let m = warp_matrix([100.0, 100.0], [50.0, 50.0], 90.0, [50.0, 50.0]).unwrap();
        assert!(close(m.apply(100.0, 100.0), (25.0, 25.0)));
        // Rotating the region 90° (image x toward y) means the image's +x direction lands on
        // the output's -y (up): "up" in the output is what lay right of the centre.
        assert!(close(m.apply(110.0, 100.0), (25.0, 15.0)));
        assert!(close(m.apply(100.0, 110.0), (35.0, 25.0)));
    }

    #[test]
    fn inverse_and_from_points_round_trip() {
        let m = Affine {
            m: [[2.0, 0.5, -3.0], [-0.25, 1.5, 7.0]],
        };
        let inv = m.inverse().unwrap();
        for (x, y) in [(0.0, 0.0), (10.0, -4.0), (123.0, 45.0)] {
            let (u, v) = m.apply(x, y);
            assert!(close(inv.apply(u, v), (x, y)));
        }
        let pts = [[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]];
        let moved = pts.map(|[x, y]| {
            let (u, v) = m.apply(x as f32, y as f32);
            [f64::from(u), f64::from(v)]
        });
        let solved = Affine::from_points(pts, moved).unwrap();
        for (a, b) in solved.m.iter().flatten().zip(m.m.iter().flatten()) {
            assert!((a - b).abs() < 1e-5);
        }
        let collinear = [[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]];
        assert_eq!(Affine::from_points(collinear, pts), None);
        assert_eq!(
            warp_matrix([1.0, 1.0], [0.0, 0.0], 0.0, [288.0, 384.0]),
            None
        );
    }

    #[test]
    fn bilinear_warp_copies_shifts_interpolates_and_blackens_outside() {
        let rgb = RgbImage {
            width: 4,
            height: 2,
            data: (0..8).flat_map(|i| [i * 10, 0, 255]).collect(),
        };
        // Output (u, v) shows image (u + 1, v): the last column falls outside.
        let shift = Affine {
            m: [[1.0, 0.0, -1.0], [0.0, 1.0, 0.0]],
        };
        let out = warp_bilinear(&rgb, &shift, 4, 2).unwrap();
        let red: Vec<f32> = out.iter().map(|p| p[0]).collect();
        assert_eq!(red, [10.0, 20.0, 30.0, 0.0, 50.0, 60.0, 70.0, 0.0]);
        assert_eq!(out[3], [0.0; 3]);
        // Half a pixel: the mean of two neighbours; past the edge blends toward black.
        let half = Affine {
            m: [[1.0, 0.0, -0.5], [0.0, 1.0, 0.0]],
        };
        let out = warp_bilinear(&rgb, &half, 4, 1).unwrap();
        assert_eq!(out[0][0], 5.0);
        assert_eq!(out[3][0], 15.0);
        assert_eq!(out[3][2], 127.5);
        // A far-off (or non-finite) sample position is black, not an overflow.
        let far = Affine {
            m: [[1.0, 0.0, -1e30], [0.0, 1.0, 0.0]],
        };
        assert_eq!(warp_bilinear(&rgb, &far, 2, 1).unwrap(), [[0.0; 3]; 2]);
        let singular = Affine { m: [[0.0; 3]; 2] };
        assert_eq!(warp_bilinear(&rgb, &singular, 4, 2), None);
    }
}
