//! How far the pose model's keypoints lie from the simulator's ground truth, whether its left and right are
//! exchanged, and the mask IoU: the figures `tuck perceive` reports per frame and sums over a sweep.

use serde_json::{json, Value as Json};
use std::ops::Range;
use tuck_api::{Keypoint, Keypoints, Mask};

/// COCO-WholeBody's body (0–16) and feet (17–22), then its two hands (91–132): the points scored. The 68
/// face points (23–90) are left out: no model tuck runs puts them on the infant, and the truth's face points
/// say nothing about where a limb lies.
const SCORED: [Range<usize>; 2] = [0..23, 91..133];

/// The simulator's truth gives a visible point score 1, a hidden one (under the quilt) 0.2 and an index the
/// body does not define 0 (sim_backend's `truth::keypoints`); anything from this up counts as visible.
const TRUTH_VISIBLE: f32 = 0.5;

/// (left, right) COCO keypoints of the limbs: shoulders, elbows, wrists, hips, knees, ankles.
const LEFT_RIGHT: [(usize, usize); 6] = [(5, 6), (7, 8), (9, 10), (11, 12), (13, 14), (15, 16)];

/// A frame's left and right count as exchanged when at least this share (numerator, denominator) of the
/// limb pairs compared is nearer crossed than straight — a clear majority, so one confused wrist is no swap.
const SWAP_MAJORITY: (usize, usize) = (2, 3);

/// Pairs that must be compared before a frame can be called swapped.
const SWAP_MIN_PAIRS: usize = 2;

/// One frame's pose against the truth.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PoseScore {
    /// Pixel errors of the points the truth shows and the model reported (score > 0).
    pub visible: Vec<f64>,
    /// The same for points the truth has hidden (under the quilt).
    pub hidden: Vec<f64>,
    /// Points the truth defines (visible, hidden) that the model gave score 0.
    pub missed: [usize; 2],
    /// Points the truth defines (visible, hidden).
    pub defined: [usize; 2],
    pub swapped: bool,
}

fn reported(k: &Keypoint) -> bool {
    k.score > 0.0 && k.x.is_finite() && k.y.is_finite()
}

fn dist(a: &Keypoint, b: &Keypoint) -> f64 {
    f64::from(a.x - b.x).hypot(f64::from(a.y - b.y))
}

/// Scores `detected` against `truth` (both COCO-WholeBody; a shorter list lacks the points past its end).
pub fn score_pose(detected: &Keypoints, truth: &Keypoints) -> PoseScore {
    let mut s = PoseScore {
        swapped: lr_swapped(detected, truth),
        ..PoseScore::default()
    };
    for i in SCORED.iter().cloned().flatten() {
        let Some(t) = truth.points.get(i).filter(|t| t.score > 0.0) else {
            continue;
        };
        let visible = t.score >= TRUTH_VISIBLE;
        let class = usize::from(!visible);
        s.defined[class] += 1;
        match detected.points.get(i).filter(|d| reported(d)) {
            Some(d) if visible => s.visible.push(dist(d, t)),
            Some(d) => s.hidden.push(dist(d, t)),
            None => s.missed[class] += 1,
        }
    }
    s
}

/// Whether the model put the person's left limbs where the truth has the right ones: of the limb pairs both
/// sides of which the truth defines and the model reported, a clear majority is nearer crossed (detected
/// left on true right, detected right on true left) than straight.
pub fn lr_swapped(detected: &Keypoints, truth: &Keypoints) -> bool {
    let (mut compared, mut crossed) = (0usize, 0usize);
    for (l, r) in LEFT_RIGHT {
        let (Some(tl), Some(tr), Some(dl), Some(dr)) = (
            truth.points.get(l).filter(|k| k.score > 0.0),
            truth.points.get(r).filter(|k| k.score > 0.0),
            detected.points.get(l).filter(|k| reported(k)),
            detected.points.get(r).filter(|k| reported(k)),
        ) else {
            continue;
        };
        // Left and right on one pixel (a limb seen edge-on) cannot tell a swap.
        if dist(tl, tr) < 1.0 {
            continue;
        }
        compared += 1;
        crossed += usize::from(dist(dl, tr) + dist(dr, tl) < dist(dl, tl) + dist(dr, tr));
    }
    compared >= SWAP_MIN_PAIRS && crossed * SWAP_MAJORITY.1 >= SWAP_MAJORITY.0 * compared
}

/// The nearest-rank percentile (`q` in 0..=1) of `values`; `None` for none.
pub fn percentile(values: &[f64], q: f64) -> Option<f64> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let rank = (q.clamp(0.0, 1.0) * v.len() as f64).ceil() as usize;
    Some(v[rank.clamp(1, v.len()) - 1])
}

/// Intersection over union; `None` when the masks differ in size. Two empty masks agree (1).
pub fn iou(a: &Mask, b: &Mask) -> Option<f64> {
    if a.data.len() != b.data.len() || a.width != b.width {
        return None;
    }
    let (mut inter, mut union) = (0usize, 0usize);
    for (&x, &y) in a.data.iter().zip(&b.data) {
        inter += usize::from(x != 0 && y != 0);
        union += usize::from(x != 0 || y != 0);
    }
    Some(if union == 0 {
        1.0
    } else {
        inter as f64 / union as f64
    })
}

/// Frames' pose scores summed: frames, frames with a person, errors, misses and swaps.
#[derive(Clone, Debug, Default)]
pub struct PoseSummary {
    pub frames: usize,
    pub found: usize,
    visible: Vec<f64>,
    hidden: Vec<f64>,
    /// The errors of the frames whose left and right are not exchanged: a swap moves every limb point to
    /// the other side, which says nothing about how well the model places a joint.
    unswapped: [Vec<f64>; 2],
    missed: [usize; 2],
    defined: [usize; 2],
    pub swaps: usize,
}

impl PoseSummary {
    /// Adds one frame: `None` when no person was found (it counts in `frames` only).
    pub fn add(&mut self, score: Option<&PoseScore>) {
        self.frames += 1;
        let Some(s) = score else {
            return;
        };
        self.found += 1;
        self.visible.extend(&s.visible);
        self.hidden.extend(&s.hidden);
        for c in 0..2 {
            self.missed[c] += s.missed[c];
            self.defined[c] += s.defined[c];
        }
        self.swaps += usize::from(s.swapped);
        if !s.swapped {
            self.unswapped[0].extend(&s.visible);
            self.unswapped[1].extend(&s.hidden);
        }
    }

    pub fn found_fraction(&self) -> Option<f64> {
        (self.frames > 0).then(|| self.found as f64 / self.frames as f64)
    }

    /// (median, p95) of the visible and of the hidden points' errors, pixels.
    pub fn errors(&self) -> [(Option<f64>, Option<f64>); 2] {
        [&self.visible, &self.hidden].map(|v| (percentile(v, 0.5), percentile(v, 0.95)))
    }

    /// The `pose_found`, `pose_error_px` (and `pose_error_px_unswapped`), `pose_missed` and `lr_swaps`
    /// fields of the JSON line (`null` where nothing was measured, never NaN).
    pub fn json(&self) -> serde_json::Map<String, Json> {
        let errors = |[(vm, v95), (hm, h95)]: [(Option<f64>, Option<f64>); 2]| json!({ "visible_median": vm, "visible_p95": v95, "hidden_median": hm, "hidden_p95": h95 });
        let unswapped = self
            .unswapped
            .each_ref()
            .map(|v| (percentile(v, 0.5), percentile(v, 0.95)));
        let share = |c: usize| {
            (self.defined[c] > 0).then(|| self.missed[c] as f64 / self.defined[c] as f64)
        };
        let mut m = serde_json::Map::new();
        m.insert("frames".into(), json!(self.frames));
        m.insert("pose_found".into(), json!(self.found_fraction()));
        m.insert("pose_error_px".into(), errors(self.errors()));
        m.insert("pose_error_px_unswapped".into(), errors(unswapped));
        m.insert(
            "pose_points".into(),
            json!({ "visible": self.visible.len(), "hidden": self.hidden.len() }),
        );
        m.insert(
            "pose_missed".into(),
            json!({ "visible": share(0), "hidden": share(1) }),
        );
        m.insert("lr_swaps".into(), json!(self.swaps));
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An infant lying head up in the image, its left on the image's right (seen from above, face up):
    /// every scored point defined, the legs (11–22) hidden.
    fn truth() -> Keypoints {
        let mut points = vec![
            Keypoint {
                x: 0.0,
                y: 0.0,
                score: 0.0
            };
            133
        ];
        for (l, r) in LEFT_RIGHT {
            let y = 40.0 + 30.0 * l as f32;
            points[l] = Keypoint {
                x: 260.0 + l as f32,
                y,
                score: 1.0,
            };
            points[r] = Keypoint {
                x: 180.0 - l as f32,
                y,
                score: 1.0,
            };
        }
        points[0] = Keypoint {
            x: 220.0,
            y: 20.0,
            score: 1.0,
        };
        for (i, p) in points.iter_mut().enumerate() {
            if (11..23).contains(&i) {
                p.score = 0.2;
                if i >= 17 {
                    *p = Keypoint {
                        x: 200.0 + i as f32,
                        y: 400.0,
                        score: 0.2,
                    };
                }
            }
        }
        Keypoints { points }
    }

    fn mirrored(k: &Keypoints, pairs: &[(usize, usize)]) -> Keypoints {
        let mut out = k.clone();
        for &(l, r) in pairs {
            out.points.swap(l, r);
        }
        out
    }

    #[test]
    fn left_and_right_exchanged_on_every_limb_is_a_swap() {
        let t = truth();
        let d = mirrored(&t, &LEFT_RIGHT);
        assert!(lr_swapped(&d, &t));
        let s = score_pose(&d, &t);
        assert!(s.swapped);
        // The swap shows in the errors too: each limb point is ~80 px off.
        assert!(percentile(&s.visible, 0.95).unwrap() > 70.0, "{s:?}");
    }

    #[test]
    fn the_truth_itself_and_one_confused_pair_are_no_swap() {
        let t = truth();
        assert!(!lr_swapped(&t, &t));
        let one = mirrored(&t, &LEFT_RIGHT[2..3]);
        assert!(
            !lr_swapped(&one, &t),
            "one wrist pair of six is not a majority"
        );
        let four = mirrored(&t, &LEFT_RIGHT[..4]);
        assert!(lr_swapped(&four, &t), "four of six is a clear majority");
    }

    #[test]
    fn pairs_the_model_did_not_report_are_not_compared() {
        let t = truth();
        let mut d = mirrored(&t, &LEFT_RIGHT);
        // Only the shoulders are left: one pair is too few to call a swap.
        for (l, r) in &LEFT_RIGHT[1..] {
            d.points[*l].score = 0.0;
            d.points[*r].score = 0.0;
        }
        assert!(!lr_swapped(&d, &t));
    }

    #[test]
    fn visible_and_hidden_errors_are_kept_apart_and_misses_counted() {
        let t = truth();
        let mut d = t.clone();
        d.points[5].x += 3.0; // visible shoulder, 3 px off
        d.points[13].y += 4.0; // hidden knee, 4 px off
        d.points[0].score = 0.0; // the nose missed
        let s = score_pose(&d, &t);
        // Defined: nose + 6 arm points visible (7), 6 leg points + 6 feet hidden (12); no hands.
        assert_eq!(s.defined, [7, 12]);
        assert_eq!(s.missed, [1, 0]);
        assert_eq!(s.visible.len(), 6);
        assert_eq!(s.hidden.len(), 12);
        assert_eq!(percentile(&s.visible, 1.0), Some(3.0));
        assert_eq!(percentile(&s.hidden, 1.0), Some(4.0));
        assert_eq!(percentile(&s.hidden, 0.5), Some(0.0));
        assert!(!s.swapped);
    }

    #[test]
    fn a_summary_without_a_person_has_counts_and_no_numbers() {
        let mut sum = PoseSummary::default();
        sum.add(None);
        sum.add(None);
        let j = Json::Object(sum.json());
        assert_eq!(j["frames"], 2);
        assert_eq!(j["pose_found"], 0.0);
        assert!(j["pose_error_px"]["visible_median"].is_null(), "{j}");
        assert!(!j.to_string().contains("NaN"));
        let t = truth();
        sum.add(Some(&score_pose(&mirrored(&t, &LEFT_RIGHT), &t)));
        assert_eq!(sum.found, 1);
        assert_eq!(sum.swaps, 1);
        let j = Json::Object(sum.json());
        assert!(
            j["pose_error_px"]["visible_p95"].as_f64().unwrap() > 70.0,
            "{j}"
        );
        assert!(j["pose_error_px_unswapped"]["visible_p95"].is_null(), "{j}");
        assert!((sum.found_fraction().unwrap() - 1.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn percentiles_are_nearest_rank() {
        let v: Vec<f64> = (1..=20).map(f64::from).collect();
        assert_eq!(percentile(&v, 0.5), Some(10.0));
        assert_eq!(percentile(&v, 0.95), Some(19.0));
        assert_eq!(percentile(&v, 0.0), Some(1.0));
        assert_eq!(percentile(&[], 0.5), None);
        assert_eq!(percentile(&[f64::NAN], 0.5), None);
    }
}
