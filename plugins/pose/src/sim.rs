//! `pose.sim`: the simulator's ground-truth keypoints, made as imperfect as a detector, so fast ablations can
//! stand in for a real pose model. Four errors, each a `DetectPose` parameter:
//!
//! - visible joints move by Gaussian noise of `noise_px` (a detector localises what it sees well);
//! - hidden joints (under the quilt; the truth scores them 0.2) move by `hidden_noise_px`: a detector's
//!   position for a joint it cannot see is a guess, far worse than a visible one's;
//! - each keypoint is missed (score 0) with probability `dropout`;
//! - with probability `swap_rate` per frame, left and right are exchanged over the whole body (a detector
//!   that takes the infant's front for its back).
//!
//! All four at 0 is the perfect oracle, kept for ablations only.

use rand::{Rng, SeedableRng};
use tuck_api::{Keypoint, Keypoints, WHOLEBODY_KEYPOINTS};

/// Truth scores at or above this are joints the camera sees; the simulator gives 1.0 (seen) or 0.2 (hidden).
pub const VISIBLE_SCORE: f32 = 0.5;

/// pose.sim's error model. The defaults ([`DEFAULT_NOISE_PX`] …) are calibrated against pose.blazepose's
/// errors on the same renders (`tuck perceive`'s `pose_error_px` and `lr_swaps`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimErrors {
    /// Standard deviation, pixels per axis, of a visible joint's error.
    pub noise_px: f32,
    /// Standard deviation, pixels per axis, of a hidden joint's error.
    pub hidden_noise_px: f32,
    /// Probability that a keypoint is missed.
    pub dropout: f32,
    /// Probability per frame that left and right are exchanged.
    pub swap_rate: f32,
}

impl SimErrors {
    /// No error at all: the ground truth itself.
    pub const ORACLE: SimErrors = SimErrors {
        noise_px: 0.0,
        hidden_noise_px: 0.0,
        dropout: 0.0,
        swap_rate: 0.0,
    };
}

/// The defaults, as DetectPose declares them: pose.blazepose's errors on the simulator's renders, measured
/// on tuning seeds 0–15 of all nine scenarios (docs/experiments/2026-12-22-pose-sim-calibration.md). A
/// visible joint's median error is 7.5 px and a hidden one's 37.7 px, so σ = median / 1.177 (the median of
/// a 2-D Gaussian's distance); BlazePose's tail is heavier than a Gaussian's (p95 46 px and 112 px against
/// 16 and 78 here). It misses no body point but the two small toes its 33 landmarks lack (dropout 0), and
/// swapped left and right in 1 of 288 first frames on seeds 0–31.
pub const DEFAULT_NOISE_PX: f64 = 6.4;
pub const DEFAULT_HIDDEN_NOISE_PX: f64 = 32.0;
pub const DEFAULT_DROPOUT: f64 = 0.0;
pub const DEFAULT_SWAP_RATE: f64 = 0.003;

impl Default for SimErrors {
    fn default() -> Self {
        SimErrors {
            noise_px: DEFAULT_NOISE_PX as f32,
            hidden_noise_px: DEFAULT_HIDDEN_NOISE_PX as f32,
            dropout: DEFAULT_DROPOUT as f32,
            swap_rate: DEFAULT_SWAP_RATE as f32,
        }
    }
}

/// The index each COCO-WholeBody keypoint takes when left and right are exchanged (itself on the midline).
pub fn mirror_index(k: usize) -> usize {
    // Body 0..17: nose, then left/right pairs (eyes, ears, shoulders, elbows, wrists, hips, knees, ankles).
    // Feet 17..23: left big toe, small toe, heel, then the right ones. Face 23..91: the 68-point layout.
    // Hands: left 91..112, right 112..133.
    const FACE: [usize; 68] = [
        16, 15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0, // jaw
        26, 25, 24, 23, 22, 21, 20, 19, 18, 17, // brows
        27, 28, 29, 30, // nose bridge
        35, 34, 33, 32, 31, // nostrils
        45, 44, 43, 42, 47, 46, 39, 38, 37, 36, 41, 40, // eyes
        54, 53, 52, 51, 50, 49, 48, 59, 58, 57, 56, 55, // outer lip
        64, 63, 62, 61, 60, 67, 66, 65, // inner lip
    ];
    match k {
        0 => 0,
        1..=16 => {
            if k % 2 == 1 {
                k + 1
            } else {
                k - 1
            }
        }
        17..=19 => k + 3,
        20..=22 => k - 3,
        23..=90 => 23 + FACE[k - 23],
        91..=111 => k + 21,
        112..=132 => k - 21,
        other => other,
    }
}

/// `truth` with left and right exchanged; keypoints past the 133 COCO-WholeBody ones stay.
pub fn swap_left_right(truth: &Keypoints) -> Keypoints {
    let n = truth.points.len();
    let points = (0..n)
        .map(|k| {
            let m = mirror_index(k);
            let from = if k < WHOLEBODY_KEYPOINTS && m < n {
                m
            } else {
                k
            };
            truth.points[from]
        })
        .collect();
    Keypoints { points }
}

/// The error model applied to ground truth; deterministic from `seed`.
pub fn perturb_with(truth: &Keypoints, errors: &SimErrors, seed: u64) -> Keypoints {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut gauss = move || -> f32 {
        // Box–Muller from two uniforms in (0, 1].
        let (u1, u2): (f32, f32) = (1.0 - rng.random::<f32>(), rng.random::<f32>());
        (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
    };
    // Dropout and swap draw from their own streams, so changing the noise leaves which points drop alone.
    let mut drop_rng = rand::rngs::StdRng::seed_from_u64(seed ^ 0xD20F);
    let mut swap_rng = rand::rngs::StdRng::seed_from_u64(seed ^ 0x5A4B);
    let swapped = swap_rng.random::<f32>() < errors.swap_rate;
    let source = if swapped {
        swap_left_right(truth)
    } else {
        truth.clone()
    };
    let points = source
        .points
        .iter()
        .map(|p| {
            let dropped = drop_rng.random::<f32>() < errors.dropout;
            let sigma = if p.score >= VISIBLE_SCORE {
                errors.noise_px
            } else {
                errors.hidden_noise_px
            };
            let (dx, dy) = (gauss() * sigma, gauss() * sigma);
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

/// One noise level for every joint, no swaps (the error model before hidden joints were told apart).
pub fn perturb(truth: &Keypoints, noise_px: f32, dropout: f32, seed: u64) -> Keypoints {
    let errors = SimErrors {
        noise_px,
        hidden_noise_px: noise_px,
        dropout,
        swap_rate: 0.0,
    };
    perturb_with(truth, &errors, seed)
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
        assert_eq!(perturb_with(&truth(), &SimErrors::ORACLE, 1), truth());
    }

    #[test]
    fn the_defaults_are_not_the_oracle() {
        assert_ne!(SimErrors::default(), SimErrors::ORACLE);
        assert!(SimErrors::default().hidden_noise_px > SimErrors::default().noise_px);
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

    /// Seeds 0..400 (fixed): visible joints spread by `noise_px`, hidden ones by `hidden_noise_px`, each
    /// within 5%, and the swap rate within 0.05 of the asked 0.3 (binomial σ ≈ 0.023 over 400 frames).
    #[test]
    fn hidden_joints_spread_wider_than_visible_ones_and_swaps_come_at_the_asked_rate() {
        // Left side visible, right side hidden, every joint at a distinct spot so a swap is visible.
        let t = Keypoints {
            points: (0..133)
                .map(|k| Keypoint {
                    x: 1000.0 * k as f32,
                    y: 0.0,
                    score: if k % 2 == 0 { 1.0 } else { 0.2 },
                })
                .collect(),
        };
        let errors = SimErrors {
            noise_px: 3.0,
            hidden_noise_px: 25.0,
            dropout: 0.0,
            swap_rate: 0.3,
        };
        let (mut visible, mut hidden, mut swaps) = (Vec::new(), Vec::new(), 0);
        let frames = 400;
        for seed in 0..frames {
            let p = perturb_with(&t, &errors, seed);
            // Swapped when the left wrist (9) sits nearer the right wrist's (10) true place.
            let swapped =
                (p.points[9].x - t.points[10].x).abs() < (p.points[9].x - t.points[9].x).abs();
            let reference = if swapped {
                swaps += 1;
                swap_left_right(&t)
            } else {
                t.clone()
            };
            for (q, r) in p.points.iter().zip(&reference.points) {
                let e = q.y - r.y;
                if r.score >= VISIBLE_SCORE {
                    visible.push(e);
                } else {
                    hidden.push(e);
                }
            }
        }
        let sd = |v: &[f32]| (v.iter().map(|e| e * e).sum::<f32>() / v.len() as f32).sqrt();
        let (sv, sh) = (sd(&visible), sd(&hidden));
        assert!((sv - 3.0).abs() < 0.15, "visible σ {sv}");
        assert!((sh - 25.0).abs() < 1.25, "hidden σ {sh}");
        let rate = swaps as f32 / frames as f32;
        assert!((rate - 0.3).abs() < 0.05, "swap rate {rate}");
        let none = (0..frames)
            .filter(|&s| {
                let p = perturb_with(
                    &t,
                    &SimErrors {
                        swap_rate: 0.0,
                        ..errors
                    },
                    s,
                );
                (p.points[9].x - t.points[9].x).abs() > 500.0
            })
            .count();
        assert_eq!(none, 0, "swap_rate 0 never swaps");
    }

    #[test]
    fn mirroring_twice_is_the_identity_and_pairs_the_named_joints() {
        for k in 0..133 {
            assert_eq!(mirror_index(mirror_index(k)), k, "{k}");
        }
        // Shoulders, ankles, big toes, the eyes' outer corners, the hands' wrists.
        for (l, r) in [(5, 6), (15, 16), (17, 20), (23 + 36, 23 + 45), (91, 112)] {
            assert_eq!(mirror_index(l), r);
        }
        assert_eq!(mirror_index(0), 0);
        assert_eq!(mirror_index(23 + 30), 23 + 30, "nose tip on the midline");
    }

    #[test]
    fn missing_points_stay_missing() {
        let p = perturb(&truth(), 2.0, 0.0, 3);
        assert!(p.points[23..].iter().all(|k| k.score == 0.0));
    }
}
