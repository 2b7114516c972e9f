//! Which of the decoder's masks to keep, and the mask itself from its logits.
//!
//! SAM's decoder predicts four masks: mask 0 for an unambiguous prompt (several points), masks 1..=3 for
//! the whole / part / subpart readings of an ambiguous one (a single click), each with a predicted IoU.
//! segment-anything picks among them with `SamOnnxModel.select_masks` (what `--return-single-mask` bakes
//! into the export): score = IoU, plus (points − 2.5) × 1000 for mask 0, where points counts the padding
//! point; the highest score wins. So one click (two points with the padding) takes the best of masks
//! 1..=3, and anything more takes mask 0. The same rule is used here on a four-mask export, so both kinds
//! of export give the same mask.

/// `Sam.mask_threshold`: a pixel is on the mask where its logit is above this.
pub const MASK_THRESHOLD: f32 = 0.0;

/// The index of the mask to keep among `iou_predictions.len()` masks, for a decoder call with
/// `points` points (padding included); `None` when there are no masks. A NaN prediction never wins.
pub fn choose_mask(iou_predictions: &[f32], points: usize) -> Option<usize> {
    if iou_predictions.len() <= 1 {
        return (!iou_predictions.is_empty()).then_some(0);
    }
    // The reweighting in f32, as the exported graph does it.
    let single_mask_bonus = (points as f32 - 2.5) * 1000.0;
    let mut best: Option<(usize, f32)> = None;
    for (k, &iou) in iou_predictions.iter().enumerate() {
        let score = if k == 0 { iou + single_mask_bonus } else { iou };
        // Strictly greater: the first of equal scores wins, as argmax does.
        if !score.is_nan() && best.is_none_or(|(_, s)| score > s) {
            best = Some((k, score));
        }
    }
    Some(best.map_or(0, |(k, _)| k))
}

/// 1 where a logit is above [`MASK_THRESHOLD`], else 0 (NaN included).
pub fn threshold(logits: impl IntoIterator<Item = f32>) -> Vec<u8> {
    logits
        .into_iter()
        .map(|v| u8::from(v > MASK_THRESHOLD))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_click_takes_the_best_multimask_output() {
        // Mask 0 has the highest IoU but is the single-mask output: a lone click does not take it.
        assert_eq!(choose_mask(&[0.95, 0.6, 0.8, 0.7], 2), Some(2));
        assert_eq!(choose_mask(&[0.1, 0.6, 0.8, 0.9], 2), Some(3));
    }

    #[test]
    fn several_points_take_the_single_mask_output() {
        assert_eq!(choose_mask(&[0.95, 0.6, 0.8, 0.7], 3), Some(0));
        assert_eq!(choose_mask(&[0.01, 0.6, 0.8, 0.99], 5), Some(0));
    }

    #[test]
    fn one_mask_is_taken_and_none_is_none() {
        assert_eq!(choose_mask(&[0.3], 2), Some(0));
        assert_eq!(choose_mask(&[0.3], 7), Some(0));
        assert_eq!(choose_mask(&[], 2), None);
    }

    #[test]
    fn ties_go_to_the_first_and_nan_never_wins() {
        assert_eq!(choose_mask(&[0.0, 0.5, 0.5, 0.1], 2), Some(1));
        assert_eq!(choose_mask(&[0.9, f32::NAN, 0.2, 0.1], 2), Some(2));
        assert_eq!(choose_mask(&[f32::NAN, 0.1, 0.2, 0.3], 3), Some(3));
        assert_eq!(choose_mask(&[f32::NAN; 4], 3), Some(0));
    }

    #[test]
    fn threshold_is_strictly_above_zero() {
        assert_eq!(
            threshold([-1.0, 0.0, 1e-6, 5.0, f32::NAN, f32::INFINITY]),
            vec![0, 0, 1, 1, 0, 1]
        );
    }
}
