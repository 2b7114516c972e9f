//! The segmentation model a tree picks by name, behind one call: every node that segments (the `Segment`
//! node, the paper's recognition) declares the same parameters and builds its model here.

use crate::{segment, truth, Prompt, SegmentError, SegmentParams};
use std::collections::BTreeMap;
use tuck_api::{DepthImage, Manifest, Mask, NodeError, Params, RgbImage, Value};

/// The classical graph-cut segmenter: no weights, colour and depth.
pub const CLASSICAL: &str = "segment.classical";
/// Ground truth from the simulator's instance buffer.
pub const SIM: &str = "segment.sim";

/// What a segmenter looks at: the image, depth when the camera has it, and (simulator only) ground truth.
#[derive(Clone, Copy, Debug)]
pub struct Frame<'a> {
    pub rgb: &'a RgbImage,
    pub depth: Option<&'a DepthImage>,
    pub truth: Option<&'a BTreeMap<String, Value>>,
}

/// A prompted segmentation model.
#[derive(Clone, Debug)]
pub enum Segmenter {
    Classical(SegmentParams),
    Sim,
}

impl Segmenter {
    /// Adds the parameters that choose and configure the model to a node's manifest.
    pub fn declare(manifest: Manifest) -> Manifest {
        manifest
            .param("segment", CLASSICAL, "segmentation model")
            .choices(&[CLASSICAL, SIM])
            .param(
                "min_height_m",
                f64::from(SegmentParams::default().min_height_m),
                "segment.classical: readings lower than this above the mattress are the mattress",
            )
            .range(0.0005, 0.1)
    }

    /// The model the parameters declared by [`Segmenter::declare`] name.
    pub fn from_params(p: &Params) -> Result<Segmenter, NodeError> {
        match p.get::<String>("segment")?.as_str() {
            SIM => Ok(Segmenter::Sim),
            _ => {
                let params = SegmentParams {
                    min_height_m: p.get::<f64>("min_height_m")? as f32,
                    ..SegmentParams::default()
                };
                params
                    .validate()
                    .map_err(|e| NodeError::Param(e.to_string()))?;
                Ok(Segmenter::Classical(params))
            }
        }
    }

    /// The model's name as a tree writes it.
    pub fn name(&self) -> &'static str {
        match self {
            Segmenter::Classical(_) => CLASSICAL,
            Segmenter::Sim => SIM,
        }
    }

    /// The same model told that the object is a thin layer on the support (a quilt): the classical
    /// segmenter then grows the object's region over everything above the support instead of over what
    /// stands as high as the prompt points — points on a quilt draped over the legs stand 5 cm up, the
    /// rest of the quilt 5 mm. Learned models need no hint.
    pub fn for_thin_layer(&self) -> Segmenter {
        match self {
            Segmenter::Classical(params) => Segmenter::Classical(SegmentParams {
                seed_height_fraction: 0.08,
                ..params.clone()
            }),
            other => other.clone(),
        }
    }

    /// The mask of the object the prompt points at.
    pub fn segment(&mut self, frame: &Frame, prompt: &Prompt) -> Result<Mask, SegmentError> {
        match self {
            Segmenter::Classical(params) => segment(frame.rgb, frame.depth, prompt, params),
            Segmenter::Sim => truth::segment_truth(
                frame.truth.ok_or(truth::TruthError::NoTruth)?,
                frame.rgb.width,
                frame.rgb.height,
                prompt,
            ),
        }
    }
}
