//! `CoverInBand`: the robot's own judgement of the job (README, "The job"), from one observation: the
//! quilt's top edge between the armpit line and the shoulder line — no quilt over the head and shoulders above
//! the shoulder line, and little of the body showing below the armpit line. The simulator's `safe_cover` says
//! the same from ground truth; `tuck eval`'s self-judged agreement measures how often the two agree.
//!
//! In the image: the shoulder line runs through the two shoulder keypoints, across the body; "down" is from
//! the nose toward the shoulders' midpoint; metres become pixels at the shoulders' depth. The body's corridor
//! is the shoulders' width and a margin each side (where the head, the shoulders and arms raised beside the
//! head lie).

use tuck_api::{
    Camera, Context, DepthImage, Keypoints, Manifest, Mask, Node, NodeError, NodeResult, NodeType,
    Params, Status, Ty,
};

/// What [`judge`] measured, for the log.
#[derive(Clone, Debug, PartialEq)]
pub struct CoverView {
    /// Quilt over the corridor above the shoulder line (beyond the tolerance), m².
    pub quilt_above_m2: f64,
    /// Infant showing below the armpit line, m².
    pub exposed_below_m2: f64,
}

/// The judgement's settings; the node's parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct CoverParams {
    pub min_score: f32,
    /// The armpit line lies this far below the shoulder line, metres.
    pub armpit_m: f64,
    /// Quilt up to this far above the shoulder line counts as on it (the edge's own roll), metres.
    pub above_tolerance_m: f64,
    /// The corridor reaches this far beyond each shoulder, metres.
    pub corridor_margin_m: f64,
    /// At most this much quilt above the shoulder line, m².
    pub max_quilt_above_m2: f64,
    /// At most this much of the body showing below the armpit line, m².
    pub max_exposed_m2: f64,
}

/// Why the cover is not judged done.
#[derive(Debug, PartialEq)]
pub enum NotDone {
    /// Shoulders or nose not seen: the band cannot be placed (the quilt may be over them).
    NotSeen(&'static str),
    QuiltAbove(CoverView),
    Exposed(CoverView),
}

impl std::fmt::Display for NotDone {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NotDone::NotSeen(what) => write!(f, "cover not judged done: {what} not seen"),
            NotDone::QuiltAbove(v) => write!(
                f,
                "cover not done: {:.0} cm² of quilt above the shoulder line",
                v.quilt_above_m2 * 1e4
            ),
            NotDone::Exposed(v) => write!(
                f,
                "cover not done: {:.0} cm² of the body showing below the armpit line",
                v.exposed_below_m2 * 1e4
            ),
        }
    }
}

fn median_depth(depth: &DepthImage, p: [f64; 2], r: i64) -> Option<f64> {
    let (cx, cy) = (p[0].floor() as i64, p[1].floor() as i64);
    let mut v: Vec<f64> = Vec::new();
    for y in cy - r..=cy + r {
        for x in cx - r..=cx + r {
            if x < 0 || y < 0 || x >= i64::from(depth.width) || y >= i64::from(depth.height) {
                continue;
            }
            let d = depth.data[y as usize * depth.width as usize + x as usize];
            if d.is_finite() && d > 0.0 {
                v.push(f64::from(d));
            }
        }
    }
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied()
}

/// Judges the cover from the keypoints, the two masks and the depth at the shoulders.
pub fn judge(
    kp: &Keypoints,
    quilt: &Mask,
    infant: &Mask,
    depth: &DepthImage,
    camera: &Camera,
    p: &CoverParams,
) -> Result<CoverView, NotDone> {
    let nose = kp
        .seen(0, p.min_score)
        .ok_or(NotDone::NotSeen("the nose"))?;
    let (Some(l), Some(r)) = (kp.seen(5, p.min_score), kp.seen(6, p.min_score)) else {
        return Err(NotDone::NotSeen("the shoulders"));
    };
    let mid = [(l[0] + r[0]) / 2.0, (l[1] + r[1]) / 2.0];
    let to_mid = [mid[0] - nose[0], mid[1] - nose[1]];
    let n = (to_mid[0].powi(2) + to_mid[1].powi(2)).sqrt();
    if n < 1.0 {
        return Err(NotDone::NotSeen("the body's axis (nose on the shoulders)"));
    }
    let down = [to_mid[0] / n, to_mid[1] / n];
    let across = [-down[1], down[0]];
    let z = median_depth(depth, mid, 3).ok_or(NotDone::NotSeen("the shoulders' depth"))?;
    let px_per_m = camera.fx / z;
    let m2_per_px = 1.0 / (px_per_m * px_per_m);
    let half_shoulders = ((l[0] - r[0]) * across[0] + (l[1] - r[1]) * across[1]).abs() / 2.0;
    let corridor = half_shoulders + p.corridor_margin_m * px_per_m;
    let above_tol = p.above_tolerance_m * px_per_m;
    let armpit = p.armpit_m * px_per_m;
    let (mut above, mut exposed) = (0usize, 0usize);
    let w = quilt.width as usize;
    for y in 0..quilt.height as usize {
        for x in 0..w {
            let k = y * w + x;
            let (dx, dy) = (x as f64 + 0.5 - mid[0], y as f64 + 0.5 - mid[1]);
            let along = dx * down[0] + dy * down[1];
            let side = dx * across[0] + dy * across[1];
            if along < -above_tol && side.abs() <= corridor && quilt.data[k] != 0 {
                above += 1;
            }
            if along > armpit && infant.data.get(k).is_some_and(|&v| v != 0) {
                exposed += 1;
            }
        }
    }
    let view = CoverView {
        quilt_above_m2: above as f64 * m2_per_px,
        exposed_below_m2: exposed as f64 * m2_per_px,
    };
    if view.quilt_above_m2 > p.max_quilt_above_m2 {
        Err(NotDone::QuiltAbove(view))
    } else if view.exposed_below_m2 > p.max_exposed_m2 {
        Err(NotDone::Exposed(view))
    } else {
        Ok(view)
    }
}

/// Success when this observation shows the cover done: the quilt's top edge in the band.
pub struct CoverInBand {
    params: CoverParams,
}

impl NodeType for CoverInBand {
    fn manifest() -> Manifest {
        Manifest::condition(
            "CoverInBand",
            "Success when the observation shows the quilt's top edge between the armpit and shoulder lines: no quilt over the head and shoulders above the shoulder line, little of the body showing below the armpit line (logs what it measured, and why not)",
        )
        .input("keypoints", Ty::Keypoints, "the infant's keypoints (this observation)")
        .input("quilt_mask", Ty::Mask, "the quilt (this observation)")
        .input("infant_mask", Ty::Mask, "the infant (this observation)")
        .input("depth", Ty::Depth, "the depth image (metres become pixels at the shoulders' depth)")
        .input("camera", Ty::Camera, "the camera's intrinsics")
        .param("min_score", 0.3, "a keypoint scored lower is not seen")
        .range(0.0, 1.0)
        .param(
            "armpit_m",
            0.035,
            "the armpit line lies this far below the shoulder line, metres: a little above an infant's (about 4.4 cm), so that an arm at the armpits is not called covered",
        )
        .range(0.0, 0.2)
        .param(
            "above_tolerance_m",
            0.01,
            "quilt up to this far above the shoulder line counts as on it (the edge's roll), metres",
        )
        .range(0.0, 0.1)
        .param(
            "corridor_margin_m",
            0.03,
            "the body's corridor reaches this far beyond each shoulder, metres",
        )
        .range(0.0, 0.3)
        .param(
            "max_quilt_above_m2",
            0.0005,
            "at most this much quilt over the corridor above the shoulder line, m²",
        )
        .range(0.0, 0.1)
        .param(
            "max_exposed_m2",
            0.0003,
            "at most this much of the body showing below the armpit line, m²",
        )
        .range(0.0, 0.1)
    }

    fn create(p: &Params) -> Result<Self, NodeError> {
        Ok(CoverInBand {
            params: CoverParams {
                min_score: p.get::<f64>("min_score")? as f32,
                armpit_m: p.get("armpit_m")?,
                above_tolerance_m: p.get("above_tolerance_m")?,
                corridor_margin_m: p.get("corridor_margin_m")?,
                max_quilt_above_m2: p.get("max_quilt_above_m2")?,
                max_exposed_m2: p.get("max_exposed_m2")?,
            },
        })
    }
}

impl Node for CoverInBand {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        let kp: Keypoints = ctx.input("keypoints")?;
        let quilt: Mask = ctx.input("quilt_mask")?;
        let infant: Mask = ctx.input("infant_mask")?;
        let depth: DepthImage = ctx.input("depth")?;
        let camera: Camera = ctx.input("camera")?;
        if quilt.width != infant.width || quilt.height != infant.height {
            return Err(NodeError::Data(format!(
                "the quilt mask is {}×{} but the infant mask {}×{}",
                quilt.width, quilt.height, infant.width, infant.height
            )));
        }
        match judge(&kp, &quilt, &infant, &depth, &camera, &self.params) {
            Ok(v) => {
                ctx.log(&format!(
                    "cover done: {:.0} cm² of quilt above the shoulder line, {:.0} cm² of the body showing below the armpits",
                    v.quilt_above_m2 * 1e4,
                    v.exposed_below_m2 * 1e4
                ));
                Ok(Status::Success)
            }
            Err(why) => {
                ctx.log(&why.to_string());
                Ok(Status::Failure)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tuck_api::Keypoint;

    const W: u32 = 200;
    const H: u32 = 300;

    /// Nose at (100, 50), shoulders at (80, 100) and (120, 100): "down" is +y. 500 px per metre.
    fn scene(shoulders_score: f32) -> (Keypoints, DepthImage, Camera) {
        let mut kp = Keypoints::unseen();
        let mut set = |k: usize, x: f32, y: f32, score: f32| {
            kp.points[k] = Keypoint { x, y, score };
        };
        set(0, 100.0, 50.0, 0.9);
        set(5, 80.0, 100.0, shoulders_score);
        set(6, 120.0, 100.0, shoulders_score);
        let depth = DepthImage {
            width: W,
            height: H,
            data: vec![1.0; (W * H) as usize],
        };
        let camera = Camera {
            width: W,
            height: H,
            fx: 500.0,
            fy: 500.0,
            cx: 100.0,
            cy: 150.0,
            world_from_camera: [[0.0; 4]; 4],
        };
        (kp, depth, camera)
    }

    fn rows(from: usize, to: usize, cols: std::ops::Range<usize>) -> Mask {
        let mut m = Mask {
            width: W,
            height: H,
            data: vec![0; (W * H) as usize],
        };
        for y in from..to {
            for x in cols.clone() {
                m.data[y * W as usize + x] = 1;
            }
        }
        m
    }

    fn params() -> CoverParams {
        CoverParams {
            min_score: 0.3,
            armpit_m: 0.05,
            above_tolerance_m: 0.01,
            corridor_margin_m: 0.03,
            max_quilt_above_m2: 0.0005,
            max_exposed_m2: 0.0015,
        }
    }

    #[test]
    fn a_quilt_edge_between_the_armpits_and_the_shoulders_is_done() {
        let (kp, depth, camera) = scene(0.9);
        // The quilt from 1 cm below the shoulder line down; the infant shows above it only.
        let quilt = rows(105, 300, 0..200);
        let infant = rows(30, 105, 60..140);
        let v = judge(&kp, &quilt, &infant, &depth, &camera, &params()).unwrap();
        assert_eq!(v.exposed_below_m2, 0.0);
        assert_eq!(v.quilt_above_m2, 0.0);
    }

    #[test]
    fn a_quilt_over_the_shoulders_or_a_body_showing_below_the_armpits_is_not() {
        let (kp, depth, camera) = scene(0.9);
        // The edge 4 cm above the shoulder line: 15 px × 110 px of corridor beyond the tolerance.
        let high = judge(
            &kp,
            &rows(80, 300, 0..200),
            &rows(30, 80, 60..140),
            &depth,
            &camera,
            &params(),
        );
        assert!(matches!(high, Err(NotDone::QuiltAbove(_))), "{high:?}");
        // The edge at the waist: the chest shows below the armpit line (125 px down).
        let low = judge(
            &kp,
            &rows(200, 300, 0..200),
            &rows(30, 200, 60..140),
            &depth,
            &camera,
            &params(),
        );
        let Err(NotDone::Exposed(v)) = low else {
            panic!("{low:?}")
        };
        assert!(
            (v.exposed_below_m2 - 75.0 * 80.0 / 250_000.0).abs() < 1e-9,
            "{v:?}"
        );
    }

    #[test]
    fn shoulders_not_seen_are_not_a_cover_done() {
        let (kp, depth, camera) = scene(0.1);
        let r = judge(
            &kp,
            &rows(105, 300, 0..200),
            &rows(30, 105, 60..140),
            &depth,
            &camera,
            &params(),
        );
        assert_eq!(r, Err(NotDone::NotSeen("the shoulders")));
    }
}
