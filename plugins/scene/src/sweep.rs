//! Where a dragged quilt can end up: the geometry of the model-free drag rule, in any length unit (the
//! safety envelope works in metres, the planners in grid cells; distances agree because the grid is the
//! world scaled).
//!
//! A pull moves each part of the quilt by some share (0..=1) of the grasp's displacement: the part held
//! moves all the way, a far corner may not move at all. After pulls d₁…dₙ a part that lay at q lies
//! somewhere in q + Z, where Z = {Σ tᵢ·dᵢ : tᵢ ∈ [0, 1]} (a zonotope: a segment for one pull, a
//! parallelogram for two, a hexagon for three). Z also holds every point along the way, so a quilt that
//! clears the face over q + Z clears it at every moment of the plan, however the cloth shares the pulls.
//! Checking each pull alone from the quilt as it lay (too lax after an earlier pull) or the pulls' sum
//! (too lax when an earlier pull moved a part less than it moved the grasp) misses cases Z catches.

/// A convex polygon of the zonotope's vertices, counter-clockwise (a segment is two vertices, a point one).
fn zonotope(pulls: &[[f64; 2]]) -> Vec<[f64; 2]> {
    // Each generator turned into the upper half-plane (a flipped one moves the start by itself), then
    // added in order of angle: the lower chain; subtracted in the same order: the upper chain.
    let mut start = [0.0, 0.0];
    let mut gens: Vec<[f64; 2]> = Vec::new();
    for &[x, y] in pulls {
        if !(x.is_finite() && y.is_finite()) || x * x + y * y < 1e-18 {
            continue;
        }
        if y < 0.0 || (y == 0.0 && x < 0.0) {
            start = [start[0] + x, start[1] + y];
            gens.push([-x, -y]);
        } else {
            gens.push([x, y]);
        }
    }
    gens.sort_by(|a, b| a[1].atan2(a[0]).total_cmp(&b[1].atan2(b[0])));
    let mut vertices = vec![start];
    let mut p = start;
    for g in &gens {
        p = [p[0] + g[0], p[1] + g[1]];
        vertices.push(p);
    }
    for g in &gens[..gens.len().saturating_sub(1)] {
        p = [p[0] - g[0], p[1] - g[1]];
        vertices.push(p);
    }
    vertices
}

fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (ab, ap) = ([b[0] - a[0], b[1] - a[1]], [p[0] - a[0], p[1] - a[1]]);
    let len2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t = if len2 > 0.0 {
        ((ap[0] * ab[0] + ap[1] * ab[1]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (dx, dy) = (ap[0] - t * ab[0], ap[1] - t * ab[1]);
    (dx * dx + dy * dy).sqrt()
}

/// Distance from `p` to the convex polygon (0 inside).
fn polygon_distance(p: [f64; 2], polygon: &[[f64; 2]]) -> f64 {
    let n = polygon.len();
    if n == 1 {
        return segment_distance(p, polygon[0], polygon[0]);
    }
    let edge = |k: usize| (polygon[k], polygon[(k + 1) % n]);
    let cross = |(a, b): ([f64; 2], [f64; 2])| {
        (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
    };
    // Collinear pulls make a flat polygon: only its edges count.
    let area: f64 = (0..n)
        .map(|k| {
            let (a, b) = edge(k);
            a[0] * b[1] - a[1] * b[0]
        })
        .sum();
    if area > 1e-12 && (0..n).all(|k| cross(edge(k)) >= 0.0) {
        return 0.0;
    }
    (0..n)
        .map(|k| {
            let (a, b) = edge(k);
            segment_distance(p, a, b)
        })
        .fold(f64::INFINITY, f64::min)
}

/// The swept region of a plan's pulls.
#[derive(Clone, Debug)]
pub struct Sweep {
    polygon: Vec<[f64; 2]>,
    /// The farthest any part can move: Σ |dᵢ|.
    reach: f64,
}

impl Sweep {
    pub fn new(pulls: &[[f64; 2]]) -> Sweep {
        Sweep {
            polygon: zonotope(pulls),
            reach: pulls
                .iter()
                .map(|d| (d[0] * d[0] + d[1] * d[1]).sqrt())
                .filter(|r| r.is_finite())
                .sum(),
        }
    }

    /// Least distance between a face point and a quilt point moved anywhere in the sweep.
    pub fn clearance(&self, quilt: &[[f64; 2]], face: &[[f64; 2]]) -> f64 {
        let mut best = f64::INFINITY;
        for q in quilt {
            for f in face {
                // The face point seen from the quilt point, against the offsets the quilt point can take.
                let rel = [f[0] - q[0], f[1] - q[1]];
                if (rel[0] * rel[0] + rel[1] * rel[1]).sqrt() - self.reach >= best {
                    continue;
                }
                best = best.min(polygon_distance(rel, &self.polygon));
            }
        }
        best
    }

    /// The drag rule: over the sweep no quilt point comes nearer a face point than `keep_out` — or, for a
    /// part already that near, nearer than it lies now (a pull is not to blame for where the quilt lies,
    /// but it must not make it worse). `None` when the rule holds, else the nearest approach among the
    /// points that break it.
    pub fn breach(&self, quilt: &[[f64; 2]], face: &[[f64; 2]], keep_out: f64) -> Option<f64> {
        let mut worst: Option<f64> = None;
        for q in quilt {
            for f in face {
                let rel = [f[0] - q[0], f[1] - q[1]];
                let now = (rel[0] * rel[0] + rel[1] * rel[1]).sqrt();
                let bound = keep_out.min(now);
                if now - self.reach >= bound {
                    continue;
                }
                let d = polygon_distance(rel, &self.polygon);
                if d < bound - 1e-9 && worst.is_none_or(|w| d < w) {
                    worst = Some(d);
                }
            }
        }
        worst
    }

    pub fn clears(&self, quilt: &[[f64; 2]], face: &[[f64; 2]], keep_out: f64) -> bool {
        self.breach(quilt, face, keep_out).is_none()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Property: the exact clearance equals a brute-force minimum over a fine grid of shares (tᵢ), for
    /// one, two and three pulls; it never exceeds it (the grid only samples Z).
    #[test]
    fn the_clearance_is_the_least_distance_over_every_share_of_every_pull() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        for _ in 0..300 {
            let n = rng.random_range(1..=3);
            let pulls: Vec<[f64; 2]> = (0..n)
                .map(|_| [rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3)])
                .collect();
            let quilt: Vec<[f64; 2]> = (0..5)
                .map(|_| [rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3)])
                .collect();
            let face = vec![[rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3)]];
            let exact = Sweep::new(&pulls).clearance(&quilt, &face);
            let k = 24;
            let mut brute = f64::INFINITY;
            let shares = (0..(k + 1_usize).pow(n as u32)).map(|mut i| {
                (0..n)
                    .map(|_| {
                        let t = (i % (k + 1)) as f64 / k as f64;
                        i /= k + 1;
                        t
                    })
                    .collect::<Vec<_>>()
            });
            for t in shares {
                let off = pulls
                    .iter()
                    .zip(&t)
                    .fold([0.0, 0.0], |a, (d, t)| [a[0] + t * d[0], a[1] + t * d[1]]);
                for q in &quilt {
                    let (dx, dy) = (q[0] + off[0] - face[0][0], q[1] + off[1] - face[0][1]);
                    brute = brute.min((dx * dx + dy * dy).sqrt());
                }
            }
            assert!(exact <= brute + 1e-9, "{pulls:?}: {exact} > {brute}");
            // The grid's spacing bounds how far a sampled share can be from the nearest one.
            let spacing: f64 = pulls.iter().map(|d| d[0].hypot(d[1])).sum::<f64>() / k as f64;
            assert!(brute - exact <= spacing, "{pulls:?}: {exact} vs {brute}");
            let sweep = Sweep::new(&pulls);
            assert!(sweep.clears(&quilt, &face, exact - 1e-9));
            // Nearer than every part lies now: the pulls brought it there, so a keep-out beyond it breaks.
            let now = Sweep::new(&[]).clearance(&quilt, &face);
            if exact < now - 1e-6 {
                let breach = sweep.breach(&quilt, &face, exact + 1e-6);
                assert!(
                    breach.is_some_and(|d| (d - exact).abs() < 1e-9),
                    "{breach:?}"
                );
            }
        }
    }

    #[test]
    fn a_pull_back_after_a_pull_away_is_judged_from_the_parts_the_first_one_left_behind() {
        // The quilt's top edge 20 cm below the face; pull 15 cm away, then 18 cm back toward the face. The
        // sum (3 cm toward) looks safe; a part the first pull did not move ends 2 cm from the face.
        let quilt = [[0.0, 0.0]];
        let face = [[0.0, 0.20]];
        let plan = [[0.0, -0.15], [0.0, 0.18]];
        let sum = Sweep::new(&[[0.0, 0.03]]).clearance(&quilt, &face);
        assert!((sum - 0.17).abs() < 1e-9, "{sum}");
        let both = Sweep::new(&plan).clearance(&quilt, &face);
        assert!((both - 0.02).abs() < 1e-9, "{both}");
        // Two pulls along one line make a flat region: a point beyond its end is not inside it.
        let line = Sweep::new(&[[0.0, 0.05], [0.0, 0.05]]).clearance(&quilt, &face);
        assert!((line - 0.10).abs() < 1e-9, "{line}");
        // A part already inside the keep-out may be pulled away or along, never nearer.
        let near = [[0.0, 0.18]];
        assert!(Sweep::new(&[[0.0, -0.1]]).clears(&near, &face, 0.03));
        assert!(Sweep::new(&[[0.1, 0.0]]).clears(&near, &face, 0.03));
        let toward = Sweep::new(&[[0.0, 0.015]]).breach(&near, &face, 0.03);
        assert!(
            toward.is_some_and(|d| (d - 0.005).abs() < 1e-9),
            "{toward:?}"
        );
        // No pulls: the quilt as it lies.
        assert!((Sweep::new(&[]).clearance(&quilt, &face) - 0.20).abs() < 1e-12);
    }
}
