use crate::blazepose::BlazePoseThresholds;
use crate::sim;
use tuck_api::{
    Context, Frame, Keypoints, Manifest, Models, Node, NodeError, NodeResult, NodeType, Params,
    PoseModel, Refers, RgbImage, Status, Ty, Value,
};

/// Puts COCO-WholeBody keypoints on the infant with the pose model named in the tree (any registered
/// one: `tuck nodes` lists them).
pub struct DetectPose {
    model: Box<dyn PoseModel>,
    /// The model reads the simulator's ground truth (pose.sim): only then is `truth` read.
    reads_truth: bool,
    /// Put left and right back when the torso says the back faces the camera (crate::supine).
    supine: bool,
}

impl DetectPose {
    pub const RGB: &'static str = "rgb";
    pub const TRUTH: &'static str = "truth";
    pub const KEYPOINTS: &'static str = "keypoints";
    pub const MODEL: &'static str = "model";
    /// A map a plugin's pose model reads its own settings from.
    pub const MODEL_OPTIONS: &'static str = "model_options";
    pub const SUPINE: &'static str = "supine";
    pub const BLAZEPOSE_DETECTOR: &'static str = "blazepose_detector";
    pub const BLAZEPOSE_LANDMARK: &'static str = "blazepose_landmark";
    pub const BLAZEPOSE_DETECTION_SCORE: &'static str = "blazepose_detection_score";
    pub const BLAZEPOSE_PRESENCE: &'static str = "blazepose_presence";
    pub const BLAZEPOSE_VISIBILITY: &'static str = "blazepose_visibility";
    pub const BLAZEPOSE_HAND_LANDMARK: &'static str = "blazepose_hand_landmark";
    pub const BLAZEPOSE_HAND_PRESENCE: &'static str = "blazepose_hand_presence";
}

impl NodeType for DetectPose {
    fn manifest() -> Manifest {
        let bp = BlazePoseThresholds::default();
        Manifest::action(
            "DetectPose",
            "COCO-WholeBody keypoints of the infant; Failure when no person is found (the keypoints written then all score 0)",
        )
        .input(Self::RGB, Ty::Rgb, "camera image")
        .optional_input(
            Self::TRUTH,
            Ty::Map,
            "Observe's ground truth (read only by a model that reads ground truth: pose.sim)",
        )
        .output(
            Self::KEYPOINTS,
            Ty::Keypoints,
            "133 scored keypoints, image pixels",
        )
        .param(Self::MODEL, crate::models::BLAZEPOSE, "pose model (a registered name: pose.blazepose, pose.blazepose_hands, pose.dwpose, pose.sim, or a plugin's)")
        .refers(Refers::PoseModel)
        .param(
            Self::SUPINE,
            true,
            "the infant lies on its back (safe sleep): a pose whose shoulders and hips say the back faces the camera has left and right mistaken, and they are exchanged (false: keypoints as the model gives them)",
        )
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
            Self::BLAZEPOSE_DETECTION_SCORE,
            f64::from(bp.detection_score),
            "pose.blazepose: a person detection counts from this score (MediaPipe's min_score_thresh)",
        )
        .range(0.0, 1.0)
        .param(
            Self::BLAZEPOSE_PRESENCE,
            f64::from(bp.pose_presence),
            "pose.blazepose: the landmark model's pose presence from which a person is found",
        )
        .range(0.0, 1.0)
        .param(
            Self::BLAZEPOSE_VISIBILITY,
            0.0,
            "pose.blazepose: landmarks less visible than this are reported missing (score 0)",
        )
        .range(0.0, 1.0)
        .param(
            Self::BLAZEPOSE_HAND_LANDMARK,
            "",
            "pose.blazepose_hands: path of hand_landmark_full.onnx; empty for the committed model",
        )
        .param(
            Self::BLAZEPOSE_HAND_PRESENCE,
            f64::from(crate::blazepose::hands::HAND_PRESENCE),
            "pose.blazepose_hands: the hand model's presence from which a hand is found (MediaPipe's 0.5)",
        )
        .range(0.0, 1.0)
        // pose.sim's error model, its defaults calibrated against pose.blazepose (sim::SimErrors).
        .param(
            "noise_px",
            sim::DEFAULT_NOISE_PX,
            "pose.sim: error of a visible joint, pixels (standard deviation per axis)",
        )
        .range(0.0, 100.0)
        .param(
            "hidden_noise_px",
            sim::DEFAULT_HIDDEN_NOISE_PX,
            "pose.sim: error of a joint hidden under the quilt, pixels (a detector's guess)",
        )
        .range(0.0, 500.0)
        .param(
            "dropout",
            sim::DEFAULT_DROPOUT,
            "pose.sim: probability that a keypoint is missed",
        )
        .range(0.0, 1.0)
        .param(
            "swap_rate",
            sim::DEFAULT_SWAP_RATE,
            "pose.sim: probability per frame that left and right are exchanged",
        )
        .range(0.0, 1.0)
        .param("seed", 0, "pose.sim: noise seed")
        .param(
            Self::MODEL_OPTIONS,
            Value::Map(Default::default()),
            "settings of a plugin's pose model, handed to its factory as written (the built-in models take theirs as the parameters above)",
        )
    }

    /// Standalone (no runtime): the built-in pose models of this crate only.
    fn create(p: &Params) -> Result<Self, NodeError> {
        let mut own = tuck_api::Registrar::new("built-in tuck-pose");
        crate::models::register(&mut own).map_err(|e| NodeError::Logic(e.to_string()))?;
        Self::create_with(p, &own)
    }

    fn create_with(p: &Params, models: &dyn Models) -> Result<Self, NodeError> {
        let name: String = p.get(Self::MODEL)?;
        Ok(DetectPose {
            model: models.build_pose_model(&name, p)?,
            reads_truth: models.reads_ground_truth(Refers::PoseModel, &name),
            supine: p.get(Self::SUPINE)?,
        })
    }
}

impl Node for DetectPose {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        let rgb: RgbImage = ctx.input(Self::RGB)?;
        let truth: Option<std::collections::BTreeMap<String, Value>> = if self.reads_truth {
            ctx.optional_input(Self::TRUTH)?
        } else {
            None
        };
        let frame = Frame {
            rgb: &rgb,
            depth: None,
            truth: truth.as_ref(),
        };
        let keypoints = match self.model.detect(&frame)? {
            Some(k) if k.points.iter().any(|k| k.score > 0.0) => k,
            found => {
                ctx.log(if found.is_none() {
                    "no person found"
                } else {
                    "no keypoint found"
                });
                // Nobody seen is this observation's keypoints too: a face guard downstream must judge a
                // face it cannot see (hidden: covered), never by the last frame's.
                ctx.output(Self::KEYPOINTS, Value::Keypoints(Keypoints::unseen()))?;
                return Ok(Status::Failure);
            }
        };
        let keypoints = if self.supine {
            let (k, exchanged) = crate::supine::face_up(keypoints);
            if exchanged {
                ctx.log("left and right exchanged: the model read the torso as seen from behind");
            }
            k
        } else {
            keypoints
        };
        ctx.output(Self::KEYPOINTS, Value::Keypoints(keypoints))?;
        Ok(Status::Success)
    }
}
