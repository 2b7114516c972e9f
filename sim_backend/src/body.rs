//! The infant: a ~6-month-old (about 67 cm, 7.5 kg) lying on its back, head toward +y, made of ellipsoids
//! (head, torso) and capsules (limbs). The pose varies by seed within comfortable joint ranges. The body never
//! moves; a limb that lies on the quilt is raised onto it and presses it with its weight.

use crate::geometry::Shape;
use crate::math::*;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use tuck_api::Limb;

/// Body parts, in the order masks, coverage and instance ids use (instance id = 2 + index).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Part {
    Head,
    Torso,
    LeftUpperArm,
    LeftForearm,
    LeftHand,
    RightUpperArm,
    RightForearm,
    RightHand,
    LeftThigh,
    LeftShin,
    LeftFoot,
    RightThigh,
    RightShin,
    RightFoot,
}

pub const PARTS: [Part; 14] = [
    Part::Head,
    Part::Torso,
    Part::LeftUpperArm,
    Part::LeftForearm,
    Part::LeftHand,
    Part::RightUpperArm,
    Part::RightForearm,
    Part::RightHand,
    Part::LeftThigh,
    Part::LeftShin,
    Part::LeftFoot,
    Part::RightThigh,
    Part::RightShin,
    Part::RightFoot,
];

impl Part {
    pub fn name(self) -> &'static str {
        match self {
            Part::Head => "head",
            Part::Torso => "torso",
            Part::LeftUpperArm => "left_upper_arm",
            Part::LeftForearm => "left_forearm",
            Part::LeftHand => "left_hand",
            Part::RightUpperArm => "right_upper_arm",
            Part::RightForearm => "right_forearm",
            Part::RightHand => "right_hand",
            Part::LeftThigh => "left_thigh",
            Part::LeftShin => "left_shin",
            Part::LeftFoot => "left_foot",
            Part::RightThigh => "right_thigh",
            Part::RightShin => "right_shin",
            Part::RightFoot => "right_foot",
        }
    }

    pub fn limb(self) -> Option<Limb> {
        match self {
            Part::LeftUpperArm | Part::LeftForearm | Part::LeftHand => Some(Limb::LeftArm),
            Part::RightUpperArm | Part::RightForearm | Part::RightHand => Some(Limb::RightArm),
            Part::LeftThigh | Part::LeftShin | Part::LeftFoot => Some(Limb::LeftLeg),
            Part::RightThigh | Part::RightShin | Part::RightFoot => Some(Limb::RightLeg),
            Part::Head | Part::Torso => None,
        }
    }

    /// The parts of a limb that lie on the quilt when that limb interferes: the forearm and hand of an arm,
    /// the shin and foot of a leg (the paper's "right foot on the quilt").
    pub fn rests_on_quilt_for(self, limb: Limb) -> bool {
        self.limb() == Some(limb)
            && matches!(
                self,
                Part::LeftForearm
                    | Part::LeftHand
                    | Part::RightForearm
                    | Part::RightHand
                    | Part::LeftShin
                    | Part::LeftFoot
                    | Part::RightShin
                    | Part::RightFoot
            )
    }

    /// Mass, kg (infant segment fractions: head ~20%, torso ~45%, each arm ~4.5%, each leg ~13%).
    pub fn mass_kg(self) -> f32 {
        match self {
            Part::Head => 1.5,
            Part::Torso => 3.4,
            Part::LeftUpperArm | Part::RightUpperArm => 0.17,
            Part::LeftForearm | Part::RightForearm => 0.11,
            Part::LeftHand | Part::RightHand => 0.06,
            Part::LeftThigh | Part::RightThigh => 0.55,
            Part::LeftShin | Part::RightShin => 0.3,
            Part::LeftFoot | Part::RightFoot => 0.12,
        }
    }

    /// Weight in the score: each part's share of the body (head excluded: it is meant to stay uncovered).
    /// Roughly its share of the top surface, the torso counted a little heavier because it matters most for
    /// warmth. The weights sum to 1.
    pub fn score_weight(self) -> f32 {
        match self {
            Part::Head => 0.0,
            Part::Torso => 0.44,
            Part::LeftUpperArm | Part::RightUpperArm => 0.05,
            Part::LeftForearm | Part::RightForearm => 0.04,
            Part::LeftHand | Part::RightHand => 0.02,
            Part::LeftThigh | Part::RightThigh => 0.08,
            Part::LeftShin | Part::RightShin => 0.06,
            Part::LeftFoot | Part::RightFoot => 0.03,
        }
    }

    pub fn instance(self) -> u8 {
        2 + PARTS.iter().position(|p| *p == self).unwrap_or(0) as u8
    }
}

/// Named 3-D points of the skeleton (COCO-WholeBody body and foot points) for ground-truth keypoints.
#[derive(Clone, Debug, PartialEq)]
pub struct Skeleton {
    /// COCO-WholeBody index → world point; only the indices the body defines (0..=22).
    pub points: Vec<(usize, V3)>,
}

#[derive(Clone, Debug)]
pub struct Body {
    pub parts: Vec<(Part, Shape)>,
    pub skeleton: Skeleton,
    /// Skin tone and sleepsuit colours, varied by seed.
    pub skin: [u8; 3],
    pub suit: [u8; 3],
    pub suit_print: [u8; 3],
}

/// Rotates the 2-D direction `d` by `deg` degrees.
fn turn(d: [f32; 2], deg: f32) -> [f32; 2] {
    let (s, c) = deg.to_radians().sin_cos();
    [d[0] * c - d[1] * s, d[0] * s + d[1] * c]
}

fn at(p: [f32; 2], dir: [f32; 2], len: f32, z: f32) -> V3 {
    [p[0] + dir[0] * len, p[1] + dir[1] * len, z]
}

impl Body {
    /// The body for `seed`, centred on x = 0 with the crown of the head near y = +0.34 m.
    pub fn new(seed: u64) -> Body {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed ^ 0xB0D1);
        let mut j = |lo: f32, hi: f32| rng.random_range(lo..hi);
        let head_c = [j(-0.01, 0.01), 0.27, 0.062];
        let head_tilt = j(-12.0, 12.0);
        let torso_c = [0.0, 0.08, 0.056];
        let axes = |deg: f32| {
            let d = turn([1.0, 0.0], deg);
            [[d[0], d[1], 0.0], [-d[1], d[0], 0.0], [0.0, 0.0, 1.0]]
        };
        let mut parts = vec![
            (
                Part::Head,
                Shape::Ellipsoid {
                    center: head_c,
                    radii: [0.062, 0.072, 0.062],
                    axes: axes(head_tilt),
                },
            ),
            (
                Part::Torso,
                Shape::Ellipsoid {
                    center: torso_c,
                    radii: [0.088, 0.145, 0.056],
                    axes: axes(0.0),
                },
            ),
        ];
        let mut points: Vec<(usize, V3)> = Vec::new();
        // Face points on the upper surface of the head (the infant looks up).
        let face = |dx: f32, dy: f32, dz: f32| [head_c[0] + dx, head_c[1] + dy, head_c[2] + dz];
        points.push((0, face(0.0, -0.012, 0.062)));
        points.push((1, face(0.022, 0.008, 0.054)));
        points.push((2, face(-0.022, 0.008, 0.054)));
        points.push((3, face(0.060, 0.0, 0.012)));
        points.push((4, face(-0.060, 0.0, 0.012)));
        // COCO "left" is the infant's left, which lies at +x here (seen from above, head up, the infant's left
        // is on the image's left? No: the infant faces the camera, so its left appears on the image's right).
        for (side, sign) in [(0usize, 1.0f32), (1, -1.0)] {
            let (upper, fore, hand, thigh, shin, foot) = if side == 0 {
                (
                    Part::LeftUpperArm,
                    Part::LeftForearm,
                    Part::LeftHand,
                    Part::LeftThigh,
                    Part::LeftShin,
                    Part::LeftFoot,
                )
            } else {
                (
                    Part::RightUpperArm,
                    Part::RightForearm,
                    Part::RightHand,
                    Part::RightThigh,
                    Part::RightShin,
                    Part::RightFoot,
                )
            };
            let shoulder = [sign * 0.085, 0.17];
            // Arm: from the shoulder, pointing down the body and out by the abduction angle.
            let abduction = j(10.0, 60.0);
            let arm_dir = turn([0.0, -1.0], sign * abduction);
            let elbow = at(shoulder, arm_dir, 0.095, 0.035);
            let fore_dir = turn(arm_dir, -sign * j(-10.0, 50.0));
            let wrist = at([elbow[0], elbow[1]], fore_dir, 0.085, 0.03);
            let hand_c = at([wrist[0], wrist[1]], fore_dir, 0.025, 0.026);
            parts.push((
                upper,
                Shape::Capsule {
                    a: [shoulder[0], shoulder[1], 0.04],
                    b: elbow,
                    radius: 0.022,
                },
            ));
            parts.push((
                fore,
                Shape::Capsule {
                    a: elbow,
                    b: wrist,
                    radius: 0.019,
                },
            ));
            parts.push((
                hand,
                Shape::Capsule {
                    a: hand_c,
                    b: at([hand_c[0], hand_c[1]], fore_dir, 0.012, 0.026),
                    radius: 0.02,
                },
            ));
            points.push((5 + side, [shoulder[0], shoulder[1], 0.05]));
            points.push((7 + side, add(elbow, [0.0, 0.0, 0.019])));
            points.push((9 + side, add(wrist, [0.0, 0.0, 0.017])));
            // Leg: from the hip, down and out; knees bent a little outward (a relaxed "frog" pose).
            let hip = [sign * 0.045, -0.055];
            let leg_dir = turn([0.0, -1.0], sign * j(5.0, 25.0));
            let knee = at(hip, leg_dir, 0.12, 0.035);
            let shin_dir = turn(leg_dir, -sign * j(-5.0, 20.0));
            let ankle = at([knee[0], knee[1]], shin_dir, 0.105, 0.028);
            let toe = at(
                [ankle[0], ankle[1]],
                turn(shin_dir, sign * 10.0),
                0.06,
                0.03,
            );
            parts.push((
                thigh,
                Shape::Capsule {
                    a: [hip[0], hip[1], 0.04],
                    b: knee,
                    radius: 0.03,
                },
            ));
            parts.push((
                shin,
                Shape::Capsule {
                    a: knee,
                    b: ankle,
                    radius: 0.024,
                },
            ));
            parts.push((
                foot,
                Shape::Capsule {
                    a: ankle,
                    b: toe,
                    radius: 0.02,
                },
            ));
            points.push((11 + side, [hip[0], hip[1], 0.06]));
            points.push((13 + side, add(knee, [0.0, 0.0, 0.03])));
            points.push((15 + side, add(ankle, [0.0, 0.0, 0.024])));
            // Foot: big toe, small toe, heel (left 17-19, right 20-22).
            let base = if side == 0 { 17 } else { 20 };
            let across = [shin_dir[1] * sign, -shin_dir[0] * sign];
            points.push((
                base,
                add(toe, [across[0] * -0.008, across[1] * -0.008, 0.02]),
            ));
            points.push((
                base + 1,
                add(toe, [across[0] * 0.012, across[1] * 0.012, 0.018]),
            ));
            points.push((
                base + 2,
                add(ankle, [-shin_dir[0] * 0.012, -shin_dir[1] * 0.012, 0.005]),
            ));
        }
        points.sort_by_key(|(k, _)| *k);
        let tones = [
            [241, 194, 167],
            [224, 172, 138],
            [198, 134, 100],
            [141, 85, 60],
            [255, 214, 190],
        ];
        let suits = [
            [150, 190, 230],
            [240, 200, 210],
            [200, 230, 190],
            [250, 240, 200],
            [220, 220, 220],
        ];
        let skin = tones[rng.random_range(0..tones.len())];
        let suit = suits[rng.random_range(0..suits.len())];
        let suit_print = [suit[0] / 2 + 60, suit[1] / 2 + 40, suit[2] / 2 + 50];
        Body {
            parts,
            skeleton: Skeleton { points },
            skin,
            suit,
            suit_print,
        }
    }

    pub fn shape(&self, part: Part) -> &Shape {
        self.parts
            .iter()
            .find(|(p, _)| *p == part)
            .map(|(_, s)| s)
            .unwrap_or(&self.parts[0].1)
    }

    pub fn shapes(&self) -> Vec<Shape> {
        self.parts.iter().map(|(_, s)| s.clone()).collect()
    }

    /// Raises `part` (and the skeleton points on it) by `dz`.
    pub fn raise(&mut self, part: Part, dz: f32) {
        if let Some((_, s)) = self.parts.iter_mut().find(|(p, _)| *p == part) {
            *s = s.translated([0.0, 0.0, dz]);
        }
        let moved: &[usize] = match part {
            Part::LeftForearm => &[9],
            Part::RightForearm => &[10],
            Part::LeftShin => &[15],
            Part::RightShin => &[16],
            Part::LeftFoot => &[17, 18, 19],
            Part::RightFoot => &[20, 21, 22],
            _ => &[],
        };
        for (k, p) in &mut self.skeleton.points {
            if moved.contains(k) {
                p[2] += dz;
            }
        }
    }
}
