//! What the primitives look at and share: the view of one observation, the scene a node reads, world
//! points from pixels, the body axis, grasps on the quilt near a spot, a limb's pixels.

use super::*;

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
pub(crate) const MAX_HEADWARD: f64 = 0.2;

/// Releases stay this far inside the bed's edge.
pub(crate) const EDGE_MARGIN_M: f64 = 0.02;

/// `from + dir * length`, shortened so it stays inside the workspace.
pub(crate) fn clipped(
    view: &View,
    from: Vector2<f64>,
    dir: Vector2<f64>,
    length: f64,
) -> Vector2<f64> {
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

/// A depth reading at (u, v) or, failing that, the nearest one within 6 pixels (sensor holes).
pub(crate) fn depth_near(depth: &DepthImage, u: f64, v: f64) -> Option<f64> {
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
pub(crate) fn quilt_near(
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

pub(crate) fn manipulation(
    grasp: Vector2<f64>,
    release: Vector2<f64>,
    lift_m: f64,
    p: &PrimitiveParams,
) -> Manipulation {
    world_move(grasp, release, lift_m, p.speed_mps)
}

/// Keypoint `k` on the bed wherever the pose model puts it, even scored too low to count as seen (a
/// joint the quilt hides still has the model's guess of a position).
pub(crate) fn guessed(view: &View, k: usize) -> Option<Vector2<f64>> {
    view.keypoints
        .seen(k, f32::MIN_POSITIVE)
        .and_then(|q| world_of(view, q).ok())
}

/// The keypoint segments that draw a limb (COCO-WholeBody indices): shin and foot, or forearm and hand.
pub(crate) fn limb_segments(limb: Limb) -> &'static [(usize, usize)] {
    match limb {
        Limb::LeftLeg => &[(13, 15), (15, 17), (15, 18), (15, 19)],
        Limb::RightLeg => &[(14, 16), (16, 20), (16, 21), (16, 22)],
        Limb::LeftArm => &[(7, 9), (9, 100)],
        Limb::RightArm => &[(8, 10), (10, 121)],
    }
}

/// Image pixels per metre at mattress height near a world spot.
pub(crate) fn px_per_m(view: &View, at: Vector2<f64>) -> f64 {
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
pub(crate) fn limb_pixels(
    view: &View,
    limb: &Interference,
    p: &PrimitiveParams,
) -> Vec<(i64, i64)> {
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
