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

use crate::geometry::pixel_to_world;
use crate::safety::depth_at;
use nalgebra::Vector2;
use tuck_api::{
    Camera, Context, DepthImage, Interference, Keypoints, Limb, Manifest, Manipulation, Mask,
    NodeError, Target, Ty, Workspace,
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

/// One observation as the world-action nodes read it from their ports (`keypoints`, `depth`, `camera`,
/// `quilt_mask`, `infant_mask`, `workspace`); [`Scene::view`] lends it to the primitives.
pub struct Scene {
    pub keypoints: Keypoints,
    pub depth: DepthImage,
    pub camera: Camera,
    pub quilt: Mask,
    pub infant: Mask,
    pub workspace: Workspace,
}

impl Scene {
    /// Declares the input ports [`Scene::read`] reads.
    pub fn inputs(m: Manifest) -> Manifest {
        m.input("keypoints", Ty::Keypoints, "the infant's keypoints")
            .input("depth", Ty::Depth, "depth image")
            .input("camera", Ty::Camera, "the camera")
            .input("quilt_mask", Ty::Mask, "the quilt")
            .input("infant_mask", Ty::Mask, "the infant")
            .input("workspace", Ty::Workspace, "the bed (releases stay on it)")
    }

    pub fn read(ctx: &dyn Context) -> Result<Scene, NodeError> {
        Ok(Scene {
            keypoints: ctx.input("keypoints")?,
            depth: ctx.input("depth")?,
            camera: ctx.input("camera")?,
            quilt: ctx.input("quilt_mask")?,
            infant: ctx.input("infant_mask")?,
            workspace: ctx.input("workspace")?,
        })
    }

    pub fn view(&self) -> View<'_> {
        View {
            camera: &self.camera,
            depth: &self.depth,
            keypoints: &self.keypoints,
            quilt: &self.quilt,
            infant: &self.infant,
            workspace: &self.workspace,
        }
    }
}

/// A pick-and-place between two world points on the mattress.
pub fn world_move(
    grasp: Vector2<f64>,
    release: Vector2<f64>,
    lift_m: f64,
    speed_mps: f64,
) -> Manipulation {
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
        lift_m,
        speed_mps,
    }
}

/// Leg pulls lean toward the head at most this much (the cosine with the head direction): across the body
/// is allowed, up it is not.
const MAX_HEADWARD: f64 = 0.2;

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

pub(crate) fn world_of(view: &View, p: [f64; 2]) -> Result<Vector2<f64>, PrimitiveError> {
    let d = depth_near(view.depth, p[0], p[1]).ok_or(PrimitiveError::NoDepth(p[0], p[1]))?;
    let w = pixel_to_world(view.camera, p[0], p[1], d);
    Ok(Vector2::new(w.x, w.y))
}

/// The unit world direction from the head toward the feet: perpendicular to the shoulder line, away from
/// the nose. Falls back to low-scored guesses when a point is hidden, as the recognition does.
pub fn feet_direction(view: &View, min_score: f32) -> Result<Vector2<f64>, PrimitiveError> {
    for score in [min_score, f32::MIN_POSITIVE] {
        let (Some(nose), Some(l), Some(r)) = (
            view.keypoints.seen(0, score),
            view.keypoints.seen(5, score),
            view.keypoints.seen(6, score),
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
fn quilt_near(
    view: &View,
    spot: Vector2<f64>,
    limbs: &[&Interference],
    inset: i64,
) -> Option<Vector2<f64>> {
    // Projected at mattress height: the quilt is thin.
    let (u, v, _) =
        crate::geometry::world_to_pixel(view.camera, nalgebra::Point3::new(spot.x, spot.y, 0.0))?;
    let (w, h) = (view.quilt.width as i64, view.quilt.height as i64);
    let usable = |x: i64, y: i64| {
        if x < 0 || y < 0 || x >= w || y >= h {
            return false;
        }
        let i = (y * w + x) as usize;
        let quilt_at = |x: i64, y: i64| {
            x >= 0
                && y >= 0
                && x < w
                && y < h
                && view.quilt.data.get((y * w + x) as usize) == Some(&1)
        };
        let k = inset;
        [(k, 0), (-k, 0), (0, k), (0, -k)]
            .iter()
            .all(|(dx, dy)| quilt_at(x + dx, y + dy))
            && view.quilt.data.get(i) == Some(&1)
            && view.infant.data.get(i) != Some(&1)
            && limbs
                .iter()
                .all(|l| l.mask.as_ref().is_none_or(|m| m.data.get(i) != Some(&1)))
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

fn manipulation(
    grasp: Vector2<f64>,
    release: Vector2<f64>,
    lift_m: f64,
    p: &PrimitiveParams,
) -> Manipulation {
    world_move(grasp, release, lift_m, p.speed_mps)
}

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
        view.keypoints.seen(knee, p.min_score),
        view.keypoints.seen(ankle, p.min_score),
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
    let guess = |k| guessed(view, k);
    let anchor = match (guess(knee), guess(ankle)) {
        (Some(k), Some(a)) => (k + a) / 2.0,
        _ => points.iter().sum::<Vector2<f64>>() / points.len() as f64,
    };
    let pull = match p.pull {
        LegPull::Auto => return pull_clear(view, &[limb], p, &feet, None),
        LegPull::Toes => along,
        LegPull::Head => -along,
        LegPull::Outward => {
            // Away from the midline: the side of the leg away from the nose's line along the body.
            let nose = guessed(view, 0).unwrap_or(anchor);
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
        let grasp = quilt_near(view, spot, &[limb], p.inset_px)
            .ok_or(PrimitiveError::NoQuilt(limb.limb))?;
        out.push(manipulation(
            grasp,
            clipped(view, grasp, pull, p.pull_m),
            p.leg_lift_m,
            p,
        ));
    }
    Ok(out)
}

/// Keypoint `k` on the bed wherever the pose model puts it, even scored too low to count as seen (a
/// joint the quilt hides still has the model's guess of a position).
pub(crate) fn guessed(view: &View, k: usize) -> Option<Vector2<f64>> {
    view.keypoints
        .seen(k, f32::MIN_POSITIVE)
        .and_then(|q| world_of(view, q).ok())
}

/// The keypoint segments that draw a limb (COCO-WholeBody indices): shin and foot, or forearm and hand.
fn limb_segments(limb: Limb) -> &'static [(usize, usize)] {
    match limb {
        Limb::LeftLeg => &[(13, 15), (15, 17), (15, 18), (15, 19)],
        Limb::RightLeg => &[(14, 16), (16, 20), (16, 21), (16, 22)],
        Limb::LeftArm => &[(7, 9), (9, 100)],
        Limb::RightArm => &[(8, 10), (10, 121)],
    }
}

/// Image pixels per metre at mattress height near a world spot.
fn px_per_m(view: &View, at: Vector2<f64>) -> f64 {
    let pix = |x: f64, y: f64| {
        crate::geometry::world_to_pixel(view.camera, nalgebra::Point3::new(x, y, 0.0))
    };
    match (pix(at.x, at.y), pix(at.x + 0.1, at.y)) {
        (Some(a), Some(b)) => ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt() / 0.1,
        _ => view.camera.fx,
    }
}

/// The limb as the camera sees it lying on the quilt: the pixels of its mask (or, without one, not
/// quilt) within `tube_m` of its keypoints' polyline (low-scored guesses included: a hidden knee still
/// bounds the shin). The segmenter's mask may cover the whole infant; the tube keeps the limb.
fn limb_pixels(view: &View, limb: &Interference, p: &PrimitiveParams) -> Vec<(i64, i64)> {
    let segs: Vec<([f64; 2], [f64; 2])> = limb_segments(limb.limb)
        .iter()
        .filter_map(|&(a, b)| {
            Some((
                view.keypoints.seen(a, f32::MIN_POSITIVE)?,
                view.keypoints.seen(b, f32::MIN_POSITIVE)?,
            ))
        })
        .collect();
    let fallback: Vec<(i64, i64)> = limb
        .points
        .iter()
        .map(|q| (q[0].floor() as i64, q[1].floor() as i64))
        .collect();
    if segs.is_empty() {
        return fallback;
    }
    let (w, h) = (view.quilt.width as i64, view.quilt.height as i64);
    let centre = segs[0].0;
    let r = p.tube_m
        * world_of(view, centre)
            .map(|c| px_per_m(view, c))
            .unwrap_or(view.camera.fx);
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for (a, b) in &segs {
        x0 = x0.min(a[0]).min(b[0]);
        y0 = y0.min(a[1]).min(b[1]);
        x1 = x1.max(a[0]).max(b[0]);
        y1 = y1.max(a[1]).max(b[1]);
    }
    let mut out = Vec::new();
    for y in ((y0 - r).floor() as i64).max(0)..((y1 + r).ceil() as i64).min(h) {
        for x in ((x0 - r).floor() as i64).max(0)..((x1 + r).ceil() as i64).min(w) {
            let i = (y * w + x) as usize;
            let on = match &limb.mask {
                Some(m) => m.data.get(i) == Some(&1),
                None => view.quilt.data.get(i) != Some(&1),
            };
            if !on || view.quilt.data.get(i) == Some(&1) {
                continue;
            }
            let q = [x as f64 + 0.5, y as f64 + 0.5];
            if segs
                .iter()
                .any(|(a, b)| crate::geometry::segment_distance2(q, *a, *b) <= r * r)
            {
                out.push((x, y));
            }
        }
    }
    if out.is_empty() {
        fallback
    } else {
        out
    }
}

/// How far the quilt reaches behind the limb, pixels: from each limb pixel, back against image direction
/// `e`, across quilt (and limb) pixels to the quilt's edge — the largest of these. Pulling the quilt
/// along `e` by that much brings its trailing edge out from under the whole limb. Gaps of a few pixels
/// in the quilt mask (its pattern, a fold's shadow) do not end the quilt.
fn quilt_behind_px(view: &View, pixels: &[(i64, i64)], limb_set: &[bool], e: (f64, f64)) -> f64 {
    let (w, h) = (view.quilt.width as i64, view.quilt.height as i64);
    let on = |x: f64, y: f64| {
        let (x, y) = (x.floor() as i64, y.floor() as i64);
        // Beyond the image the quilt's edge is unseen: assume it goes on rather than ends there.
        if x < 0 || y < 0 || x >= w || y >= h {
            return true;
        }
        let i = (y * w + x) as usize;
        view.quilt.data.get(i) == Some(&1) || limb_set[i]
    };
    let mut worst = 0.0f64;
    for &(x, y) in pixels.iter().step_by(2) {
        let (mut last, mut gap) = (0usize, 0usize);
        for k in 1..2000usize {
            let (qx, qy) = (
                x as f64 + 0.5 - e.0 * k as f64,
                y as f64 + 0.5 - e.1 * k as f64,
            );
            if on(qx, qy) {
                last = k;
                gap = 0;
            } else {
                gap += 1;
                if gap > 4 {
                    break;
                }
            }
        }
        worst = worst.max(last as f64);
    }
    worst
}

/// The lower-limb primitive, `Auto`: the paper grasps "the cloth nearest to the interference and moves it
/// vertically". In the simulator a leg lying on the quilt holds the cloth under it by friction, and the
/// leg does not move: the interference is gone only once the quilt's trailing edge has slid out from under
/// the whole shin and foot. So the direction that works is the one with the least quilt behind the leg:
/// for every candidate direction the quilt lying behind the leg's pixels (back to the quilt's edge) is
/// measured in the image, and the pull goes the way where that is shortest (a headward pull counts
/// longer: it moves the quilt toward the face; one that cannot fit in the bed counts longer still). Both
/// grasps are in front of the leg in that direction — pulling, never pushing, the cloth out from under
/// it — and each travels the quilt behind the leg plus `margin_m`.
fn pull_clear(
    view: &View,
    limbs: &[&Interference],
    p: &PrimitiveParams,
    feet: &Vector2<f64>,
    only: Option<Vector2<f64>>,
) -> Result<Vec<Manipulation>, PrimitiveError> {
    let Some(first) = limbs.first() else {
        return Err(PrimitiveError::NoBodyAxis);
    };
    let pixels: Vec<(i64, i64)> = limbs.iter().flat_map(|l| limb_pixels(view, l, p)).collect();
    let world: Vec<Vector2<f64>> = pixels
        .iter()
        .step_by(3)
        .filter_map(|&(x, y)| world_of(view, [x as f64 + 0.5, y as f64 + 0.5]).ok())
        .collect();
    if world.is_empty() {
        return Err(PrimitiveError::NoLimbPoint(first.limb));
    }
    let centre = world.iter().sum::<Vector2<f64>>() / world.len() as f64;
    let ppm = px_per_m(view, centre);
    let (w, h) = (view.quilt.width as usize, view.quilt.height as usize);
    let mut limb_set = vec![false; w * h];
    for &(x, y) in &pixels {
        if x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h {
            limb_set[y as usize * w + x as usize] = true;
        }
    }
    let image_dir = |d: Vector2<f64>| {
        let pix = |q: Vector2<f64>| {
            crate::geometry::world_to_pixel(view.camera, nalgebra::Point3::new(q.x, q.y, 0.0))
        };
        let (a, b) = (pix(centre)?, pix(centre + d * 0.05)?);
        let (du, dv) = (b.0 - a.0, b.1 - a.1);
        let n = (du * du + dv * dv).sqrt();
        (n > 1e-9).then(|| (du / n, dv / n))
    };
    // Grasp spots for pulling along d: in front of the limb when it lies across d (at a quarter and three
    // quarters of its width), beside it when it lies along d.
    let spots = |d: Vector2<f64>| {
        let side = Vector2::new(-d.y, d.x);
        let (mut lo, mut hi, mut back, mut lead) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for q in &world {
            let (a, s) = (q.dot(&d), q.dot(&side));
            lo = lo.min(s);
            hi = hi.max(s);
            back = back.min(a);
            lead = lead.max(a);
        }
        if p.grasps < 2 {
            // Kept on the bed: a grasp past its edge is refused by the safety envelope.
            let front = d * lead + side * ((lo + hi) / 2.0);
            vec![clipped(view, front, d, p.leg_ahead_m)]
        } else if hi - lo > 2.0 * p.side_offset_m {
            let at = lead + p.side_offset_m;
            [lo + 0.25 * (hi - lo), lo + 0.75 * (hi - lo)]
                .map(|s| d * at + side * s)
                .to_vec()
        } else {
            let at = (lead + back) / 2.0;
            [lo - p.side_offset_m, hi + p.side_offset_m]
                .map(|s| d * at + side * s)
                .to_vec()
        }
    };
    let face: Vec<Vector2<f64>> = (0..5).filter_map(|k| guessed(view, k)).collect();
    let mut best: Option<(f64, Vector2<f64>, f64)> = None;
    let directions: Vec<Vector2<f64>> = match only {
        Some(d) => vec![d],
        None => (0..16)
            .map(|k| {
                let angle = f64::from(k) * std::f64::consts::PI / 8.0;
                Vector2::new(angle.cos(), angle.sin())
            })
            .collect(),
    };
    for d in directions {
        // Never toward the head: the cloth dragged that way ends on the face.
        if d.dot(feet) < -MAX_HEADWARD {
            continue;
        }
        let Some(e) = image_dir(d) else { continue };
        let behind = quilt_behind_px(view, &pixels, &limb_set, e) / ppm;
        let length = behind + p.margin_m;
        // Each grasp spot with its release, clipped to the bed.
        let moves: Vec<(Vector2<f64>, Vector2<f64>)> = spots(d)
            .into_iter()
            .map(|s| (s, clipped(view, s, d, length)))
            .collect();
        let short: f64 = moves
            .iter()
            .map(|(s, r)| length - (r - s).norm())
            .fold(0.0, f64::max);
        let cramped = moves.iter().any(|(s, r)| (r - s).norm() < p.min_travel_m);
        let near_face = moves
            .iter()
            .any(|(_, r)| face.iter().any(|f| (r - f).norm() < p.face_clear_m));
        let cost = behind
            + p.head_penalty_m * (-d.dot(feet)).max(0.0)
            + 3.0 * short
            + if near_face { 10.0 } else { 0.0 }
            + if cramped { 5.0 } else { 0.0 };
        if best.is_none_or(|b| cost < b.0) {
            best = Some((cost, d, length));
        }
    }
    let (_, d, length) = best.ok_or(PrimitiveError::NoBodyAxis)?;
    spots(d)
        .iter()
        .map(|&spot| {
            let grasp = quilt_near(view, spot, limbs, p.inset_px)
                .ok_or(PrimitiveError::NoQuilt(first.limb))?;
            Ok(manipulation(
                grasp,
                clipped(view, grasp, d, length),
                p.leg_lift_m,
                p,
            ))
        })
        .collect()
}

/// Both legs at once (`pull: auto`): one pull that clears the quilt from under every leg given, the way
/// with the least quilt behind all of them. Freeing one leg at a time pulls the quilt sideways from under
/// the first only to leave it under (or folded over) the second, where it is easily missed.
pub fn lower_limbs_together(
    view: &View,
    legs: &[&Interference],
    p: &PrimitiveParams,
) -> Result<Vec<Manipulation>, PrimitiveError> {
    let feet = feet_direction(view, p.min_score)?;
    pull_clear(view, legs, p, &feet, None)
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
