//! BlazePose (MediaPipe Pose, "full" landmark model) for tuck: a single-person detector finds
//! the body and its alignment points, a landmark model puts 33 landmarks on a rotated crop
//! around it, and they are mapped onto COCO-WholeBody.
//!
//! The weights are committed (`plugins/pose/models/blazepose/`, converted from the mediapipe
//! 0.10.21 wheel by `plugins/pose/scripts/convert_blazepose.py`), so unlike DWPose this model
//! works out of the box. Pre- and post-processing follow MediaPipe's CPU graphs of that release
//! (`pose_detection_cpu`, `pose_detection_to_roi`, `pose_landmark_by_roi_cpu`,
//! `tensors_to_pose_landmarks_and_segmentation`), step by step:
//!
//! 1. [`roi::Roi::letterbox`] + [`roi::tensor`]: the image centred in a square, black
//!    around it, to 224×224 RGB in [−1, 1].
//! 2. [`anchors`] + [`detection`]: 2254 SSD anchors, boxes and 4 keypoints decoded at
//!    scale 224, `sigmoid(clamp(logit, ±100)) ≥ 0.5`, weighted NMS at IoU 0.3; the best
//!    detection, back in image pixels.
//! 3. [`roi::Roi::from_alignment_points`]: a square on the mid-hip keypoint, side 2.5 × the
//!    body-circle radius, rotated so the body points up; cut to 256×256 RGB in [0, 1] with the
//!    edge pixels replicated outside the image.
//! 4. [`landmarks`]: 33 landmarks (x, y, z, sigmoid visibility and presence), refined on the
//!    heatmap (7×7 window), projected back through the crop. The pose-presence output (already
//!    a probability) under 0.5 means no person.
//! 5. [`wholebody`]: onto the COCO-WholeBody indices; score = visibility.
//! 6. Optionally ([`BlazePose::load_hands`]), [`hands`]: MediaPipe's hand landmark model on
//!    each hand the pose shows, its 21 points onto the WholeBody hands (91–132).
//!
//! Not reproduced from MediaPipe: the temporal parts (landmark smoothing, tracking the next
//! frame's region from the auxiliary landmarks: every call is a still image), and the
//! segmentation mask (computed by the model, not decoded).

pub mod anchors;
pub mod detection;
pub mod hands;
pub mod landmarks;
pub mod quarter;
pub mod roi;
pub mod wholebody;

use std::path::{Path, PathBuf};

use tuck_api::{Keypoints, RgbImage};
use tuck_onnx::ndarray::{ArrayD, ArrayView, Axis, Dimension, Ix1, Ix2, Ix3};
use tuck_onnx::{Model, OnnxError, Signature, TensorSpec};

use crate::{check_image, PersonBox, PoseError};
use anchors::{Anchor, ANCHOR_COUNT, DETECTOR_INPUT_SIZE};
use detection::{Detection, DETECTION_KEYPOINTS, VALUES_PER_ANCHOR};
use hands::{HandLandmarks, HandModel, Side};
use landmarks::{
    Landmark, HEATMAP_KERNEL, HEATMAP_SIZE, LANDMARK_INPUT_SIZE, MIN_CONFIDENCE_TO_REFINE,
    MODEL_LANDMARKS, POSE_LANDMARKS, VALUES_PER_LANDMARK,
};
use roi::{Border, Roi};

/// Shown when a model file is missing.
pub const BLAZEPOSE_HINT: &str =
    "the BlazePose models are committed in plugins/pose/models/blazepose/ \
     (rebuild them with `python3 plugins/pose/scripts/convert_blazepose.py`; a `tuck` installed away \
     from its checkout finds them through $TUCK_BLAZEPOSE_MODELS)";

/// Both models' input name.
pub const IMAGE_INPUT: &str = "image";
/// The detector's outputs.
pub const REGRESSORS: &str = "regressors";
pub const CLASSIFICATORS: &str = "classificators";
/// The landmark model's outputs, in signature order.
pub const LANDMARKS: &str = "landmarks";
pub const POSE_FLAG: &str = "pose_flag";
pub const SEGMENTATION: &str = "segmentation";
pub const HEATMAP: &str = "heatmap";
pub const WORLD_LANDMARKS: &str = "world_landmarks";

/// How much larger than the body circle's diameter the landmark crop is (`scale_x/y: 1.25`).
pub const ROI_SCALE: f32 = 1.25;
/// The detector's input range.
pub const DETECTOR_RANGE: (f32, f32) = (-1.0, 1.0);
/// The landmark model's input range.
pub const LANDMARK_RANGE: (f32, f32) = (0.0, 1.0);

/// `pose_detection.onnx`: `image` f32[1, 224, 224, 3] → `regressors` f32[1, 2254, 12],
/// `classificators` f32[1, 2254, 1].
pub fn detector_signature() -> Signature {
    let side = Some(DETECTOR_INPUT_SIZE);
    let anchors = Some(ANCHOR_COUNT);
    Signature::new(BLAZEPOSE_HINT)
        .input(TensorSpec::f32(
            IMAGE_INPUT,
            &[Some(1), side, side, Some(3)],
        ))
        .output(TensorSpec::f32(
            REGRESSORS,
            &[Some(1), anchors, Some(VALUES_PER_ANCHOR)],
        ))
        .output(TensorSpec::f32(
            CLASSIFICATORS,
            &[Some(1), anchors, Some(1)],
        ))
}

/// `pose_landmark_full.onnx`: `image` f32[1, 256, 256, 3] → `landmarks` f32[1, 195],
/// `pose_flag` f32[1, 1], `segmentation` f32[1, 256, 256, 1], `heatmap` f32[1, 64, 64, 39],
/// `world_landmarks` f32[1, 117].
pub fn landmark_signature() -> Signature {
    let side = Some(LANDMARK_INPUT_SIZE);
    let heat = Some(HEATMAP_SIZE);
    Signature::new(BLAZEPOSE_HINT)
        .input(TensorSpec::f32(
            IMAGE_INPUT,
            &[Some(1), side, side, Some(3)],
        ))
        .output(TensorSpec::f32(
            LANDMARKS,
            &[Some(1), Some(MODEL_LANDMARKS * VALUES_PER_LANDMARK)],
        ))
        .output(TensorSpec::f32(POSE_FLAG, &[Some(1), Some(1)]))
        .output(TensorSpec::f32(
            SEGMENTATION,
            &[Some(1), side, side, Some(1)],
        ))
        .output(TensorSpec::f32(
            HEATMAP,
            &[Some(1), heat, heat, Some(MODEL_LANDMARKS)],
        ))
        .output(TensorSpec::f32(
            WORLD_LANDMARKS,
            &[Some(1), Some(MODEL_LANDMARKS * 3)],
        ))
}

/// Environment variable naming another folder with the BlazePose models (`pose_detection.onnx`,
/// `pose_landmark_full.onnx`, …): for a `tuck` installed away from the checkout it was built in.
pub const MODELS_ENV: &str = "TUCK_BLAZEPOSE_MODELS";

/// `$TUCK_BLAZEPOSE_MODELS` when set and not empty, else the committed models' folder (resolved at
/// compile time: a plugin library has no other way to find the checkout it was built from).
pub fn default_model_dir() -> PathBuf {
    match std::env::var_os(MODELS_ENV) {
        Some(v) if !v.is_empty() => PathBuf::from(v),
        _ => Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("models")
            .join("blazepose"),
    }
}

/// The committed `pose_detection.onnx`.
pub fn default_detector_path() -> PathBuf {
    default_model_dir().join("pose_detection.onnx")
}

/// The committed `pose_landmark_full.onnx`.
pub fn default_landmark_path() -> PathBuf {
    default_model_dir().join("pose_landmark_full.onnx")
}

/// The landmark model's pose presence that counts as a person. MediaPipe's is 0.5; an infant seen from
/// above with the quilt over most of its body scores lower while its landmarks stay good (the simulator's
/// seeds 0–31, all scenarios: found 87% of first frames at 0.5, 99% at 0.1, body-point median error 11.3
/// and 12.0 px; docs/experiments/2026-12-22-infant-look.md).
pub const POSE_PRESENCE: f32 = 0.1;

/// The turns the detector tries, in quarter turns clockwise: as seen, upside down, then sideways.
const TURNS: [u8; 4] = [0, 2, 1, 3];

/// Thresholds; the detector's defaults are MediaPipe's, the pose presence is [`POSE_PRESENCE`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlazePoseThresholds {
    /// A detection is kept when its score is at least this (`min_score_thresh`).
    pub detection_score: f32,
    /// Detections overlapping by more than this IoU are merged (`min_suppression_threshold`).
    pub nms_iou: f32,
    /// The landmark model's pose-presence probability must be at least this for a person
    /// to count as found (`ThresholdingCalculator`).
    pub pose_presence: f32,
}

impl Default for BlazePoseThresholds {
    fn default() -> Self {
        BlazePoseThresholds {
            detection_score: detection::MIN_SCORE,
            nms_iou: detection::NMS_IOU,
            pose_presence: POSE_PRESENCE,
        }
    }
}

/// A person the detector found, in image pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseDetection {
    /// The detector's box (for a cut-off body it covers only the visible part), with its score.
    pub person: PersonBox,
    /// The alignment keypoints: mid-hip, a point on the whole-body circle, mid-shoulder, a
    /// point on the upper-body circle.
    pub keypoints: [[f32; 2]; DETECTION_KEYPOINTS],
}

impl PoseDetection {
    /// The landmark model's crop for this detection; `None` when its keypoints are degenerate.
    pub fn roi(&self) -> Option<Roi> {
        Roi::from_alignment_points(self.keypoints[0], self.keypoints[1], ROI_SCALE)
    }
}

/// What the landmark model found in one region.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseLandmarks {
    /// The region the landmark model saw.
    pub roi: Roi,
    /// The model's probability that a person is in it.
    pub pose_presence: f32,
    /// BlazePose's 33 landmarks, x and y in image pixels, z on the x scale.
    pub landmarks: Vec<Landmark>,
}

/// The two BlazePose models, loaded and checked against their signatures.
#[derive(Debug)]
pub struct BlazePose {
    detector: Model,
    landmark: Model,
    anchors: Vec<Anchor>,
    /// The hand stage, when loaded.
    hands: Option<Box<HandModel>>,
    pub thresholds: BlazePoseThresholds,
}

impl BlazePose {
    /// Loads `pose_detection.onnx` and `pose_landmark_full.onnx` (or models with the same
    /// signatures). A missing file, a file that is not a model, or a model with other inputs
    /// or outputs is an error naming the file and the expected signature.
    pub fn load(
        detector_path: impl AsRef<Path>,
        landmark_path: impl AsRef<Path>,
    ) -> Result<BlazePose, OnnxError> {
        Ok(BlazePose {
            detector: Model::load(detector_path.as_ref(), &detector_signature())?,
            landmark: Model::load(landmark_path.as_ref(), &landmark_signature())?,
            anchors: anchors::anchors(),
            hands: None,
            thresholds: BlazePoseThresholds::default(),
        })
    }

    /// Loads the committed models.
    pub fn load_default() -> Result<BlazePose, OnnxError> {
        BlazePose::load(default_detector_path(), default_landmark_path())
    }

    /// Turns the hand stage on with `hand_landmark_full.onnx` at `path` (or a model with its
    /// signature): [`BlazePose::detect`] then also fills the hands' 21 keypoints each.
    pub fn load_hands(&mut self, path: impl AsRef<Path>) -> Result<(), OnnxError> {
        self.hands = Some(Box::new(HandModel::load(path)?));
        Ok(())
    }

    /// The hand stage's presence threshold, when it is loaded.
    pub fn hand_presence_mut(&mut self) -> Option<&mut f32> {
        self.hands.as_mut().map(|h| &mut h.presence)
    }

    /// The COCO-WholeBody keypoints of the best-scoring person in `rgb` (see [`wholebody`]
    /// for which of the 133 are filled, and [`hands`] for the hands when that stage is loaded),
    /// `None` when there is no person.
    pub fn detect(&mut self, rgb: &RgbImage) -> Result<Option<Keypoints>, PoseError> {
        let Some(found) = self.detect_landmarks(rgb)? else {
            return Ok(None);
        };
        let mut keypoints = wholebody::to_wholebody(&found.landmarks);
        for (side, hand) in self.hands(rgb, &found)? {
            hands::to_wholebody(&hand, side, &mut keypoints.points);
        }
        Ok(Some(keypoints))
    }

    /// The hands the hand stage finds on `pose` (nothing when the stage is not loaded).
    pub fn hands(
        &mut self,
        rgb: &RgbImage,
        pose: &PoseLandmarks,
    ) -> Result<Vec<(Side, HandLandmarks)>, PoseError> {
        let Some(model) = self.hands.as_mut() else {
            return Ok(Vec::new());
        };
        let mut found = Vec::new();
        for side in Side::BOTH {
            if let Some(hand) = model.hand(rgb, &pose.landmarks, side)? {
                found.push((side, hand));
            }
        }
        Ok(found)
    }

    /// BlazePose's own 33 landmarks for the best-scoring person, `None` when the detector finds
    /// nobody, its best detection gives no usable region, or the landmark model says there is
    /// no person in that region.
    ///
    /// Where the image as it is gives nobody, the detector looks again at it turned upside down, then a
    /// quarter turn either way ([`quarter`]): the crop the landmark model sees is aligned to the body
    /// whichever way it lies, so only detection depends on the turn.
    pub fn detect_landmarks(&mut self, rgb: &RgbImage) -> Result<Option<PoseLandmarks>, PoseError> {
        for quarters in TURNS {
            let found = if quarters == 0 {
                self.first_person(rgb)?
            } else {
                let turned = quarter::turn(rgb, quarters);
                self.first_person(&turned)?.map(|mut found| {
                    // Found on the turned image, the landmarks are projected back through the same turn:
                    // the crop is turned back with them, so the hand stage reads the image as it is.
                    for lm in &mut found.landmarks {
                        [lm.x, lm.y] = quarter::back([lm.x, lm.y], quarters, rgb.width, rgb.height);
                    }
                    found.roi.center =
                        quarter::back(found.roi.center, quarters, rgb.width, rgb.height);
                    found.roi.rotation -= f32::from(quarters) * std::f32::consts::FRAC_PI_2;
                    found
                })
            };
            if found.is_some() {
                return Ok(found);
            }
        }
        Ok(None)
    }

    /// The landmarks of the best detection in `rgb` whose region the landmark model says holds a person.
    fn first_person(&mut self, rgb: &RgbImage) -> Result<Option<PoseLandmarks>, PoseError> {
        for person in self.people(rgb)? {
            // Degenerate alignment points can only come from the model, not the caller: nobody there.
            let Some(roi) = person.roi() else {
                continue;
            };
            if let Some(found) = self.landmarks(rgb, &roi)? {
                return Ok(Some(found));
            }
        }
        Ok(None)
    }

    /// Every detection after the score threshold and weighted NMS, best first, in image pixels.
    pub fn people(&mut self, rgb: &RgbImage) -> Result<Vec<PoseDetection>, PoseError> {
        check_image(rgb)?;
        let Some(letterbox) = Roi::letterbox(rgb.width, rgb.height) else {
            return Ok(Vec::new());
        };
        let input = roi::tensor(
            rgb,
            &letterbox,
            DETECTOR_INPUT_SIZE,
            DETECTOR_RANGE,
            Border::Zero,
        )
        .ok_or(PoseError::DegenerateRoi(letterbox))?;
        let outputs = self
            .detector
            .run_f32(&[(IMAGE_INPUT, input.view().into_dyn())])?;
        let regressors = batch_item::<Ix2>(&self.detector, &outputs, 0)?;
        let classificators = batch_item::<Ix2>(&self.detector, &outputs, 1)?;
        let found = detection::decode(
            regressors,
            classificators,
            &self.anchors,
            self.thresholds.detection_score,
        );
        Ok(detection::weighted_nms(found, self.thresholds.nms_iou)
            .iter()
            .map(|d| to_image(d, &letterbox))
            .collect())
    }

    /// The landmark model on `roi` of `rgb`: `None` when its pose presence is under the
    /// threshold. A degenerate region is an error.
    pub fn landmarks(
        &mut self,
        rgb: &RgbImage,
        roi: &Roi,
    ) -> Result<Option<PoseLandmarks>, PoseError> {
        check_image(rgb)?;
        let input = roi::tensor(
            rgb,
            roi,
            LANDMARK_INPUT_SIZE,
            LANDMARK_RANGE,
            Border::Replicate,
        )
        .ok_or(PoseError::DegenerateRoi(*roi))?;
        let outputs = self
            .landmark
            .run_f32(&[(IMAGE_INPUT, input.view().into_dyn())])?;
        let raw = batch_item::<Ix1>(&self.landmark, &outputs, 0)?;
        let flag = batch_item::<Ix1>(&self.landmark, &outputs, 1)?;
        let heatmap = batch_item::<Ix3>(&self.landmark, &outputs, 3)?;
        let pose_presence = flag.iter().next().copied().unwrap_or(0.0);
        if pose_presence.is_nan() || pose_presence < self.thresholds.pose_presence {
            return Ok(None);
        }
        let raw: Vec<f32> = raw.iter().copied().collect();
        let mut all = landmarks::decode(&raw).ok_or_else(|| PoseError::UnexpectedOutput {
            path: self.landmark.path().to_path_buf(),
            detail: format!("`{LANDMARKS}` has {} values", raw.len()),
        })?;
        landmarks::refine_from_heatmap(&mut all, heatmap, HEATMAP_KERNEL, MIN_CONFIDENCE_TO_REFINE);
        all.truncate(POSE_LANDMARKS);
        Ok(Some(PoseLandmarks {
            roi: *roi,
            pose_presence,
            landmarks: landmarks::project(&all, roi),
        }))
    }
}

/// A detection from detector-tensor coordinates to image pixels (the letterbox undone).
fn to_image(d: &Detection, letterbox: &Roi) -> PoseDetection {
    let (x0, y0) = letterbox.tensor_to_image(d.x_min, d.y_min);
    let (x1, y1) = letterbox.tensor_to_image(d.x_max, d.y_max);
    let keypoints = d.keypoints.map(|[u, v]| {
        let (x, y) = letterbox.tensor_to_image(u, v);
        [x, y]
    });
    PoseDetection {
        person: PersonBox {
            x0,
            y0,
            x1,
            y1,
            score: d.score,
        },
        keypoints,
    }
}

/// Output `index` with its batch axis dropped, as a `D` view. `run_f32` has already checked the
/// shapes against the signature; this turns a broken promise into an error, not a panic.
fn batch_item<'a, D: Dimension>(
    model: &Model,
    outputs: &'a [(String, ArrayD<f32>)],
    index: usize,
) -> Result<ArrayView<'a, f32, D>, PoseError> {
    let unexpected = |detail: String| PoseError::UnexpectedOutput {
        path: model.path().to_path_buf(),
        detail,
    };
    let (name, array) = outputs
        .get(index)
        .ok_or_else(|| unexpected(format!("output {index} is missing")))?;
    if array.ndim() == 0 || array.shape()[0] != 1 {
        return Err(unexpected(format!(
            "output `{name}` has shape {:?}, expected a batch of 1",
            array.shape()
        )));
    }
    array
        .index_axis(Axis(0), 0)
        .into_dimensionality::<D>()
        .map_err(|e| unexpected(format!("output `{name}`: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signatures_are_the_converted_models() {
        assert_eq!(
            detector_signature().to_string(),
            "(image: f32[1, 224, 224, 3]) -> (regressors: f32[1, 2254, 12], classificators: f32[1, 2254, 1])"
        );
        assert_eq!(
            landmark_signature().to_string(),
            "(image: f32[1, 256, 256, 3]) -> (landmarks: f32[1, 195], pose_flag: f32[1, 1], \
             segmentation: f32[1, 256, 256, 1], heatmap: f32[1, 64, 64, 39], world_landmarks: f32[1, 117])"
        );
    }

    #[test]
    fn the_default_models_are_the_committed_files() {
        assert!(
            default_detector_path().is_file(),
            "{}",
            default_detector_path().display()
        );
        assert!(
            default_landmark_path().is_file(),
            "{}",
            default_landmark_path().display()
        );
    }

    #[test]
    fn detections_come_back_through_the_letterbox() {
        // 400×200: the square is 400 wide, centred, so the tensor's top is 100 px above.
        let letterbox = Roi::letterbox(400, 200).unwrap();
        let d = Detection {
            score: 0.8,
            x_min: 0.25,
            y_min: 0.25,
            x_max: 0.75,
            y_max: 0.5,
            keypoints: [[0.5, 0.5], [0.5, 0.25], [0.0, 0.0], [1.0, 1.0]],
        };
        let p = to_image(&d, &letterbox);
        assert_eq!(
            (
                p.person.x0,
                p.person.y0,
                p.person.x1,
                p.person.y1,
                p.person.score
            ),
            (100.0, 0.0, 300.0, 100.0, 0.8)
        );
        assert_eq!(
            p.keypoints,
            [[200.0, 100.0], [200.0, 0.0], [0.0, -100.0], [400.0, 300.0]]
        );
        // Its crop: centred on the hips, 2 × 100 px radius × 1.25, upright.
        let roi = p.roi().unwrap();
        assert_eq!(
            (roi.center, roi.width, roi.height),
            ([200.0, 100.0], 250.0, 250.0)
        );
        assert!(roi.rotation.abs() < 1e-6);
    }

    #[test]
    fn blazepose_can_move_between_threads() {
        fn assert_send_sync<T: Send + Sync>() {}
        assert_send_sync::<BlazePose>();
    }
}
