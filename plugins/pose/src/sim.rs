//! `pose.sim`: the simulator's ground-truth keypoints, made as imperfect as a detector: Gaussian pixel noise
//! and random dropout (a dropped keypoint keeps score 0, like a detector's miss).

use rand::{Rng, SeedableRng};
use tuck_api::{Keypoint, Keypoints};

/// Noise and dropout applied to ground truth; deterministic from `seed`.
pub fn perturb(truth: &Keypoints, noise_px: f32, dropout: f32, seed: u64) -> Keypoints {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut gauss = move || -> f32 {
        // Box–Muller from two uniforms in (0, 1].
        let (u1, u2): (f32, f32) = (1.0 - rng.random::<f32>(), rng.random::<f32>());
        (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
    };
    let mut drop_rng = rand::rngs::StdRng::seed_from_u64(seed ^ 0xD20F);
    let points = truth
        .points
        .iter()
        .map(|p| {
            let dropped = drop_rng.random::<f32>() < dropout;
            let (dx, dy) = (gauss() * noise_px, gauss() * noise_px);
            if p.score <= 0.0 || dropped {
                Keypoint {
                    x: p.x,
                    y: p.y,
                    score: 0.0,
                }
            } else {
                Keypoint {
                    x: p.x + dx,
                    y: p.y + dy,
                    score: p.score,
                }
            }
        })
        .collect();
    Keypoints { points }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn truth() -> Keypoints {
        Keypoints {
            points: (0..133)
                .map(|k| Keypoint {
                    x: k as f32,
                    y: 2.0 * k as f32,
                    score: if k < 23 { 1.0 } else { 0.0 },
                })
                .collect(),
        }
    }

    #[test]
    fn no_noise_no_dropout_is_the_truth() {
        assert_eq!(perturb(&truth(), 0.0, 0.0, 1), truth());
    }

    #[test]
    fn noise_has_the_asked_spread_and_dropout_the_asked_rate() {
        let t = Keypoints {
            points: vec![
                Keypoint {
                    x: 100.0,
                    y: 100.0,
                    score: 1.0
                };
                20_000
            ],
        };
        let p = perturb(&t, 3.0, 0.25, 7);
        let kept: Vec<&Keypoint> = p.points.iter().filter(|k| k.score > 0.0).collect();
        let rate = 1.0 - kept.len() as f32 / t.points.len() as f32;
        assert!((rate - 0.25).abs() < 0.02, "dropout {rate}");
        let var = kept.iter().map(|k| (k.x - 100.0).powi(2)).sum::<f32>() / kept.len() as f32;
        assert!((var.sqrt() - 3.0).abs() < 0.1, "σ {}", var.sqrt());
        assert_eq!(perturb(&t, 3.0, 0.25, 7), p, "deterministic from the seed");
    }

    #[test]
    fn missing_points_stay_missing() {
        let p = perturb(&truth(), 2.0, 0.0, 3);
        assert!(p.points[23..].iter().all(|k| k.score == 0.0));
    }
}
