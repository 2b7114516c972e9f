//! The segmentation model a tree picks by name, behind one call: every node that segments (the `Segment`
//! node, the paper's recognition) declares the same parameters and builds its model here.

use crate::{segment, truth, Prompt, SegmentError, SegmentParams};
use tuck_api::{
    Manifest, Mask, ModelError, Models, NodeError, Params, Refers, Registrar, SegmentFailure,
    SegmentModel,
};

/// The classical graph-cut segmenter: no weights, colour and depth.
pub const CLASSICAL: &str = "segment.classical";
/// Ground truth from the simulator's instance buffer.
pub const SIM: &str = "segment.sim";
/// Segment Anything, from the user's exported encoder and decoder.
pub const SAM: &str = "segment.sam";

/// [`SegmentParams::seed_height_fraction`] for a thin layer: 0 (everything above the support) lets the
/// region run over the infant too and the colour cut alone cannot take it back; 0.08 of the points' 5 cm
/// stops at about 4 mm. Measured over 9 scenarios × 5 seeds: quilt IoU 0.934 with the default 0.2, 0.714
/// with 0, 0.998 with 0.08.
const THIN_LAYER_SEED_FRACTION: f32 = 0.08;

/// What a segmenter looks at: the perception API's frame (image, depth, ground truth for a model that
/// reads it).
pub use tuck_api::Frame;

/// A prompted segmentation model.
pub enum Segmenter {
    Classical(SegmentParams),
    Sim,
    Sam(Box<crate::sam::Sam>),
}

impl Segmenter {
    /// Adds the parameters that choose and configure the model to a node's manifest.
    pub fn declare(manifest: Manifest) -> Manifest {
        manifest
            .param(
                "segment",
                CLASSICAL,
                "segmentation model (a registered name: segment.classical, segment.sam, segment.sim, or a plugin's)",
            )
            .refers(Refers::Segmenter)
            .param(
                "segment_options",
                tuck_api::Value::Map(Default::default()),
                "settings of a plugin's segmenter, handed to its factory as written",
            )
            .param(
                "sam_encoder",
                "",
                "segment.sam: path of the exported image encoder (input_image → image_embeddings)",
            )
            .param(
                "sam_decoder",
                "",
                "segment.sam: path of the decoder from segment-anything's export_onnx_model.py",
            )
            .param(
                "min_height_m",
                f64::from(SegmentParams::default().min_height_m),
                "segment.classical: readings lower than this above the mattress are the mattress",
            )
            .range(0.0005, 0.1)
    }

    /// The registered segmenter the `segment` parameter names, and whether it reads ground truth.
    pub fn named(
        p: &Params,
        models: &dyn Models,
    ) -> Result<(Box<dyn SegmentModel>, bool), NodeError> {
        let name: String = p.get("segment")?;
        let model = models.build_segmenter(&name, p)?;
        Ok((model, models.reads_ground_truth(Refers::Segmenter, &name)))
    }

    /// `segment.classical`, tuned by the parameters [`Segmenter::declare`] adds.
    pub fn classical(p: &Params) -> Result<Segmenter, ModelError> {
        let min_height_m = p
            .get::<f64>("min_height_m")
            .map_err(|e| ModelError::Input(e.to_string()))?;
        let params = SegmentParams {
            min_height_m: min_height_m as f32,
            ..SegmentParams::default()
        };
        params
            .validate()
            .map_err(|e| ModelError::Input(e.to_string()))?;
        Ok(Segmenter::Classical(params))
    }

    /// `segment.sam`, from the exported encoder and decoder the parameters name.
    pub fn sam(p: &Params) -> Result<Segmenter, ModelError> {
        let path = |name: &str| {
            p.get::<String>(name)
                .map_err(|e| ModelError::Input(e.to_string()))
        };
        crate::sam::Sam::load(&path("sam_encoder")?, &path("sam_decoder")?)
            .map(|sam| Segmenter::Sam(Box::new(sam)))
            .map_err(|e| ModelError::Load(e.to_string()))
    }

    /// The model's name as a tree writes it.
    pub fn name(&self) -> &'static str {
        match self {
            Segmenter::Classical(_) => CLASSICAL,
            Segmenter::Sim => SIM,
            Segmenter::Sam(_) => SAM,
        }
    }

    /// The mask of a thin layer lying on the support (a quilt): the classical segmenter then grows the
    /// object's region over everything a little above the support instead of over what stands about as
    /// high as the prompt points — points on a quilt draped over the legs stand 5 cm up, the rest of the
    /// quilt 5 mm. Learned models need no hint.
    pub fn segment_thin_layer(
        &mut self,
        frame: &Frame,
        prompt: &Prompt,
    ) -> Result<Mask, SegmentError> {
        match self {
            Segmenter::Classical(params) => {
                let thin = SegmentParams {
                    seed_height_fraction: THIN_LAYER_SEED_FRACTION,
                    ..params.clone()
                };
                segment(frame.rgb, frame.depth, prompt, &thin)
            }
            other => other.segment(frame, prompt),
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
            Segmenter::Sam(sam) => sam.segment(frame.rgb, prompt).map_err(|e| match e {
                crate::sam::SamError::NoPositivePoint { width, height } => {
                    SegmentError::NoPositivePoint { width, height }
                }
                other => SegmentError::Model(other.to_string()),
            }),
        }
    }
}

impl SegmentModel for Segmenter {
    fn name(&self) -> &str {
        Segmenter::name(self)
    }

    fn segment(&mut self, frame: &Frame, prompt: &Prompt) -> Result<Mask, SegmentFailure> {
        Segmenter::segment(self, frame, prompt).map_err(failure)
    }

    fn segment_thin_layer(
        &mut self,
        frame: &Frame,
        prompt: &Prompt,
    ) -> Result<Mask, SegmentFailure> {
        Segmenter::segment_thin_layer(self, frame, prompt).map_err(failure)
    }
}

fn failure(e: SegmentError) -> SegmentFailure {
    match e {
        SegmentError::NoPositivePoint { width, height } => {
            SegmentFailure::NoPositivePoint { width, height }
        }
        other => SegmentFailure::Failed(other.to_string()),
    }
}

/// This crate's segmenters, for building its nodes without a runtime.
pub fn own_models() -> Result<Registrar, NodeError> {
    let mut own = Registrar::new("built-in tuck-segment");
    crate::register(&mut own).map_err(|e| NodeError::Logic(e.to_string()))?;
    Ok(own)
}
