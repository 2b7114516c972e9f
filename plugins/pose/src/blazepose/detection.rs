//! Decoding the detector's raw outputs into scored detections, and MediaPipe's weighted
//! non-maximum suppression, as `TensorsToDetectionsCalculator` and
//! `NonMaxSuppressionCalculator` do with the options of `pose_detection_cpu.pbtxt`.
//!
//! Per anchor the detector gives 12 regressor values and one classificator logit. In
//! `reverse_output_order` the 12 are `[x, y, w, h, kp0x, kp0y, … kp3x, kp3y]`, offsets in
//! input pixels (scale 224) from the anchor centre; with 1×1 anchors a coordinate decodes to
//! `raw / 224 + anchor centre` and a size to `raw / 224`. The score is `sigmoid(clamp(logit,
//! ±100))`, kept when at least 0.5.
//!
//! The four keypoints are BlazePose's alignment points: 0 the mid-hip centre, 1 a point on the
//! circle circumscribing the whole body (its distance from 0 is the radius), 2 the
//! mid-shoulder centre, 3 the same for the upper body.

use tuck_onnx::ndarray::ArrayView2;

use super::anchors::{Anchor, DETECTOR_INPUT_SIZE};

/// Regressor values per anchor: box (4) and four (x, y) keypoints.
pub const VALUES_PER_ANCHOR: usize = 12;
/// Keypoints per detection.
pub const DETECTION_KEYPOINTS: usize = 4;
/// `x_scale` = `y_scale` = `w_scale` = `h_scale`: raw offsets are in input pixels.
pub const COORD_SCALE: f32 = DETECTOR_INPUT_SIZE as f32;
/// Logits are clamped to ±this before the sigmoid (`score_clipping_thresh`).
pub const SCORE_CLIPPING: f32 = 100.0;
/// `min_score_thresh`: a detection is kept when its score is at least this.
pub const MIN_SCORE: f32 = 0.5;
/// `min_suppression_threshold`: boxes overlapping more than this are merged.
pub const NMS_IOU: f32 = 0.3;

/// A detection in the detector input's normalised coordinates (0..1 across the square).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Detection {
    pub score: f32,
    pub x_min: f32,
    pub y_min: f32,
    pub x_max: f32,
    pub y_max: f32,
    /// `[x, y]` of the four alignment keypoints.
    pub keypoints: [[f32; 2]; DETECTION_KEYPOINTS],
}

impl Detection {
    fn area(&self) -> f32 {
        (self.x_max - self.x_min).max(0.0) * (self.y_max - self.y_min).max(0.0)
    }

    /// Intersection over union, 0 when the boxes do not overlap or both are empty.
    pub fn iou(&self, other: &Detection) -> f32 {
        let w = self.x_max.min(other.x_max) - self.x_min.max(other.x_min);
        let h = self.y_max.min(other.y_max) - self.y_min.max(other.y_min);
        if w <= 0.0 || h <= 0.0 {
            return 0.0;
        }
        let intersection = w * h;
        let union = self.area() + other.area() - intersection;
        if union > 0.0 {
            intersection / union
        } else {
            0.0
        }
    }
}

/// `1 / (1 + e^-x)`.
pub fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

/// The detector's score for a logit: clamped to ±[`SCORE_CLIPPING`], then the sigmoid.
pub fn score(logit: f32) -> f32 {
    sigmoid(logit.clamp(-SCORE_CLIPPING, SCORE_CLIPPING))
}

/// Decodes one anchor's 12 regressor values.
pub fn decode_one(raw: &[f32; VALUES_PER_ANCHOR], anchor: Anchor, score: f32) -> Detection {
    let x = |v: f32| v / COORD_SCALE + anchor.x_center;
    let y = |v: f32| v / COORD_SCALE + anchor.y_center;
    let (cx, cy) = (x(raw[0]), y(raw[1]));
    let (w, h) = (raw[2] / COORD_SCALE, raw[3] / COORD_SCALE);
    let mut keypoints = [[0.0; 2]; DETECTION_KEYPOINTS];
    for (k, point) in keypoints.iter_mut().enumerate() {
        *point = [x(raw[4 + 2 * k]), y(raw[5 + 2 * k])];
    }
    Detection {
        score,
        x_min: cx - w / 2.0,
        y_min: cy - h / 2.0,
        x_max: cx + w / 2.0,
        y_max: cy + h / 2.0,
        keypoints,
    }
}

/// The detections scoring at least `min_score`, in anchor order, before NMS.
///
/// `regressors` is anchors × 12 and `classificators` anchors × 1, rows in the order of
/// `anchors`; any other shape gives nothing. Unlike MediaPipe, a detection whose score is NaN
/// or whose box or keypoints are not finite, or whose box is empty, is dropped: it can only
/// come from a broken model and would poison the NMS average.
pub fn decode(
    regressors: ArrayView2<'_, f32>,
    classificators: ArrayView2<'_, f32>,
    anchors: &[Anchor],
    min_score: f32,
) -> Vec<Detection> {
    let n = anchors.len();
    if regressors.dim() != (n, VALUES_PER_ANCHOR) || classificators.dim() != (n, 1) {
        return Vec::new();
    }
    let mut out = Vec::new();
    for ((row, logit), anchor) in regressors
        .rows()
        .into_iter()
        .zip(classificators.column(0))
        .zip(anchors)
    {
        let s = score(*logit);
        if s.is_nan() || s < min_score {
            continue;
        }
        let mut raw = [0.0; VALUES_PER_ANCHOR];
        for (r, v) in raw.iter_mut().zip(row) {
            *r = *v;
        }
        let d = decode_one(&raw, *anchor, s);
        let finite = [d.x_min, d.y_min, d.x_max, d.y_max]
            .into_iter()
            .chain(d.keypoints.iter().flatten().copied())
            .all(f32::is_finite);
        if finite && d.x_max > d.x_min && d.y_max > d.y_min {
            out.push(d);
        }
    }
    out
}

/// MediaPipe's `WEIGHTED` non-maximum suppression: take the best remaining detection, gather
/// every remaining one overlapping it by more than `iou_threshold` (itself included), and
/// replace it by their score-weighted mean box and keypoints, keeping the best one's score.
/// Repeat on what was not gathered. Returns the merged detections, best first.
///
/// Averaging, rather than keeping the best box as plain NMS does, is what MediaPipe uses for
/// BlazePose; it steadies the keypoints the crop is built from. Ties in score keep input order.
pub fn weighted_nms(mut detections: Vec<Detection>, iou_threshold: f32) -> Vec<Detection> {
    detections.sort_by(|a, b| b.score.total_cmp(&a.score));
    let mut remaining = detections;
    let mut out = Vec::new();
    while let Some(best) = remaining.first().copied() {
        // The best one always goes (MediaPipe gathers it through its own IoU of 1; an empty box
        // has IoU 0 with itself, and there MediaPipe stops instead).
        let mut candidates = Vec::new();
        let mut rest = Vec::new();
        for (i, d) in remaining.into_iter().enumerate() {
            if i == 0 || d.iou(&best) > iou_threshold {
                candidates.push(d);
            } else {
                rest.push(d);
            }
        }
        let total: f32 = candidates.iter().map(|d| d.score).sum();
        let mut merged = best;
        if candidates.len() > 1 && total > 0.0 {
            let mean = |f: &dyn Fn(&Detection) -> f32| {
                candidates.iter().map(|d| f(d) * d.score).sum::<f32>() / total
            };
            merged.x_min = mean(&|d| d.x_min);
            merged.y_min = mean(&|d| d.y_min);
            merged.x_max = mean(&|d| d.x_max);
            merged.y_max = mean(&|d| d.y_max);
            for k in 0..DETECTION_KEYPOINTS {
                merged.keypoints[k] = [mean(&|d| d.keypoints[k][0]), mean(&|d| d.keypoints[k][1])];
            }
        }
        out.push(merged);
        remaining = rest;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::blazepose::anchors::anchors;
    use tuck_onnx::ndarray::Array2;

    #[test]
    fn scores_are_clipped_sigmoids() {
        assert_eq!(score(0.0), 0.5);
        assert!((score(2.0) - 0.880_797).abs() < 1e-6);
        assert_eq!(score(1e6), score(100.0));
        assert_eq!(score(-1e6), score(-100.0));
        // In f32 (as in MediaPipe's float) e^100 overflows: the clipped floor is exactly 0.
        assert_eq!(score(-1e6), 0.0);
        assert!(score(-50.0) > 0.0);
        assert!(score(f32::NAN).is_nan());
    }

    #[test]
    fn one_anchor_decodes_exactly() {
        // Anchor at (0.25, 0.75); offsets in 224ths.
        let anchor = Anchor {
            x_center: 0.25,
            y_center: 0.75,
        };
        let raw = [
            22.4, -11.2, 56.0, 112.0, // box: centre (+0.1, -0.05), size 0.25 × 0.5
            0.0, 0.0, 22.4, 22.4, -44.8, 0.0, 0.0, 224.0,
        ];
        let d = decode_one(&raw, anchor, 0.9);
        let close = |a: f32, b: f32| (a - b).abs() < 1e-6;
        assert!(close(d.x_min, 0.35 - 0.125) && close(d.x_max, 0.35 + 0.125));
        assert!(close(d.y_min, 0.70 - 0.25) && close(d.y_max, 0.70 + 0.25));
        let want = [[0.25, 0.75], [0.35, 0.85], [0.05, 0.75], [0.25, 1.75]];
        for (got, want) in d.keypoints.iter().zip(want) {
            assert!(close(got[0], want[0]) && close(got[1], want[1]), "{got:?}");
        }
        assert_eq!(d.score, 0.9);
    }

    #[test]
    fn decode_keeps_scores_from_the_threshold_up_and_drops_broken_rows() {
        let all = anchors();
        let n = all.len();
        let mut reg = Array2::<f32>::zeros((n, 12));
        let mut cls = Array2::<f32>::from_elem((n, 1), -10.0);
        for i in [5, 700, 2000, 2001, 2002, 2003] {
            reg[[i, 2]] = 44.8;
            reg[[i, 3]] = 44.8;
            cls[[i, 0]] = 3.0;
        }
        cls[[700, 0]] = 0.0; // exactly 0.5: kept (at least the threshold)
        cls[[2000, 0]] = -0.01; // just under
        cls[[2001, 0]] = f32::NAN;
        reg[[2002, 7]] = f32::INFINITY; // a keypoint not finite
        reg[[2003, 2]] = 0.0; // an empty box
        let got = decode(reg.view(), cls.view(), &all, MIN_SCORE);
        assert_eq!(got.len(), 2, "{got:?}");
        assert_eq!(got[0].keypoints[0], [all[5].x_center, all[5].y_center]);
        assert_eq!(got[1].score, 0.5);
        assert!((got[0].x_max - got[0].x_min - 0.2).abs() < 1e-6);
        // The wrong number of rows is refused, not indexed out of range.
        let short = Array2::<f32>::zeros((10, 12));
        assert!(decode(short.view(), cls.view(), &all, MIN_SCORE).is_empty());
    }

    fn det(x: f32, score: f32, keypoint_x: f32) -> Detection {
        Detection {
            score,
            x_min: x,
            y_min: 0.0,
            x_max: x + 0.2,
            y_max: 0.4,
            keypoints: [[keypoint_x, 0.1]; DETECTION_KEYPOINTS],
        }
    }

    #[test]
    fn weighted_nms_averages_overlapping_detections_by_score() {
        // a and b overlap (IoU 0.6); c is apart.
        let a = det(0.10, 0.9, 0.2);
        let b = det(0.15, 0.6, 0.5);
        let c = det(0.60, 0.8, 0.7);
        assert!((a.iou(&b) - 0.6).abs() < 1e-5);
        let out = weighted_nms(vec![b, c, a], NMS_IOU);
        assert_eq!(out.len(), 2, "{out:?}");
        let m = out[0];
        assert_eq!(m.score, 0.9, "the best one's score");
        let w = |va: f32, vb: f32| (0.9 * va + 0.6 * vb) / 1.5;
        assert!((m.x_min - w(0.10, 0.15)).abs() < 1e-6);
        assert!((m.x_max - w(0.30, 0.35)).abs() < 1e-6);
        assert!((m.keypoints[2][0] - w(0.2, 0.5)).abs() < 1e-6);
        assert!((m.keypoints[2][1] - 0.1).abs() < 1e-6);
        assert_eq!(out[1], c, "alone, unchanged");
    }

    #[test]
    fn weighted_nms_at_the_threshold_and_empty_boxes() {
        let a = det(0.10, 0.9, 0.2);
        let b = det(0.125, 0.6, 0.5);
        // An overlap equal to the threshold is not merged.
        let iou = a.iou(&b);
        assert_eq!(weighted_nms(vec![a, b], iou), vec![a, b]);
        // An empty box overlaps nothing, itself included, and still comes out once.
        let mut empty = det(0.5, 0.95, 0.0);
        empty.x_max = empty.x_min;
        assert_eq!(weighted_nms(vec![a, empty], NMS_IOU), vec![empty, a]);
        assert!(weighted_nms(Vec::new(), NMS_IOU).is_empty());
    }
}
