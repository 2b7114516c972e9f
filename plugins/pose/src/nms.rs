//! Person boxes and greedy non-maximum suppression, as YOLOX's demo post-processing does it.

/// An axis-aligned box in image pixels, corners (x0, y0) top-left and (x1, y1) bottom-right,
/// with the detector's score (objectness × class score).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PersonBox {
    pub x0: f32,
    pub y0: f32,
    pub x1: f32,
    pub y1: f32,
    pub score: f32,
}

impl PersonBox {
    pub fn width(&self) -> f32 {
        self.x1 - self.x0
    }

    pub fn height(&self) -> f32 {
        self.y1 - self.y0
    }

    pub fn area(&self) -> f32 {
        self.width().max(0.0) * self.height().max(0.0)
    }

    /// Intersection over union; 0 when either box is empty.
    ///
    /// Continuous areas, not the `+ 1` pixel-count convention of YOLOX's numpy `nms`: the two
    /// differ by well under a percent for person-sized boxes.
    pub fn iou(&self, other: &PersonBox) -> f32 {
        let w = (self.x1.min(other.x1) - self.x0.max(other.x0)).max(0.0);
        let h = (self.y1.min(other.y1) - self.y0.max(other.y0)).max(0.0);
        let intersection = w * h;
        let union = self.area() + other.area() - intersection;
        if union > 0.0 {
            intersection / union
        } else {
            0.0
        }
    }
}

/// Keeps the highest-scoring box, drops every remaining box overlapping it by more than
/// `iou_threshold`, and repeats. Returns the kept boxes, best first.
///
/// Boxes with a NaN score sort last rather than poisoning the order.
pub fn nms(mut boxes: Vec<PersonBox>, iou_threshold: f32) -> Vec<PersonBox> {
    boxes.sort_by(|a, b| descending_score(a.score).total_cmp(&descending_score(b.score)));
    let mut kept: Vec<PersonBox> = Vec::new();
    for candidate in boxes {
        if kept.iter().all(|k| k.iou(&candidate) <= iou_threshold) {
            kept.push(candidate);
        }
    }
    kept
}

fn descending_score(score: f32) -> f32 {
    if score.is_nan() {
        f32::INFINITY
    } else {
        -score
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn b(x0: f32, y0: f32, x1: f32, y1: f32, score: f32) -> PersonBox {
        PersonBox {
            x0,
            y0,
            x1,
            y1,
            score,
        }
    }

    #[test]
    fn iou_of_known_overlaps() {
        let a = b(0.0, 0.0, 10.0, 10.0, 1.0);
        assert_eq!(a.iou(&a), 1.0);
        // Half of a shifted by 5: intersection 50, union 150.
        assert!((a.iou(&b(5.0, 0.0, 15.0, 10.0, 1.0)) - 1.0 / 3.0).abs() < 1e-6);
        assert_eq!(a.iou(&b(20.0, 20.0, 30.0, 30.0, 1.0)), 0.0);
        // Touching edges do not overlap; an empty box overlaps nothing.
        assert_eq!(a.iou(&b(10.0, 0.0, 20.0, 10.0, 1.0)), 0.0);
        assert_eq!(
            b(3.0, 3.0, 3.0, 3.0, 1.0).iou(&b(3.0, 3.0, 3.0, 3.0, 1.0)),
            0.0
        );
    }

    #[test]
    fn keeps_the_best_of_overlapping_boxes_and_separate_ones() {
        let best = b(0.0, 0.0, 100.0, 200.0, 0.9);
        let shadow = b(5.0, 5.0, 105.0, 205.0, 0.7);
        let apart = b(300.0, 0.0, 400.0, 200.0, 0.5);
        let kept = nms(vec![apart, shadow, best], 0.45);
        assert_eq!(kept, vec![best, apart]);
    }

    #[test]
    fn overlap_equal_to_the_threshold_is_kept() {
        // IoU exactly 1/3, as in the YOLOX code, which suppresses only `ovr > nms_thr`.
        let a = b(0.0, 0.0, 10.0, 10.0, 0.9);
        let c = b(5.0, 0.0, 15.0, 10.0, 0.8);
        assert_eq!(nms(vec![a, c], a.iou(&c)).len(), 2);
        assert_eq!(nms(vec![a, c], 0.3).len(), 1);
    }

    #[test]
    fn output_is_sorted_best_first_and_nan_goes_last() {
        let boxes: Vec<PersonBox> = [0.2, f32::NAN, 0.8, 0.5]
            .iter()
            .enumerate()
            .map(|(i, &s)| {
                let x = i as f32 * 100.0;
                b(x, 0.0, x + 10.0, 10.0, s)
            })
            .collect();
        let scores: Vec<f32> = nms(boxes, 0.45).iter().map(|k| k.score).collect();
        assert_eq!(&scores[..3], &[0.8, 0.5, 0.2]);
        assert!(scores[3].is_nan());
    }
}
