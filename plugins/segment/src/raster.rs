//! Image plumbing: box downsampling of colour and depth, sparse depth readings for the plane fit, and
//! 4-connected flood fills.

use crate::plane::Reading;

/// RGB in 0..255 (or a colour feature, see `pipeline::colour_feature`).
pub type Colour = [f32; 3];

/// Whether a depth value is a reading (the tuck-api convention: ≤ 0 or not finite is none).
pub fn valid_depth(d: f32) -> bool {
    d.is_finite() && d > 0.0
}

/// The smallest integer factor that leaves at most `max_pixels` pixels.
pub fn work_factor(width: usize, height: usize, max_pixels: usize) -> usize {
    let mut f = 1;
    while width.div_ceil(f) * height.div_ceil(f) > max_pixels {
        f += 1;
    }
    f
}

/// An image box-downsampled by `factor` (edge blocks are partial).
pub struct Coarse {
    pub factor: usize,
    pub width: usize,
    pub height: usize,
    pub colour: Vec<Colour>,
    /// Nearest reading in the block (so a thin raised edge is not averaged away), NaN when none.
    pub depth_near: Vec<f32>,
    /// Largest depth step between horizontal (`across`) and vertical (`along`) full-resolution neighbours
    /// starting in the block (0 where there is no pair of readings): occlusion edges survive the
    /// downsampling, and smooth slopes do not turn into steps as block means would.
    pub jump_across: Vec<f32>,
    pub jump_along: Vec<f32>,
}

impl Coarse {
    pub fn build(
        rgb: &[u8],
        depth: Option<&[f32]>,
        width: usize,
        height: usize,
        factor: usize,
    ) -> Coarse {
        let (cw, ch) = (width.div_ceil(factor), height.div_ceil(factor));
        let n = cw * ch;
        let mut sum = vec![[0u32; 3]; n];
        let mut count = vec![0u32; n];
        let depth_len = if depth.is_some() { n } else { 0 };
        let mut depth_near = vec![f32::NAN; depth_len];
        for y in 0..height {
            let row = (y / factor) * cw;
            for x in 0..width {
                let c = row + x / factor;
                let k = y * width + x;
                let s = &mut sum[c];
                s[0] += u32::from(rgb[3 * k]);
                s[1] += u32::from(rgb[3 * k + 1]);
                s[2] += u32::from(rgb[3 * k + 2]);
                count[c] += 1;
                if let Some(d) = depth {
                    let z = d[k];
                    if valid_depth(z) {
                        // NaN.min(z) is z: the first reading initialises the block.
                        depth_near[c] = depth_near[c].min(z);
                    }
                }
            }
        }
        let mut jump_across = vec![0.0f32; depth_len];
        let mut jump_along = vec![0.0f32; depth_len];
        if let Some(d) = depth {
            let step = |a: f32, b: f32| {
                if valid_depth(a) && valid_depth(b) {
                    (a - b).abs()
                } else {
                    0.0
                }
            };
            for y in 0..height {
                let row = (y / factor) * cw;
                for x in 0..width {
                    let k = y * width + x;
                    let c = row + x / factor;
                    if x + 1 < width {
                        jump_across[c] = jump_across[c].max(step(d[k], d[k + 1]));
                    }
                    if y + 1 < height {
                        jump_along[c] = jump_along[c].max(step(d[k], d[k + width]));
                    }
                }
            }
        }
        let colour = sum
            .iter()
            .zip(&count)
            .map(|(s, &n)| s.map(|v| v as f32 / n.max(1) as f32))
            .collect();
        Coarse {
            factor,
            width: cw,
            height: ch,
            colour,
            depth_near,
            jump_across,
            jump_along,
        }
    }

    pub fn has_depth(&self) -> bool {
        !self.depth_near.is_empty()
    }

    /// Full-resolution pixel coordinates of coarse pixel `i`'s block centre.
    pub fn centre(&self, i: usize) -> (f32, f32) {
        let f = self.factor as f32;
        (
            ((i % self.width) as f32 + 0.5) * f,
            ((i / self.width) as f32 + 0.5) * f,
        )
    }
}

/// Valid readings on a regular grid of at most about 20 000 points, for the plane fit.
pub fn plane_readings(width: usize, height: usize, depth: &[f32]) -> Vec<Reading> {
    let stride = work_factor(width, height, 20_000);
    let mut readings = Vec::new();
    for y in (stride / 2..height).step_by(stride) {
        for x in (stride / 2..width).step_by(stride) {
            let z = depth[y * width + x];
            if valid_depth(z) {
                readings.push(Reading {
                    u: x as f32 + 0.5,
                    v: y as f32 + 0.5,
                    depth: z,
                });
            }
        }
    }
    readings
}

/// The 4-connected component(s) of `allowed` pixels containing any of `seeds` (seeds themselves need not be
/// allowed: they always join).
pub fn flood(allowed: &[bool], width: usize, height: usize, seeds: &[usize]) -> Vec<bool> {
    let mut inside = vec![false; allowed.len()];
    let mut stack: Vec<usize> = Vec::new();
    for &s in seeds {
        if s < inside.len() && !inside[s] {
            inside[s] = true;
            stack.push(s);
        }
    }
    while let Some(i) = stack.pop() {
        let (x, y) = (i % width, i / width);
        let mut visit = |j: usize| {
            if allowed[j] && !inside[j] {
                inside[j] = true;
                stack.push(j);
            }
        };
        if x > 0 {
            visit(i - 1);
        }
        if x + 1 < width {
            visit(i + 1);
        }
        if y > 0 {
            visit(i - width);
        }
        if y + 1 < height {
            visit(i + width);
        }
    }
    inside
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn downsampling_averages_blocks_and_skips_missing_depth() {
        // 3×2 image, factor 2: blocks [0..2)×[0..2) and the partial column 2.
        let rgb: Vec<u8> = (0..6).flat_map(|i| [i * 10, 0, 255]).collect();
        let depth = [1.0, f32::NAN, 2.0, 3.0, -1.0, 0.0];
        let c = Coarse::build(&rgb, Some(&depth), 3, 2, 2);
        assert_eq!((c.width, c.height), (2, 1));
        assert_eq!(c.colour[0], [(0.0 + 10.0 + 30.0 + 40.0) / 4.0, 0.0, 255.0]);
        assert_eq!(c.colour[1], [(20.0 + 50.0) / 2.0, 0.0, 255.0]);
        assert_eq!(c.depth_near[0], 1.0);
        assert_eq!(c.depth_near[1], 2.0);
        // Steps only between two readings: 1 m over 3 m (down the first column) is the one.
        assert_eq!(c.jump_across, vec![0.0, 0.0]);
        assert_eq!(c.jump_along, vec![2.0, 0.0]);
        assert_eq!(work_factor(640, 480, 20_000), 4);
        assert_eq!(work_factor(1, 1, 64), 1);
    }

    #[test]
    fn flood_follows_four_connectivity() {
        // Two diagonal pixels are not connected.
        let allowed = [true, false, false, true];
        assert_eq!(flood(&allowed, 2, 2, &[0]), vec![true, false, false, false]);
        let allowed = [true, true, false, true];
        assert_eq!(flood(&allowed, 2, 2, &[0]), vec![true, true, false, true]);
    }
}
