//! The infant as perception sees it: keypoints, limbs, and a limb found lying on the quilt.

use super::*;
use serde::{Deserialize, Serialize};

/// The quilt's edge a resolved limb is checked against ([`Keypoints::doubts_freed`]): the quilt mask, and
/// how near it the hand or foot (`end_px`) or a leg's shin (`shin_px`, 0: not checked) must come.
#[derive(Clone, Copy, Debug)]
pub struct QuiltEdge<'a> {
    pub quilt: &'a Mask,
    pub end_px: f64,
    pub shin_px: f64,
}

/// One 2-D keypoint in image pixels with a detector score in 0..1; a missing point has score 0.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Keypoint {
    pub x: f32,
    pub y: f32,
    pub score: f32,
}

/// Scored keypoints in COCO-WholeBody order (`WHOLEBODY_KEYPOINTS` entries when complete).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Keypoints {
    pub points: Vec<Keypoint>,
}

impl Keypoints {
    /// All `WHOLEBODY_KEYPOINTS` at the origin with score 0: nobody seen, or the start a model fills in.
    pub fn unseen() -> Keypoints {
        Keypoints {
            points: vec![
                Keypoint {
                    x: 0.0,
                    y: 0.0,
                    score: 0.0
                };
                WHOLEBODY_KEYPOINTS
            ],
        }
    }

    /// Keypoint `k` in image pixels when it is scored at least `min_score` and its position is finite.
    pub fn seen(&self, k: usize, min_score: f32) -> Option<[f64; 2]> {
        self.points
            .get(k)
            .filter(|p| p.score >= min_score && p.x.is_finite() && p.y.is_finite())
            .map(|p| [f64::from(p.x), f64::from(p.y)])
    }

    /// Whether none of the limb's keypoints ([`Limb::keypoints`]) is seen at `min_score`: the pose
    /// model only guesses where it is (under the quilt, or out of view).
    pub fn hides(&self, limb: Limb, min_score: f32) -> bool {
        limb.keypoints()
            .iter()
            .all(|&k| self.seen(k, min_score).is_none())
    }

    /// Whether a limb already resolved may still lie on the quilt unseen: its keypoints hide it, or (with
    /// `quilt_edge`) its hand or foot, or a leg's shin, lies that close to the quilt's edge.
    pub fn doubts_freed(&self, limb: Limb, min_score: f32, quilt_edge: Option<QuiltEdge>) -> bool {
        self.hides(limb, min_score)
            || quilt_edge.is_some_and(|e| {
                self.end_near(limb, e.quilt, e.end_px, min_score)
                    || (e.shin_px > 0.0 && self.shin_near(limb, e.quilt, e.shin_px))
            })
    }

    /// Whether `mask` has a pixel within `radius_px` of a leg's shin, the line from knee to ankle (at the
    /// model's guesses when hidden): a pull can leave the quilt's edge under the shin, away from the foot.
    /// Always false for arms.
    pub fn shin_near(&self, limb: Limb, mask: &Mask, radius_px: f64) -> bool {
        if limb.is_upper() {
            return false;
        }
        let (knee, ankle) = limb.middle_and_end();
        let (Some(k), Some(a)) = (
            self.seen(knee, f32::MIN_POSITIVE),
            self.seen(ankle, f32::MIN_POSITIVE),
        ) else {
            return false;
        };
        (0..=8).any(|i| {
            let t = f64::from(i) / 8.0;
            mask.any_within(
                k[0] + (a[0] - k[0]) * t,
                k[1] + (a[1] - k[1]) * t,
                radius_px,
            )
        })
    }

    /// Whether `mask` has a pixel within `radius_px` of a seen keypoint of the limb's hand or foot
    /// ([`Limb::end_keypoints`]): after a resolution, the quilt's edge still at the hand or foot.
    /// An arm with no hand keypoint seen counts its hand's guessed centre too ([`Self::hand_guess`]).
    pub fn end_near(&self, limb: Limb, mask: &Mask, radius_px: f64, min_score: f32) -> bool {
        limb.end_keypoints()
            .filter_map(|k| self.seen(k, min_score))
            .chain(self.hand_guess(limb, min_score))
            .any(|[x, y]| mask.any_within(x, y, radius_px))
    }

    /// Where an arm's hand lies when the wrist is seen but none of the hand's own keypoints is: half a
    /// forearm beyond the wrist, along the forearm (the elbow at the model's guess when hidden). A
    /// quilt edge left under the fingers lies a hand's length from the wrist, farther than the edge
    /// radius reaches. `None` for legs, and when the hand is seen or the wrist or elbow is not.
    pub fn hand_guess(&self, limb: Limb, min_score: f32) -> Option<[f64; 2]> {
        if !limb.is_upper() {
            return None;
        }
        let (elbow, wrist) = limb.middle_and_end();
        let hand_seen = limb
            .end_keypoints()
            .skip(1)
            .any(|k| self.seen(k, min_score).is_some());
        if hand_seen {
            return None;
        }
        let w = self.seen(wrist, min_score)?;
        let e = self.seen(elbow, f32::MIN_POSITIVE)?;
        Some([w[0] + 0.5 * (w[0] - e[0]), w[1] + 0.5 * (w[1] - e[1])])
    }
}

/// Which limb interferes with the quilt (lies on top of it).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Limb {
    LeftArm,
    RightArm,
    LeftLeg,
    RightLeg,
}

impl Limb {
    /// Arms are resolved with the paper's upper-limb primitive, legs with the lower-limb one.
    pub fn is_upper(self) -> bool {
        matches!(self, Limb::LeftArm | Limb::RightArm)
    }

    /// The limb's keypoints (COCO-WholeBody indices) that the interference check looks at: elbow and
    /// wrist, or knee, ankle and toes.
    pub fn keypoints(self) -> &'static [usize] {
        match self {
            Limb::LeftArm => &[7, 9],
            Limb::RightArm => &[8, 10],
            Limb::LeftLeg => &[13, 15, 17, 18, 19],
            Limb::RightLeg => &[14, 16, 20, 21, 22],
        }
    }

    /// The limb's middle joint and the joint after it: elbow and wrist, or knee and ankle.
    pub fn middle_and_end(self) -> (usize, usize) {
        match self {
            Limb::LeftArm => (7, 9),
            Limb::RightArm => (8, 10),
            Limb::LeftLeg => (13, 15),
            Limb::RightLeg => (14, 16),
        }
    }

    /// The hand's or foot's keypoints: the wrist and the hand's 21 (COCO-WholeBody 91–111 left,
    /// 112–132 right), or the ankle, toes and heel.
    pub fn end_keypoints(self) -> impl Iterator<Item = usize> {
        let (joint, range) = match self {
            Limb::LeftArm => (9, 91..112),
            Limb::RightArm => (10, 112..133),
            Limb::LeftLeg => (15, 17..20),
            Limb::RightLeg => (16, 20..23),
        };
        std::iter::once(joint).chain(range)
    }
}

/// One detected interference: a limb lying on the quilt.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Interference {
    pub limb: Limb,
    /// How much of the limb's hull the quilt's hull encloses, 0..1.
    pub envelopment: f32,
    /// Image pixels of the limb's keypoints that led to the detection.
    pub points: Vec<[f32; 2]>,
    /// The interference mask, when a segmenter produced one.
    pub mask: Option<Mask>,
    /// The limb's visible point farthest toward the feet, image pixels: the upper-limb primitive drags the
    /// quilt past it.
    pub lowest: [f32; 2],
}
