//! The paper's state recognition end to end (section II.A), on whichever segmentation model is plugged in:
//! infant mask from the head points, quilt mask from the points sampled down the body axis, the
//! interference check per limb, and each interfering limb's own mask.

use crate::hull::Point;
use crate::islands::{islands_on_quilt, nearest_limb, Island};
use crate::recognition::{body_axis, check_limbs, quilt_prompt_points, LimbCheck, FACE};
use tuck_api::SegmentModel;
use tuck_api::{Interference, Keypoints, Mask, Value};
use tuck_segment::{Frame, Prompt};

pub use crate::cues::end_gap_px;
use crate::cues::*;

/// Tuning of [`recognize`]; the node exposes each as a tree parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct RecognizeParams {
    /// Spacing of the quilt prompt points along the body axis, pixels (paper: a fixed interval).
    pub interval_px: f64,
    /// Case 2: a limb interferes when the quilt's hull encloses at least this share of the limb's hull.
    pub envelopment_threshold: f64,
    /// Keypoints are widened by this radius into a limb outline, pixels.
    pub limb_radius_px: f64,
    /// Keypoints scored below this are not seen.
    pub min_score: f32,
    /// Without depth, a candidate must also lie on the quilt locally: of the pixels around its points (a
    /// ring at twice the limb radius) that are not the infant, at least this share must be quilt. The hull
    /// test alone cannot tell a limb on the quilt from one beside it inside a concavity of the quilt's
    /// outline. 0 turns it off.
    pub min_support: f64,
    /// With depth, the hull test is only a gate (this share, lower than `envelopment_threshold`, so a
    /// forearm whose elbow is off the quilt still counts) and depth decides:
    pub depth_envelopment_threshold: f64,
    /// … a limb lies on the quilt when one of its points (or a place along its bones) stands at least this high above the quilt around
    /// it, metres. In the simulator limbs on the quilt stand 3–8 cm above it; a foot or hand under the
    /// quilt, the quilt draped over it, at most 2.2 cm (a toe through the cloth, an elbow at its edge).
    pub min_lift_m: f64,
    /// With depth, a quilt prompt point must stand this high above the mattress (the quilt is a few
    /// millimetres thick); points on the bare mattress are dropped.
    pub min_quilt_height_m: f64,
    /// With depth, also this share of quilt around the limb: a limb beside the quilt stands as high above
    /// it as one lying on it, but has bed, not quilt, around it.
    pub depth_min_support: f64,
    /// With depth, a leg also needs quilt on two opposite sides of it somewhere along it (a pair of ring
    /// samples at twice the limb radius, both quilt). A leg beside the quilt after a sideways pull has
    /// quilt on one side only, and stands as high above that cloth as a leg lying on it. Not for arms:
    /// an arm on the quilt beside the torso has the infant on one side, and recall fell.
    pub both_sides: bool,
    /// With depth, case 1 (every point inside the quilt mask) does not exclude a limb: depth tells a limb
    /// under the quilt (the cloth draped over it, little lift) from one on it whose colours the segmenter
    /// took for the quilt's.
    pub depth_overrides_inside: bool,
    /// With depth, a limb also interferes when the quilt touches its visible outline at mattress level
    /// (at most this high above the mattress, metres) in at least `edge_contact_samples` places along
    /// its bones: the quilt's edge tucked under the limb's side. The camera cannot see under the limb,
    /// but cloth flat on the mattress right against it runs under it. 0 turns it off.
    pub edge_contact_m: f64,
    /// See `edge_contact_m`.
    pub edge_contact_samples: usize,
    /// With depth, an arm whose wrist or hand keypoints (seen) lie within this many pixels of the quilt
    /// mask passes the hull gate (`depth_envelopment_threshold`) whatever its share: an arm lying along
    /// the quilt's top edge, its hand on the cloth, is mostly outside the quilt's hull. Lift and support
    /// still decide. 0 turns it off.
    pub hand_at_edge_px: f64,
    /// With depth, a limb also interferes when its middle joint (elbow, knee) is hidden while its wrist
    /// or ankle is seen with at least this hull envelopment and this quilt support: it comes out from
    /// under the quilt's edge onto the cloth. Such a forearm stands hardly above the quilt bunched at
    /// that edge, so the lift test misses it. 0 turns it off.
    pub emerging_min: f64,
    /// With depth, the lift is also measured at the infant pixel standing highest above the mattress
    /// within this many pixels of each limb point: a pose model often puts a limb lying on the quilt's
    /// points a little beside it, on the cloth, where the limb shows no lift. 0 turns it off.
    pub snap_px: f64,
    /// With more than 0: a part of the infant mask apart from the body and ringed by the quilt (a shin or
    /// forearm on the cloth whose thigh or upper arm runs under it, [`crate::islands`]) lists the limb whose
    /// points lie nearest it, within this many pixels, whatever the other cues say: the camera sees it on
    /// the quilt even where the pose model put the limb's points beside it. Its pixels join the limb's
    /// mask and points.
    pub island_px: f64,
    /// Ablation, simulator only: the limbs listed are exactly those the ground truth (`limbs_on_quilt`)
    /// has on the quilt, each checked from its keypoints whatever their score (a limb the quilt hides
    /// still has a position). The masks are the perception's. It measures what the recognition's
    /// misses and false alarms cost a tree, with the primitives unchanged.
    pub from_truth: bool,
    /// When the quilt hides every face keypoint, prompt the infant with the body keypoints still seen (an
    /// empty infant mask when none is) instead of failing, so that the quilt is still found and a face
    /// guard can pull it off. Off: the paper's face prompt only, and `NoFace`.
    pub face_hidden_fallback: bool,
}

impl Default for RecognizeParams {
    fn default() -> Self {
        RecognizeParams {
            interval_px: 15.0,
            envelopment_threshold: 0.5,
            limb_radius_px: 12.0,
            min_score: 0.5,
            min_support: 0.5,
            depth_envelopment_threshold: 0.15,
            min_lift_m: 0.027,
            min_quilt_height_m: 0.003,
            depth_min_support: 0.3,
            both_sides: true,
            depth_overrides_inside: true,
            edge_contact_m: 0.0,
            edge_contact_samples: 2,
            emerging_min: 0.0,
            snap_px: 0.0,
            island_px: 0.0,
            hand_at_edge_px: 0.0,
            from_truth: false,
            face_hidden_fallback: true,
        }
    }
}

/// Everything the recognition found, kept for overlays and logs.
#[derive(Clone, Debug)]
pub struct Recognition {
    pub infant: Mask,
    pub quilt: Mask,
    /// Quilt prompt points on the infant (negatives) and off it (positives).
    pub p_in: Vec<Point>,
    pub p_out: Vec<Point>,
    pub checks: Vec<LimbCheck>,
    /// Per check, the quilt support around the limb (see [`RecognizeParams::min_support`]).
    pub support: Vec<f64>,
    /// Per check, how far the limb stands above the quilt around it, metres (`None` without depth).
    pub lift: Vec<Option<f64>>,
    /// Per check, the places along the limb where the quilt touches its outline at mattress level (see
    /// [`RecognizeParams::edge_contact_m`]; 0 without depth).
    pub edge_contacts: Vec<usize>,
    /// Per check, whether the quilt lies on two opposite sides of the limb somewhere along it (see
    /// [`RecognizeParams::both_sides`]).
    pub flanked: Vec<bool>,
    /// Per check, the part of the infant apart from the body, on the quilt, nearest this limb (see
    /// [`RecognizeParams::island_px`]).
    pub islands: Vec<Option<Island>>,
    pub interferences: Vec<Interference>,
}

#[derive(Debug, thiserror::Error)]
pub enum RecognizeError {
    #[error("no face keypoint (nose, eyes, ears) is visible: cannot prompt for the infant")]
    NoFace,
    #[error("no nose and shoulders visible: cannot find the body axis to prompt for the quilt")]
    NoBodyAxis,
    #[error("segmentation failed: {0}")]
    Segment(#[from] tuck_api::SegmentFailure),
    #[error(
        "from_truth needs the simulator's ground truth (`limbs_on_quilt`): connect `truth` to Observe's `truth` on the sim backend"
    )]
    NoTruth,
}

/// The limbs the simulator's ground truth has on the quilt, as `Limb`'s names.
fn limbs_on_quilt_truth(frame: &Frame) -> Result<Vec<String>, RecognizeError> {
    match frame.truth.and_then(|t| t.get("limbs_on_quilt")) {
        Some(Value::List(limbs)) => Ok(limbs
            .iter()
            .filter_map(|v| match v {
                Value::Text(name) => Some(name.clone()),
                _ => None,
            })
            .collect()),
        _ => Err(RecognizeError::NoTruth),
    }
}

/// The positive prompt for the infant: the paper's face points; when the quilt hides every one, the body
/// keypoints still seen (with `face_hidden_fallback`), which are on the infant too. `None` when nothing
/// usable is seen.
fn infant_prompt(kp: &Keypoints, params: &RecognizeParams) -> Option<Vec<[f32; 2]>> {
    let seen = |ks: &mut dyn Iterator<Item = usize>| -> Vec<[f32; 2]> {
        ks.filter_map(|k| kp.seen(k, params.min_score))
            .map(|p| [p[0] as f32, p[1] as f32])
            .collect()
    };
    let face = seen(&mut FACE.iter().copied());
    if !face.is_empty() {
        return Some(face);
    }
    if !params.face_hidden_fallback {
        return None;
    }
    let body = seen(&mut (FACE.len()..kp.points.len()));
    (!body.is_empty()).then_some(body)
}

pub(crate) fn empty_mask(width: u32, height: u32) -> Mask {
    Mask {
        width,
        height,
        data: vec![0; width as usize * height as usize],
    }
}

fn to_f32(points: &[Point]) -> Vec<[f32; 2]> {
    points.iter().map(|p| [p[0] as f32, p[1] as f32]).collect()
}

/// Runs the recognition on one frame.
pub fn recognize(
    frame: &Frame,
    kp: &Keypoints,
    segmenter: &mut dyn SegmentModel,
    params: &RecognizeParams,
) -> Result<Recognition, RecognizeError> {
    // Before any work: the ablation cannot run without the simulator's answer.
    let truth_on = if params.from_truth {
        Some(limbs_on_quilt_truth(frame)?)
    } else {
        None
    };
    let infant = match infant_prompt(kp, params) {
        Some(positive) => segmenter.segment(
            frame,
            &Prompt {
                positive,
                negative: Vec::new(),
            },
        )?,
        // Nothing of the infant is seen: the quilt covers it whole, face included. The quilt is still
        // found down the body axis the pose model guesses, so the face guard can pull it off.
        None if params.face_hidden_fallback => empty_mask(frame.rgb.width, frame.rgb.height),
        None => return Err(RecognizeError::NoFace),
    };
    let (p_in, axis_out) = quilt_prompt_points(kp, &infant, params.interval_px, params.min_score)
        .ok_or(RecognizeError::NoBodyAxis)?;
    let plane = frame
        .depth
        .and_then(|d| tuck_segment::support_plane(d, 0.003).map(|p| (d, p)));
    let p_out = match &plane {
        Some((depth, plane)) => quilt_points_on_something(&axis_out, depth, plane, &infant, params),
        None => axis_out,
    };
    let quilt = if p_out.is_empty() {
        // Every point down the body axis is on the infant: no quilt in sight along it.
        empty_like(&infant)
    } else {
        segmenter.segment_thin_layer(
            frame,
            &Prompt {
                positive: to_f32(&p_out),
                negative: to_f32(&p_in),
            },
        )?
    };
    let checks = check_limbs(
        kp,
        &quilt,
        params.limb_radius_px,
        params.envelopment_threshold,
        if params.from_truth {
            0.0
        } else {
            params.min_score
        },
    );
    let support: Vec<f64> = checks
        .iter()
        .map(|c| {
            c.points
                .iter()
                .map(|p| quilt_support(&[*p], &infant, &quilt, 2.0 * params.limb_radius_px))
                .fold(0.0, f64::max)
        })
        .collect();
    let limb_points: Vec<Vec<Point>> = checks
        .iter()
        .map(|c| {
            c.points
                .iter()
                .copied()
                .chain(along_limb(kp, c.limb, &infant, params))
                .collect()
        })
        .collect();
    let flanked: Vec<bool> = limb_points
        .iter()
        .map(|points| quilt_on_both_sides(points, &infant, &quilt, 2.0 * params.limb_radius_px))
        .collect();
    let lift: Vec<Option<f64>> = limb_points
        .iter()
        .map(|points| {
            let (depth, plane) = plane.as_ref()?;
            let snapped = snap_to_top(points, depth, plane, &infant, params.snap_px);
            points
                .iter()
                .chain(&snapped)
                .filter_map(|p| {
                    lift_above_quilt(
                        *p,
                        depth,
                        plane,
                        &infant,
                        &quilt,
                        2.0 * params.limb_radius_px,
                    )
                })
                .reduce(f64::max)
        })
        .collect();
    let edge_contacts: Vec<usize> = checks
        .iter()
        .map(|c| match &plane {
            Some((depth, plane)) if params.edge_contact_m > 0.0 => {
                edge_contacts(kp, c.limb, &infant, &quilt, depth, plane, params)
            }
            _ => 0,
        })
        .collect();
    let mut islands: Vec<Option<Island>> = vec![None; checks.len()];
    if params.island_px > 0.0 {
        let face: Vec<Point> = FACE
            .iter()
            .filter_map(|&k| kp.seen(k, f32::MIN_POSITIVE))
            .collect();
        for island in islands_on_quilt(&infant, &quilt, &face) {
            if let Some(i) = nearest_limb(&island, &limb_points, params.island_px) {
                // Two islands near one limb (a shin and its foot): the larger stands for it.
                if islands[i]
                    .as_ref()
                    .is_none_or(|o| o.pixels.len() < island.pixels.len())
                {
                    islands[i] = Some(island);
                }
            }
        }
    }
    let (_, feet) = body_axis(kp, params.min_score).ok_or(RecognizeError::NoBodyAxis)?;
    let negatives: Vec<[f32; 2]> = to_f32(&p_out).into_iter().chain(to_f32(&p_in)).collect();
    let mut interferences = Vec::new();
    for (i, (check, &s)) in checks.iter().zip(&support).enumerate() {
        let touched =
            params.edge_contact_m > 0.0 && edge_contacts[i] >= params.edge_contact_samples.max(1);
        let emerging = params.emerging_min > 0.0
            && plane.is_some()
            && check.envelopment >= params.emerging_min
            && s >= params.emerging_min
            && emerges_from_under(kp, check.limb, params.min_score);
        let listed = match &truth_on {
            Some(on) => on.contains(&format!("{:?}", check.limb)),
            None => {
                let hand_at_edge = params.hand_at_edge_px > 0.0
                    && check.limb.is_upper()
                    && end_gap_px(
                        kp,
                        check.limb,
                        &quilt,
                        params.min_score,
                        params.hand_at_edge_px,
                    )
                    .is_some();
                touched
                    || emerging
                    || islands[i].is_some()
                    || interferes(
                        check,
                        s,
                        lift[i],
                        flanked[i],
                        plane.is_some(),
                        hand_at_edge,
                        params,
                    )
            }
        };
        if !listed {
            continue;
        }
        let mut mask = segmenter.segment(
            frame,
            &Prompt {
                positive: to_f32(&check.points),
                negative: negatives.clone(),
            },
        )?;
        let mut points = check.points.clone();
        if let Some(island) = &islands[i] {
            island.paint(&mut mask);
            points.extend(island.samples(6));
        }
        let lowest = lowest_point(&points, &mask, feet, 2.0 * params.limb_radius_px);
        interferences.push(Interference {
            limb: check.limb,
            envelopment: check.envelopment as f32,
            points: to_f32(&points),
            mask: Some(mask),
            lowest: [lowest[0] as f32, lowest[1] as f32],
        });
    }
    Ok(Recognition {
        infant,
        quilt,
        p_in,
        p_out,
        checks,
        support,
        lift,
        edge_contacts,
        flanked,
        islands,
        interferences,
    })
}

/// One line per checked limb for the run log: every cue the decision used, and the decision, so a
/// miss or a false alarm can be traced to the cue that caused it.
pub fn check_report(r: &Recognition, kp: &Keypoints, min_score: f32) -> Vec<serde_json::Value> {
    r.checks
        .iter()
        .enumerate()
        .map(|(i, c)| {
            serde_json::json!({
                "limb": format!("{:?}", c.limb),
                "points": c.points.len(),
                "inside": c.inside_quilt,
                "envelopment": c.envelopment,
                "support": r.support[i],
                "lift_m": r.lift[i],
                "flanked": r.flanked[i],
                "edge_contacts": r.edge_contacts[i],
                "island_px": r.islands[i].as_ref().map(|o| o.pixels.len()),
                "end_gap_px": end_gap_px(kp, c.limb, &r.quilt, min_score, 64.0),
                "listed": r.interferences.iter().any(|x| x.limb == c.limb),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use tuck_api::{DepthImage, Limb};
    use tuck_segment::SupportPlane;

    fn mask(w: u32, h: u32, f: impl Fn(u32, u32) -> bool) -> Mask {
        let mut data = Vec::new();
        for y in 0..h {
            for x in 0..w {
                data.push(u8::from(f(x, y)));
            }
        }
        Mask {
            width: w,
            height: h,
            data,
        }
    }

    #[test]
    fn support_is_the_quilt_share_of_what_surrounds_a_limb() {
        let infant = mask(100, 100, |_, _| false);
        let left_half = mask(100, 100, |x, _| x < 50);
        let all = mask(100, 100, |_, _| true);
        assert_eq!(quilt_support(&[[50.0, 50.0]], &infant, &all, 10.0), 1.0);
        let half = quilt_support(&[[50.0, 50.0]], &infant, &left_half, 10.0);
        assert!((0.4..0.6).contains(&half), "{half}");
        let everywhere_infant = mask(100, 100, |_, _| true);
        assert_eq!(
            quilt_support(&[[50.0, 50.0]], &everywhere_infant, &left_half, 10.0),
            1.0
        );
    }

    #[test]
    fn with_depth_a_limb_inside_the_quilt_mask_that_stands_above_the_quilt_still_interferes() {
        // The segmenter took the suit for the quilt (case 1), but the limb stands 5 cm above the cloth.
        let check = LimbCheck {
            limb: Limb::RightArm,
            points: vec![[10.0, 10.0]],
            inside_quilt: true,
            envelopment: 1.0,
            interferes: false,
        };
        let on = RecognizeParams::default();
        assert!(interferes(&check, 0.8, Some(0.05), true, true, false, &on));
        assert!(
            !interferes(&check, 0.8, Some(0.01), true, true, false, &on),
            "draped"
        );
        assert!(
            !interferes(&check, 0.8, None, true, false, false, &on),
            "no depth: case 1"
        );
        let off = RecognizeParams {
            depth_overrides_inside: false,
            ..on
        };
        assert!(!interferes(
            &check,
            0.8,
            Some(0.05),
            true,
            true,
            false,
            &off
        ));
    }

    #[test]
    fn a_limb_flanked_by_quilt_on_one_side_only_is_not_on_both_sides() {
        // A vertical limb at x = 20; the quilt fills the image (left case) or only x > 20 (right case).
        let infant = mask(40, 40, |x, _| (18..23).contains(&x));
        let all_quilt = mask(40, 40, |x, _| !(18..23).contains(&x));
        let right_only = mask(40, 40, |x, _| x >= 23);
        let limb = [[20.5, 20.5]];
        assert!(quilt_on_both_sides(&limb, &infant, &all_quilt, 8.0));
        assert!(!quilt_on_both_sides(&limb, &infant, &right_only, 8.0));
    }

    #[test]
    fn quilt_flat_against_a_limbs_side_is_an_edge_contact_but_not_raised_or_apart() {
        // A left leg along x = 20 (hip, knee, ankle, toe keypoints), 7 px wide, on a mattress 1 m from
        // the camera; the quilt beside it on its right.
        use tuck_api::Keypoint;
        let mut points = vec![
            Keypoint {
                x: 0.0,
                y: 0.0,
                score: 0.0
            };
            133
        ];
        for (k, y) in [(11, 5.0), (13, 20.0), (15, 40.0), (17, 55.0)] {
            points[k] = Keypoint {
                x: 20.5,
                y,
                score: 1.0,
            };
        }
        let kp = Keypoints { points };
        let infant = mask(60, 60, |x, _| (17..24).contains(&x));
        let plane = SupportPlane {
            a: 0.0,
            b: 0.0,
            c: 1.0,
        };
        let params = RecognizeParams {
            edge_contact_m: 0.01,
            limb_radius_px: 4.0,
            ..RecognizeParams::default()
        };
        let contacts = |quilt_from: u32, quilt_height: f32| {
            let quilt = mask(60, 60, |x, _| x >= quilt_from);
            let depth = DepthImage {
                width: 60,
                height: 60,
                data: (0..3600)
                    .map(|i| {
                        if i % 60 >= quilt_from {
                            1.0 - quilt_height
                        } else {
                            1.0
                        }
                    })
                    .collect(),
            };
            edge_contacts(&kp, Limb::LeftLeg, &infant, &quilt, &depth, &plane, &params)
        };
        assert!(contacts(24, 0.005) >= 10, "flat against the leg");
        assert_eq!(contacts(24, 0.03), 0, "raised: draped over the leg's side");
        assert_eq!(contacts(30, 0.005), 0, "a gap of mattress between");
    }

    #[test]
    fn a_limb_emerges_from_under_when_its_middle_joint_is_hidden_and_the_next_one_seen() {
        use tuck_api::Keypoint;
        let mut kp = Keypoints {
            points: vec![
                Keypoint {
                    x: 1.0,
                    y: 1.0,
                    score: 0.9
                };
                133
            ],
        };
        assert!(!emerges_from_under(&kp, Limb::RightArm, 0.5), "all seen");
        kp.points[8].score = 0.2; // right elbow under the quilt
        assert!(emerges_from_under(&kp, Limb::RightArm, 0.5));
        assert!(!emerges_from_under(&kp, Limb::LeftArm, 0.5));
        kp.points[10].score = 0.2; // the wrist too: the arm is under the quilt
        assert!(!emerges_from_under(&kp, Limb::RightArm, 0.5));
        kp.points[13].score = 0.1;
        assert!(
            emerges_from_under(&kp, Limb::LeftLeg, 0.5),
            "knee hidden, ankle seen"
        );
    }

    #[test]
    fn the_lowest_point_follows_the_mask_near_the_limb_only() {
        // Feet toward +y; the mask runs from the wrist at y = 40 down to y = 55 and, far away, to y = 90.
        let m = mask(100, 100, |x, y| {
            (x == 20 && (40..56).contains(&y)) || (x == 80 && y == 90)
        });
        let low = lowest_point(&[[20.5, 30.0], [20.5, 40.0]], &m, [0.0, 1.0], 20.0);
        assert_eq!(low, [20.5, 55.5]);
        let empty = mask(100, 100, |_, _| false);
        assert_eq!(
            lowest_point(&[[20.5, 30.0], [20.5, 40.0]], &empty, [0.0, 1.0], 20.0),
            [20.5, 40.0]
        );
    }
}
