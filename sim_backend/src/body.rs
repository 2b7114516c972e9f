//! The infant: a ~6-month-old (about 67 cm, 7.5 kg) lying on its back, head toward +y, made of ellipsoids
//! (head, torso) and capsules (limbs) for the physics, with render-only details a camera and a pose model
//! need to recognise an infant: a face, ears, a neck, mitten hands and shaped feet. The pose varies by seed within comfortable joint ranges. The body never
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

/// What a rendered surface of the body is made of.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Look {
    Skin,
    /// The sleepsuit.
    Suit,
    /// Skin with the face (closed eyes, brows, nostrils, lips) and the hair painted on in the head's frame.
    Face,
}

/// A surface the camera sees but the cloth does not collide with: the face's nose, the ears, the neck,
/// the mitten-shaped hands and the feet. Each belongs to a part (its instance id in the masks) and moves
/// with it.
#[derive(Clone, Debug)]
pub struct Detail {
    pub part: Part,
    pub shape: Shape,
    pub look: Look,
}

/// The seed's colours: skin over the Fitzpatrick range, hair, lips, and the sleepsuit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Colours {
    pub skin: [u8; 3],
    pub hair: [u8; 3],
    /// How densely the hair covers the scalp, 0 (bald) to 1.
    pub hair_cover: f32,
    pub lips: [u8; 3],
    pub suit: [u8; 3],
    pub suit_print: [u8; 3],
    /// Bare feet, or a footed sleepsuit.
    pub bare_feet: bool,
}

#[derive(Clone, Debug)]
pub struct Body {
    /// The collision shapes (one per part), which are also what ground truth measures.
    pub parts: Vec<(Part, Shape)>,
    /// Render-only surfaces (see [`Detail`]).
    pub details: Vec<Detail>,
    pub skeleton: Skeleton,
    pub colours: Colours,
}

/// Rotates the 2-D direction `d` by `deg` degrees.
fn turn(d: [f32; 2], deg: f32) -> [f32; 2] {
    let (s, c) = deg.to_radians().sin_cos();
    [d[0] * c - d[1] * s, d[0] * s + d[1] * c]
}

fn at(p: [f32; 2], dir: [f32; 2], len: f32, z: f32) -> V3 {
    [p[0] + dir[0] * len, p[1] + dir[1] * len, z]
}

/// Ellipsoid axes: the first along the bed direction `d`, the second across it, the third up.
fn flat_axes(d: [f32; 2]) -> [V3; 3] {
    [[d[0], d[1], 0.0], [-d[1], d[0], 0.0], [0.0, 0.0, 1.0]]
}

/// Head radii: across (ear to ear), chin to crown, and front to back (upward, the infant lying on its back).
/// A 6-month-old's head is about 12 × 14 × 12.5 cm, a quarter of its length.
pub const HEAD_RADII: [f32; 3] = [0.06, 0.07, 0.062];

/// Face features in the head's frame (metres; x toward the infant's left, y toward the crown).
pub mod face {
    pub const EYE: [f32; 2] = [0.022, 0.007];
    pub const NOSE: [f32; 2] = [0.0, -0.012];
    pub const MOUTH: [f32; 2] = [0.0, -0.035];
    /// The ear's centre: x from the head's centre, and its height above the head's centre.
    pub const EAR_X: f32 = 0.06;
    pub const EAR_Z: f32 = 0.006;
}

/// A head-frame point (x across, y toward the crown, z above the head's centre) in the world.
fn head_point(center: V3, [ax, ay, _]: [V3; 3], x: f32, y: f32, z: f32) -> V3 {
    [
        center[0] + ax[0] * x + ay[0] * y,
        center[1] + ax[1] * x + ay[1] * y,
        center[2] + z,
    ]
}

/// The height above the head's centre of its surface at head-frame (x, y).
fn head_surface(x: f32, y: f32) -> f32 {
    let [rx, ry, rz] = HEAD_RADII;
    rz * (1.0 - (x / rx).powi(2) - (y / ry).powi(2)).max(0.0).sqrt()
}

/// Skin colours along the Fitzpatrick scale, types I to VI (sRGB, roughly as photographed).
const FITZPATRICK: [[f32; 3]; 6] = [
    [246.0, 224.0, 208.0],
    [234.0, 197.0, 170.0],
    [212.0, 164.0, 128.0],
    [174.0, 122.0, 86.0],
    [124.0, 83.0, 56.0],
    [82.0, 55.0, 40.0],
];

/// Hair from platinum to black.
const HAIR: [[f32; 3]; 5] = [
    [222.0, 198.0, 150.0],
    [176.0, 132.0, 78.0],
    [118.0, 78.0, 45.0],
    [62.0, 42.0, 28.0],
    [28.0, 22.0, 19.0],
];

/// Linear interpolation along a colour scale at `t` in 0..len−1.
fn along(scale: &[[f32; 3]], t: f32) -> [f32; 3] {
    let t = t.clamp(0.0, (scale.len() - 1) as f32);
    let k = (t.floor() as usize).min(scale.len() - 2);
    let f = t - k as f32;
    [0, 1, 2].map(|c| scale[k][c] + (scale[k + 1][c] - scale[k][c]) * f)
}

fn to_u8(c: [f32; 3]) -> [u8; 3] {
    c.map(|x| x.round().clamp(0.0, 255.0) as u8)
}

impl Colours {
    fn draw(rng: &mut impl Rng) -> Colours {
        // Continuous over types I–VI, with a little warmth or pinkness of its own.
        let tone = rng.random_range(0.0..5.0f32);
        let warm = rng.random_range(-0.04..0.04f32);
        let base = along(&FITZPATRICK, tone);
        let skin = [base[0] * (1.0 + warm), base[1], base[2] * (1.0 - warm)];
        // Darker skin mostly goes with darker hair.
        let hair_t = (tone * 0.8 + rng.random_range(-1.2..1.5f32)).clamp(0.0, 4.0);
        let hair = along(&HAIR, hair_t);
        let lips = [skin[0] * 0.88, skin[1] * 0.62, skin[2] * 0.64];
        let hue = rng.random_range(0.0..1.0f32);
        let suit = crate::render::hsv(
            hue,
            rng.random_range(0.05..0.6),
            rng.random_range(0.55..0.97),
        );
        let print = if rng.random_bool(0.3) {
            // White or cream prints on a coloured suit.
            crate::render::hsv(hue, 0.05, 0.97)
        } else {
            crate::render::hsv(
                hue + rng.random_range(0.25..0.75),
                rng.random_range(0.3..0.8),
                rng.random_range(0.35..0.9),
            )
        };
        Colours {
            skin: to_u8(skin),
            hair: to_u8(hair),
            hair_cover: rng.random_range(0.35..1.0),
            lips: to_u8(lips),
            suit: to_u8(suit.map(|x| x * 255.0)),
            suit_print: to_u8(print.map(|x| x * 255.0)),
            bare_feet: rng.random_bool(0.5),
        }
    }
}

impl Body {
    /// The body for `seed`, centred on x = 0 with the crown of the head near y = +0.36 m.
    pub fn new(seed: u64) -> Body {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed ^ 0xB0D1);
        let mut j = |lo: f32, hi: f32| rng.random_range(lo..hi);
        let head_c = [j(-0.01, 0.01), 0.29, HEAD_RADII[2]];
        let head_tilt = j(-12.0, 12.0);
        let torso_c = [0.0, 0.08, 0.056];
        let head_axes = flat_axes(turn([1.0, 0.0], head_tilt));
        let mut parts = vec![
            (
                Part::Head,
                Shape::Ellipsoid {
                    center: head_c,
                    radii: HEAD_RADII,
                    axes: head_axes,
                },
            ),
            (
                Part::Torso,
                Shape::Ellipsoid {
                    center: torso_c,
                    radii: [0.088, 0.145, 0.056],
                    axes: flat_axes([1.0, 0.0]),
                },
            ),
        ];
        let in_head = |x: f32, y: f32, z: f32| head_point(head_c, head_axes, x, y, z);
        let mut details = Vec::new();
        // The nose: a small bump on the face, so it shades as well as being painted.
        let nose_z = head_surface(face::NOSE[0], face::NOSE[1]) - 0.003;
        details.push(Detail {
            part: Part::Head,
            shape: Shape::Ellipsoid {
                center: in_head(face::NOSE[0], face::NOSE[1], nose_z),
                radii: [0.0105, 0.012, 0.0085],
                axes: head_axes,
            },
            look: Look::Face,
        });
        // Ears on the sides of the head, standing out a little, their flat side facing outward.
        for sign in [1.0f32, -1.0] {
            let [ax, ay, _] = head_axes;
            let out = [ax[0] * sign, ax[1] * sign, 0.2];
            let out = scale(out, 1.0 / norm(out));
            details.push(Detail {
                part: Part::Head,
                shape: Shape::Ellipsoid {
                    center: in_head(sign * face::EAR_X, -0.002, face::EAR_Z),
                    radii: [0.0075, 0.021, 0.015],
                    axes: [out, ay, cross(out, ay)],
                },
                look: Look::Skin,
            });
        }
        // A short neck between the chin and the sleepsuit's collar.
        details.push(Detail {
            part: Part::Head,
            shape: Shape::Capsule {
                a: [head_c[0] * 0.5, 0.205, 0.038],
                b: [head_c[0], 0.24, 0.04],
                radius: 0.032,
            },
            look: Look::Skin,
        });
        let mut points: Vec<(usize, V3)> = Vec::new();
        // Face points where the face is drawn (the infant looks up): nose tip, eyes, ears.
        points.push((
            0,
            in_head(face::NOSE[0], face::NOSE[1] - 0.002, nose_z + 0.0085),
        ));
        let eye_z = head_surface(face::EYE[0], face::EYE[1]);
        points.push((1, in_head(face::EYE[0], face::EYE[1], eye_z)));
        points.push((2, in_head(-face::EYE[0], face::EYE[1], eye_z)));
        points.push((3, in_head(face::EAR_X + 0.003, -0.002, face::EAR_Z + 0.012)));
        points.push((
            4,
            in_head(-face::EAR_X - 0.003, -0.002, face::EAR_Z + 0.012),
        ));
        // COCO "left" is the infant's left, which lies at +x here; the infant faces the camera, so its left
        // appears on the image's right.
        let colours = Colours::draw(&mut rng);
        let mut j = |lo: f32, hi: f32| rng.random_range(lo..hi);
        let foot_look = if colours.bare_feet {
            Look::Skin
        } else {
            Look::Suit
        };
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
            // The hand as seen: a flat mitten (a loose fist, palm down) with the thumb toward the body.
            let palm = at([hand_c[0], hand_c[1]], fore_dir, 0.006, 0.017);
            details.push(Detail {
                part: hand,
                shape: Shape::Ellipsoid {
                    center: palm,
                    radii: [0.026, 0.019, 0.012],
                    axes: flat_axes(fore_dir),
                },
                look: Look::Skin,
            });
            let thumb_dir = turn(fore_dir, -sign * 35.0);
            let medial = turn(fore_dir, -sign * 90.0);
            details.push(Detail {
                part: hand,
                shape: Shape::Ellipsoid {
                    center: add(
                        at([palm[0], palm[1]], medial, 0.016, 0.018),
                        [fore_dir[0] * -0.004, fore_dir[1] * -0.004, 0.0],
                    ),
                    radii: [0.012, 0.0068, 0.0075],
                    axes: flat_axes(thumb_dir),
                },
                look: Look::Skin,
            });
            points.push((5 + side, [shoulder[0], shoulder[1], 0.05]));
            points.push((7 + side, add(elbow, [0.0, 0.0, 0.019])));
            points.push((9 + side, add(wrist, [0.0, 0.0, 0.017])));
            // Leg: from the hip, down and out; knees bent a little outward (a relaxed "frog" pose).
            let hip = [sign * 0.045, -0.055];
            let leg_dir = turn([0.0, -1.0], sign * j(5.0, 25.0));
            let knee = at(hip, leg_dir, 0.12, 0.035);
            let shin_dir = turn(leg_dir, -sign * j(-5.0, 20.0));
            let ankle = at([knee[0], knee[1]], shin_dir, 0.105, 0.028);
            let foot_dir = turn(shin_dir, sign * 10.0);
            let toe = at([ankle[0], ankle[1]], foot_dir, 0.06, 0.03);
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
            // The foot as seen: a rounded heel behind the ankle and a broader, flatter forefoot to the toes.
            details.push(Detail {
                part: foot,
                shape: Shape::Ellipsoid {
                    center: at([ankle[0], ankle[1]], foot_dir, -0.004, 0.024),
                    radii: [0.02, 0.018, 0.017],
                    axes: flat_axes(foot_dir),
                },
                look: foot_look,
            });
            details.push(Detail {
                part: foot,
                shape: Shape::Ellipsoid {
                    center: at([ankle[0], ankle[1]], foot_dir, 0.037, 0.026),
                    radii: [0.036, 0.023, 0.0145],
                    axes: flat_axes(foot_dir),
                },
                look: foot_look,
            });
            points.push((11 + side, [hip[0], hip[1], 0.06]));
            points.push((13 + side, add(knee, [0.0, 0.0, 0.03])));
            points.push((15 + side, add(ankle, [0.0, 0.0, 0.024])));
            // Foot: big toe, small toe, heel (left 17-19, right 20-22).
            let base = if side == 0 { 17 } else { 20 };
            let across = [shin_dir[1] * sign, -shin_dir[0] * sign];
            points.push((
                base,
                add(toe, [across[0] * -0.008, across[1] * -0.008, 0.01]),
            ));
            points.push((
                base + 1,
                add(toe, [across[0] * 0.012, across[1] * 0.012, 0.008]),
            ));
            points.push((
                base + 2,
                add(ankle, [-foot_dir[0] * 0.022, -foot_dir[1] * 0.022, 0.01]),
            ));
        }
        points.sort_by_key(|(k, _)| *k);
        Body {
            parts,
            details,
            skeleton: Skeleton { points },
            colours,
        }
    }

    /// The head's centre and axes (x toward the infant's left, y toward the crown, z up): the frame the
    /// face is drawn in.
    pub fn head_frame(&self) -> (V3, [V3; 3]) {
        match self.shape(Part::Head) {
            Shape::Ellipsoid { center, axes, .. } => (*center, *axes),
            Shape::Capsule { a, .. } => (*a, [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
        }
    }

    /// A point on the face's surface at head-frame (x, y) (see [`face`]): the nose's is `face::NOSE`.
    pub fn face_point(&self, [x, y]: [f32; 2]) -> V3 {
        let (c, axes) = self.head_frame();
        head_point(c, axes, x, y, head_surface(x, y))
    }

    /// What the camera sees: every part's shape, except the hands and feet, which are drawn as their
    /// details, and the details — each with its part and look.
    pub fn surfaces(&self) -> Vec<(Part, &Shape, Look)> {
        let drawn_by_details = |p: Part| {
            matches!(
                p,
                Part::LeftHand | Part::RightHand | Part::LeftFoot | Part::RightFoot
            )
        };
        let mut out: Vec<(Part, &Shape, Look)> = self
            .parts
            .iter()
            .filter(|(p, _)| !drawn_by_details(*p))
            .map(|(p, s)| {
                let look = match p {
                    Part::Head => Look::Face,
                    _ => Look::Suit,
                };
                (*p, s, look)
            })
            .collect();
        out.extend(self.details.iter().map(|d| (d.part, &d.shape, d.look)));
        out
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
        for d in self.details.iter_mut().filter(|d| d.part == part) {
            d.shape = d.shape.translated([0.0, 0.0, dz]);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloth::ClothParams;
    use crate::world::World;

    #[test]
    fn the_face_points_sit_on_the_drawn_face_and_are_seen() {
        let scenario = crate::scenario::load("none").unwrap();
        for seed in [0, 7] {
            let mut world = World::from_scenario(&scenario, seed, ClothParams::default()).unwrap();
            let frame = world.render();
            let kp = crate::truth::keypoints(&world.body, &world.camera, &frame);
            for k in 0..5 {
                let p = &kp.points[k];
                assert_eq!(p.score, 1.0, "seed {seed}: face point {k} hidden");
                let i = p.y as usize * frame.width as usize + p.x as usize;
                assert_eq!(
                    frame.instance[i],
                    Part::Head.instance(),
                    "seed {seed}: face point {k} off the head"
                );
            }
            // The infant faces the camera: its left eye and ear are on the image's right.
            assert!(kp.points[1].x > kp.points[2].x && kp.points[3].x > kp.points[4].x);
        }
    }

    #[test]
    fn the_face_turns_with_the_head() {
        for seed in 0..20 {
            let body = Body::new(seed);
            let (_, axes) = body.head_frame();
            let point = |k: usize| {
                body.skeleton
                    .points
                    .iter()
                    .find(|(i, _)| *i == k)
                    .unwrap()
                    .1
            };
            let eyes = sub(point(1), point(2));
            // Right eye to left eye runs along the head's x axis, whatever the tilt.
            assert!(
                dot(normalize_or(eyes, [0.0; 3]), axes[0]) > 0.999,
                "seed {seed}"
            );
            let ears = sub(point(3), point(4));
            assert!(
                dot(normalize_or(ears, [0.0; 3]), axes[0]) > 0.999,
                "seed {seed}"
            );
        }
    }

    #[test]
    fn skin_tones_span_light_to_dark_and_vary_continuously() {
        let luma =
            |c: [u8; 3]| 0.3 * f32::from(c[0]) + 0.59 * f32::from(c[1]) + 0.11 * f32::from(c[2]);
        let tones: Vec<[u8; 3]> = (0..300).map(|s| Body::new(s).colours.skin).collect();
        let lumas: Vec<f32> = tones.iter().map(|&c| luma(c)).collect();
        let (lo, hi) = lumas
            .iter()
            .fold((f32::MAX, f32::MIN), |(lo, hi), &l| (lo.min(l), hi.max(l)));
        assert!(lo < 80.0 && hi > 200.0, "skin luma {lo}..{hi}");
        let mut distinct = tones.clone();
        distinct.sort();
        distinct.dedup();
        assert!(distinct.len() > 250, "{} distinct tones", distinct.len());
        // Every sixth of the range is drawn (types I–VI, not a few fixed tones).
        for band in 0..6 {
            let (a, b) = (70.0 + 25.0 * band as f32, 95.0 + 25.0 * band as f32);
            assert!(
                lumas.iter().any(|&l| (a..b).contains(&l)),
                "none in {a}..{b}"
            );
        }
    }
}
