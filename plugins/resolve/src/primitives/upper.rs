//! The upper-limb primitive: the quilt dragged from under an arm toward the feet, past its lowest point.

use super::*;

/// The upper-limb primitive: two drags, one on each side of the arm, from beside its lower end to past its
/// lowest visible point along the body axis.
pub fn upper_limb(
    view: &View,
    limb: &Interference,
    p: &PrimitiveParams,
) -> Result<Vec<Manipulation>, PrimitiveError> {
    let feet = feet_direction(view, p.min_score)?;
    if p.arm_grasps < 2 {
        // One drag: the two drags beside the arm pull the same cloth, and after the first the second
        // grasp mostly finds no quilt where it was.
        let single = PrimitiveParams {
            grasps: 1,
            leg_lift_m: p.lift_m,
            leg_ahead_m: p.side_offset_m,
            ..p.clone()
        };
        return pull_clear(view, &[limb], &single, &feet, Some(feet));
    }
    let side = Vector2::new(-feet.y, feet.x);
    let lowest = world_of(view, [f64::from(limb.lowest[0]), f64::from(limb.lowest[1])])?;
    let anchor = lowest - feet * p.grasp_back_m;
    let mut out = Vec::new();
    for sign in [-1.0, 1.0] {
        let spot = anchor + side * (sign * p.side_offset_m);
        let grasp = quilt_near(view, spot, &[limb], p.inset_px)
            .ok_or(PrimitiveError::NoQuilt(limb.limb))?;
        let to_lowest = (lowest - grasp).dot(&feet).max(0.0);
        let release = clipped(view, grasp, feet, to_lowest + p.overshoot_m);
        out.push(manipulation(grasp, release, p.lift_m, p));
    }
    Ok(out)
}
