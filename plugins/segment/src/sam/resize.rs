//! `ResizeLongestSide` as SAM's predictor applies it to an image, reproduced to the byte.
//!
//! `SamPredictor.set_image` resizes with `torchvision.transforms.functional.resize` on a PIL image, which
//! is PIL's bilinear resample: a triangle filter widened by the scale factor when shrinking (so it
//! antialiases), applied horizontally and then vertically, each pass in 22-bit fixed point and rounded to
//! `u8` in between. The encoder was trained on images made that way, so the same pixels are made here
//! rather than an OpenCV-style two-tap bilinear, which differs by up to a few grey levels, and far more
//! when shrinking. `fixtures/pil_resize_reference.txt` holds PIL's own output (as CRC-32s) for the tests.

/// PIL's fixed-point precision for 8-bit images (`PRECISION_BITS` in `Resample.c`).
const PRECISION_BITS: u32 = 32 - 8 - 2;

/// `ResizeLongestSide.get_preprocess_shape`: the (width, height) of a `width` × `height` image scaled so
/// its longer side is `long_side`, each side rounded half up. `None` for an empty image or one so
/// elongated that its short side would round to nothing.
pub fn preprocess_size(width: u32, height: u32, long_side: usize) -> Option<(usize, usize)> {
    if width == 0 || height == 0 {
        return None;
    }
    // f64 as Python computes it: `scale = long * 1.0 / max(h, w)`, `int(side * scale + 0.5)`.
    let scale = long_side as f64 / f64::from(width.max(height));
    let new_width = (f64::from(width) * scale + 0.5) as usize;
    let new_height = (f64::from(height) * scale + 0.5) as usize;
    (new_width > 0 && new_height > 0).then_some((new_width, new_height))
}

/// PIL's filter taps for one axis: per output index, the first input index, how many inputs it reads,
/// and their fixed-point weights (`precompute_coeffs` + `normalize_coeffs_8bpc` for the bilinear filter).
struct Taps {
    per_output: usize,
    bounds: Vec<(usize, usize)>,
    weights: Vec<i32>,
}

impl Taps {
    fn new(in_size: usize, out_size: usize) -> Taps {
        let scale = in_size as f64 / out_size as f64;
        let filter_scale = scale.max(1.0);
        // The bilinear filter's support is 1, widened when shrinking.
        let support = filter_scale;
        let per_output = support.ceil() as usize * 2 + 1;
        let mut bounds = Vec::with_capacity(out_size);
        let mut weights = vec![0_i32; out_size * per_output];
        let mut exact = vec![0.0_f64; per_output];
        // Multiplied by the reciprocal, not divided, as PIL does: the weights must round the same way.
        let inverse_scale = 1.0 / filter_scale;
        for (xx, row) in weights.chunks_exact_mut(per_output).enumerate() {
            let center = (xx as f64 + 0.5) * scale;
            // C's `(int)` truncates towards zero, as `as` does.
            let first = ((center - support + 0.5) as i64).max(0) as usize;
            let end = ((center + support + 0.5) as i64).min(in_size as i64) as usize;
            let count = end.saturating_sub(first).min(per_output);
            let mut total = 0.0;
            for (x, w) in exact.iter_mut().enumerate().take(count) {
                let t = ((x + first) as f64 - center + 0.5) * inverse_scale;
                *w = (1.0 - t.abs()).max(0.0);
                total += *w;
            }
            for (k, w) in row.iter_mut().zip(&exact).take(count) {
                let w = if total != 0.0 { w / total } else { *w };
                // Weights are never negative for this filter: PIL rounds them half up.
                *k = (0.5 + w * f64::from(1_u32 << PRECISION_BITS)) as i32;
            }
            bounds.push((first, count));
        }
        Taps {
            per_output,
            bounds,
            weights,
        }
    }

    /// Weighted sum of `count` samples read by `sample(i)` for input indices `first..first + count`,
    /// rounded and clamped to `u8` as PIL's `clip8` does.
    #[inline]
    fn apply(&self, out: usize, sample: impl Fn(usize) -> u8) -> u8 {
        let (first, count) = self.bounds[out];
        let weights = &self.weights[out * self.per_output..][..count];
        let mut sum: i32 = 1 << (PRECISION_BITS - 1);
        for (i, &k) in weights.iter().enumerate() {
            sum += i32::from(sample(first + i)) * k;
        }
        (sum >> PRECISION_BITS).clamp(0, 255) as u8
    }
}

/// `rgb` (row-major RGB, `width` × `height`) resized to `new_width` × `new_height` exactly as PIL's
/// `Image.resize(..., Image.BILINEAR)` does it. An axis whose size does not change is not resampled (PIL
/// skips that pass), so an image already of the target size comes back unchanged. `None` when a size is
/// zero or `rgb` does not hold `width × height` pixels.
pub fn resize_bilinear(
    rgb: &[u8],
    width: usize,
    height: usize,
    new_width: usize,
    new_height: usize,
) -> Option<Vec<u8>> {
    if width == 0 || height == 0 || new_width == 0 || new_height == 0 {
        return None;
    }
    if width.checked_mul(height)?.checked_mul(3)? != rgb.len() {
        return None;
    }
    // Horizontal pass first, into u8, as PIL does (the rounding in between is part of its result).
    let horizontal = if new_width == width {
        rgb.to_vec()
    } else {
        let taps = Taps::new(width, new_width);
        let mut out = vec![0_u8; height * new_width * 3];
        for (src, dst) in rgb
            .chunks_exact(width * 3)
            .zip(out.chunks_exact_mut(new_width * 3))
        {
            for (xx, pixel) in dst.chunks_exact_mut(3).enumerate() {
                for (c, v) in pixel.iter_mut().enumerate() {
                    *v = taps.apply(xx, |x| src[x * 3 + c]);
                }
            }
        }
        out
    };
    if new_height == height {
        return Some(horizontal);
    }
    let taps = Taps::new(height, new_height);
    let stride = new_width * 3;
    let mut out = vec![0_u8; new_height * stride];
    for (yy, dst) in out.chunks_exact_mut(stride).enumerate() {
        for (i, v) in dst.iter_mut().enumerate() {
            *v = taps.apply(yy, |y| horizontal[y * stride + i]);
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `test_pattern` in fixtures/make_fixtures.py: detail at every pixel, so every tap and rounding
    /// shows.
    fn test_pattern(width: usize, height: usize) -> Vec<u8> {
        let mut data = Vec::with_capacity(width * height * 3);
        for y in 0..height {
            for x in 0..width {
                for c in 0..3 {
                    data.push(((x * 131 + y * 71 + c * 37 + (x * y % 17) * 9) % 256) as u8);
                }
            }
        }
        data
    }

    #[test]
    fn preprocess_size_rounds_half_up_like_get_preprocess_shape() {
        assert_eq!(preprocess_size(640, 480, 1024), Some((1024, 768)));
        assert_eq!(preprocess_size(480, 640, 1024), Some((768, 1024)));
        // 1000 × 1.024 = 1024, 333 × 1.024 = 340.99 → 341; 401 × 1024/600 = 684.37 → 684.
        assert_eq!(preprocess_size(1000, 333, 1024), Some((1024, 341)));
        assert_eq!(preprocess_size(600, 401, 1024), Some((1024, 684)));
        // 3 × 0.512 + 0.5 = 2.036 → 2; 1 × 0.3413 + 0.5 < 1 → nothing left.
        assert_eq!(preprocess_size(2000, 3, 1024), Some((1024, 2)));
        assert_eq!(preprocess_size(3000, 1, 1024), None);
        assert_eq!(preprocess_size(0, 10, 1024), None);
        assert_eq!(preprocess_size(1024, 1024, 1024), Some((1024, 1024)));
    }

    /// Every case in pil_resize_reference.txt: the whole resized image, byte for byte (by CRC-32), and
    /// a few pixels to show where a difference is.
    #[test]
    fn matches_pil_byte_for_byte() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/fixtures/pil_resize_reference.txt"
        );
        let reference = std::fs::read_to_string(path).unwrap();
        let mut cases = 0;
        let mut current: Option<(usize, Vec<u8>)> = None;
        for line in reference.lines().filter(|l| !l.starts_with('#')) {
            let f: Vec<&str> = line.split_whitespace().collect();
            let num = |i: usize| f[i].parse::<usize>().unwrap();
            match f[0] {
                "case" => {
                    let (w, h, nw, nh) = (num(1), num(2), num(3), num(4));
                    assert_eq!(
                        preprocess_size(w as u32, h as u32, 1024),
                        Some((nw, nh)),
                        "{line}"
                    );
                    let out = resize_bilinear(&test_pattern(w, h), w, h, nw, nh).unwrap();
                    assert_eq!(out.len(), nw * nh * 3);
                    let crc = u32::from_str_radix(f[5], 16).unwrap();
                    assert_eq!(crc32fast::hash(&out), crc, "{w}×{h} → {nw}×{nh}");
                    current = Some((nw, out));
                    cases += 1;
                }
                "sample" => {
                    let (nw, out) = current.as_ref().unwrap();
                    let i = (num(2) * nw + num(1)) * 3;
                    let want = [num(3), num(4), num(5)].map(|v| v as u8);
                    assert_eq!(out[i..i + 3], want, "{line}");
                }
                other => panic!("unknown line kind {other}"),
            }
        }
        assert_eq!(cases, 7);
    }

    #[test]
    fn uniform_stays_uniform_and_same_size_is_a_copy() {
        let grey = vec![77_u8; 5 * 4 * 3];
        for (nw, nh) in [(13, 9), (2, 1), (5, 9), (17, 4)] {
            let out = resize_bilinear(&grey, 5, 4, nw, nh).unwrap();
            assert!(out.iter().all(|&v| v == 77), "{nw}×{nh}");
        }
        let pattern = test_pattern(6, 4);
        assert_eq!(resize_bilinear(&pattern, 6, 4, 6, 4).unwrap(), pattern);
    }

    #[test]
    fn bad_sizes_are_none_not_panics() {
        assert_eq!(resize_bilinear(&[0; 11], 2, 2, 4, 4), None);
        assert_eq!(resize_bilinear(&[], 0, 2, 4, 4), None);
        assert_eq!(resize_bilinear(&[0; 12], 2, 2, 0, 4), None);
        assert_eq!(resize_bilinear(&[0; 12], usize::MAX, 2, 4, 4), None);
    }
}
