//! Decoding SimCC outputs: per keypoint, one 1-D classification over x bins and one over y.

use tuck_onnx::ndarray::ArrayView2;

/// SimCC bins per input pixel for `dw-ll_ucoco_384` (576 x bins for 288 pixels).
pub const SIMCC_SPLIT_RATIO: f32 = 2.0;

/// A keypoint in model-input pixels with its score.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimccPeak {
    pub x: f32,
    pub y: f32,
    pub score: f32,
}

/// One peak per keypoint from `simcc_x` (keypoints × x bins) and `simcc_y` (keypoints × y
/// bins): location = argmax bin / `split_ratio` along each axis (the first bin on ties, as
/// numpy's argmax), score = the smaller of the two maxima, as mmpose's and DWPose's
/// `get_simcc_maximum`.
///
/// Unlike them, the score is clamped to 0..1 (tuck's keypoint contract), and a keypoint whose
/// score is not positive keeps its location with score 0 instead of being moved to -1.
/// NaN bins are skipped; a row of NaN scores 0. Extra rows of the longer array are ignored.
pub fn decode(
    simcc_x: ArrayView2<'_, f32>,
    simcc_y: ArrayView2<'_, f32>,
    split_ratio: f32,
) -> Vec<SimccPeak> {
    simcc_x
        .rows()
        .into_iter()
        .zip(simcc_y.rows())
        .map(|(row_x, row_y)| {
            let (bin_x, max_x) = argmax(row_x.iter().copied());
            let (bin_y, max_y) = argmax(row_y.iter().copied());
            // f32::min would pick the other value over a NaN (an all-NaN row); that must be 0.
            let score = if max_x.is_nan() || max_y.is_nan() {
                0.0
            } else {
                max_x.min(max_y).clamp(0.0, 1.0)
            };
            SimccPeak {
                x: bin_x as f32 / split_ratio,
                y: bin_y as f32 / split_ratio,
                score,
            }
        })
        .collect()
}

/// Index and value of the first maximum, NaN ignored; (0, NaN) when there is none.
fn argmax(values: impl Iterator<Item = f32>) -> (usize, f32) {
    let mut best = (0, f32::NAN);
    for (i, v) in values.enumerate() {
        if v > best.1 || (best.1.is_nan() && !v.is_nan()) {
            best = (i, v);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use tuck_onnx::ndarray::array;

    #[test]
    fn location_is_the_argmax_over_the_split_ratio_and_score_the_smaller_max() {
        let x = array![[0.0, 0.1, 0.9, 0.2, 0.0], [0.3, 0.0, 0.0, 0.0, 0.2]];
        let y = array![[0.0, 0.0, 0.0, 0.6], [0.0, 0.8, 0.1, 0.0]];
        let peaks = decode(x.view(), y.view(), 2.0);
        assert_eq!(
            peaks,
            [
                SimccPeak {
                    x: 1.0,
                    y: 1.5,
                    score: 0.6
                },
                SimccPeak {
                    x: 0.0,
                    y: 0.5,
                    score: 0.3
                },
            ]
        );
    }

    #[test]
    fn ties_take_the_first_bin() {
        let x = array![[0.1, 0.5, 0.5]];
        let y = array![[0.5, 0.5]];
        let p = decode(x.view(), y.view(), 1.0)[0];
        assert_eq!((p.x, p.y), (1.0, 0.0));
    }

    #[test]
    fn scores_are_clamped_to_the_unit_interval() {
        let x = array![
            [0.0, 3.0],
            [-0.5, -0.2],
            [f32::NAN, f32::NAN],
            [f32::NAN, 0.4]
        ];
        let y = array![[2.0, 0.0], [-0.1, -0.3], [0.5, 0.1], [0.7, f32::NAN]];
        let peaks = decode(x.view(), y.view(), 2.0);
        let scores: Vec<f32> = peaks.iter().map(|p| p.score).collect();
        assert_eq!(scores, [1.0, 0.0, 0.0, 0.4]);
        // A non-positive keypoint keeps its location.
        assert_eq!((peaks[1].x, peaks[1].y), (0.5, 0.0));
        assert_eq!((peaks[3].x, peaks[3].y), (0.5, 0.0));
    }
}
