//! The face check after every manipulation, and the way back: `FaceCovered` (a condition: the quilt is on
//! or against the face, or the face keypoints vanished under it) and `UncoverFace` (a plan that grasps the
//! quilt just outside the grasp keep-out below the face and pulls it toward the feet). No model can promise
//! a quilt never slides up; the tree looks after every action and undoes it.

use crate::face_skin;
use crate::geometry::pixel_to_world;
use crate::primitives::feet_direction;
use crate::primitives::{world_move, Scene};
use crate::safety::{depth_at, FaceRegion, FACE_KEYPOINTS};
use nalgebra::Vector2;
use tuck_api::{
    Camera, Context, DepthImage, Keypoints, Manifest, Mask, Node, NodeError, NodeResult, NodeType,
    Params, Plan, RgbImage, Status, Ty, Value,
};

/// Success when the face is covered or about to be.
pub struct FaceCovered {
    min_score: f32,
    head_scale: f64,
    chin_scale: f64,
    not_skin_max: f64,
}

impl NodeType for FaceCovered {
    fn manifest() -> Manifest {
        Manifest::condition(
            "FaceCovered",
            "Success when quilt lies on the head (within `head_scale` × the nose-to-ear distance of the nose) or the nose is no longer seen",
        )
        .optional_input(
            "keypoints",
            Ty::Keypoints,
            "the infant's keypoints (this observation); none written yet counts as a covered face",
        )
        .optional_input(
            "quilt_mask",
            Ty::Mask,
            "the quilt (this observation); without it only a hidden nose counts",
        )
        .param(
            "head_scale",
            1.3,
            "the head is this many nose-to-ear distances around the nose (quilt inside it is on the face)",
        )
        .range(0.5, 3.0)
        .param(
            "chin_scale",
            1.3,
            "on the side toward the feet (from the nose toward the shoulders) the zone reaches this many nose-to-ear distances instead (the quilt's edge at the chin)",
        )
        .range(0.5, 3.0)
        .param("min_score", 0.3, "a face keypoint scored lower is hidden")
        .range(0.0, 1.0)
        .optional_input(
            "rgb",
            Ty::Rgb,
            "the camera image (this observation): with it, the chin's side of the face showing too little skin counts as covered, whatever the quilt mask says",
        )
        .param(
            "not_skin_max",
            0.3,
            "with `rgb`: the face is covered when more than this share of the chin's side of the zone is not the cheeks' skin colour",
        )
        .range(0.05, 1.0)
    }
    fn create(p: &Params) -> Result<Self, NodeError> {
        Ok(FaceCovered {
            min_score: p.get::<f64>("min_score")? as f32,
            head_scale: p.get("head_scale")?,
            chin_scale: p.get("chin_scale")?,
            not_skin_max: p.get("not_skin_max")?,
        })
    }
}

impl Node for FaceCovered {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        // No keypoints at all (no pose seen yet): a face that cannot be seen is judged covered, never clear.
        let Some(kp) = ctx.optional_input::<Keypoints>("keypoints")? else {
            ctx.log("face covered: no keypoints, the face is not seen");
            return Ok(Status::Success);
        };
        let quilt: Option<Mask> = ctx.optional_input("quilt_mask")?;
        // The nose is the face's middle: hidden, the quilt is on it (an eye or an ear still showing beside
        // a fold does not make the face clear).
        let hidden = kp.points.first().is_none_or(|p| p.score < self.min_score);
        // The head's extent in the image: the farthest face keypoint from the nose (an ear, seen from above).
        let seen: Vec<[f64; 2]> = FACE_KEYPOINTS
            .iter()
            .filter_map(|&k| kp.seen(k, self.min_score))
            .collect();
        let nose = kp.seen(0, self.min_score);
        let reach = nose.map(|nose| {
            seen.iter()
                .map(|q| ((q[0] - nose[0]).powi(2) + (q[1] - nose[1]).powi(2)).sqrt())
                .fold(0.0, f64::max)
        });
        let touching = match (nose, reach, &quilt) {
            (Some(nose), Some(reach), Some(quilt)) => {
                let radius = |scale: f64| (reach * scale).max(6.0);
                match chin_direction(&kp, nose) {
                    Some(feet) if self.chin_scale != self.head_scale => quilt_in_zone(
                        quilt,
                        nose,
                        feet,
                        radius(self.head_scale),
                        radius(self.chin_scale),
                    ),
                    _ => quilt.any_within(nose[0], nose[1], radius(self.head_scale)),
                }
            }
            _ => false,
        };
        if hidden || touching {
            ctx.log(if hidden {
                "face covered: the nose is hidden"
            } else {
                "face covered: the quilt is on the head"
            });
            return Ok(Status::Success);
        }
        if let (Some(rgb), Some(nose), Some(reach)) =
            (ctx.optional_input::<RgbImage>("rgb")?, nose, reach)
        {
            let ears: Vec<[f64; 2]> = [3, 4]
                .iter()
                .filter_map(|&k| kp.seen(k, self.min_score))
                .collect();
            let reach = reach.max(6.0);
            let feet = chin_direction(&kp, nose).unwrap_or([0.0, 1.0]);
            let across = [-feet[1], feet[0]];
            let share =
                face_skin::cheek_colour(&rgb, nose, &ears, across, reach).and_then(|skin| {
                    face_skin::not_skin_share(&rgb, nose, feet, reach * self.chin_scale, skin)
                });
            match share {
                None => {
                    ctx.log("face covered: no skin seen on the cheeks");
                    return Ok(Status::Success);
                }
                Some(s) if s > self.not_skin_max => {
                    ctx.log(&format!(
                        "face covered: {:.0}% of the chin's side is not skin",
                        100.0 * s
                    ));
                    return Ok(Status::Success);
                }
                Some(s) => ctx.log(&format!(
                    "face clear: {:.0}% of the chin's side is not skin",
                    100.0 * s
                )),
            }
        }
        Ok(Status::Failure)
    }
}

/// The image direction from the nose toward the shoulders' midpoint (guesses of covered shoulders too).
fn chin_direction(kp: &Keypoints, nose: [f64; 2]) -> Option<[f64; 2]> {
    let (l, r) = (
        kp.seen(5, f32::MIN_POSITIVE)?,
        kp.seen(6, f32::MIN_POSITIVE)?,
    );
    let d = [(l[0] + r[0]) / 2.0 - nose[0], (l[1] + r[1]) / 2.0 - nose[1]];
    let n = d[0].hypot(d[1]);
    (n > 1e-6).then(|| [d[0] / n, d[1] / n])
}

/// Whether the quilt has a pixel within `head_r` of the nose, or within `chin_r` on the side toward `feet`.
fn quilt_in_zone(quilt: &Mask, nose: [f64; 2], feet: [f64; 2], head_r: f64, chin_r: f64) -> bool {
    quilt.any_where(nose[0], nose[1], head_r.max(chin_r), |dx, dy| {
        let limit = if dx * feet[0] + dy * feet[1] > 0.0 {
            chin_r
        } else {
            head_r
        };
        dx * dx + dy * dy <= limit * limit
    })
}

/// How far from a grasp point the gripper still finds cloth (the simulator's and the twin's reach).
const GRASP_REACH_M: f64 = 0.03;

/// Whether the quilt mask has a pixel within `reach` metres of world point `at` (projected at mattress
/// height: the quilt is thin).
pub(crate) fn quilt_within(quilt: &Mask, camera: &Camera, at: (f64, f64), reach: f64) -> bool {
    let Some((u, v, depth)) =
        crate::geometry::world_to_pixel(camera, nalgebra::Point3::new(at.0, at.1, 0.0))
    else {
        return false;
    };
    quilt.any_within(u, v, reach * camera.fx / depth.max(0.1))
}

/// The quilt pixel, lifted to the world, nearest to `nose` among those at least `min_m` from it, not
/// toward the head (along `feet`, from the nose) and outside `keep_out` (a grasp there would be
/// refused); `None` when no quilt lies within 0.25 m.
fn nearest_quilt(
    quilt: &Mask,
    depth: &DepthImage,
    camera: &Camera,
    nose: [f64; 2],
    feet: [f64; 2],
    min_m: f64,
    keep_out: &dyn Fn(f64, f64) -> bool,
) -> Option<(f64, f64)> {
    let mut best: Option<(f64, (f64, f64))> = None;
    let w = quilt.width as usize;
    for (i, _) in quilt
        .data
        .iter()
        .enumerate()
        .filter(|(_, &m)| m == 1)
        .step_by(3)
    {
        let (u, v) = ((i % w) as f64 + 0.5, (i / w) as f64 + 0.5);
        let Some(d) = depth_at(depth, u, v) else {
            continue;
        };
        let p = pixel_to_world(camera, u, v, d);
        let (dx, dy) = (p.x - nose[0], p.y - nose[1]);
        let r = (dx * dx + dy * dy).sqrt();
        if r < min_m || r > 0.25 || dx * feet[0] + dy * feet[1] < 0.0 || keep_out(p.x, p.y) {
            continue;
        }
        if best.is_none_or(|b| r < b.0) {
            best = Some((r, (p.x, p.y)));
        }
    }
    best.map(|b| b.1)
}

/// A plan that pulls the quilt off the face toward the feet.
pub struct UncoverFace {
    below_m: f64,
    pull_m: f64,
    lift_m: f64,
    keep_out_m: f64,
}

/// Keypoints scored above this count as the face for the grasp's keep-out: the guesses of a face the
/// quilt hides included, as the guard's Execute (`face_min_score: 0.05`) checks them.
const GUESSED_FACE_SCORE: f32 = 0.05;

impl NodeType for UncoverFace {
    fn manifest() -> Manifest {
        Scene::inputs(Manifest::action(
            "UncoverFace",
            "grasps the quilt `below_m` below the face (outside the grasp keep-out) and pulls it `pull_m` toward the feet",
        ))
        .output("plan", Ty::Plan, "one manipulation")
        .param(
            "below_m",
            0.10,
            "grasp this far below the nose along the body (deep in the quilt, not at its edge by the chin)",
        )
        .range(0.05, 0.3)
        .param("pull_m", 0.15, "pull this far toward the feet")
        .range(0.02, 0.5)
        .param("lift_m", 0.1, "gripper altitude")
        .range(0.02, 0.4)
        .param(
            "keep_out_m",
            0.06,
            "the grasp stays this far from every face keypoint, guesses included (Execute's grasp keep-out, 5 cm, plus a margin)",
        )
        .range(0.0, 0.3)
    }
    fn create(p: &Params) -> Result<Self, NodeError> {
        Ok(UncoverFace {
            below_m: p.get("below_m")?,
            pull_m: p.get("pull_m")?,
            lift_m: p.get("lift_m")?,
            keep_out_m: p.get("keep_out_m")?,
        })
    }
}

impl Node for UncoverFace {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        let scene = Scene::read(ctx)?;
        let view = scene.view();
        let (kp, depth, camera, quilt) =
            (&scene.keypoints, &scene.depth, &scene.camera, &scene.quilt);
        let Ok(feet) = feet_direction(&view, 0.3) else {
            ctx.log("no body axis: cannot tell which way is off the face");
            return Ok(Status::Failure);
        };
        // The nose, even a low-scored guess of it (a covered nose is why this runs).
        let Some(nose) = kp
            .points
            .first()
            .filter(|p| p.score > 0.0 && p.x.is_finite())
        else {
            ctx.log("no nose estimate");
            return Ok(Status::Failure);
        };
        let (u, v) = (f64::from(nose.x), f64::from(nose.y));
        let d = depth_at(depth, u, v).unwrap_or(1.0);
        let n = pixel_to_world(camera, u, v, d);
        // The spot `below_m` down the body from the nose, well inside a quilt over the face or against
        // the chin (grasped at its very edge, the pull drags little cloth and can fold it back up over
        // the head); when the quilt is not there (it lies beside the head), the quilt nearest the face at
        // least `below_m` from the nose and not above it — grasping bare mattress would leave the face as
        // it is.
        let face = FaceRegion::from_keypoints(kp, depth, camera, GUESSED_FACE_SCORE);
        let keep_out = |x: f64, y: f64| {
            face.as_ref()
                .is_some_and(|f| f.distance(x, y) < self.keep_out_m)
        };
        let below = (n.x + feet.x * self.below_m, n.y + feet.y * self.below_m);
        let grasp =
            if quilt_within(quilt, camera, below, GRASP_REACH_M) && !keep_out(below.0, below.1) {
                below
            } else {
                nearest_quilt(
                    quilt,
                    depth,
                    camera,
                    [n.x, n.y],
                    [feet.x, feet.y],
                    self.below_m,
                    &keep_out,
                )
                .unwrap_or(below)
            };
        let release = (
            grasp.0 + feet.x * self.pull_m,
            grasp.1 + feet.y * self.pull_m,
        );
        ctx.output(
            "plan",
            Value::Plan(Plan {
                steps: vec![world_move(
                    Vector2::new(grasp.0, grasp.1),
                    Vector2::new(release.0, release.1),
                    self.lift_m,
                    0.2,
                )],
            }),
        )?;
        Ok(Status::Success)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_scene::{camera, flat_depth, quilt};
    use std::collections::BTreeMap;
    use tuck_api::{Backend, ForwardModel, Keypoint};

    /// Just enough context for a condition node: two inputs and a log.
    struct Ctx {
        values: BTreeMap<String, Value>,
        log: Vec<String>,
    }

    impl Context for Ctx {
        fn read(&self, port: &str) -> Result<Option<&Value>, NodeError> {
            Ok(self.values.get(port))
        }
        fn write(&mut self, _: &str, _: Value) -> Result<(), NodeError> {
            Ok(())
        }
        fn backend(&mut self) -> Result<&mut dyn Backend, NodeError> {
            Err(NodeError::Data("no backend".into()))
        }
        fn forward_model(&mut self, _: &str) -> Result<&mut dyn ForwardModel, NodeError> {
            Err(NodeError::Data("no models".into()))
        }
        fn now_s(&self) -> f64 {
            0.0
        }
        fn path(&self) -> &str {
            "test"
        }
        fn log(&mut self, m: &str) {
            self.log.push(m.into());
        }
    }

    fn face(score: f32) -> Keypoints {
        // Nose at (50, 50), eyes 5 px up, ears 10 px to the sides.
        let at = |x: f32, y: f32| Keypoint { x, y, score };
        Keypoints {
            points: vec![
                at(50.0, 50.0),
                at(45.0, 45.0),
                at(55.0, 45.0),
                at(40.0, 50.0),
                at(60.0, 50.0),
            ],
        }
    }

    fn quilt_below(row: u32) -> Mask {
        Mask {
            width: 100,
            height: 100,
            data: (0..100 * 100).map(|i| u8::from(i / 100 >= row)).collect(),
        }
    }

    fn covered(kp: Keypoints, quilt: Mask) -> Status {
        covered_seen(kp, Some(quilt))
    }

    fn covered_seen(kp: Keypoints, quilt: Option<Mask>) -> Status {
        let mut node = FaceCovered {
            min_score: 0.3,
            head_scale: 1.3,
            chin_scale: 1.3,
            not_skin_max: 0.5,
        };
        let mut values = BTreeMap::from([("keypoints".to_string(), Value::Keypoints(kp))]);
        if let Some(quilt) = quilt {
            values.insert("quilt_mask".to_string(), Value::Mask(quilt));
        }
        let mut ctx = Ctx {
            values,
            log: Vec::new(),
        };
        node.on_start(&mut ctx).unwrap()
    }

    #[test]
    fn a_face_never_seen_or_seen_by_nobody_counts_as_covered() {
        let mut node = FaceCovered {
            min_score: 0.3,
            head_scale: 1.3,
            chin_scale: 1.3,
            not_skin_max: 0.5,
        };
        let mut ctx = Ctx {
            values: BTreeMap::from([("quilt_mask".to_string(), Value::Mask(quilt_below(0)))]),
            log: Vec::new(),
        };
        assert_eq!(node.on_start(&mut ctx).unwrap(), Status::Success);
        assert!(ctx.log[0].contains("no keypoints"), "{:?}", ctx.log);
        // What DetectPose writes when it finds nobody: every point unseen.
        assert_eq!(covered(face(0.0), quilt_below(99)), Status::Success);
    }

    #[test]
    fn the_zone_toward_the_shoulders_can_be_narrower_than_the_head() {
        // Shoulders 30 px below the nose; the quilt from row 62, 12 px below it (the head's zone: 13 px).
        let mut kp = face(1.0);
        let at = |x: f32, y: f32| Keypoint { x, y, score: 1.0 };
        kp.points.extend([at(35.0, 80.0), at(65.0, 80.0)]);
        let covered_with = |chin_scale: f64, quilt: Mask| {
            let mut node = FaceCovered {
                min_score: 0.3,
                head_scale: 1.3,
                chin_scale,
                not_skin_max: 0.5,
            };
            let mut ctx = Ctx {
                values: BTreeMap::from([
                    ("keypoints".to_string(), Value::Keypoints(kp.clone())),
                    ("quilt_mask".to_string(), Value::Mask(quilt)),
                ]),
                log: Vec::new(),
            };
            node.on_start(&mut ctx).unwrap()
        };
        assert_eq!(covered_with(1.3, quilt_below(62)), Status::Success);
        assert_eq!(covered_with(1.1, quilt_below(62)), Status::Failure);
        // Above the head the head's zone still holds: quilt down to row 38, 12 px above the nose.
        let above = Mask {
            width: 100,
            height: 100,
            data: (0..100 * 100).map(|i| u8::from(i / 100 <= 38)).collect(),
        };
        assert_eq!(covered_with(1.1, above), Status::Success);
    }

    #[test]
    fn without_a_quilt_mask_only_a_hidden_nose_counts() {
        assert_eq!(covered_seen(face(0.1), None), Status::Success);
        assert_eq!(covered_seen(face(1.0), None), Status::Failure);
    }

    #[test]
    fn quilt_on_the_head_or_a_hidden_face_counts_as_covered() {
        // The head reaches 13 px from the nose (1.3 × the 10 px to the ears).
        assert_eq!(covered(face(1.0), quilt_below(70)), Status::Failure);
        assert_eq!(covered(face(1.0), quilt_below(60)), Status::Success);
        assert_eq!(
            covered(face(0.1), quilt_below(90)),
            Status::Success,
            "nose and eyes hidden"
        );
        let mut eye_beside_a_fold = face(1.0);
        eye_beside_a_fold.points[0].score = 0.1;
        assert_eq!(
            covered(eye_beside_a_fold, quilt_below(90)),
            Status::Success,
            "the nose hidden, an eye still seen"
        );
    }

    #[test]
    fn the_uncover_grasp_is_the_quilt_nearest_the_face_outside_the_keep_out_and_never_above_it() {
        let (camera, depth) = (camera(), flat_depth());
        let quilt = quilt(&[
            (-0.05, 0.28, 0.05, 0.33), // above the head: never pulled toward the feet from there
            (0.08, 0.10, 0.16, 0.20),  // beside the chest
        ]);
        let nose = [0.0, 0.25];
        let anywhere = |_: f64, _: f64| false;
        let (x, y) =
            nearest_quilt(&quilt, &depth, &camera, nose, [0.0, -1.0], 0.07, &anywhere).unwrap();
        let r = ((x - nose[0]).powi(2) + (y - nose[1]).powi(2)).sqrt();
        assert!((0.07..0.12).contains(&r), "({x:.3}, {y:.3}) at {r:.3} m");
        assert!(y <= nose[1] && x >= 0.079, "({x:.3}, {y:.3})");
        // Nothing within reach: the caller falls back to the spot below the face.
        let bare = crate::test_scene::quilt(&[]);
        assert!(
            nearest_quilt(&bare, &depth, &camera, nose, [0.0, -1.0], 0.07, &anywhere).is_none()
        );
        // A keypoint's keep-out (an ear guessed beside the chest) pushes the grasp past it.
        let ear = (0.10, 0.15);
        let near_ear = |x: f64, y: f64| ((x - ear.0).powi(2) + (y - ear.1).powi(2)).sqrt() < 0.06;
        let (x, y) =
            nearest_quilt(&quilt, &depth, &camera, nose, [0.0, -1.0], 0.07, &near_ear).unwrap();
        assert!(!near_ear(x, y), "({x:.3}, {y:.3})");
    }
}
