//! The hand stage: MediaPipe's "full" hand landmark model on a region each BlazePose hand gives,
//! its 21 points onto COCO-WholeBody's hands (91–111 left, 112–132 right, the same order).
//!
//! The region follows MediaPipe Holistic (mediapipe 0.10.21, `hand_landmarks_from_pose_cpu`):
//! dropped when the pose wrist's visibility is at most 0.1; otherwise centred on an estimated
//! middle-finger knuckle `(2·index + pinky) / 3`, side twice its distance from the wrist, turned so
//! wrist → knuckle points up (`HandDetectionsFromPoseToRectsCalculator`). Holistic then enlarges
//! that 2.7 times for its hand re-crop model, which tuck does not run; instead the landmark model
//! runs twice: first on the pose's square enlarged [`POSE_ROI_SCALE`] times, then, when it found a
//! hand, on the region its own landmarks give (MediaPipe Hands' `hand_landmark_landmarks_to_roi`:
//! the stable points' box turned with the wrist → knuckles direction, moved a tenth of its height
//! toward the fingers, squared, doubled), the region MediaPipe would track the hand with on the
//! next frame. The second pass's points are kept. The palm detector is not used (the pose already
//! says where each hand is).

use tuck_api::{Keypoint, RgbImage};
use tuck_onnx::ndarray::Ix1;
use tuck_onnx::{Model, OnnxError, Signature, TensorSpec};

use super::landmarks::Landmark;
use super::roi::{self, normalize_radians, Border, Roi};
use super::{batch_item, IMAGE_INPUT};
use crate::{check_image, PoseError};

/// Side of the hand model's square input.
pub const HAND_INPUT_SIZE: usize = 224;
/// Points per hand, in MediaPipe's order, which is COCO-WholeBody's: wrist; thumb CMC, MCP, IP,
/// tip; index, middle, ring, pinky MCP, PIP, DIP, tip.
pub const HAND_POINTS: usize = 21;
/// The hand model's input range (`hand_landmark_cpu`: `output_tensor_float_range` 0..1).
pub const HAND_RANGE: (f32, f32) = (0.0, 1.0);
/// The hand model's outputs, in signature order.
pub const HAND_LANDMARKS: &str = "landmarks";
pub const HAND_FLAG: &str = "hand_flag";
pub const HANDEDNESS: &str = "handedness";
pub const HAND_WORLD_LANDMARKS: &str = "world_landmarks";

/// Hand presence (already a probability) from which a hand counts as found (MediaPipe's
/// `ThresholdingCalculator` in `hand_landmark_cpu`).
pub const HAND_PRESENCE: f32 = 0.5;
/// A pose wrist at most this visible gives no hand region (Holistic's
/// `hand_visibility_from_hand_landmarks_from_pose`).
pub const WRIST_VISIBILITY: f32 = 0.1;
/// The pose's hand square (side twice wrist → knuckle) is enlarged this much for the first pass.
/// MediaPipe's own tracking region is about 2.8 × that distance across; the pose's hand points
/// are rougher than the hand model's, so the first look is wider (4 × that distance).
pub const POSE_ROI_SCALE: f32 = 2.0;
/// `hand_landmark_landmarks_to_roi`'s `RectTransformationCalculator`: scale 2, `shift_y` −0.1,
/// square on the long side.
pub const LANDMARK_ROI_SCALE: f32 = 2.0;
pub const LANDMARK_ROI_SHIFT_Y: f32 = -0.1;
/// The hand points `hand_landmark_landmarks_to_roi` keeps for the box: wrist, thumb CMC to IP,
/// and the MCP and PIP of each finger (tips and DIPs move too much).
const STABLE_POINTS: [usize; 12] = [0, 1, 2, 3, 5, 6, 9, 10, 13, 14, 17, 18];

/// Shown when the hand model file is missing.
pub const HAND_HINT: &str =
    "the hand model is committed as plugins/pose/models/blazepose/hand_landmark_full.onnx \
     (rebuild it with `python3 plugins/pose/scripts/convert_blazepose.py`)";

/// `hand_landmark_full.onnx`: `image` f32[1, 224, 224, 3] → `landmarks` f32[1, 63],
/// `hand_flag` f32[1, 1], `handedness` f32[1, 1], `world_landmarks` f32[1, 63].
pub fn hand_signature() -> Signature {
    let side = Some(HAND_INPUT_SIZE);
    Signature::new(HAND_HINT)
        .input(TensorSpec::f32(
            IMAGE_INPUT,
            &[Some(1), side, side, Some(3)],
        ))
        .output(TensorSpec::f32(
            HAND_LANDMARKS,
            &[Some(1), Some(HAND_POINTS * 3)],
        ))
        .output(TensorSpec::f32(HAND_FLAG, &[Some(1), Some(1)]))
        .output(TensorSpec::f32(HANDEDNESS, &[Some(1), Some(1)]))
        .output(TensorSpec::f32(
            HAND_WORLD_LANDMARKS,
            &[Some(1), Some(HAND_POINTS * 3)],
        ))
}

/// The committed `hand_landmark_full.onnx`.
pub fn default_hand_path() -> std::path::PathBuf {
    super::default_model_dir().join("hand_landmark_full.onnx")
}

/// The person's left or right hand.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    Left,
    Right,
}

impl Side {
    pub const BOTH: [Side; 2] = [Side::Left, Side::Right];

    /// BlazePose's wrist, pinky and index landmarks of this hand.
    pub fn pose_landmarks(self) -> (usize, usize, usize) {
        match self {
            Side::Left => (15, 17, 19),
            Side::Right => (16, 18, 20),
        }
    }

    /// The first of this hand's 21 COCO-WholeBody keypoints (its wrist).
    pub fn first_keypoint(self) -> usize {
        match self {
            Side::Left => 91,
            Side::Right => 112,
        }
    }
}

/// `HandDetectionsFromPoseToRectsCalculator`, then the square enlarged `scale` times: `None` when
/// the wrist is not visible enough, or the points are degenerate.
pub fn roi_from_pose(pose: &[Landmark], side: Side, scale: f32) -> Option<Roi> {
    let (wrist, pinky, index) = side.pose_landmarks();
    let (wrist, pinky, index) = (pose.get(wrist)?, pose.get(pinky)?, pose.get(index)?);
    // NaN visibility counts as hidden.
    if wrist.visibility.is_nan() || wrist.visibility <= WRIST_VISIBILITY {
        return None;
    }
    let middle = [
        (2.0 * index.x + pinky.x) / 3.0,
        (2.0 * index.y + pinky.y) / 3.0,
    ];
    // The body region's maker gives the same square: side 2·|scale point − centre|, rotation
    // π/2 − atan2(−dy, dx) of centre → scale point; the point one knuckle-distance past the
    // knuckle, away from the wrist, makes that vector wrist → knuckle.
    let away = [2.0 * middle[0] - wrist.x, 2.0 * middle[1] - wrist.y];
    Roi::from_alignment_points(middle, away, scale)
}

/// `hand_landmark_landmarks_to_roi`: the region the hand's own landmarks (image pixels, 21)
/// give; `None` for fewer points or a degenerate box.
pub fn roi_from_hand(points: &[[f32; 2]]) -> Option<Roi> {
    if points.len() < HAND_POINTS {
        return None;
    }
    let stable: Vec<[f32; 2]> = STABLE_POINTS.iter().map(|&i| points[i]).collect();
    // `HandLandmarksToRectCalculator`: the rotation from the wrist to the mean of the middle
    // knuckle and the index and ring knuckles' midpoint (stable points 4, 6, 8).
    let (i, m, r) = (stable[4], stable[6], stable[8]);
    let target = [
        ((i[0] + r[0]) / 2.0 + m[0]) / 2.0,
        ((i[1] + r[1]) / 2.0 + m[1]) / 2.0,
    ];
    let wrist = stable[0];
    let rotation = normalize_radians(
        std::f32::consts::FRAC_PI_2 - (-(target[1] - wrist[1])).atan2(target[0] - wrist[0]),
    );
    // The box of the points in the rotated frame, about the axis-aligned box's centre.
    let (min, max) = bounds(&stable);
    let centre = [(min[0] + max[0]) / 2.0, (min[1] + max[1]) / 2.0];
    let (sin, cos) = rotation.sin_cos();
    let turned: Vec<[f32; 2]> = stable
        .iter()
        .map(|p| {
            let (dx, dy) = (p[0] - centre[0], p[1] - centre[1]);
            [cos * dx + sin * dy, -sin * dx + cos * dy]
        })
        .collect();
    let (tmin, tmax) = bounds(&turned);
    let (pu, pv) = ((tmin[0] + tmax[0]) / 2.0, (tmin[1] + tmax[1]) / 2.0);
    let (width, height) = (tmax[0] - tmin[0], tmax[1] - tmin[1]);
    // `RectTransformationCalculator`: shift by a share of the height along the region's own
    // y axis, then square on the long side and scale.
    let (u, v) = (pu, pv + LANDMARK_ROI_SHIFT_Y * height);
    let side = width.max(height) * LANDMARK_ROI_SCALE;
    let roi = Roi {
        center: [centre[0] + cos * u - sin * v, centre[1] + sin * u + cos * v],
        width: side,
        height: side,
        rotation,
    };
    (side.is_finite() && side > 0.0 && roi.center.iter().all(|c| c.is_finite())).then_some(roi)
}

fn bounds(points: &[[f32; 2]]) -> ([f32; 2], [f32; 2]) {
    points.iter().fold(
        ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]),
        |(lo, hi), p| {
            (
                [lo[0].min(p[0]), lo[1].min(p[1])],
                [hi[0].max(p[0]), hi[1].max(p[1])],
            )
        },
    )
}

/// What the hand model found in one region.
#[derive(Clone, Debug, PartialEq)]
pub struct HandLandmarks {
    /// The region the model saw.
    pub roi: Roi,
    /// The model's probability that a hand is in it.
    pub presence: f32,
    /// The model's handedness score (MediaPipe reads it as "Right" above 0.5, for a mirrored
    /// image); kept for inspection, the side comes from the pose.
    pub handedness: f32,
    /// The 21 points, image pixels.
    pub points: Vec<[f32; 2]>,
}

/// The hand landmark model, loaded and checked against its signature.
#[derive(Debug)]
pub struct HandModel {
    model: Model,
    /// Presence from which a hand counts as found.
    pub presence: f32,
}

impl HandModel {
    /// Loads `hand_landmark_full.onnx` (or a model with its signature); a missing file is an
    /// error naming it and where the committed one is.
    pub fn load(path: impl AsRef<std::path::Path>) -> Result<HandModel, OnnxError> {
        Ok(HandModel {
            model: Model::load(path.as_ref(), &hand_signature())?,
            presence: HAND_PRESENCE,
        })
    }

    /// The model once on `roi` of `rgb`, whatever its presence. A degenerate region is an error.
    pub fn run(&mut self, rgb: &RgbImage, roi: &Roi) -> Result<HandLandmarks, PoseError> {
        check_image(rgb)?;
        let input = roi::tensor(rgb, roi, HAND_INPUT_SIZE, HAND_RANGE, Border::Replicate)
            .ok_or(PoseError::DegenerateRoi(*roi))?;
        let outputs = self
            .model
            .run_f32(&[(IMAGE_INPUT, input.view().into_dyn())])?;
        let first = |index: usize| -> Result<Vec<f32>, PoseError> {
            Ok(batch_item::<Ix1>(&self.model, &outputs, index)?.to_vec())
        };
        let (raw, flag, handedness) = (first(0)?, first(1)?, first(2)?);
        if raw.len() != HAND_POINTS * 3 {
            return Err(PoseError::UnexpectedOutput {
                path: self.model.path().to_path_buf(),
                detail: format!("`{HAND_LANDMARKS}` has {} values", raw.len()),
            });
        }
        let size = HAND_INPUT_SIZE as f32;
        let points = raw
            .chunks_exact(3)
            .map(|p| {
                let (x, y) = roi.tensor_to_image(p[0] / size, p[1] / size);
                [x, y]
            })
            .collect();
        Ok(HandLandmarks {
            roi: *roi,
            presence: flag.first().copied().unwrap_or(0.0),
            handedness: handedness.first().copied().unwrap_or(0.0),
            points,
        })
    }

    /// The hand at `side` of a BlazePose `pose` (33 landmarks, image pixels): the two passes
    /// described in the module. `None` when the wrist is not visible enough or either pass's
    /// presence is under [`HandModel::presence`].
    pub fn hand(
        &mut self,
        rgb: &RgbImage,
        pose: &[Landmark],
        side: Side,
    ) -> Result<Option<HandLandmarks>, PoseError> {
        let Some(first_roi) = roi_from_pose(pose, side, POSE_ROI_SCALE) else {
            return Ok(None);
        };
        let first = self.run(rgb, &first_roi)?;
        if !self.found(&first) {
            return Ok(None);
        }
        let Some(second_roi) = roi_from_hand(&first.points) else {
            return Ok(None);
        };
        let second = self.run(rgb, &second_roi)?;
        Ok(self.found(&second).then_some(second))
    }

    fn found(&self, hand: &HandLandmarks) -> bool {
        // NaN presence is no hand.
        hand.presence >= self.presence
    }
}

/// Writes `hand`'s 21 points onto `side`'s COCO-WholeBody keypoints, each scored with the hand's
/// presence (the model gives no per-point confidence). The hand's wrist replaces the pose wrist
/// BlazePose put on the hand root (91, 112); the body's wrist (9, 10) stays the pose's.
pub fn to_wholebody(hand: &HandLandmarks, side: Side, points: &mut [Keypoint]) {
    let score = hand.presence.clamp(0.0, 1.0);
    let first = side.first_keypoint();
    for (k, p) in hand.points.iter().take(HAND_POINTS).enumerate() {
        if let Some(point) = points.get_mut(first + k) {
            *point = Keypoint {
                x: p[0],
                y: p[1],
                score,
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::{FRAC_PI_2, PI};

    fn pose_with_hand(
        wrist: [f32; 2],
        pinky: [f32; 2],
        index: [f32; 2],
        vis: f32,
    ) -> Vec<Landmark> {
        let mut pose = vec![
            Landmark {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                visibility: 1.0,
                presence: 1.0,
            };
            33
        ];
        for (k, p) in [(16, wrist), (18, pinky), (20, index)] {
            pose[k].x = p[0];
            pose[k].y = p[1];
        }
        pose[16].visibility = vis;
        pose
    }

    #[test]
    fn signature_is_the_converted_model() {
        assert_eq!(
            hand_signature().to_string(),
            "(image: f32[1, 224, 224, 3]) -> (landmarks: f32[1, 63], hand_flag: f32[1, 1], \
             handedness: f32[1, 1], world_landmarks: f32[1, 63])"
        );
    }

    #[test]
    fn the_pose_region_sits_on_the_knuckles_and_points_the_fingers_up() {
        // Wrist at the origin, knuckles 30 px to the right: middle at (30, 0) when the pinky and
        // index points are (30, ±…) weighted 1:2.
        let pose = pose_with_hand([0.0, 0.0], [30.0, 15.0], [30.0, -7.5], 0.9);
        let roi = roi_from_pose(&pose, Side::Right, 1.0).unwrap();
        assert!(
            (roi.center[0] - 30.0).abs() < 1e-4 && roi.center[1].abs() < 1e-4,
            "{roi:?}"
        );
        assert!((roi.width - 60.0).abs() < 1e-3 && roi.width == roi.height);
        // Fingers to the image's right: the crop is turned a quarter so that they point up in it.
        assert!((roi.rotation - FRAC_PI_2).abs() < 1e-5, "{}", roi.rotation);
        // The crop's top centre is toward the fingers, its bottom centre toward the wrist.
        let (tx, _) = roi.tensor_to_image(0.5, 0.0);
        let (bx, _) = roi.tensor_to_image(0.5, 1.0);
        assert!(tx > bx, "top {tx}, bottom {bx}");
        // Fingers up in the image: no rotation.
        let pose = pose_with_hand([0.0, 0.0], [0.0, -30.0], [0.0, -30.0], 0.9);
        assert!(
            roi_from_pose(&pose, Side::Right, 2.0)
                .unwrap()
                .rotation
                .abs()
                < 1e-6
        );
        // Fingers down: a half turn.
        let pose = pose_with_hand([0.0, 0.0], [0.0, 30.0], [0.0, 30.0], 0.9);
        let down = roi_from_pose(&pose, Side::Right, 2.0).unwrap();
        assert!((down.rotation.abs() - PI).abs() < 1e-5);
        assert!((down.width - 120.0).abs() < 1e-3);
    }

    #[test]
    fn no_pose_region_for_a_hidden_wrist_or_degenerate_points() {
        let pose = pose_with_hand([0.0, 0.0], [30.0, 0.0], [30.0, 0.0], 0.1);
        assert_eq!(roi_from_pose(&pose, Side::Right, 2.0), None);
        let pose = pose_with_hand([0.0, 0.0], [30.0, 0.0], [30.0, 0.0], f32::NAN);
        assert_eq!(roi_from_pose(&pose, Side::Right, 2.0), None);
        let pose = pose_with_hand([5.0, 5.0], [5.0, 5.0], [5.0, 5.0], 0.9);
        assert_eq!(roi_from_pose(&pose, Side::Right, 2.0), None);
        assert_eq!(roi_from_pose(&pose[..20], Side::Right, 2.0), None);
    }

    /// A hand pointing up: wrist at (100, 200), knuckles on y = 160, PIPs on y = 140.
    fn upright_hand() -> Vec<[f32; 2]> {
        let mut p = vec![[100.0, 150.0]; 21];
        p[0] = [100.0, 200.0];
        p[1] = [85.0, 190.0];
        p[2] = [78.0, 180.0];
        p[3] = [74.0, 170.0];
        for (finger, x) in [(5, 88.0), (9, 100.0), (13, 112.0), (17, 122.0)] {
            p[finger] = [x, 160.0];
            p[finger + 1] = [x, 140.0];
            p[finger + 2] = [x, 130.0];
            p[finger + 3] = [x, 120.0];
        }
        p
    }

    #[test]
    fn the_hand_region_boxes_the_stable_points_like_mediapipe() {
        let roi = roi_from_hand(&upright_hand()).unwrap();
        assert!(roi.rotation.abs() < 1e-6, "{}", roi.rotation);
        // Box x 74..122 (48), y 140..200 (60): centre (98, 170), shifted 6 px up, side 120.
        assert!((roi.width - 120.0).abs() < 1e-3, "{roi:?}");
        assert!((roi.center[0] - 98.0).abs() < 1e-3, "{roi:?}");
        assert!((roi.center[1] - 164.0).abs() < 1e-3, "{roi:?}");
        // Turned a quarter (fingers to the right), the region turns with it and keeps its size.
        let turned: Vec<[f32; 2]> = upright_hand()
            .iter()
            .map(|p| [100.0 + (200.0 - p[1]), 200.0 + (p[0] - 100.0)])
            .collect();
        let t = roi_from_hand(&turned).unwrap();
        assert!((t.rotation - FRAC_PI_2).abs() < 1e-5, "{}", t.rotation);
        assert!((t.width - 120.0).abs() < 1e-3);
        let want = [100.0 + (200.0 - 164.0), 200.0 + (98.0 - 100.0)];
        assert!(
            (t.center[0] - want[0]).abs() < 1e-3 && (t.center[1] - want[1]).abs() < 1e-3,
            "{t:?} vs {want:?}"
        );
        assert_eq!(roi_from_hand(&upright_hand()[..20]), None);
        assert_eq!(roi_from_hand(&[[1.0, 1.0]; 21]), None);
    }

    #[test]
    fn hand_points_land_on_their_side_scored_by_presence() {
        let hand = HandLandmarks {
            roi: roi_from_hand(&upright_hand()).unwrap(),
            presence: 0.8,
            handedness: 0.3,
            points: upright_hand(),
        };
        let mut points = tuck_api::Keypoints::unseen().points;
        to_wholebody(&hand, Side::Left, &mut points);
        assert_eq!(points.len(), 133);
        for (k, p) in points.iter().enumerate() {
            if (91..112).contains(&k) {
                assert_eq!([p.x, p.y], hand.points[k - 91]);
                assert_eq!(p.score, 0.8);
            } else {
                assert_eq!(p.score, 0.0, "keypoint {k}");
            }
        }
        to_wholebody(&hand, Side::Right, &mut points);
        assert_eq!([points[132].x, points[132].y], hand.points[20]);
        assert_eq!(points[112].score, 0.8);
    }
}
