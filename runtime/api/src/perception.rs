//! Perception models a tree picks by name: pose models (image → COCO-WholeBody keypoints) and prompted
//! segmenters (image + points → mask). Plugins register them with [`crate::Registrar::pose_model`] and
//! [`crate::Registrar::segmenter`]; `DetectPose`, `Segment` and `RecognizeState` build the one their
//! parameters name through [`Models`] when the tree is built, so a missing weights file stops the run
//! before the robot moves.

use crate::error::{ModelError, NodeError};
use crate::manifest::{Params, Refers};
use crate::value::{DepthImage, Keypoints, Mask, RgbImage, Value};
use std::collections::BTreeMap;

/// What a perception model looks at: the image, depth when the camera has it, and the simulator's ground
/// truth only for a model registered as reading it (`None` for every other model).
#[derive(Clone, Copy, Debug)]
pub struct Frame<'a> {
    pub rgb: &'a RgbImage,
    pub depth: Option<&'a DepthImage>,
    pub truth: Option<&'a BTreeMap<String, Value>>,
}

/// Prompt points in image pixels (x = column u, y = row v; pixel centres at +0.5). Points outside the
/// image or not finite are ignored.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Prompt {
    /// Points on the object: at least one must lie inside the image.
    pub positive: Vec<[f32; 2]>,
    /// Points that are not on the object (a pixel that is both is positive).
    pub negative: Vec<[f32; 2]>,
}

/// A pose model: the keypoints of the one person it finds.
pub trait PoseModel: Send {
    fn name(&self) -> &str;
    /// 133 COCO-WholeBody keypoints in image pixels (score 0: not found), or `None` when no person is
    /// in view (not an error: the tree decides what next).
    fn detect(&mut self, frame: &Frame) -> Result<Option<Keypoints>, ModelError>;
}

/// Why a segmenter returned no mask.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SegmentFailure {
    /// No positive prompt point lies in the image: the prompt's fault, the tree decides what next.
    #[error("no positive prompt point lies inside the {width}×{height} image")]
    NoPositivePoint { width: u32, height: u32 },
    /// Anything else (bad image, model failure, no ground truth); the message says which.
    #[error("{0}")]
    Failed(String),
}

/// A prompted segmentation model.
pub trait SegmentModel: Send {
    fn name(&self) -> &str;
    /// The mask of the object the prompt points at.
    fn segment(&mut self, frame: &Frame, prompt: &Prompt) -> Result<Mask, SegmentFailure>;
    /// The mask of a thin layer lying on the support (a quilt). Models that need no hint segment as usual.
    fn segment_thin_layer(
        &mut self,
        frame: &Frame,
        prompt: &Prompt,
    ) -> Result<Mask, SegmentFailure> {
        self.segment(frame, prompt)
    }
}

/// Builds registered perception models by name, for a node at construction. The runtime's registry is
/// one; a [`crate::Registrar`] is another, so a plugin's own nodes can be built without a runtime (tests).
pub trait Models {
    /// The pose model `name`, configured from the node's parameters.
    fn build_pose_model(
        &self,
        name: &str,
        params: &Params,
    ) -> Result<Box<dyn PoseModel>, NodeError>;
    /// The segmenter `name`, configured from the node's parameters.
    fn build_segmenter(
        &self,
        name: &str,
        params: &Params,
    ) -> Result<Box<dyn SegmentModel>, NodeError>;
    /// Whether the entry `name` of `kind` was registered as reading the simulator's ground truth.
    fn reads_ground_truth(&self, kind: Refers, name: &str) -> bool;
}

/// A model's build error as a node's, naming the model.
pub fn build_error(what: &str, name: &str, e: ModelError) -> NodeError {
    match e {
        ModelError::Load(m) => NodeError::Data(format!("{what} `{name}`: {m}")),
        other => NodeError::Data(format!("{what} `{name}`: {other}")),
    }
}
