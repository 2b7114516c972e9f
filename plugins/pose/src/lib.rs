//! DWPose whole-body keypoints for tuck: a YOLOX person detector (`yolox_l.onnx`) finds the
//! infant, the top-down model `dw-ll_ucoco_384.onnx` puts 133 COCO-WholeBody keypoints on them.
//!
//! The models run through [`tuck_onnx`]; everything around them (letterbox, YOLOX decoding,
//! NMS, the crop affine, SimCC decoding) is plain Rust in the modules below, so it can be
//! tested without ONNX Runtime and matches the DWPose / rtmlib Python pipeline:
//!
//! 1. [`letterbox`]: the image, as BGR, resized into a 640 square on grey.
//! 2. [`yolox`] + [`nms`]: person boxes above 0.3, NMS at IoU 0.45, back in image pixels.
//! 3. [`topdown`] + [`affine`]: the best box, padded ×1.25 and fixed to 3:4, warped to
//!    288×384, as normalised RGB.
//! 4. [`simcc`]: argmax per axis / 2, score = the smaller maximum, back through the crop.
//!
//! [`blazepose`] is the second model: MediaPipe's BlazePose (single person, 33 landmarks, of
//! which 23 keypoints map onto COCO-WholeBody), with its weights committed in
//! `models/blazepose/`.

pub mod affine;
pub mod blazepose;
mod detect_pose;
pub mod letterbox;
pub mod models;
pub mod nms;
pub mod sim;
pub mod simcc;
pub mod supine;
pub mod topdown;
pub mod yolox;

use std::path::{Path, PathBuf};

use tuck_api::{Keypoint, Keypoints, RgbImage, WHOLEBODY_KEYPOINTS};
use tuck_onnx::ndarray::{Array2, ArrayD, Axis, Ix2};
use tuck_onnx::{Model, OnnxError, Signature, TensorSpec};

pub use blazepose::BlazePose;
pub use detect_pose::DetectPose;
pub use nms::PersonBox;
pub use topdown::Crop;

use letterbox::DETECTOR_INPUT_SIZE;
use simcc::SIMCC_SPLIT_RATIO;
use topdown::{POSE_INPUT_HEIGHT, POSE_INPUT_WIDTH};

/// Shown when a model file is missing.
pub const WEIGHTS_HINT: &str = "DWPose weights cannot be downloaded here: pass the paths of \
     yolox_l.onnx and dw-ll_ucoco_384.onnx from the DWPose release";

/// The detector's input and output names.
pub const DETECTOR_INPUT: &str = "images";
pub const DETECTOR_OUTPUT: &str = "output";
/// The pose model's input and output names.
pub const POSE_INPUT: &str = "input";
pub const SIMCC_X: &str = "simcc_x";
pub const SIMCC_Y: &str = "simcc_y";

/// `yolox_l.onnx`: `images` f32[1, 3, 640, 640] → `output` f32[1, 8400, 85].
pub fn detector_signature() -> Signature {
    let side = Some(DETECTOR_INPUT_SIZE);
    Signature::new(WEIGHTS_HINT)
        .input(TensorSpec::f32(
            DETECTOR_INPUT,
            &[Some(1), Some(3), side, side],
        ))
        .output(TensorSpec::f32(
            DETECTOR_OUTPUT,
            &[
                Some(1),
                Some(yolox::anchor_count(DETECTOR_INPUT_SIZE)),
                Some(yolox::VALUES_PER_ANCHOR),
            ],
        ))
}

/// `dw-ll_ucoco_384.onnx`: `input` f32[1, 3, 384, 288] → `simcc_x` f32[1, 133, 576],
/// `simcc_y` f32[1, 133, 768].
pub fn pose_signature() -> Signature {
    let bins = |pixels: usize| Some((pixels as f32 * SIMCC_SPLIT_RATIO) as usize);
    let k = Some(WHOLEBODY_KEYPOINTS);
    Signature::new(WEIGHTS_HINT)
        .input(TensorSpec::f32(
            POSE_INPUT,
            &[
                Some(1),
                Some(3),
                Some(POSE_INPUT_HEIGHT),
                Some(POSE_INPUT_WIDTH),
            ],
        ))
        .output(TensorSpec::f32(
            SIMCC_X,
            &[Some(1), k, bins(POSE_INPUT_WIDTH)],
        ))
        .output(TensorSpec::f32(
            SIMCC_Y,
            &[Some(1), k, bins(POSE_INPUT_HEIGHT)],
        ))
}

/// What can go wrong loading or running DWPose or BlazePose. No person in view is not an error.
#[derive(Debug, thiserror::Error)]
pub enum PoseError {
    /// Loading or running a model failed; the message names the file.
    #[error(transparent)]
    Onnx(#[from] OnnxError),
    /// The image's pixel buffer does not match its size.
    #[error("RGB image is {width}×{height}, which needs {expected} bytes, but has {actual}")]
    BadImage {
        width: u32,
        height: u32,
        expected: usize,
        actual: usize,
    },
    /// A person box too small or not finite to crop.
    #[error("cannot crop the pose model's input from person box {0:?}")]
    DegenerateBox(PersonBox),
    /// A BlazePose region of interest that is empty or not finite.
    #[error("cannot crop the pose model's input from region {0:?}")]
    DegenerateRoi(blazepose::roi::Roi),
    /// A model returned something its signature promised it would not.
    #[error("{}: {detail}", .path.display())]
    UnexpectedOutput { path: PathBuf, detail: String },
}

/// Detector thresholds; the defaults are DWPose's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DetectorThresholds {
    /// A person box is kept when objectness × person score is above this.
    pub score: f32,
    /// Of two person boxes overlapping by more than this IoU, the lower-scoring one is dropped.
    pub nms_iou: f32,
}

impl Default for DetectorThresholds {
    fn default() -> Self {
        DetectorThresholds {
            score: 0.3,
            nms_iou: 0.45,
        }
    }
}

/// The two DWPose models, loaded and checked against their signatures.
#[derive(Debug)]
pub struct DwPose {
    detector: Model,
    pose: Model,
    pub thresholds: DetectorThresholds,
}

impl DwPose {
    /// Loads `yolox_l.onnx` and `dw-ll_ucoco_384.onnx` (or models with the same signatures).
    /// A missing file, a file that is not a model, or a model with other inputs/outputs is an
    /// error naming the file.
    pub fn load(
        detector_path: impl AsRef<Path>,
        pose_path: impl AsRef<Path>,
    ) -> Result<DwPose, PoseError> {
        let detector = Model::load(detector_path.as_ref(), &detector_signature())?;
        let pose = Model::load(pose_path.as_ref(), &pose_signature())?;
        Ok(DwPose {
            detector,
            pose,
            thresholds: DetectorThresholds::default(),
        })
    }

    /// Keypoints of the highest-scoring person in `rgb`, `None` when there is no person (or
    /// the image is empty).
    pub fn detect(&mut self, rgb: &RgbImage) -> Result<Option<Keypoints>, PoseError> {
        match self.people(rgb)?.first() {
            Some(best) => self.keypoints(rgb, best).map(Some),
            None => Ok(None),
        }
    }

    /// Every person box the detector finds, after the score threshold and NMS, best first,
    /// in image pixels.
    pub fn people(&mut self, rgb: &RgbImage) -> Result<Vec<PersonBox>, PoseError> {
        check_image(rgb)?;
        let Some((input, fit)) = letterbox::letterbox_bgr(rgb, DETECTOR_INPUT_SIZE) else {
            return Ok(Vec::new());
        };
        let mut outputs = self
            .detector
            .run_f32(&[(DETECTOR_INPUT, input.view().into_dyn())])?
            .into_iter();
        let output = batch_item(&self.detector, outputs.next())?;
        let boxes = yolox::person_boxes(
            output.view(),
            DETECTOR_INPUT_SIZE,
            &fit,
            self.thresholds.score,
        );
        Ok(nms::nms(boxes, self.thresholds.nms_iou))
    }

    /// The 133 keypoints of the person in `person`, in image pixels.
    pub fn keypoints(
        &mut self,
        rgb: &RgbImage,
        person: &PersonBox,
    ) -> Result<Keypoints, PoseError> {
        check_image(rgb)?;
        let crop = Crop::for_pose_model(person);
        let input = topdown::pose_input(rgb, &crop).ok_or(PoseError::DegenerateBox(*person))?;
        let mut outputs = self
            .pose
            .run_f32(&[(POSE_INPUT, input.view().into_dyn())])?
            .into_iter();
        let simcc_x = batch_item(&self.pose, outputs.next())?;
        let simcc_y = batch_item(&self.pose, outputs.next())?;
        let input_size = [POSE_INPUT_WIDTH, POSE_INPUT_HEIGHT];
        let points = simcc::decode(simcc_x.view(), simcc_y.view(), SIMCC_SPLIT_RATIO)
            .into_iter()
            .map(|peak| {
                let (x, y) = crop.input_to_image(peak.x, peak.y, input_size);
                Keypoint {
                    x,
                    y,
                    score: peak.score,
                }
            })
            .collect();
        Ok(Keypoints { points })
    }
}

pub(crate) fn check_image(rgb: &RgbImage) -> Result<(), PoseError> {
    let expected = rgb.width as usize * rgb.height as usize * 3;
    if rgb.data.len() == expected {
        Ok(())
    } else {
        Err(PoseError::BadImage {
            width: rgb.width,
            height: rgb.height,
            expected,
            actual: rgb.data.len(),
        })
    }
}

/// A batch-1 output with its batch axis dropped. `run_f32` has already checked the shapes
/// against the signature; this turns a broken promise into an error, not a panic.
fn batch_item(
    model: &Model,
    output: Option<(String, ArrayD<f32>)>,
) -> Result<Array2<f32>, PoseError> {
    let unexpected = |detail: String| PoseError::UnexpectedOutput {
        path: model.path().to_path_buf(),
        detail,
    };
    let (name, array) = output.ok_or_else(|| unexpected("an output is missing".to_string()))?;
    if array.ndim() != 3 || array.shape()[0] != 1 {
        return Err(unexpected(format!(
            "output `{name}` has shape {:?}, expected [1, _, _]",
            array.shape()
        )));
    }
    array
        .index_axis_move(Axis(0), 0)
        .into_dimensionality::<Ix2>()
        .map_err(|e| unexpected(format!("output `{name}`: {e}")))
}

/// Registers the `DetectPose` node and the pose models `pose.sim`, `pose.dwpose`, `pose.blazepose`,
/// `pose.blazepose_hands`.
pub fn register(r: &mut tuck_api::Registrar) -> Result<(), tuck_api::RegisterError> {
    r.node::<DetectPose>()?;
    models::register(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signatures_are_the_published_ones() {
        assert_eq!(
            detector_signature().to_string(),
            "(images: f32[1, 3, 640, 640]) -> (output: f32[1, 8400, 85])"
        );
        assert_eq!(
            pose_signature().to_string(),
            "(input: f32[1, 3, 384, 288]) -> (simcc_x: f32[1, 133, 576], simcc_y: f32[1, 133, 768])"
        );
    }

    #[test]
    fn image_size_is_checked() {
        let rgb = RgbImage {
            width: 4,
            height: 2,
            data: vec![0; 23],
        };
        let msg = check_image(&rgb).unwrap_err().to_string();
        assert_eq!(msg, "RGB image is 4×2, which needs 24 bytes, but has 23");
    }

    #[test]
    fn dwpose_can_move_between_threads() {
        // Plugins keep models inside nodes, which the executor may hand to other threads.
        fn assert_send_sync<T: Send + Sync>() {}
        assert_send_sync::<DwPose>();
        assert_send_sync::<PoseError>();
    }
}
