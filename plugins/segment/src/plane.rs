//! The support plane (a mattress, a table) found in a depth image, and heights above it.
//!
//! For a pinhole camera a plane's inverse depth is affine in the pixel coordinates, 1/Z = a·u + b·v + c,
//! so the plane is fitted in image space and needs no intrinsics. RANSAC picks the plane with the most
//! readings on it and few behind it: the support is the farthest large surface, which keeps a big flat
//! object lying on it (a quilt 5 mm above a mattress) from being taken for it.

/// Hypotheses tried; drawn from a fixed-seed generator so results are reproducible.
const HYPOTHESES: usize = 200;
/// Readings each hypothesis is scored on (a fixed subsample).
const SCORE_SAMPLES: usize = 1500;
/// The least share of the readings a support plane must carry.
const MIN_SUPPORT_FRACTION: f32 = 0.05;
/// A reading behind a candidate plane counts this much against it (nothing should lie behind a support).
const BEHIND_PENALTY: f32 = 2.0;

/// A plane in inverse depth over pixel coordinates (full-resolution pixels, pixel centres at +0.5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SupportPlane {
    pub a: f64,
    pub b: f64,
    pub c: f64,
}

impl SupportPlane {
    /// Depth of the plane along the optical axis at pixel (u, v); `None` where the plane is behind the camera
    /// or at the horizon.
    pub fn depth_at(&self, u: f32, v: f32) -> Option<f32> {
        let inv = self.a * f64::from(u) + self.b * f64::from(v) + self.c;
        (inv > 1e-9).then(|| (1.0 / inv) as f32)
    }

    /// Height of a reading `depth` at (u, v) above the plane, measured along the optical axis (exact for a
    /// camera looking straight at the plane, slightly more than the normal distance for an oblique one).
    /// `None` for an invalid reading (≤ 0 or not finite).
    pub fn height(&self, u: f32, v: f32, depth: f32) -> Option<f32> {
        if !(depth.is_finite() && depth > 0.0) {
            return None;
        }
        self.depth_at(u, v).map(|plane| plane - depth)
    }
}

/// A depth reading at pixel (u, v).
#[derive(Clone, Copy, Debug)]
pub struct Reading {
    pub u: f32,
    pub v: f32,
    pub depth: f32,
}

struct Lcg(u64);

impl Lcg {
    fn below(&mut self, n: usize) -> usize {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 33) % n as u64) as usize
    }
}

/// Least-squares plane through readings (in inverse depth); `None` when they are (nearly) collinear.
fn fit(readings: &[Reading]) -> Option<SupportPlane> {
    // Normal equations for [u v 1]·[a b c] = 1/Z, coordinates centred for conditioning.
    let n = readings.len() as f64;
    if n < 3.0 {
        return None;
    }
    let (mu, mv) = readings.iter().fold((0.0, 0.0), |(su, sv), r| {
        (su + f64::from(r.u), sv + f64::from(r.v))
    });
    let (mu, mv) = (mu / n, mv / n);
    let mut m = [[0.0f64; 3]; 3];
    let mut rhs = [0.0f64; 3];
    for r in readings {
        let x = [f64::from(r.u) - mu, f64::from(r.v) - mv, 1.0];
        let y = 1.0 / f64::from(r.depth);
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] += x[i] * x[j];
            }
            rhs[i] += x[i] * y;
        }
    }
    let [a, b, c] = solve3(m, rhs)?;
    // Undo the centring: a(u − mu) + b(v − mv) + c.
    Some(SupportPlane {
        a,
        b,
        c: c - a * mu - b * mv,
    })
}

/// Solves a 3×3 system by Cramer's rule; `None` when it is singular.
fn solve3(m: [[f64; 3]; 3], r: [f64; 3]) -> Option<[f64; 3]> {
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(m);
    let scale: f64 = m.iter().flatten().map(|x| x.abs()).fold(0.0, f64::max);
    if !d.is_finite() || d.abs() <= 1e-12 * scale.powi(3) {
        return None;
    }
    let mut out = [0.0; 3];
    for (k, slot) in out.iter_mut().enumerate() {
        let mut mk = m;
        for i in 0..3 {
            mk[i][k] = r[i];
        }
        *slot = det(mk) / d;
    }
    out.iter().all(|x| x.is_finite()).then_some(out)
}

/// Inliers minus the penalty for readings behind the plane.
fn score(plane: &SupportPlane, readings: &[Reading], tolerance: f32) -> f32 {
    let mut s = 0.0;
    for r in readings {
        let Some(h) = plane.height(r.u, r.v, r.depth) else {
            continue;
        };
        if h.abs() <= tolerance {
            s += 1.0;
        } else if h < -tolerance {
            s -= BEHIND_PENALTY;
        }
    }
    s
}

/// The support plane among `readings` (valid depths only), or `None` when no plane carries enough of them.
pub fn find_support_plane(readings: &[Reading], tolerance: f32) -> Option<SupportPlane> {
    if readings.len() < 3 || !(tolerance.is_finite() && tolerance > 0.0) {
        return None;
    }
    let stride = readings.len().div_ceil(SCORE_SAMPLES);
    let subsample: Vec<Reading> = readings.iter().step_by(stride).copied().collect();
    let mut rng = Lcg(0x0005_EED0_FBED);
    let mut best: Option<(f32, SupportPlane)> = None;
    for _ in 0..HYPOTHESES {
        let pick = [0, 1, 2].map(|_| subsample[rng.below(subsample.len())]);
        let area = (pick[1].u - pick[0].u) * (pick[2].v - pick[0].v)
            - (pick[2].u - pick[0].u) * (pick[1].v - pick[0].v);
        // Points too close together give a plane tilted at random by depth quantisation.
        if area.abs() < 100.0 {
            continue;
        }
        let Some(plane) = fit(&pick) else { continue };
        let s = score(&plane, &subsample, tolerance);
        if best.is_none_or(|(b, _)| s > b) {
            best = Some((s, plane));
        }
    }
    let (_, plane) = best?;
    // Refit on all inliers, twice (the first refit can pull in a few more).
    let mut plane = plane;
    for _ in 0..2 {
        let inliers: Vec<Reading> = readings
            .iter()
            .filter(|r| {
                plane
                    .height(r.u, r.v, r.depth)
                    .is_some_and(|h| h.abs() <= tolerance)
            })
            .copied()
            .collect();
        if (inliers.len() as f32) < MIN_SUPPORT_FRACTION * readings.len() as f32 {
            return None;
        }
        plane = fit(&inliers)?;
    }
    Some(plane)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tilted_floor(u: f32, v: f32) -> f32 {
        1.0 / (1.0 / 1.2 + 1e-4 * f64::from(u) as f32 - 5e-5 * v)
    }

    #[test]
    fn the_floor_wins_over_a_larger_sheet_lying_on_it() {
        // 60 % of the view is a sheet 5 mm nearer than the floor, which shows all round it; the floor is
        // still the support.
        let mut readings = Vec::new();
        for y in 0..60 {
            for x in 0..80 {
                let (u, v) = (x as f32 * 4.0 + 2.0, y as f32 * 4.0 + 2.0);
                let floor = tilted_floor(u, v);
                let on_sheet = (10..70).contains(&x) && (6..54).contains(&y);
                let depth = if on_sheet { floor - 0.005 } else { floor };
                readings.push(Reading { u, v, depth });
            }
        }
        let plane = find_support_plane(&readings, 0.002).unwrap();
        let (u, v) = (100.0, 100.0);
        let err = plane.depth_at(u, v).unwrap() - tilted_floor(u, v);
        assert!(err.abs() < 1e-4, "{err} {plane:?}");
        let h = plane.height(u, v, tilted_floor(u, v) - 0.005).unwrap();
        assert!((h - 0.005).abs() < 1e-4, "{h}");
        assert_eq!(plane.height(u, v, f32::NAN), None);
        assert_eq!(plane.height(u, v, 0.0), None);
    }

    #[test]
    fn too_few_or_scattered_readings_give_no_plane() {
        assert!(find_support_plane(&[], 0.003).is_none());
        let mut rng = Lcg(3);
        let scattered: Vec<Reading> = (0..500)
            .map(|i| Reading {
                u: (i % 25) as f32 * 10.0,
                v: (i / 25) as f32 * 10.0,
                depth: 0.5 + rng.below(1000) as f32 * 0.002,
            })
            .collect();
        assert!(find_support_plane(&scattered, 0.001).is_none());
    }
}
