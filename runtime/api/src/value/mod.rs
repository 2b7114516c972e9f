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

mod body;
mod images;
mod world;

pub use body::*;
pub use images::*;
pub use world::*;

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
