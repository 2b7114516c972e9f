use crate::{sim, BlazePose, DwPose};
use std::path::{Path, PathBuf};
use tuck_api::{
    Context, Keypoints, Manifest, Node, NodeError, NodeResult, NodeType, Params, RgbImage, Status,
    Ty, Value,
};

/// Puts COCO-WholeBody keypoints on the infant with the model named in the tree.
pub struct DetectPose {
    model: Model,
    ticks: u64,
}

enum Model {
    /// Ground truth from the simulator, with noise and dropout.
    Sim {
        noise_px: f32,
        dropout: f32,
        seed: u64,
    },
    DwPose(Box<DwPose>),
    BlazePose(Box<BlazePose>),
}

impl DetectPose {
    pub const RGB: &'static str = "rgb";
    pub const TRUTH: &'static str = "truth";
    pub const KEYPOINTS: &'static str = "keypoints";
    pub const BLAZEPOSE_DETECTOR: &'static str = "blazepose_detector";
    pub const BLAZEPOSE_LANDMARK: &'static str = "blazepose_landmark";
}

/// A path parameter, or `default` when the tree leaves it empty.
fn path_or(param: String, default: PathBuf) -> PathBuf {
    if param.is_empty() {
        default
    } else {
        PathBuf::from(param)
    }
}

impl NodeType for DetectPose {
    fn manifest() -> Manifest {
        Manifest::action(
            "DetectPose",
            "COCO-WholeBody keypoints of the infant; Failure when no person is found",
        )
        .input(Self::RGB, Ty::Rgb, "camera image")
        .optional_input(
            Self::TRUTH,
            Ty::Map,
            "Observe's ground truth (pose.sim only)",
        )
        .output(
            Self::KEYPOINTS,
            Ty::Keypoints,
            "133 scored keypoints, image pixels",
        )
        .param("model", "pose.sim", "pose model")
        .choices(&["pose.sim", "pose.dwpose", "pose.blazepose"])
        .param("detector", "", "pose.dwpose: path of yolox_l.onnx")
        .param("pose", "", "pose.dwpose: path of dw-ll_ucoco_384.onnx")
        .param(
            Self::BLAZEPOSE_DETECTOR,
            "",
            "pose.blazepose: path of pose_detection.onnx; empty for the committed model",
        )
        .param(
            Self::BLAZEPOSE_LANDMARK,
            "",
            "pose.blazepose: path of pose_landmark_full.onnx; empty for the committed model",
        )
        .param(
            "noise_px",
            0.0,
            "pose.sim: pixel noise (standard deviation)",
        )
        .range(0.0, 100.0)
        .param(
            "dropout",
            0.0,
            "pose.sim: probability that a keypoint is missed",
        )
        .range(0.0, 1.0)
        .param("seed", 0, "pose.sim: noise seed")
    }

    fn create(p: &Params) -> Result<Self, NodeError> {
        let model = match p.get::<String>("model")?.as_str() {
            "pose.dwpose" => {
                let (det, pose): (String, String) = (p.get("detector")?, p.get("pose")?);
                let dw = DwPose::load(Path::new(&det), Path::new(&pose))
                    .map_err(|e| NodeError::Data(e.to_string()))?;
                Model::DwPose(Box::new(dw))
            }
            "pose.blazepose" => {
                let detector = path_or(
                    p.get(Self::BLAZEPOSE_DETECTOR)?,
                    crate::blazepose::default_detector_path(),
                );
                let landmark = path_or(
                    p.get(Self::BLAZEPOSE_LANDMARK)?,
                    crate::blazepose::default_landmark_path(),
                );
                let bp = BlazePose::load(&detector, &landmark)
                    .map_err(|e| NodeError::Data(e.to_string()))?;
                Model::BlazePose(Box::new(bp))
            }
            _ => Model::Sim {
                noise_px: p.get::<f64>("noise_px")? as f32,
                dropout: p.get::<f64>("dropout")? as f32,
                seed: p.get::<i64>("seed")? as u64,
            },
        };
        Ok(DetectPose { model, ticks: 0 })
    }
}

impl Node for DetectPose {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        self.ticks += 1;
        let keypoints = match &mut self.model {
            Model::Sim {
                noise_px,
                dropout,
                seed,
            } => {
                let truth = match ctx.read(Self::TRUTH)? {
                    Some(Value::Map(m)) => m.get("keypoints").cloned(),
                    _ => None,
                };
                let Some(Value::Keypoints(truth)) = truth else {
                    return Err(NodeError::Data(
                        "pose.sim needs ground truth: connect `truth` to Observe's `truth` on the sim backend".into(),
                    ));
                };
                // A different draw per detection, reproducible per run.
                sim::perturb(&truth, *noise_px, *dropout, seed.wrapping_add(self.ticks))
            }
            Model::DwPose(dw) => {
                let rgb: RgbImage = ctx.input(Self::RGB)?;
                match dw
                    .detect(&rgb)
                    .map_err(|e| NodeError::Data(e.to_string()))?
                {
                    Some(k) => k,
                    None => {
                        ctx.log("no person found");
                        return Ok(Status::Failure);
                    }
                }
            }
            Model::BlazePose(bp) => {
                let rgb: RgbImage = ctx.input(Self::RGB)?;
                match bp
                    .detect(&rgb)
                    .map_err(|e| NodeError::Data(e.to_string()))?
                {
                    Some(k) => k,
                    None => {
                        ctx.log("no person found");
                        return Ok(Status::Failure);
                    }
                }
            }
        };
        if !keypoints.points.iter().any(|k| k.score > 0.0) {
            ctx.log("no keypoint found");
            return Ok(Status::Failure);
        }
        ctx.output(
            Self::KEYPOINTS,
            Value::Keypoints(Keypoints {
                points: keypoints.points,
            }),
        )?;
        Ok(Status::Success)
    }
}
