//! The closed set of values that travel on the blackboard, across plugin boundaries, into run logs and over
//! the wire. Every variant owns its data; there is deliberately no `dyn Any`.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;

/// Side of the paper's bed grid: states and desired states are `GRID_SIZE × GRID_SIZE` cells.
pub const GRID_SIZE: usize = 64;
/// Elevation levels per grid cell (0 = no quilt), as in the paper's S^depth.
pub const GRID_LEVELS: u8 = 32;
/// Height of one grid level, metres: one quilt thickness, so a flat layer on the mattress is level 1 and each
/// layer folded on top adds one; level 31 is 15.5 cm, above an infant's chest.
pub const GRID_LEVEL_M: f64 = 0.005;
/// Number of COCO-WholeBody keypoints (body 17, feet 6, face 68, hands 42).
pub const WHOLEBODY_KEYPOINTS: usize = 133;

/// An 8-bit RGB image, row-major, 3 bytes per pixel, origin top-left.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RgbImage {
    pub width: u32,
    pub height: u32,
    pub data: Vec<u8>,
}

/// A depth image in metres along the camera axis, row-major; non-finite or ≤ 0 means no reading.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DepthImage {
    pub width: u32,
    pub height: u32,
    pub data: Vec<f32>,
}

/// A binary mask with an image's size, row-major, one byte per pixel (0 or 1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Mask {
    pub width: u32,
    pub height: u32,
    pub data: Vec<u8>,
}

impl Mask {
    /// Whether a pixel of the mask lies within `r` pixels of image point (x, y) (the pixel holding the
    /// point is the centre).
    pub fn any_within(&self, x: f64, y: f64, r: f64) -> bool {
        self.any_where(x, y, r, |dx, dy| dx * dx + dy * dy <= r * r)
    }

    /// Whether a pixel of the mask at offset (dx, dy) from the pixel holding (x, y), both within `r`,
    /// satisfies `keep` (a zone of another shape inside that square).
    pub fn any_where(&self, x: f64, y: f64, r: f64, keep: impl Fn(f64, f64) -> bool) -> bool {
        if !(x.is_finite() && y.is_finite() && r.is_finite()) {
            return false;
        }
        let (w, h) = (i64::from(self.width), i64::from(self.height));
        let (cx, cy, ri) = (x.floor() as i64, y.floor() as i64, r.max(0.0).ceil() as i64);
        (-ri..=ri).any(|dy| {
            (-ri..=ri).any(|dx| {
                let (px, py) = (cx + dx, cy + dy);
                (0..w).contains(&px)
                    && (0..h).contains(&py)
                    && self.data.get((py * w + px) as usize) == Some(&1)
                    && keep(dx as f64, dy as f64)
            })
        })
    }
}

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

/// The paper's quilt state: `GRID_SIZE × GRID_SIZE` elevation levels 0..GRID_LEVELS, row 0 at the head end.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    pub levels: Vec<u8>,
}

/// A point a manipulation grasps or releases at, in one of the two frames a backend accepts.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Target {
    /// World frame, metres; the mattress top is z = 0.
    World { x: f64, y: f64, z: f64 },
    /// The paper's bed grid, in (fractional) cells: x = column, y = row.
    Grid { x: f64, y: f64 },
}

/// The paper's pick-and-place primitive: grasp, lift, move, lower, release.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manipulation {
    pub grasp: Target,
    pub release: Target,
    /// Altitude of the gripper above the mattress while moving, metres.
    pub lift_m: f64,
    /// Horizontal speed, metres per second.
    pub speed_mps: f64,
}

/// A sequence of manipulations, first one executed first.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    pub steps: Vec<Manipulation>,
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

/// A pinhole camera: intrinsics in pixels and the camera-to-world pose (row-major 4×4, metres).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub world_from_camera: [[f64; 4]; 4],
}

/// Every value a blackboard entry, port literal or parameter can hold.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Value {
    Bool(bool),
    Int(i64),
    Float(f64),
    Text(String),
    Rgb(RgbImage),
    Depth(DepthImage),
    Mask(Mask),
    Keypoints(Keypoints),
    Grid(Grid),
    Manipulation(Manipulation),
    Plan(Plan),
    Interferences(Vec<Interference>),
    Camera(Camera),
    Workspace(Workspace),
    List(Vec<Value>),
    Map(BTreeMap<String, Value>),
}

/// The type of a port or parameter; `Any` accepts every value.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Ty {
    Bool,
    Int,
    Float,
    Text,
    Rgb,
    Depth,
    Mask,
    Keypoints,
    Grid,
    Manipulation,
    Plan,
    Interferences,
    Camera,
    Workspace,
    List,
    Map,
    Any,
}

impl Ty {
    /// Whether a value of type `other` may be stored where `self` is expected.
    /// An `Int` widens to `Float`; `Any` on either side matches.
    pub fn accepts(self, other: Ty) -> bool {
        self == other
            || self == Ty::Any
            || other == Ty::Any
            || (self == Ty::Float && other == Ty::Int)
    }

    /// Whether a tree file can spell a literal of this type.
    pub fn has_literal(self) -> bool {
        matches!(
            self,
            Ty::Bool | Ty::Int | Ty::Float | Ty::Text | Ty::List | Ty::Map | Ty::Any
        )
    }
}

impl fmt::Display for Ty {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self, f)
    }
}

impl Value {
    pub fn ty(&self) -> Ty {
        match self {
            Value::Bool(_) => Ty::Bool,
            Value::Int(_) => Ty::Int,
            Value::Float(_) => Ty::Float,
            Value::Text(_) => Ty::Text,
            Value::Rgb(_) => Ty::Rgb,
            Value::Depth(_) => Ty::Depth,
            Value::Mask(_) => Ty::Mask,
            Value::Keypoints(_) => Ty::Keypoints,
            Value::Grid(_) => Ty::Grid,
            Value::Manipulation(_) => Ty::Manipulation,
            Value::Plan(_) => Ty::Plan,
            Value::Interferences(_) => Ty::Interferences,
            Value::Camera(_) => Ty::Camera,
            Value::Workspace(_) => Ty::Workspace,
            Value::List(_) => Ty::List,
            Value::Map(_) => Ty::Map,
        }
    }

    /// Converts to the port type `ty`, widening an `Int` to a `Float`; `None` when the types don't match.
    pub fn coerce(self, ty: Ty) -> Option<Value> {
        match (self, ty) {
            (Value::Int(i), Ty::Float) => Some(Value::Float(i as f64)),
            (v, t) if t.accepts(v.ty()) => Some(v),
            _ => None,
        }
    }
}

/// Extracts a concrete Rust type from a [`Value`]; the bridge behind typed port and parameter reads.
pub trait FromValue: Sized {
    const TY: Ty;
    fn from_value(value: Value) -> Option<Self>;
}

macro_rules! value_conversions {
    ($($rust:ty => $variant:ident),* $(,)?) => {$(
        impl FromValue for $rust {
            const TY: Ty = Ty::$variant;
            fn from_value(value: Value) -> Option<Self> {
                match value.coerce(Ty::$variant)? {
                    Value::$variant(inner) => Some(inner),
                    _ => None,
                }
            }
        }
        impl From<$rust> for Value {
            fn from(inner: $rust) -> Self {
                Value::$variant(inner)
            }
        }
    )*};
}

value_conversions! {
    bool => Bool,
    i64 => Int,
    f64 => Float,
    String => Text,
    RgbImage => Rgb,
    DepthImage => Depth,
    Mask => Mask,
    Keypoints => Keypoints,
    Grid => Grid,
    Manipulation => Manipulation,
    Plan => Plan,
    Vec<Interference> => Interferences,
    Camera => Camera,
    Workspace => Workspace,
    Vec<Value> => List,
    BTreeMap<String, Value> => Map,
}

impl FromValue for Value {
    const TY: Ty = Ty::Any;
    fn from_value(value: Value) -> Option<Self> {
        Some(value)
    }
}

impl From<&str> for Value {
    fn from(text: &str) -> Self {
        Value::Text(text.to_string())
    }
}

impl From<i32> for Value {
    fn from(i: i32) -> Self {
        Value::Int(i64::from(i))
    }
}

impl Grid {
    /// An empty grid: no quilt anywhere.
    pub fn empty() -> Self {
        Grid {
            levels: vec![0; GRID_SIZE * GRID_SIZE],
        }
    }

    /// Level at (row, column); `None` outside the grid.
    pub fn get(&self, row: usize, col: usize) -> Option<u8> {
        (row < GRID_SIZE && col < GRID_SIZE).then(|| self.levels[row * GRID_SIZE + col])
    }

    /// Whether the grid has the right number of cells and every level is in range.
    pub fn is_well_formed(&self) -> bool {
        self.levels.len() == GRID_SIZE * GRID_SIZE && self.levels.iter().all(|&l| l < GRID_LEVELS)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A full keypoint list, all unseen at (0, 0), but for `(index, x, y, score)`.
    fn keypoints_with(points: &[(usize, f32, f32, f32)]) -> Keypoints {
        let mut kp = Keypoints {
            points: vec![
                Keypoint {
                    x: 0.0,
                    y: 0.0,
                    score: 0.0,
                };
                133
            ],
        };
        for &(k, x, y, score) in points {
            kp.points[k] = Keypoint { x, y, score };
        }
        kp
    }

    /// A 40 × 20 mask with the one pixel (x, y) set.
    fn one_pixel_mask(x: usize, y: usize) -> Mask {
        let mut mask = Mask {
            width: 40,
            height: 20,
            data: vec![0; 800],
        };
        mask.data[y * 40 + x] = 1;
        mask
    }

    #[test]
    fn a_limb_is_hidden_when_none_of_its_keypoints_is_seen() {
        let guess = Keypoint {
            x: 10.0,
            y: 10.0,
            score: 0.2,
        };
        let mut kp = Keypoints {
            points: vec![guess; 133],
        };
        assert!(kp.hides(Limb::LeftLeg, 0.5));
        kp.points[19].score = 0.9; // one toe seen
        assert!(!kp.hides(Limb::LeftLeg, 0.5));
        assert!(kp.hides(Limb::RightLeg, 0.5));
        kp.points[9].x = f32::NAN; // a wrist scored high at no position is not seen
        kp.points[9].score = 0.9;
        assert!(kp.hides(Limb::LeftArm, 0.5));
    }

    #[test]
    fn a_hand_or_foot_is_near_a_mask_within_the_radius_of_a_seen_end_keypoint() {
        let mut kp = Keypoints {
            points: vec![
                Keypoint {
                    x: 5.0,
                    y: 5.0,
                    score: 0.9,
                };
                133
            ],
        };
        // A left-hand keypoint at (20, 10) and one mask pixel at (26, 10): 6 px from it, 21 px from
        // the other keypoints.
        kp.points[100] = Keypoint {
            x: 20.0,
            y: 10.0,
            score: 0.9,
        };
        let mask = one_pixel_mask(26, 10);
        assert!(kp.end_near(Limb::LeftArm, &mask, 6.0, 0.5));
        assert!(!kp.end_near(Limb::LeftArm, &mask, 5.0, 0.5));
        assert!(!kp.end_near(Limb::RightArm, &mask, 6.0, 0.5));
        kp.points[100].score = 0.1; // hidden: only guessed there
        assert!(!kp.end_near(Limb::LeftArm, &mask, 6.0, 0.5));
        assert!(Limb::LeftLeg.end_keypoints().eq([15, 17, 18, 19]));
    }

    #[test]
    fn a_legs_shin_near_the_quilt_counts_only_for_the_shin_check() {
        // Left knee hidden (a guess at (10, 2)), ankle seen at (10, 18): the shin runs down x = 10.
        let kp = keypoints_with(&[(13, 10.0, 2.0, 0.2), (15, 10.0, 18.0, 0.9)]);
        // The quilt's edge at (22, 10): 12 px from the shin's middle, 14.4 px from the ankle.
        let mask = one_pixel_mask(22, 10);
        assert!(kp.shin_near(Limb::LeftLeg, &mask, 12.5));
        assert!(!kp.shin_near(Limb::LeftLeg, &mask, 11.5));
        assert!(!kp.shin_near(Limb::RightLeg, &mask, 12.5));
        assert!(!kp.shin_near(Limb::LeftArm, &mask, 12.5));
        let edge = |shin_px| QuiltEdge {
            quilt: &mask,
            end_px: 10.0,
            shin_px,
        };
        assert!(
            !kp.doubts_freed(Limb::LeftLeg, 0.5, Some(edge(0.0))),
            "shin off"
        );
        assert!(kp.doubts_freed(Limb::LeftLeg, 0.5, Some(edge(12.5))));
    }

    #[test]
    fn an_arm_without_hand_keypoints_has_its_hand_guessed_half_a_forearm_past_the_wrist() {
        // Left elbow hidden (a guess at (10, 10)), wrist seen at (20, 10), no hand keypoint.
        let mut kp = keypoints_with(&[(7, 10.0, 10.0, 0.2), (9, 20.0, 10.0, 0.9)]);
        assert_eq!(kp.hand_guess(Limb::LeftArm, 0.5), Some([25.0, 10.0]));
        assert_eq!(kp.hand_guess(Limb::LeftLeg, 0.5), None);
        // The quilt's edge at (30, 10): 10 px from the wrist, 5 px from the hand.
        let mask = one_pixel_mask(30, 10);
        assert!(kp.end_near(Limb::LeftArm, &mask, 6.0, 0.5));
        // A hand keypoint seen: the hand is where the model says, not guessed.
        kp.points[100] = Keypoint {
            x: 21.0,
            y: 10.0,
            score: 0.9,
        };
        assert_eq!(kp.hand_guess(Limb::LeftArm, 0.5), None);
        assert!(!kp.end_near(Limb::LeftArm, &mask, 6.0, 0.5));
    }

    #[test]
    fn int_widens_to_float_but_not_back() {
        assert_eq!(f64::from_value(Value::Int(3)), Some(3.0));
        assert_eq!(i64::from_value(Value::Float(3.0)), None);
        assert_eq!(String::from_value(Value::Int(1)), None);
    }

    #[test]
    fn workspace_maps_grid_cells_and_back() {
        let w = Workspace {
            center_x: 0.0,
            center_y: 0.0,
            size: 0.64,
        };
        assert_eq!(w.grid_to_world(0.0, 0.0), (-0.315, 0.315));
        let (c, r) = w.world_to_grid(0.1, -0.2);
        let (x, y) = w.grid_to_world(c, r);
        assert!((x - 0.1).abs() < 1e-12 && (y + 0.2).abs() < 1e-12);
    }

    #[test]
    fn any_accepts_everything_and_literal_types_are_the_plain_ones() {
        assert!(Ty::Any.accepts(Ty::Rgb));
        assert!(!Ty::Grid.accepts(Ty::Rgb));
        assert!(Ty::Int.has_literal());
        assert!(!Ty::Camera.has_literal());
    }
}

/// The bed workspace the 64×64 grid covers: a square of `size` metres centred on (`center_x`, `center_y`) in the
/// world's x–y plane. Row 0 is the head end (+y), column 0 the −x side; cells are `size / GRID_SIZE` wide.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Workspace {
    pub center_x: f64,
    pub center_y: f64,
    pub size: f64,
}

impl Workspace {
    pub fn cell(&self) -> f64 {
        self.size / GRID_SIZE as f64
    }

    /// World (x, y) of a (fractional) grid position; integer positions are cell centres.
    pub fn grid_to_world(&self, col: f64, row: f64) -> (f64, f64) {
        let c = self.cell();
        (
            self.center_x - self.size / 2.0 + (col + 0.5) * c,
            self.center_y + self.size / 2.0 - (row + 0.5) * c,
        )
    }

    /// The (fractional) grid position of a world (x, y); the inverse of [`Workspace::grid_to_world`].
    pub fn world_to_grid(&self, x: f64, y: f64) -> (f64, f64) {
        let c = self.cell();
        (
            (x - self.center_x + self.size / 2.0) / c - 0.5,
            (self.center_y + self.size / 2.0 - y) / c - 0.5,
        )
    }
}
