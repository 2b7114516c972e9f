//! The paper's interference-resolution primitives (section II.B), from perception only: the camera, the
//! depth image, the keypoints and the masks. Each returns the manipulations (world coordinates) that free
//! the quilt from under one limb.
//!
//! - Upper limb (arm): grasp the quilt on both sides of the arm and drag it downwards — along the body
//!   axis toward the feet — past the arm's lowest visible point, as the paper does.
//! - Lower limb (leg, foot): grasp the quilt on both sides of the leg where it lies on the quilt and pull
//!   it along the leg, past the toes. The paper says "vertically" (in its image, along the bed); in the
//!   simulator a pull along the leg frees a resting shin where a drag away from it does not: the quilt
//!   slides out from under the leg the way the leg points, instead of being dragged sideways against the
//!   friction the leg's weight holds it with (`sim_backend/tests/interference.rs` measures both). For a
//!   leg lying along the bed the two directions are nearly the same.

use crate::geometry::pixel_to_world;
use crate::safety::depth_at;
use nalgebra::Vector2;
use tuck_api::{
    Camera, DepthImage, Interference, Keypoints, Limb, Manipulation, Mask, Target, Workspace,
};

/// What the primitives look at.
pub struct View<'a> {
    pub camera: &'a Camera,
    pub depth: &'a DepthImage,
    pub keypoints: &'a Keypoints,
    pub quilt: &'a Mask,
    pub infant: &'a Mask,
    /// The bed: releases are kept this far inside it (a pull is shortened at the edge).
    pub workspace: &'a Workspace,
}

/// Releases stay this far inside the bed's edge.
const EDGE_MARGIN_M: f64 = 0.02;

/// `from + dir * length`, shortened so it stays inside the workspace.
fn clipped(view: &View, from: Vector2<f64>, dir: Vector2<f64>, length: f64) -> Vector2<f64> {
    let ws = view.workspace;
    let half = ws.size / 2.0 - EDGE_MARGIN_M;
    let centre = Vector2::new(ws.center_x, ws.center_y);
    let mut t = length;
    for axis in 0..2 {
        if dir[axis].abs() > 1e-9 {
            let limit = if dir[axis] > 0.0 { half } else { -half };
            let room = (centre[axis] + limit - from[axis]) / dir[axis];
            t = t.min(room.max(0.0));
        }
    }
    from + dir * t
}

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
    pub lift_m: f64,
    pub speed_mps: f64,
    pub min_score: f32,
}

impl Default for PrimitiveParams {
    fn default() -> Self {
        PrimitiveParams {
            side_offset_m: 0.05,
            overshoot_m: 0.15,
            grasp_back_m: 0.03,
            pull_m: 0.3,
            pull: LegPull::Toes,
            lift_m: 0.15,
            speed_mps: 0.3,
            min_score: 0.5,
        }
    }
}

/// The lower-limb pull's direction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LegPull {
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

/// A depth reading at (u, v) or, failing that, the nearest one within 6 pixels (sensor holes).
fn depth_near(depth: &DepthImage, u: f64, v: f64) -> Option<f64> {
    depth_at(depth, u, v).or_else(|| {
        (1..=6).find_map(|r| {
            let r = f64::from(r);
            [
                (-r, 0.0),
                (r, 0.0),
                (0.0, -r),
                (0.0, r),
                (-r, -r),
                (r, r),
                (-r, r),
                (r, -r),
            ]
            .iter()
            .find_map(|(du, dv)| depth_at(depth, u + du, v + dv))
        })
    })
}

fn world_of(view: &View, p: [f64; 2]) -> Result<Vector2<f64>, PrimitiveError> {
    let d = depth_near(view.depth, p[0], p[1]).ok_or(PrimitiveError::NoDepth(p[0], p[1]))?;
    let w = pixel_to_world(view.camera, p[0], p[1], d);
    Ok(Vector2::new(w.x, w.y))
}

fn keypoint(view: &View, k: usize, min_score: f32) -> Option<[f64; 2]> {
    view.keypoints
        .points
        .get(k)
        .filter(|p| p.score >= min_score && p.x.is_finite() && p.y.is_finite())
        .map(|p| [f64::from(p.x), f64::from(p.y)])
}

/// The unit world direction from the head toward the feet: perpendicular to the shoulder line, away from
/// the nose. Falls back to low-scored guesses when a point is hidden, as the recognition does.
pub fn feet_direction(view: &View, min_score: f32) -> Result<Vector2<f64>, PrimitiveError> {
    for score in [min_score, f32::MIN_POSITIVE] {
        let (Some(nose), Some(l), Some(r)) = (
            keypoint(view, 0, score),
            keypoint(view, 5, score),
            keypoint(view, 6, score),
        ) else {
            continue;
        };
        let (nose, l, r) = (
            world_of(view, nose)?,
            world_of(view, l)?,
            world_of(view, r)?,
        );
        let shoulder = r - l;
        if shoulder.norm() < 1e-6 {
            continue;
        }
        let mut dir = Vector2::new(-shoulder.y, shoulder.x).normalize();
        if dir.dot(&((l + r) / 2.0 - nose)) < 0.0 {
            dir = -dir;
        }
        return Ok(dir);
    }
    Err(PrimitiveError::NoBodyAxis)
}

/// The quilt pixel nearest to where a world spot projects, that is neither the infant nor the limb, lifted
/// to the world: where the gripper actually finds quilt near the spot.
fn quilt_near(view: &View, spot: Vector2<f64>, limb: &Interference) -> Option<Vector2<f64>> {
    // Projected at mattress height: the quilt is thin.
    let (u, v, _) =
        crate::geometry::world_to_pixel(view.camera, nalgebra::Point3::new(spot.x, spot.y, 0.0))?;
    let (w, h) = (view.quilt.width as i64, view.quilt.height as i64);
    let limb_mask = limb.mask.as_ref();
    let usable = |x: i64, y: i64| {
        if x < 0 || y < 0 || x >= w || y >= h {
            return false;
        }
        let i = (y * w + x) as usize;
        view.quilt.data.get(i) == Some(&1)
            && view.infant.data.get(i) != Some(&1)
            && limb_mask.is_none_or(|m| m.data.get(i) != Some(&1))
            && depth_at(view.depth, x as f64 + 0.5, y as f64 + 0.5).is_some()
    };
    let (cx, cy) = (u.floor() as i64, v.floor() as i64);
    // Rings of growing radius: the first usable pixel on the smallest ring, nearest first.
    for r in 0..200i64 {
        let mut best: Option<(i64, i64, i64)> = None;
        for dy in -r..=r {
            for dx in -r..=r {
                if dx.abs().max(dy.abs()) != r || !usable(cx + dx, cy + dy) {
                    continue;
                }
                let d2 = dx * dx + dy * dy;
                if best.is_none_or(|b| d2 < b.2) {
                    best = Some((cx + dx, cy + dy, d2));
                }
            }
        }
        if let Some((x, y, _)) = best {
            return world_of(view, [x as f64 + 0.5, y as f64 + 0.5]).ok();
        }
    }
    None
}

fn manipulation(grasp: Vector2<f64>, release: Vector2<f64>, p: &PrimitiveParams) -> Manipulation {
    Manipulation {
        grasp: Target::World {
            x: grasp.x,
            y: grasp.y,
            z: 0.0,
        },
        release: Target::World {
            x: release.x,
            y: release.y,
            z: 0.0,
        },
        lift_m: p.lift_m,
        speed_mps: p.speed_mps,
    }
}

/// The upper-limb primitive: two drags, one on each side of the arm, from beside its lower end to past its
/// lowest visible point along the body axis.
pub fn upper_limb(
    view: &View,
    limb: &Interference,
    p: &PrimitiveParams,
) -> Result<Vec<Manipulation>, PrimitiveError> {
    let feet = feet_direction(view, p.min_score)?;
    let side = Vector2::new(-feet.y, feet.x);
    let lowest = world_of(view, [f64::from(limb.lowest[0]), f64::from(limb.lowest[1])])?;
    let anchor = lowest - feet * p.grasp_back_m;
    let mut out = Vec::new();
    for sign in [-1.0, 1.0] {
        let spot = anchor + side * (sign * p.side_offset_m);
        let grasp = quilt_near(view, spot, limb).ok_or(PrimitiveError::NoQuilt(limb.limb))?;
        let to_lowest = (lowest - grasp).dot(&feet).max(0.0);
        let release = clipped(view, grasp, feet, to_lowest + p.overshoot_m);
        out.push(manipulation(grasp, release, p));
    }
    Ok(out)
}

/// The lower-limb primitive: two pulls, one on each side of the leg where it lies on the quilt, along the
/// leg toward the toes.
pub fn lower_limb(
    view: &View,
    limb: &Interference,
    p: &PrimitiveParams,
) -> Result<Vec<Manipulation>, PrimitiveError> {
    let points: Vec<Vector2<f64>> = limb
        .points
        .iter()
        .filter_map(|q| world_of(view, [f64::from(q[0]), f64::from(q[1])]).ok())
        .collect();
    if points.is_empty() {
        return Err(PrimitiveError::NoLimbPoint(limb.limb));
    }
    let feet = feet_direction(view, p.min_score)?;
    let (knee, ankle) = match limb.limb {
        Limb::LeftLeg => (13, 15),
        _ => (14, 16),
    };
    // Along the leg when knee and ankle are both seen and the leg is not folded back; else along the body.
    let along = match (
        keypoint(view, knee, p.min_score),
        keypoint(view, ankle, p.min_score),
    ) {
        (Some(k), Some(a)) => {
            let d = world_of(view, a)? - world_of(view, k)?;
            if d.norm() > 0.03 && d.normalize().dot(&feet) > 0.3 {
                d.normalize()
            } else {
                feet
            }
        }
        _ => feet,
    };
    let side = Vector2::new(-along.y, along.x);
    // Beside the shin, where the leg's weight holds the quilt: between knee and ankle, using the model's
    // guesses for whichever is hidden; the visible points' centre when it has none.
    let guess = |k| keypoint(view, k, f32::MIN_POSITIVE).and_then(|q| world_of(view, q).ok());
    let anchor = match (guess(knee), guess(ankle)) {
        (Some(k), Some(a)) => (k + a) / 2.0,
        _ => points.iter().sum::<Vector2<f64>>() / points.len() as f64,
    };
    let pull = match p.pull {
        LegPull::Toes => along,
        LegPull::Head => -along,
        LegPull::Outward => {
            // Away from the midline: the side of the leg away from the nose's line along the body.
            let nose = keypoint(view, 0, f32::MIN_POSITIVE)
                .and_then(|n| world_of(view, n).ok())
                .unwrap_or(anchor);
            let off = (anchor - nose) - feet * (anchor - nose).dot(&feet);
            if off.dot(&side) >= 0.0 {
                side
            } else {
                -side
            }
        }
    };
    let mut out = Vec::new();
    for sign in [-1.0, 1.0] {
        let spot = anchor + side * (sign * p.side_offset_m);
        let grasp = quilt_near(view, spot, limb).ok_or(PrimitiveError::NoQuilt(limb.limb))?;
        out.push(manipulation(grasp, clipped(view, grasp, pull, p.pull_m), p));
    }
    Ok(out)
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
