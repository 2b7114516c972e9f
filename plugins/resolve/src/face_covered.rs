//! `FaceCovered`, the face check after every manipulation: a condition that succeeds when the quilt is on or
//! against the face, or the face keypoints vanished under it. No model can promise a quilt never slides up;
//! the tree looks after every action and, with `UncoverFace`, undoes it.

use crate::face_skin;
use crate::safety::FACE_KEYPOINTS;
use tuck_api::{
    Context, Keypoints, Manifest, Mask, Node, NodeError, NodeResult, NodeType, Params, RgbImage,
    Status, Ty,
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;
    use tuck_api::{Backend, ForwardModel, Keypoint, Value};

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
}
