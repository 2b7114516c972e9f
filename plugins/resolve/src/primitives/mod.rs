//! The paper's interference-resolution primitives (section II.B), from perception only: the camera, the
//! depth image, the keypoints and the masks. Each returns the manipulations (world coordinates) that free
//! the quilt from under one limb.
//!
//! - Upper limb (arm): grasp the quilt on both sides of the arm and drag it downwards — along the body
//!   axis toward the feet — past the arm's lowest visible point, as the paper does.
//! - Lower limb (leg, foot), `pull: auto` (the default): grasp the quilt right in front of the leg and
//!   pull it the way in which the least quilt lies behind the leg, by that much plus a margin. The paper
//!   says "vertically"; what decides it in the simulator is that the leg does not move and holds the
//!   cloth under it by friction, so the interference is gone only once the quilt's trailing edge has slid
//!   out from under the whole shin and foot. The quilt behind the leg is measured in the image for 16
//!   directions (ray-marching from the leg's pixels back across the quilt mask to its edge) and the
//!   shortest wins; headward pulls are penalised (`head_penalty_m`) because the cloth dragged toward the
//!   head ends on the face — measured: with headward pulls favoured, 6 of 15 feet episodes covered the
//!   face. Measured on left_foot/right_foot × 5 seeds: the first `auto` primitive (two grasps) frees the
//!   leg in 9 of 10 episodes; a pull along the leg toward the toes freed 0–2 of 12 (the quilt bunches at
//!   the bed's foot edge before its top edge clears the foot), toward the head 4 of 12. For a leg near
//!   the quilt's side edge `auto` pulls across the leg; for a leg lying along the bed with the quilt's
//!   lower edge close, along it. `toes`, `head` and `outward` keep the fixed directions for comparison.
//!   No `auto` pull leans toward the head by more than `MAX_HEADWARD`: with both legs planned together
//!   the shortest way was sometimes up past the face, and 3 of 5 both_feet episodes ended with the quilt
//!   on it. Quilt running out of the image counts as going on (its edge is unseen), not as ending there.
//! - Both legs on the quilt (`lower_limbs_together`): one `auto` pull over the union of their pixels.
//!   One leg at a time pulled the quilt sideways from under the first leg and left it under (or folded
//!   over, unseen) the second: both_feet × 5 seeds freed 1 that way, 3 together (10 seeds: 5).

mod lower;
mod scene;
mod upper;

use crate::geometry::pixel_to_world;
use crate::safety::depth_at;
use nalgebra::Vector2;
use tuck_api::{
    Camera, Context, DepthImage, Interference, Keypoints, Limb, Manifest, Manipulation, Mask,
    NodeError, Target, Ty, Workspace,
};

pub(crate) use lower::*;
pub use lower::{lower_limb, lower_limbs_together};
pub(crate) use scene::*;
pub use scene::{feet_direction, world_move, Scene, View};
pub use upper::upper_limb;

/// Tuning, set from the tree.
#[derive(Clone, Debug, PartialEq)]
pub struct PrimitiveParams {
    /// Grasps lie this far to each side of the limb's axis, metres (limb radius plus a margin).
    pub side_offset_m: f64,
    /// Upper limb: the release lies this far past the arm's lowest point along the body axis.
    pub overshoot_m: f64,
    /// Upper limb: grasps this far back up the arm from its lowest point, so they are beside the forearm
    /// and not past the hand.
    pub grasp_back_m: f64,
    /// Lower limb: the quilt is pulled this far along the leg.
    pub pull_m: f64,
    /// Lower limb: which way along the leg.
    pub pull: LegPull,
    /// Upper limb: gripper altitude while moving, metres.
    pub lift_m: f64,
    /// Lower limb: gripper altitude while moving, metres. Higher than an arm's: a leg presses more cloth
    /// and a high lift peels the quilt out from under it where a low drag only bunches it.
    pub leg_lift_m: f64,
    pub speed_mps: f64,
    pub min_score: f32,
    /// Lower limb, `Auto`: the pull goes this far past the quilt that lies behind the leg, metres.
    pub margin_m: f64,
    /// Lower limb, `Auto`: a pull toward the head counts this much longer per unit of its headward
    /// component, metres (it brings the quilt's top edge toward the face).
    pub head_penalty_m: f64,
    /// Lower limb, `Auto`: a direction whose releases come this close to the face keypoints is not taken
    /// (the safety envelope would refuse it, and the quilt would land on the face).
    pub face_clear_m: f64,
    /// The limb's pixels: its mask within this distance of its keypoints' polyline, metres.
    pub tube_m: f64,
    /// Grasps lie this far inside the quilt mask's edge, pixels (a grasp on the mask's rim may miss the
    /// cloth).
    pub inset_px: i64,
    /// Lower limb, `Auto`: one grasp (in front of the leg's middle) or two.
    pub grasps: usize,
    /// Lower limb, `Auto`, one grasp: the grasp lies this far in front of the leg along the pull, metres.
    pub leg_ahead_m: f64,
    /// Lower limb, `Auto`: a direction whose pull the bed's edge cuts below this, metres, is taken only
    /// when no other is left (a pull of a centimetre or two frees nothing).
    pub min_travel_m: f64,
    /// Upper limb: two drags, one on each side of the arm (the paper's), or one in front of the arm's
    /// lowest point, as long as the quilt behind the arm plus `margin_m`.
    pub arm_grasps: usize,
}

impl Default for PrimitiveParams {
    fn default() -> Self {
        PrimitiveParams {
            side_offset_m: 0.05,
            overshoot_m: 0.25,
            grasp_back_m: 0.03,
            pull_m: 0.3,
            pull: LegPull::Auto,
            lift_m: 0.15,
            leg_lift_m: 0.15,
            speed_mps: 0.3,
            min_score: 0.5,
            margin_m: 0.08,
            head_penalty_m: 0.5,
            face_clear_m: 0.15,
            tube_m: 0.05,
            inset_px: 3,
            grasps: 2,
            leg_ahead_m: 0.05,
            min_travel_m: 0.0,
            arm_grasps: 2,
        }
    }
}

/// The lower-limb pull's direction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LegPull {
    /// The direction in which the least quilt lies behind the leg (see [`lower_limb`]).
    Auto,
    /// Along the leg, past the toes.
    Toes,
    /// Along the leg, toward the head.
    Head,
    /// Across the leg, away from the body's midline.
    Outward,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PrimitiveError {
    #[error("no nose and shoulders seen: the body axis is unknown")]
    NoBodyAxis,
    #[error("no depth reading near pixel ({0:.0}, {1:.0})")]
    NoDepth(f64, f64),
    #[error("no quilt in view to grasp beside the {0:?}")]
    NoQuilt(Limb),
    #[error("the {0:?} has no visible point")]
    NoLimbPoint(Limb),
}

/// The primitive for the limb's class.
pub fn resolve(
    view: &View,
    limb: &Interference,
    p: &PrimitiveParams,
) -> Result<Vec<Manipulation>, PrimitiveError> {
    if limb.limb.is_upper() {
        upper_limb(view, limb, p)
    } else {
        lower_limb(view, limb, p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_scene::{bed, camera, flat_depth, keypoints, quilt};

    /// Head up (+y); only the feet seen, ankles at y −0.36, toes at −0.41, 4 cm inside the bed's foot
    /// edge (y −0.45).
    fn infant() -> Keypoints {
        keypoints(
            23,
            &[
                (0, 0.0, 0.25),
                (5, -0.07, 0.15),
                (6, 0.07, 0.15),
                (15, 0.05, -0.36),
                (16, -0.05, -0.36),
                (17, 0.05, -0.41),
                (20, -0.05, -0.41),
            ],
        )
    }

    fn foot(limb: Limb, kp: &Keypoints) -> Interference {
        let (ankle, toe) = if limb == Limb::LeftLeg {
            (15, 17)
        } else {
            (16, 20)
        };
        let at = |k: usize| kp.seen(k, 0.5).map(|p| [p[0] as f32, p[1] as f32]);
        let (ankle, toe) = (at(ankle).unwrap(), at(toe).unwrap());
        Interference {
            limb,
            envelopment: 1.0,
            points: vec![ankle, toe],
            mask: None,
            lowest: toe,
        }
    }

    /// Both legs' one pull, the feet on a strip of quilt along the bed's foot edge (2 cm inside it) that
    /// runs past the bed's sides: (grasp, release) of its one step.
    fn both_legs_pull(p: &PrimitiveParams) -> (Vector2<f64>, Vector2<f64>) {
        let (cam, depth, kp) = (camera(), flat_depth(), infant());
        let mut quilt_mask = quilt(&[(-0.6, -0.43, 0.6, -0.33)]);
        // The camera sees the feet, not the quilt under them.
        let feet = quilt(&[(0.03, -0.42, 0.07, -0.35), (-0.07, -0.42, -0.03, -0.35)]);
        for (q, f) in quilt_mask.data.iter_mut().zip(&feet.data) {
            *q &= 1 - f;
        }
        let workspace = bed();
        let view = View {
            camera: &cam,
            depth: &depth,
            keypoints: &kp,
            quilt: &quilt_mask,
            infant: &feet,
            workspace: &workspace,
        };
        let (l, r) = (foot(Limb::LeftLeg, &kp), foot(Limb::RightLeg, &kp));
        let plan = lower_limbs_together(&view, &[&l, &r], p).unwrap();
        assert_eq!(plan.len(), 1);
        let point = |t: &Target| match *t {
            Target::World { x, y, .. } => Vector2::new(x, y),
            _ => panic!("not a world target: {t:?}"),
        };
        (point(&plan[0].grasp), point(&plan[0].release))
    }

    fn one_grasp() -> PrimitiveParams {
        PrimitiveParams {
            grasps: 1,
            margin_m: 0.2,
            ..PrimitiveParams::default()
        }
    }

    #[test]
    fn a_pull_the_beds_edge_cuts_to_nothing_is_not_taken_with_min_travel() {
        // Toward the feet the least quilt lies behind the feet, but the bed ends 2 cm past them.
        let (g, r) = both_legs_pull(&one_grasp());
        assert!((r - g).norm() < 0.03, "{g:?} → {r:?}");
        let p = PrimitiveParams {
            min_travel_m: 0.08,
            ..one_grasp()
        };
        let (g, r) = both_legs_pull(&p);
        assert!((r - g).norm() >= 0.08, "{g:?} → {r:?}");
    }

    #[test]
    fn the_grasp_lies_leg_ahead_m_in_front_of_the_legs_and_on_the_bed() {
        let at = |ahead: f64| {
            let p = PrimitiveParams {
                min_travel_m: 0.08,
                leg_ahead_m: ahead,
                ..one_grasp()
            };
            both_legs_pull(&p)
        };
        let (near, r_near) = at(0.05);
        let (far, r_far) = at(0.15);
        let d = (r_near - near).normalize();
        assert!((r_far - far).normalize().dot(&d) > 0.99, "the same way");
        let ahead = (far - near).dot(&d);
        assert!((ahead - 0.1).abs() < 0.02, "{near:?} then {far:?}");
        // Far past the bed's side, the spot is brought back onto it.
        let (edge, _) = at(0.3);
        assert!(
            edge.x.abs() <= 0.43 + 1e-9 && edge.y.abs() <= 0.43 + 1e-9,
            "{edge:?}"
        );
    }
}
