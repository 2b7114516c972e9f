//! The built-in pose models as registry entries: `pose.sim` (ground truth with a detector's errors),
//! `pose.blazepose` (committed weights), `pose.blazepose_hands` (the same with MediaPipe's hand model on
//! each hand) and `pose.dwpose` (weights the user supplies). Each is built from
//! DetectPose's parameters when the tree is built, so a missing file fails the load, naming it.

use crate::blazepose::BlazePoseThresholds;
use crate::sim::{self, SimErrors};
use crate::{BlazePose, DetectPose, DwPose};
use std::path::{Path, PathBuf};
use tuck_api::{Frame, Keypoints, ModelError, Params, PoseModel, RegisterError, Registrar, Value};

pub const SIM: &str = "pose.sim";
pub const BLAZEPOSE: &str = "pose.blazepose";
pub const BLAZEPOSE_HANDS: &str = "pose.blazepose_hands";
pub const DWPOSE: &str = "pose.dwpose";

/// Registers `pose.sim`, `pose.blazepose`, `pose.blazepose_hands` and `pose.dwpose`.
pub fn register(r: &mut Registrar) -> Result<(), RegisterError> {
    r.pose_model(
        SIM,
        "the simulator's ground-truth keypoints with a detector's errors (noise_px, hidden_noise_px, dropout, swap_rate); simulator only",
        |p: &Params| SimPose::from_params(p),
    )?
    .reads_ground_truth();
    r.pose_model(
        BLAZEPOSE,
        "MediaPipe BlazePose (committed weights; blazepose_* parameters)",
        |p: &Params| BlazePoseModel::from_params(p, false),
    )?;
    r.pose_model(
        BLAZEPOSE_HANDS,
        "MediaPipe BlazePose and its hand landmark model on each hand (committed weights; blazepose_* and blazepose_hand_* parameters); measured not to help on the simulator's mittens",
        |p: &Params| BlazePoseModel::from_params(p, true),
    )?;
    r.pose_model(
        DWPOSE,
        "DWPose whole-body (YOLOX detector + dw-ll_ucoco_384; weights the user supplies: detector, pose)",
        |p: &Params| {
            let (det, pose): (String, String) = (param(p, "detector")?, param(p, "pose")?);
            let dw = DwPose::load(Path::new(&det), Path::new(&pose))
                .map_err(|e| ModelError::Load(e.to_string()))?;
            Ok(DwPoseModel(Box::new(dw)))
        },
    )?;
    Ok(())
}

fn param<T: tuck_api::FromValue>(p: &Params, name: &str) -> Result<T, ModelError> {
    p.get(name).map_err(|e| ModelError::Input(e.to_string()))
}

/// A path parameter, or `default` when the tree leaves it empty.
fn path_or(param: String, default: PathBuf) -> PathBuf {
    if param.is_empty() {
        default
    } else {
        PathBuf::from(param)
    }
}

/// `pose.sim`: a fresh draw of the error model per detection, reproducible per run.
pub struct SimPose {
    pub errors: SimErrors,
    seed: u64,
    detections: u64,
}

impl SimPose {
    pub fn from_params(p: &Params) -> Result<SimPose, ModelError> {
        let f = |name: &str| param::<f64>(p, name).map(|x| x as f32);
        Ok(SimPose {
            errors: SimErrors {
                noise_px: f("noise_px")?,
                hidden_noise_px: f("hidden_noise_px")?,
                dropout: f("dropout")?,
                swap_rate: f("swap_rate")?,
            },
            seed: param::<i64>(p, "seed")? as u64,
            detections: 0,
        })
    }
}

impl PoseModel for SimPose {
    fn name(&self) -> &str {
        SIM
    }

    fn detect(&mut self, frame: &Frame) -> Result<Option<Keypoints>, ModelError> {
        self.detections += 1;
        let truth = frame.truth.and_then(|t| t.get("keypoints"));
        let Some(Value::Keypoints(truth)) = truth else {
            return Err(ModelError::Input(
                "pose.sim needs ground truth: connect `truth` to Observe's `truth` on the sim backend"
                    .into(),
            ));
        };
        // The scene's own keypoints join the seed: each episode's first frame gets its own draw (with the
        // seed alone every episode's first detection would err the same way), still reproducible.
        let scene = truth.points.iter().fold(0u64, |h, k| {
            (h ^ u64::from(k.x.to_bits()) ^ (u64::from(k.y.to_bits()) << 32))
                .wrapping_mul(0x0100_0000_01B3)
        });
        Ok(Some(sim::perturb_with(
            truth,
            &self.errors,
            self.seed.wrapping_add(self.detections) ^ scene,
        )))
    }
}

/// `pose.blazepose` (or `pose.blazepose_hands`), with its thresholds from DetectPose's parameters.
pub struct BlazePoseModel {
    model: Box<BlazePose>,
    name: &'static str,
    /// Landmarks whose visibility is below this are reported missing (score 0).
    min_visibility: f32,
}

impl BlazePoseModel {
    /// With `hands`, the hand stage too (`pose.blazepose_hands`).
    pub fn from_params(p: &Params, hands: bool) -> Result<BlazePoseModel, ModelError> {
        let detector = path_or(
            param(p, DetectPose::BLAZEPOSE_DETECTOR)?,
            crate::blazepose::default_detector_path(),
        );
        let landmark = path_or(
            param(p, DetectPose::BLAZEPOSE_LANDMARK)?,
            crate::blazepose::default_landmark_path(),
        );
        let mut model =
            BlazePose::load(&detector, &landmark).map_err(|e| ModelError::Load(e.to_string()))?;
        let f = |name: &str| param::<f64>(p, name).map(|x| x as f32);
        model.thresholds = BlazePoseThresholds {
            detection_score: f(DetectPose::BLAZEPOSE_DETECTION_SCORE)?,
            pose_presence: f(DetectPose::BLAZEPOSE_PRESENCE)?,
            ..model.thresholds
        };
        if hands {
            let hand = path_or(
                param(p, DetectPose::BLAZEPOSE_HAND_LANDMARK)?,
                crate::blazepose::hands::default_hand_path(),
            );
            model
                .load_hands(&hand)
                .map_err(|e| ModelError::Load(e.to_string()))?;
            if let Some(presence) = model.hand_presence_mut() {
                *presence = f(DetectPose::BLAZEPOSE_HAND_PRESENCE)?;
            }
        }
        Ok(BlazePoseModel {
            model: Box::new(model),
            name: if hands { BLAZEPOSE_HANDS } else { BLAZEPOSE },
            min_visibility: f(DetectPose::BLAZEPOSE_VISIBILITY)?,
        })
    }
}

impl PoseModel for BlazePoseModel {
    fn name(&self) -> &str {
        self.name
    }

    fn detect(&mut self, frame: &Frame) -> Result<Option<Keypoints>, ModelError> {
        let found = self
            .model
            .detect(frame.rgb)
            .map_err(|e| ModelError::Inference(e.to_string()))?;
        Ok(found.map(|mut k| {
            // A keypoint's score is BlazePose's visibility.
            for p in &mut k.points {
                if p.score < self.min_visibility {
                    p.score = 0.0;
                }
            }
            k
        }))
    }
}

/// `pose.dwpose`.
pub struct DwPoseModel(Box<DwPose>);

impl PoseModel for DwPoseModel {
    fn name(&self) -> &str {
        DWPOSE
    }

    fn detect(&mut self, frame: &Frame) -> Result<Option<Keypoints>, ModelError> {
        self.0
            .detect(frame.rgb)
            .map_err(|e| ModelError::Inference(e.to_string()))
    }
}
