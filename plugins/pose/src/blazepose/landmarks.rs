//! Decoding the landmark model's outputs, as MediaPipe's `TensorsToLandmarksCalculator`,
//! `RefineLandmarksFromHeatmapCalculator` and `LandmarkProjectionCalculator` do with the
//! options of `tensors_to_pose_landmarks_and_segmentation.pbtxt` (mediapipe 0.10.21).
//!
//! `landmarks` holds 39 × `[x, y, z, visibility, presence]`: x and y in crop pixels (0..256),
//! z on the same scale (negative toward the camera, 0 at the hips' depth), visibility and
//! presence as logits. The first 33 are BlazePose's landmarks; 33 and 34 are the auxiliary
//! points MediaPipe tracks the next frame's region with, the last four are unused.

use tuck_onnx::ndarray::ArrayView3;

use super::detection::sigmoid;
use super::roi::Roi;

/// Side of the landmark model's square input.
pub const LANDMARK_INPUT_SIZE: usize = 256;
/// Landmarks in the model's `landmarks` output.
pub const MODEL_LANDMARKS: usize = 39;
/// BlazePose's body landmarks, the first of those.
pub const POSE_LANDMARKS: usize = 33;
/// Values per landmark: x, y, z, visibility, presence.
pub const VALUES_PER_LANDMARK: usize = 5;
/// Side of the `heatmap` output (1 × 64 × 64 × 39, one channel per landmark).
pub const HEATMAP_SIZE: usize = 64;
/// `kernel_size` of the heatmap refinement.
pub const HEATMAP_KERNEL: usize = 7;
/// `min_confidence_to_refine` (the option's default).
pub const MIN_CONFIDENCE_TO_REFINE: f32 = 0.5;

/// One landmark. Coordinates are normalised to the crop (0..1) after [`decode`] and
/// [`refine_from_heatmap`], image pixels after [`project`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Landmark {
    pub x: f32,
    pub y: f32,
    pub z: f32,
    /// Probability that the landmark is visible (not occluded), after the sigmoid.
    pub visibility: f32,
    /// Probability that it lies inside the image, after the sigmoid.
    pub presence: f32,
}

/// The landmarks in a flat `landmarks` output (39 × 5), coordinates divided by the input
/// size, visibility and presence through the sigmoid. `None` for a slice of another length.
pub fn decode(raw: &[f32]) -> Option<Vec<Landmark>> {
    if raw.len() != MODEL_LANDMARKS * VALUES_PER_LANDMARK {
        return None;
    }
    let size = LANDMARK_INPUT_SIZE as f32;
    Some(
        raw.chunks_exact(VALUES_PER_LANDMARK)
            .map(|v| Landmark {
                x: v[0] / size,
                y: v[1] / size,
                z: v[2] / size,
                visibility: sigmoid(v[3]),
                presence: sigmoid(v[4]),
            })
            .collect(),
    )
}

/// `RefineLandmarksFromHeatmapCalculator`: each landmark inside the crop moves to the
/// sigmoid-weighted mean cell of a `kernel` × `kernel` window of its heatmap channel (cut at
/// the heatmap's edges) around the cell it falls in, when the window's largest sigmoid is at
/// least `min_confidence`. The mean cell index divided by the heatmap size is the new position
/// (cell corners, not centres, as MediaPipe has it). Landmarks outside the heatmap stay.
///
/// `heatmap` is height × width × landmarks. MediaPipe tests the row against the width by
/// mistake (`center_col >= hm_height`); the heatmap is square, so checking the row against the
/// height, as here, differs only in skipping points below the crop that MediaPipe would pull
/// onto its last rows. Nothing happens when the channels do not match the landmarks.
pub fn refine_from_heatmap(
    landmarks: &mut [Landmark],
    heatmap: ArrayView3<'_, f32>,
    kernel: usize,
    min_confidence: f32,
) {
    let (height, width, channels) = heatmap.dim();
    if channels != landmarks.len() || height == 0 || width == 0 {
        return;
    }
    let offset = (kernel.saturating_sub(1) / 2) as i64;
    for (k, lm) in landmarks.iter_mut().enumerate() {
        // Truncation toward zero, as C++'s float → int: −0.5 cells still counts as cell 0.
        let col = (lm.x * width as f32) as i64;
        let row = (lm.y * height as f32) as i64;
        if !(0..width as i64).contains(&col) || !(0..height as i64).contains(&row) {
            continue;
        }
        let (mut sum, mut weighted_col, mut weighted_row, mut max) =
            (0.0_f32, 0.0_f32, 0.0_f32, 0.0_f32);
        for r in (row - offset).max(0)..(row + offset + 1).min(height as i64) {
            for c in (col - offset).max(0)..(col + offset + 1).min(width as i64) {
                let confidence = sigmoid(heatmap[[r as usize, c as usize, k]]);
                sum += confidence;
                max = max.max(confidence);
                weighted_col += c as f32 * confidence;
                weighted_row += r as f32 * confidence;
            }
        }
        if max >= min_confidence && sum > 0.0 {
            lm.x = weighted_col / width as f32 / sum;
            lm.y = weighted_row / height as f32 / sum;
        }
    }
}

/// Crop-normalised landmarks → image pixels through `roi` (`LandmarkProjectionCalculator`);
/// z is scaled by the region's width, so it stays on the x scale.
pub fn project(landmarks: &[Landmark], roi: &Roi) -> Vec<Landmark> {
    landmarks
        .iter()
        .map(|lm| {
            let (x, y) = roi.tensor_to_image(lm.x, lm.y);
            Landmark {
                x,
                y,
                z: lm.z * roi.width,
                ..*lm
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use tuck_onnx::ndarray::Array3;

    fn landmark(x: f32, y: f32) -> Landmark {
        Landmark {
            x,
            y,
            z: 0.0,
            visibility: 1.0,
            presence: 1.0,
        }
    }

    #[test]
    fn decode_scales_coordinates_and_squashes_the_logits() {
        let mut raw = vec![0.0_f32; 195];
        raw[..5].copy_from_slice(&[128.0, 64.0, -25.6, 0.0, 2.0]);
        raw[190..].copy_from_slice(&[256.0, 0.0, 0.0, -100.0, 100.0]);
        let lms = decode(&raw).unwrap();
        assert_eq!(lms.len(), 39);
        assert_eq!((lms[0].x, lms[0].y, lms[0].z), (0.5, 0.25, -0.1));
        assert_eq!(lms[0].visibility, 0.5);
        assert!((lms[0].presence - 0.880_797).abs() < 1e-6);
        assert_eq!(lms[38].x, 1.0);
        assert!(lms[38].visibility < 1e-30 && lms[38].presence == 1.0);
        assert_eq!(decode(&raw[..194]), None);
    }

    /// A 64×64 heatmap with one channel, logit `hot` on the given cells and −20 elsewhere.
    fn heatmap(cells: &[(usize, usize, f32)]) -> Array3<f32> {
        let mut h = Array3::from_elem((64, 64, 1), -20.0_f32);
        for &(row, col, logit) in cells {
            h[[row, col, 0]] = logit;
        }
        h
    }

    #[test]
    fn refinement_moves_to_the_weighted_mean_cell() {
        // Two hot cells at columns 10 and 12 of row 20; the point sits in cell (11, 20).
        let h = heatmap(&[(20, 10, 3.0), (20, 12, 3.0)]);
        let mut lms = [landmark(11.7 / 64.0, 20.2 / 64.0)];
        refine_from_heatmap(&mut lms, h.view(), 7, 0.5);
        // The background's sigmoid(−20) ≈ 2e-9 barely counts: the mean is (11, 20) / 64.
        assert!((lms[0].x - 11.0 / 64.0).abs() < 1e-6, "{}", lms[0].x);
        assert!((lms[0].y - 20.0 / 64.0).abs() < 1e-6, "{}", lms[0].y);
        // Unequal weights pull toward the hotter cell.
        let h = heatmap(&[(20, 10, 3.0), (20, 12, 0.0)]);
        let mut lms = [landmark(11.0 / 64.0, 20.0 / 64.0)];
        refine_from_heatmap(&mut lms, h.view(), 7, 0.5);
        let (a, b) = (sigmoid(3.0), 0.5);
        assert!((lms[0].x - (10.0 * a + 12.0 * b) / (a + b) / 64.0).abs() < 1e-5);
    }

    #[test]
    fn refinement_needs_confidence_a_window_and_a_point_inside() {
        // The hot cell is 4 columns away: outside the 7-wide window.
        let h = heatmap(&[(20, 15, 5.0)]);
        let before = landmark(11.0 / 64.0, 20.0 / 64.0);
        let mut lms = [before];
        refine_from_heatmap(&mut lms, h.view(), 7, 0.5);
        assert_eq!(lms[0], before);
        // Within the window but under the confidence threshold (sigmoid(−0.1) < 0.5).
        let h = heatmap(&[(20, 12, -0.1)]);
        refine_from_heatmap(&mut lms, h.view(), 7, 0.5);
        assert_eq!(lms[0], before);
        // Outside the crop: left alone, however hot the edge.
        let h = heatmap(&[(0, 0, 9.0), (63, 63, 9.0)]);
        for (x, y) in [(-0.1, 0.0), (0.0, 1.0), (1.2, 0.5)] {
            let mut lms = [landmark(x, y)];
            refine_from_heatmap(&mut lms, h.view(), 7, 0.5);
            assert_eq!((lms[0].x, lms[0].y), (x, y));
        }
        // Just left of the crop still truncates into column 0 and is refined, as in MediaPipe.
        let mut lms = [landmark(-0.005, 0.0)];
        refine_from_heatmap(&mut lms, h.view(), 7, 0.5);
        assert!(lms[0].x.abs() < 1e-6 && lms[0].y.abs() < 1e-6);
        // A heatmap with the wrong channel count changes nothing.
        let mut two = [before, before];
        refine_from_heatmap(&mut two, h.view(), 7, 0.5);
        assert_eq!(two, [before, before]);
    }

    #[test]
    fn the_window_is_cut_at_the_edge() {
        // Point in cell (0, 0); window rows/cols 0..=3 only. Hot cells at (0, 3) and (3, 0).
        let h = heatmap(&[(0, 3, 4.0), (3, 0, 4.0)]);
        let mut lms = [landmark(0.001, 0.001)];
        refine_from_heatmap(&mut lms, h.view(), 7, 0.5);
        assert!((lms[0].x - 1.5 / 64.0).abs() < 1e-5 && (lms[0].y - 1.5 / 64.0).abs() < 1e-5);
    }

    #[test]
    fn projection_goes_through_the_region() {
        let roi = Roi {
            center: [200.0, 100.0],
            width: 80.0,
            height: 80.0,
            rotation: std::f32::consts::FRAC_PI_2,
        };
        let mut lm = landmark(0.75, 0.5);
        lm.z = -0.25;
        let out = project(&[lm], &roi)[0];
        // +u in the crop is image +y when the crop is turned 90°.
        assert!(
            (out.x - 200.0).abs() < 1e-4 && (out.y - 120.0).abs() < 1e-4,
            "{out:?}"
        );
        assert_eq!(out.z, -20.0);
        assert_eq!((out.visibility, out.presence), (1.0, 1.0));
    }
}
