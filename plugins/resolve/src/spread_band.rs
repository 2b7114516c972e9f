//! `SpreadToBand`: spreading as a carer does it, model-free, toward the job's goal state (README, "The job"):
//! the quilt's top edge in the band between the armpit and shoulder lines, the body below it covered, the
//! arms beside it too. Each tick plans one pull from the observed edge, the first of these that applies:
//! 1. an edge above its line (quilt toward the neck) is pulled back down, from the quilt's far end or else
//!    from a grasp clear of the face;
//! 2. a side of the body the quilt does not reach (an arm showing) gets the quilt's side edge pulled out;
//! 3. the lane of the edge that stops shortest of its line is pulled up to it (shortened by the drag rule);
//! 4. a part showing below the armpit line gets the nearest edge pulled over it.
//!
//! Failure when none applies (the loop around it ends), or when no safe pull is left.
//!
//! Everything is measured in the body's frame from the quilt pixels lifted to the world through the depth
//! image (so the draped edge's height does not shift it), the shoulders' and hips' keypoints (the model's
//! guesses where the quilt hides them) and the head-to-feet direction.

use crate::primitives::{feet_direction, guessed, world_move, Scene, View};
use crate::safety::{drag_allowed, quilt_face_distance, FaceRegion, QuiltFootprint};
use nalgebra::Vector2;
use tuck_api::{Context, Manifest, Node, NodeResult, NodeType, Params, Plan, Status, Ty, Value};

/// The node's settings (its parameters).
#[derive(Clone, Debug, PartialEq)]
pub struct BandParams {
    /// The edge's line lies this far below the shoulders' line, metres.
    pub below_shoulders_m: f64,
    /// A lane of the edge this close to its line is done, metres.
    pub tolerance_m: f64,
    /// The quilt must reach this far beyond each shoulder (the arms lie there), metres.
    pub beyond_shoulders_m: f64,
    /// The grasp lies this far inside the edge, metres.
    pub grip_m: f64,
    /// No grasp nearer a face keypoint than this, metres.
    pub grasp_keep_out_m: f64,
    /// Execute's drag rule: the quilt, each part moved by any share of a pull toward the head, stays this far from the face.
    pub drag_keep_out_m: f64,
    /// Releases stay this far inside the bed, metres.
    pub bed_margin_m: f64,
    /// A pull up is released this far short of its line (the hanging cloth falls forward), metres.
    pub settle_m: f64,
    /// The armpit line lies this far below the edge's line, metres.
    pub armpit_below_line_m: f64,
    /// Less of the body than this showing below the armpit line is done, m².
    pub max_exposed_m2: f64,
    /// A part showing is covered this far past it, metres.
    pub cover_margin_m: f64,
}

impl Default for BandParams {
    fn default() -> Self {
        BandParams {
            below_shoulders_m: 0.022,
            tolerance_m: 0.012,
            beyond_shoulders_m: 0.06,
            grip_m: 0.03,
            grasp_keep_out_m: 0.07,
            drag_keep_out_m: 0.03,
            bed_margin_m: 0.03,
            settle_m: 0.0,
            armpit_below_line_m: 0.013,
            max_exposed_m2: 0.0003,
            cover_margin_m: 0.04,
        }
    }
}

/// Lanes up the body are this wide, metres.
const LANE_M: f64 = 0.02;
/// The body reaches this far below the hips' line (legs and feet), metres.
const LEGS_M: f64 = 0.32;
/// Quilt farther than this above the shoulders is the face guard's business (over the head), metres.
const ABOVE_LIMIT_M: f64 = 0.12;

/// The body's frame on the bed: `t` toward the head from the shoulders' line, `s` across toward the right
/// shoulder.
struct Frame {
    mid: Vector2<f64>,
    up: Vector2<f64>,
    across: Vector2<f64>,
    half_shoulders: f64,
    hips_t: f64,
}

impl Frame {
    fn of(view: &View) -> Result<Frame, String> {
        let feet = feet_direction(view, 0.5).map_err(|e| e.to_string())?;
        let (Some(l), Some(r)) = (guessed(view, 5), guessed(view, 6)) else {
            return Err("no shoulders".into());
        };
        let hips: Vec<Vector2<f64>> = [11, 12].iter().filter_map(|&k| guessed(view, k)).collect();
        if hips.is_empty() {
            return Err("no hips".into());
        }
        let hips = hips.iter().sum::<Vector2<f64>>() / hips.len() as f64;
        let mid = (l + r) / 2.0;
        let up = -feet;
        let mut across = Vector2::new(up.y, -up.x);
        if across.dot(&(r - l)) < 0.0 {
            across = -across;
        }
        Ok(Frame {
            mid,
            up,
            across,
            half_shoulders: ((r - l).dot(&across) / 2.0).abs(),
            hips_t: (hips - mid).dot(&up),
        })
    }

    fn st(&self, p: [f64; 2]) -> (f64, f64) {
        let d = Vector2::new(p[0], p[1]) - self.mid;
        (d.dot(&self.across), d.dot(&self.up))
    }

    fn world(&self, s: f64, t: f64) -> Vector2<f64> {
        self.mid + self.across * s + self.up * t
    }
}

/// Which correction a pull makes (for the log).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Pull {
    Down,
    Out,
    Up,
}

/// One planned pull: grasp, release, what it corrects and by how much (metres).
#[derive(Clone, Debug, PartialEq)]
pub struct BandPull {
    pub kind: Pull,
    pub grasp: Vector2<f64>,
    pub release: Vector2<f64>,
    pub by_m: f64,
}

/// The next pull toward the band, or why there is none (`Ok(None)`: the cover is in the band).
pub fn plan_band(view: &View, p: &BandParams) -> Result<Option<BandPull>, String> {
    let frame = Frame::of(view)?;
    let face = FaceRegion::from_keypoints(
        view.keypoints,
        view.depth,
        view.camera,
        crate::safety::FACE_MIN_SCORE as f32,
    )
    .ok_or("no face keypoint seen")?;
    let footprint = QuiltFootprint::from_mask(view.quilt, view.depth, view.camera, 2);
    // Quilt over the head is the face guard's business; quilt hanging off the bed cannot be grasped.
    let ws = view.workspace;
    let half = ws.size / 2.0 - p.bed_margin_m;
    let on_bed =
        |q: &[f64; 2]| (q[0] - ws.center_x).abs() <= half && (q[1] - ws.center_y).abs() <= half;
    let pts: Vec<(f64, f64)> = footprint
        .points
        .iter()
        .filter(|q| on_bed(q))
        .map(|&q| frame.st(q))
        .filter(|&(_, t)| t <= ABOVE_LIMIT_M)
        .collect();
    if pts.is_empty() {
        return Err("no quilt in view".into());
    }
    let line = -p.below_shoulders_m;
    let reach = frame.half_shoulders + p.beyond_shoulders_m;
    let lanes = (2.0 * reach / LANE_M).ceil().max(1.0) as usize;
    // Each lane's quilt: its top edge and its bottom edge.
    let edges: Vec<(f64, Option<(f64, f64)>)> = (0..lanes)
        .map(|k| {
            let s = -reach + (k as f64 + 0.5) * (2.0 * reach / lanes as f64);
            let span = pts
                .iter()
                .filter(|(ps, _)| (ps - s).abs() <= LANE_M / 2.0)
                .fold(None, |m: Option<(f64, f64)>, &(_, t)| {
                    Some(m.map_or((t, t), |(lo, hi)| (lo.min(t), hi.max(t))))
                });
            (s, span)
        })
        .collect();
    let clamp = |q: Vector2<f64>| {
        Vector2::new(
            q.x.clamp(ws.center_x - half, ws.center_x + half),
            q.y.clamp(ws.center_y - half, ws.center_y + half),
        )
    };
    let pull = |kind, grasp: Vector2<f64>, to: Vector2<f64>| {
        let release = clamp(to);
        let by_m = (release - grasp).norm();
        (by_m >= p.tolerance_m).then_some(BandPull {
            kind,
            grasp,
            release,
            by_m,
        })
    };
    let top = |e: &(f64, Option<(f64, f64)>)| e.1.map(|(_, hi)| hi);

    // 1. Too high: the highest lane's quilt pulled down from its bottom edge (away from the face, and the
    // whole quilt follows a pull from its far end), or failing that from inside its top edge, clear of
    // the face.
    if let Some(&(s, Some((bottom, edge)))) = edges
        .iter()
        .filter(|e| top(e).is_some_and(|t| t > line + p.tolerance_m))
        .max_by(|a, b| {
            top(a)
                .partial_cmp(&top(b))
                .unwrap_or(std::cmp::Ordering::Equal)
        })
    {
        let by = edge - line;
        let g = frame.world(s, bottom + p.grip_m);
        let from_bottom = pull(Pull::Down, g, g - frame.up * by);
        // The bed's edge may cut the pull from the bottom short: then from the top, if that goes further.
        if from_bottom.as_ref().is_some_and(|m| m.by_m >= 0.8 * by) {
            return Ok(from_bottom);
        }
        let mut t = edge - p.grip_m;
        while t > bottom {
            let g = frame.world(s, t);
            if face.distance(g.x, g.y) >= p.grasp_keep_out_m {
                let from_top = pull(Pull::Down, g, g - frame.up * by);
                if from_top.as_ref().map(|m| m.by_m) > from_bottom.as_ref().map(|m| m.by_m) {
                    return Ok(from_top);
                }
                break;
            }
            t -= 0.01;
        }
        if from_bottom.is_some() {
            return Ok(from_bottom);
        }
        return Err(format!(
            "the edge lies {:.0} mm above its line, but no pull down is clear of the face and on the bed",
            by * 1000.0
        ));
    }

    // 2. A side of the body the quilt does not reach: the quilt's edge on that side, over the body's
    // length, pulled out past it.
    let body: Vec<(f64, f64)> = pts
        .iter()
        .copied()
        .filter(|&(_, t)| t <= line && t >= frame.hips_t - LEGS_M)
        .collect();
    let sides = body
        .iter()
        .fold(None, |m: Option<((f64, f64), (f64, f64))>, &q| {
            Some(m.map_or((q, q), |(lo, hi)| {
                (
                    if q.0 < lo.0 { q } else { lo },
                    if q.0 > hi.0 { q } else { hi },
                )
            }))
        });
    if let Some((left, right)) = sides {
        let (edge, short, sign) = if reach - right.0 >= left.0 + reach {
            (right, reach - right.0, 1.0)
        } else {
            (left, left.0 + reach, -1.0)
        };
        if short > p.tolerance_m {
            let t = edge.1.min(line - p.grip_m);
            let g = frame.world(edge.0 - sign * p.grip_m, t);
            if let Some(m) = pull(Pull::Out, g, g + frame.across * (sign * short)) {
                return Ok(Some(m));
            }
        }
    }

    // A pull up the drag rule forbids leaves the rest to try; said when nothing else is left.
    let mut blocked = None;
    // 3. Too low: the lane that stops shortest, pulled up from inside its top edge to its line
    // (shortened by the drag rule).
    if let Some(&(s, Some((_, edge)))) = edges
        .iter()
        .filter(|e| top(e).is_some_and(|t| t < line - p.tolerance_m))
        .min_by(|a, b| {
            top(a)
                .partial_cmp(&top(b))
                .unwrap_or(std::cmp::Ordering::Equal)
        })
    {
        let grasp = frame.world(s, edge - p.grip_m);
        let clear = |d: f64| {
            let shift = frame.up * d;
            drag_allowed(
                &footprint,
                &face,
                shift.x,
                shift.y,
                p.drag_keep_out_m + 0.005,
            )
        };
        let mut by = line - edge - p.settle_m;
        while by >= p.tolerance_m && !clear(by) {
            by -= 0.005;
        }
        match pull(Pull::Up, grasp, grasp + frame.up * by) {
            Some(m) => return Ok(Some(m)),
            None => {
                blocked = Some(format!(
                    "the edge lies {:.0} mm short of its line, but pulling it up would bring the quilt within {:.0} mm of the face (its nearest part lies {:.0} mm from it now)",
                    (line - edge) * 1000.0,
                    p.drag_keep_out_m * 1000.0,
                    quilt_face_distance(&footprint, &face) * 1000.0
                ))
            }
        }
    }
    if edges.iter().all(|e| e.1.is_none()) {
        return Err("no quilt across the body".into());
    }

    // 4. The body showing below the armpit line (an arm beside the quilt, a foot below it): the quilt's
    // edge nearest the part showing farthest out pulled over it.
    let armpits = line - p.armpit_below_line_m;
    let exposed: Vec<(f64, f64)> =
        QuiltFootprint::from_mask(view.infant, view.depth, view.camera, 2)
            .points
            .iter()
            .map(|&q| frame.st(q))
            .filter(|&(_, t)| t < armpits)
            .collect();
    let px_area = exposed_area_per_point(view, &frame);
    if (exposed.len() as f64) * px_area < p.max_exposed_m2 {
        return blocked.map_or(Ok(None), Err);
    }
    // Farthest out from the quilt's middle across the body, or below the hips along it.
    let feet_t = frame.hips_t - 0.1;
    let worst = exposed
        .iter()
        .copied()
        .max_by(|a, b| {
            let out = |q: &(f64, f64)| (q.0.abs() - frame.half_shoulders).max(feet_t - q.1);
            out(a)
                .partial_cmp(&out(b))
                .unwrap_or(std::cmp::Ordering::Equal)
        })
        .expect("not empty");
    if worst.0.abs() - frame.half_shoulders >= feet_t - worst.1 {
        // Out across: the quilt's side edge near that part's level.
        let sign = worst.0.signum();
        let Some(edge) = pts
            .iter()
            .filter(|(_, t)| (t - worst.1).abs() <= 0.05)
            .map(|&(s, _)| s * sign)
            .fold(None, |m: Option<f64>, s| Some(m.map_or(s, |m| m.max(s))))
        else {
            return Err("the body shows beside the quilt, but no quilt lies at its level".into());
        };
        let short = worst.0.abs() + p.cover_margin_m - edge;
        let g = frame.world(sign * (edge - p.grip_m), worst.1.min(line - p.grip_m));
        return pull(Pull::Out, g, g + frame.across * (sign * short))
            .map(Some)
            .ok_or_else(|| {
                "the body shows beside the quilt, but no pull out is left on the bed".into()
            });
    }
    // Down along: the quilt's bottom edge in that part's lane (the top edge comes down a little too; the
    // next look pulls it up).
    let Some(bottom) = pts
        .iter()
        .filter(|(s, _)| (s - worst.0).abs() <= 0.05)
        .map(|&(_, t)| t)
        .fold(None, |m: Option<f64>, t| Some(m.map_or(t, |m| m.min(t))))
    else {
        return Err("the body shows below the quilt, but no quilt lies in its lane".into());
    };
    let short = bottom - (worst.1 - p.cover_margin_m);
    let g = frame.world(worst.0, bottom + p.grip_m);
    pull(Pull::Down, g, g - frame.up * short)
        .map(Some)
        .ok_or_else(|| "the body shows below the quilt, but no pull down is left on the bed".into())
}

/// The bed area one lifted mask sample (every second pixel both ways) stands for, m², at the shoulders.
fn exposed_area_per_point(view: &View, frame: &Frame) -> f64 {
    let per_px = |q: Vector2<f64>| {
        crate::geometry::world_to_pixel(view.camera, nalgebra::Point3::new(q.x, q.y, 0.0))
    };
    match (per_px(frame.mid), per_px(frame.mid + frame.across * 0.1)) {
        (Some(a), Some(b)) => {
            let px_per_m = ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt() / 0.1;
            4.0 / (px_per_m * px_per_m).max(1e-9)
        }
        _ => 0.0,
    }
}

pub struct SpreadToBand {
    params: BandParams,
    lift_m: f64,
    slide_lift_m: f64,
}

impl NodeType for SpreadToBand {
    fn manifest() -> Manifest {
        let d = BandParams::default();
        Scene::inputs(Manifest::action(
            "SpreadToBand",
            "plans one pull that brings the quilt toward the job's goal (its top edge `below_shoulders_m` under the shoulders' line, the sides reaching beyond the arms, nothing showing below the armpit line): an edge too high is pulled down, a side short of the arms pulled out, the lane shortest of the line pulled up, a part showing covered; Failure when none is needed, or no safe pull is left (logs which)",
        ))
        .output("plan", Ty::Plan, "one manipulation")
        .param(
            "below_shoulders_m",
            d.below_shoulders_m,
            "the top edge's line lies this far below the shoulders' line, metres (the band ends at the armpits, about 4 cm below)",
        )
        .range(0.0, 0.1)
        .param("tolerance_m", d.tolerance_m, "a lane this close to its line is done, metres")
        .range(0.002, 0.1)
        .param(
            "beyond_shoulders_m",
            d.beyond_shoulders_m,
            "the quilt must reach this far beyond each shoulder (the arms), metres",
        )
        .range(0.0, 0.3)
        .param("grip_m", d.grip_m, "the grasp lies this far inside the edge, metres")
        .range(0.0, 0.1)
        .param(
            "grasp_keep_out_m",
            d.grasp_keep_out_m,
            "no grasp nearer a face keypoint than this, metres (keep at least Execute's)",
        )
        .range(0.0, 0.3)
        .param(
            "drag_keep_out_m",
            d.drag_keep_out_m,
            "a pull up is shortened until the quilt dragged by it stays this far from the face (Execute's drag rule; keep the two equal)",
        )
        .range(0.0, 0.5)
        .param("bed_margin_m", d.bed_margin_m, "releases stay this far inside the bed, metres")
        .range(0.0, 0.2)
        .param(
            "lift_m",
            0.15,
            "gripper altitude of the pulls up and out, metres: high enough that the quilt comes down over the limbs rather than sliding under them",
        )
        .range(0.02, 0.4)
        .param(
            "slide_lift_m",
            0.05,
            "gripper altitude of the pulls down, metres: low, so the quilt slides rather than folds",
        )
        .range(0.02, 0.4)
        .param(
            "settle_m",
            d.settle_m,
            "a pull up is released this far short of its line: the cloth hanging from the gripper falls forward as it is lowered, metres",
        )
        .range(0.0, 0.15)
        .param(
            "armpit_below_line_m",
            d.armpit_below_line_m,
            "the armpit line lies this far below the edge's line, metres: the body showing below it gets the quilt pulled over",
        )
        .range(0.0, 0.1)
        .param(
            "max_exposed_m2",
            d.max_exposed_m2,
            "less of the body than this showing below the armpit line is done, m² (keep it at CoverInBand's `max_exposed_m2` or below)",
        )
        .range(0.0, 0.1)
        .param(
            "cover_margin_m",
            d.cover_margin_m,
            "a part showing is covered this far past it, metres",
        )
        .range(0.0, 0.2)
    }

    fn create(p: &Params) -> Result<Self, tuck_api::NodeError> {
        Ok(SpreadToBand {
            params: BandParams {
                below_shoulders_m: p.get("below_shoulders_m")?,
                tolerance_m: p.get("tolerance_m")?,
                beyond_shoulders_m: p.get("beyond_shoulders_m")?,
                grip_m: p.get("grip_m")?,
                grasp_keep_out_m: p.get("grasp_keep_out_m")?,
                drag_keep_out_m: p.get("drag_keep_out_m")?,
                bed_margin_m: p.get("bed_margin_m")?,
                settle_m: p.get("settle_m")?,
                armpit_below_line_m: p.get("armpit_below_line_m")?,
                max_exposed_m2: p.get("max_exposed_m2")?,
                cover_margin_m: p.get("cover_margin_m")?,
            },
            lift_m: p.get("lift_m")?,
            slide_lift_m: p.get("slide_lift_m")?,
        })
    }
}

impl Node for SpreadToBand {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        let scene = Scene::read(ctx)?;
        match plan_band(&scene.view(), &self.params) {
            Ok(Some(pull)) => {
                let (what, lift) = match pull.kind {
                    Pull::Down => (
                        "the top edge pulled down toward its line",
                        self.slide_lift_m,
                    ),
                    Pull::Out => ("the side edge pulled out past the arm", self.lift_m),
                    Pull::Up => ("the top edge pulled up to its line", self.lift_m),
                };
                ctx.log(&format!(
                    "spread to band: {what}, {:.0} mm",
                    pull.by_m * 1000.0
                ));
                ctx.output(
                    "plan",
                    Value::Plan(Plan {
                        steps: vec![world_move(pull.grasp, pull.release, lift, 0.2)],
                    }),
                )?;
                Ok(Status::Success)
            }
            Ok(None) => {
                ctx.log(
                    "spread to band: the top edge is in its band, the sides reach past the arms and nothing shows below the armpit line",
                );
                Ok(Status::Failure)
            }
            Err(why) => {
                ctx.log(&format!("spread to band: no pull: {why}"));
                Ok(Status::Failure)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_scene::{quilt, with_view};
    use tuck_api::Mask;

    fn plan(quilt_mask: &Mask) -> Result<Option<BandPull>, String> {
        with_view(quilt_mask, |view| plan_band(view, &BandParams::default()))
    }

    /// The line: 2.2 cm below the shoulders (y 0.128). The reach: 7 + 6 = 13 cm each side.
    const LINE: f64 = 0.128;

    #[test]
    fn an_edge_in_its_band_with_the_sides_reached_needs_no_pull() {
        assert_eq!(plan(&quilt(&[(-0.3, -0.4, 0.3, LINE + 0.005)])), Ok(None));
    }

    #[test]
    fn a_low_edge_is_pulled_up_to_its_line_where_it_stops_shortest() {
        // 4 cm short of the line on the right, 10 cm short of it on the left.
        let uneven = quilt(&[(-0.3, -0.4, 0.0, LINE - 0.1), (0.0, -0.4, 0.3, LINE - 0.04)]);
        let pull = plan(&uneven).unwrap().unwrap();
        assert_eq!(pull.kind, Pull::Up);
        assert!(pull.grasp.x < 0.0, "{pull:?}");
        assert!(
            (pull.grasp.y - (LINE - 0.1 - 0.03)).abs() < 0.01,
            "{pull:?}"
        );
        assert!((pull.by_m - 0.1).abs() < 0.01, "{pull:?}");
        assert!((pull.release.x - pull.grasp.x).abs() < 1e-9);
    }

    #[test]
    fn an_edge_toward_the_neck_is_pulled_down_from_the_quilts_far_end() {
        // The quilt up to y 0.2, 5 cm below the nose, its far end at y −0.3.
        let pull = plan(&quilt(&[(-0.3, -0.3, 0.3, 0.2)])).unwrap().unwrap();
        assert_eq!(pull.kind, Pull::Down);
        assert!((pull.by_m - (0.2 - LINE)).abs() < 0.01, "{pull:?}");
        assert!((pull.grasp.y - (-0.3 + 0.03)).abs() < 0.01, "{pull:?}");
        assert!(pull.release.y < pull.grasp.y);
    }

    #[test]
    fn at_the_beds_edge_an_edge_too_high_is_pulled_down_from_a_grasp_clear_of_the_face() {
        // The far end at the bed's foot (y −0.42 is as far as a release may go): from there the pull
        // would be cut short, so it is grasped inside the top edge instead, clear of the face.
        let pull = plan(&quilt(&[(-0.3, -0.41, 0.3, 0.2)])).unwrap().unwrap();
        assert_eq!(pull.kind, Pull::Down);
        assert!((pull.by_m - (0.2 - LINE)).abs() < 0.01, "{pull:?}");
        assert!(pull.grasp.y > 0.0, "{pull:?}");
        let face = [(0.0, 0.25), (-0.02, 0.27), (0.02, 0.27)];
        let near = face
            .iter()
            .map(|(x, y)| ((pull.grasp.x - x).powi(2) + (pull.grasp.y - y).powi(2)).sqrt())
            .fold(f64::INFINITY, f64::min);
        assert!(
            near >= BandParams::default().grasp_keep_out_m,
            "grasp {near:.3} m from the face"
        );
    }

    #[test]
    fn a_side_short_of_the_arm_has_its_edge_pulled_out() {
        // At its line, but ending 2 cm right of the body's middle: 11 cm short of the right arm's reach.
        let pull = plan(&quilt(&[(-0.3, -0.4, 0.02, LINE)])).unwrap().unwrap();
        assert_eq!(pull.kind, Pull::Out);
        assert!((pull.by_m - 0.11).abs() < 0.01, "{pull:?}");
        assert!(pull.release.x > pull.grasp.x + 0.1, "{pull:?}");
        assert!((pull.release.y - pull.grasp.y).abs() < 1e-9);
    }

    #[test]
    fn a_pull_up_is_shortened_where_the_quilt_dragged_by_it_would_near_the_face() {
        // At its line on the right (10 cm below the nose), 10 cm short on the left: dragged up by the
        // full 10 cm, the right part would end 2 cm from the nose.
        let uneven = quilt(&[(-0.3, -0.4, 0.0, LINE - 0.1), (0.0, -0.4, 0.3, LINE)]);
        let pull = plan(&uneven).unwrap().unwrap();
        assert_eq!(pull.kind, Pull::Up);
        assert!(pull.by_m > 0.05 && pull.by_m < 0.09, "{pull:?}");
    }

    #[test]
    fn a_flap_above_the_eyes_does_not_stop_the_edge_being_pulled_up() {
        // A flap of the quilt lies over the crown, 1 cm above the eyes (inside the drag keep-out): a pull
        // toward the head moves it away from the face, so the low edge is still pulled up to its line.
        let mask = quilt(&[(-0.3, -0.4, 0.3, LINE - 0.1), (-0.01, 0.28, 0.01, 0.285)]);
        let pull = plan(&mask).unwrap().unwrap();
        assert_eq!(pull.kind, Pull::Up);
        assert!(pull.by_m > 0.05, "{pull:?}");
    }
}
