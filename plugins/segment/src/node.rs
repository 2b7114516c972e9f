//! The `Segment` node: image + positive and negative points → mask, with the model the tree names.

use crate::segmenter::{Frame, Segmenter};
use crate::Prompt;
use std::collections::BTreeMap;
use tuck_api::{
    Context, DepthImage, Keypoints, Manifest, Models, Node, NodeError, NodeResult, NodeType,
    Params, RgbImage, SegmentFailure, SegmentModel, Status, Ty, Value,
};

pub struct Segment {
    model: Box<dyn SegmentModel>,
    /// The segmenter reads the simulator's ground truth (segment.sim): only then is `truth` read.
    reads_truth: bool,
}

impl Segment {
    pub const RGB: &'static str = "rgb";
    pub const DEPTH: &'static str = "depth";
    pub const TRUTH: &'static str = "truth";
    pub const POSITIVE: &'static str = "positive";
    pub const NEGATIVE: &'static str = "negative";
    pub const MASK: &'static str = "mask";
}

/// Prompt points from keypoints: the scored ones (a missing keypoint, score 0, prompts nothing).
pub fn points_of(kp: &Keypoints) -> Vec<[f32; 2]> {
    kp.points
        .iter()
        .filter(|k| k.score > 0.0 && k.x.is_finite() && k.y.is_finite())
        .map(|k| [k.x, k.y])
        .collect()
}

impl NodeType for Segment {
    fn manifest() -> Manifest {
        Segmenter::declare(
            Manifest::action(
                "Segment",
                "the mask of what the positive points are on and the negative points are not",
            )
            .input(Self::RGB, Ty::Rgb, "camera image")
            .optional_input(Self::DEPTH, Ty::Depth, "depth image (a cue when present)")
            .optional_input(
                Self::TRUTH,
                Ty::Map,
                "Observe's ground truth (segment.sim only)",
            )
            .input(
                Self::POSITIVE,
                Ty::Keypoints,
                "points on the object (scored keypoints)",
            )
            .optional_input(
                Self::NEGATIVE,
                Ty::Keypoints,
                "points not on the object (scored keypoints)",
            )
            .output(Self::MASK, Ty::Mask, "the object's mask"),
        )
    }

    /// Standalone (no runtime): this crate's segmenters only.
    fn create(p: &Params) -> Result<Self, NodeError> {
        Self::create_with(p, &crate::segmenter::own_models()?)
    }

    fn create_with(p: &Params, models: &dyn Models) -> Result<Self, NodeError> {
        let (model, reads_truth) = Segmenter::named(p, models)?;
        Ok(Segment { model, reads_truth })
    }
}

impl Node for Segment {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        let rgb: RgbImage = ctx.input(Self::RGB)?;
        let depth: Option<DepthImage> = ctx.optional_input(Self::DEPTH)?;
        let truth: Option<BTreeMap<String, Value>> = if self.reads_truth {
            ctx.optional_input(Self::TRUTH)?
        } else {
            None
        };
        let positive: Keypoints = ctx.input(Self::POSITIVE)?;
        let negative: Option<Keypoints> = ctx.optional_input(Self::NEGATIVE)?;
        let prompt = Prompt {
            positive: points_of(&positive),
            negative: negative.as_ref().map(points_of).unwrap_or_default(),
        };
        let frame = Frame {
            rgb: &rgb,
            depth: depth.as_ref(),
            truth: truth.as_ref(),
        };
        let mask = match self.model.segment(&frame, &prompt) {
            Ok(mask) => mask,
            // No usable point is the prompt's fault, not a broken node: the tree decides what next.
            Err(e @ SegmentFailure::NoPositivePoint { .. }) => {
                ctx.log(&e.to_string());
                return Ok(Status::Failure);
            }
            Err(e) => return Err(NodeError::Data(e.to_string())),
        };
        ctx.output(Self::MASK, Value::Mask(mask))?;
        Ok(Status::Success)
    }
}
