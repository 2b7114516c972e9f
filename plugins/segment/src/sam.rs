//! `segment.sam`: Segment Anything (SAM) from the user's ONNX exports, prompted with [`Prompt`] points.
//!
//! SAM runs as two models through [`tuck_onnx`]: the image encoder (a ViT, nearly all the cost) once per
//! image, and the prompt encoder + mask decoder once per prompt. Everything around them is plain Rust in
//! the submodules, tested without ONNX Runtime, and follows segment-anything's `SamPredictor` and its
//! ONNX example exactly:
//!
//! 1. [`resize`] + [`input`]: the image resized so its long side is 1024 (PIL bilinear, as
//!    `ResizeLongestSide.apply_image`), normalised with SAM's pixel mean/std, zero-padded bottom/right
//!    to 1024×1024, NCHW. [`cache`] keeps the last image's embedding, so several prompts on one frame
//!    encode it once.
//! 2. [`points`]: prompt points into the resized frame (`apply_coords`), labels 1 / 0, and the padding
//!    point (0, 0) labelled −1 that the predictor appends when there is no box.
//! 3. The decoder, with no mask input (`mask_input` zeros, `has_mask_input` 0) and `orig_im_size`
//!    (h, w), returns mask logits at the image's size.
//! 4. [`select`]: the mask `SamOnnxModel.select_masks` would keep, thresholded at 0.
//!
//! # The models
//!
//! SAM's weights cannot be downloaded here; the user exports them and passes both paths:
//!
//! * Encoder: `input_image: f32[1, 3, 1024, 1024]` → `image_embeddings: f32[1, 256, 64, 64]`, the
//!   image already preprocessed. `input_image` ([`ENCODER_INPUT`]) is the name that the
//!   `scripts/export_image_encoder.py` circulating with segment-anything (without `--use-preprocess`)
//!   and the exporters derived from it give it, and its output name is the decoder's input name.
//!   Hand-written `torch.onnx.export` calls name it `x`, `image` or `images`;
//!   [`Sam::load_with_encoder_input`] takes any name. An encoder exported with its preprocessing inside
//!   (an H×W×3 input) is not supported.
//! * Decoder: as `scripts/export_onnx_model.py` writes it: `image_embeddings: f32[1, 256, 64, 64]`,
//!   `point_coords: f32[1, N, 2]`, `point_labels: f32[1, N]`, `mask_input: f32[1, 1, 256, 256]`,
//!   `has_mask_input: f32[1]`, `orig_im_size: f32[2]` → `masks: f32[1, K, H, W]`,
//!   `iou_predictions: f32[1, K]`, `low_res_masks: f32[1, K, 256, 256]`, with K = 4, or 1 when
//!   exported with `--return-single-mask`. Both are accepted and give the same mask.

pub mod cache;
pub mod input;
pub mod points;
pub mod resize;
pub mod select;

use std::fmt;
use std::path::{Path, PathBuf};

use tuck_api::{Mask, RgbImage};
use tuck_onnx::ndarray::{Array1, Array2, Array3, Array4, ArrayD, ArrayView4, Axis, Ix4};
use tuck_onnx::{Model, OnnxError, Signature, TensorSpec};

use crate::Prompt;
use cache::{EmbeddingCache, ImageKey};
pub use input::{IMAGE_SIZE, PIXEL_MEAN, PIXEL_STD};
use points::DecoderPoints;
pub use select::MASK_THRESHOLD;

/// Shown when a model file is missing.
pub const WEIGHTS_HINT: &str = "SAM weights cannot be downloaded here: export SAM's image encoder and \
     its prompt decoder (segment-anything's scripts/export_onnx_model.py) to ONNX and pass both paths";

/// The encoder input name [`Sam::load`] expects (see the module docs for why).
pub const ENCODER_INPUT: &str = "input_image";
/// The encoder's output and the decoder's first input.
pub const IMAGE_EMBEDDINGS: &str = "image_embeddings";
/// Decoder input names.
pub const POINT_COORDS: &str = "point_coords";
pub const POINT_LABELS: &str = "point_labels";
pub const MASK_INPUT: &str = "mask_input";
pub const HAS_MASK_INPUT: &str = "has_mask_input";
pub const ORIG_IM_SIZE: &str = "orig_im_size";
/// Decoder output names.
pub const MASKS: &str = "masks";
pub const IOU_PREDICTIONS: &str = "iou_predictions";
pub const LOW_RES_MASKS: &str = "low_res_masks";

/// Channels of the image embedding (`prompt_encoder.embed_dim`).
pub const EMBEDDING_DIM: usize = 256;
/// Side of the image embedding (1024 / 16).
pub const EMBEDDING_SIZE: usize = 64;
/// Side of the low-resolution masks and of `mask_input` (4 × the embedding).
pub const LOW_RES_MASK_SIZE: usize = 256;
/// Masks per prompt of a decoder exported without `--return-single-mask` (SAM's mask tokens).
pub const MULTIMASK_COUNT: usize = 4;

const ENCODER_NOTE: &str = "SAM's image encoder is expected exported without its preprocessing \
     (segment-anything's scripts/export_image_encoder.py): one f32[1, 3, 1024, 1024] input; one whose \
     input has another name loads with Sam::load_with_encoder_input";
const DECODER_NOTE: &str =
    "SAM's decoder is expected as segment-anything's scripts/export_onnx_model.py \
     writes it; one exported with --return-single-mask (1 in place of 4) is accepted too, one with \
     --return-extra-metrics is not";

/// The image encoder's signature, with its input called `input_name`.
pub fn encoder_signature(input_name: &str) -> Signature {
    let side = Some(IMAGE_SIZE);
    let embed = Some(EMBEDDING_SIZE);
    Signature::new(WEIGHTS_HINT)
        .input(TensorSpec::f32(input_name, &[Some(1), Some(3), side, side]))
        .output(TensorSpec::f32(
            IMAGE_EMBEDDINGS,
            &[Some(1), Some(EMBEDDING_DIM), embed, embed],
        ))
}

/// The decoder's signature for `masks` masks per prompt (4, or 1 for `--return-single-mask`).
pub fn decoder_signature(masks: usize) -> Signature {
    let embed = Some(EMBEDDING_SIZE);
    let low = Some(LOW_RES_MASK_SIZE);
    let k = Some(masks);
    Signature::new(WEIGHTS_HINT)
        .input(TensorSpec::f32(
            IMAGE_EMBEDDINGS,
            &[Some(1), Some(EMBEDDING_DIM), embed, embed],
        ))
        .input(TensorSpec::f32(POINT_COORDS, &[Some(1), None, Some(2)]))
        .input(TensorSpec::f32(POINT_LABELS, &[Some(1), None]))
        .input(TensorSpec::f32(MASK_INPUT, &[Some(1), Some(1), low, low]))
        .input(TensorSpec::f32(HAS_MASK_INPUT, &[Some(1)]))
        .input(TensorSpec::f32(ORIG_IM_SIZE, &[Some(2)]))
        .output(TensorSpec::f32(MASKS, &[Some(1), k, None, None]))
        .output(TensorSpec::f32(IOU_PREDICTIONS, &[Some(1), k]))
        .output(TensorSpec::f32(LOW_RES_MASKS, &[Some(1), k, low, low]))
}

/// What can go wrong loading or running SAM. Never a panic on user input.
#[derive(Debug, thiserror::Error)]
pub enum SamError {
    /// Loading or running a model failed; the message names the file.
    #[error(transparent)]
    Onnx(#[from] OnnxError),
    /// A model's inputs/outputs are not SAM's; the message names the file and the expected signature.
    #[error("{source}\n  note: {note}")]
    Signature {
        source: OnnxError,
        note: &'static str,
    },
    /// The image's pixel buffer does not match its size.
    #[error("RGB image is {width}×{height}, which needs {expected} bytes, but has {actual}")]
    BadImage {
        width: u32,
        height: u32,
        expected: usize,
        actual: usize,
    },
    #[error("the image is empty ({width}×{height})")]
    EmptyImage { width: u32, height: u32 },
    /// So elongated that the short side rounds to 0 pixels at 1024 on the long side.
    #[error("the {width}×{height} image is too elongated for SAM's 1024-pixel input")]
    TooElongated { width: u32, height: u32 },
    #[error("no positive prompt point lies inside the {width}×{height} image")]
    NoPositivePoint { width: u32, height: u32 },
    /// A model returned something its signature allowed but SAM never does.
    #[error("{}: {detail}", .path.display())]
    UnexpectedOutput { path: PathBuf, detail: String },
}

/// One prompt's result, with what led to it.
#[derive(Clone, Debug, PartialEq)]
pub struct SamPrediction {
    /// The chosen mask at the image's size, 1 on the object.
    pub mask: Mask,
    /// Which of the decoder's masks it is (0..K; always 0 for a single-mask export).
    pub chosen: usize,
    /// The decoder's `iou_predictions`, one per mask.
    pub iou_predictions: Vec<f32>,
    /// Whether the image embedding came from the cache (the encoder did not run).
    pub embedding_cached: bool,
}

/// SAM's two models, loaded and checked against their signatures, and the last image's embedding.
pub struct Sam {
    encoder: Model,
    decoder: Model,
    /// K: masks per prompt the decoder returns (4, or 1 for a single-mask export).
    masks_per_prompt: usize,
    cache: EmbeddingCache,
    /// The all-zero `mask_input`, made once.
    no_mask: Array4<f32>,
}

impl fmt::Debug for Sam {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Sam")
            .field("encoder", &self.encoder.path())
            .field("decoder", &self.decoder.path())
            .field("masks_per_prompt", &self.masks_per_prompt)
            .field("encoder_runs", &self.cache.encoder_runs())
            .finish_non_exhaustive()
    }
}

impl Sam {
    /// Loads the encoder (input [`ENCODER_INPUT`]) and the decoder. A missing file, a file that is not
    /// a model, or a model with other inputs/outputs is an error naming the file.
    pub fn load(encoder: impl AsRef<Path>, decoder: impl AsRef<Path>) -> Result<Sam, SamError> {
        Sam::load_with_encoder_input(encoder, decoder, ENCODER_INPUT)
    }

    /// [`Sam::load`] for an encoder whose input is called `input_name` (`x`, `image`, ...).
    pub fn load_with_encoder_input(
        encoder: impl AsRef<Path>,
        decoder: impl AsRef<Path>,
        input_name: &str,
    ) -> Result<Sam, SamError> {
        let encoder =
            Model::load(encoder.as_ref(), &encoder_signature(input_name)).map_err(|e| match e {
                e @ OnnxError::SignatureMismatch { .. } => SamError::Signature {
                    source: e,
                    note: ENCODER_NOTE,
                },
                e => SamError::Onnx(e),
            })?;
        let (decoder, masks_per_prompt) = load_decoder(decoder.as_ref())?;
        Ok(Sam {
            encoder,
            decoder,
            masks_per_prompt,
            cache: EmbeddingCache::default(),
            no_mask: Array4::zeros((1, 1, LOW_RES_MASK_SIZE, LOW_RES_MASK_SIZE)),
        })
    }

    /// The mask of the object `prompt` points at. See [`Sam::predict`].
    pub fn segment(&mut self, rgb: &RgbImage, prompt: &Prompt) -> Result<Mask, SamError> {
        self.predict(rgb, prompt).map(|p| p.mask)
    }

    /// The mask of the object `prompt` points at, with the decoder's scores and the mask chosen.
    ///
    /// The image is encoded only if it differs from the last one encoded. Prompt points outside the
    /// image or not finite are dropped; no positive point left is [`SamError::NoPositivePoint`], found
    /// before anything runs.
    pub fn predict(&mut self, rgb: &RgbImage, prompt: &Prompt) -> Result<SamPrediction, SamError> {
        check_image(rgb)?;
        let points = points::decoder_points(prompt, rgb.width, rgb.height).ok_or(
            SamError::NoPositivePoint {
                width: rgb.width,
                height: rgb.height,
            },
        )?;
        let (embedding, embedding_cached) = embed(&mut self.encoder, &mut self.cache, rgb)?;
        let (logits, iou_predictions) = run_decoder(
            &mut self.decoder,
            embedding.view(),
            &points,
            self.no_mask.view(),
            rgb,
        )?;
        let unexpected = |detail: String| SamError::UnexpectedOutput {
            path: self.decoder.path().to_path_buf(),
            detail,
        };
        let chosen = select::choose_mask(&iou_predictions, points.len())
            .ok_or_else(|| unexpected("it returned no masks".to_string()))?;
        let mask = logits.index_axis(Axis(0), chosen);
        Ok(SamPrediction {
            mask: Mask {
                width: rgb.width,
                height: rgb.height,
                data: select::threshold(mask.iter().copied()),
            },
            chosen,
            iou_predictions,
            embedding_cached,
        })
    }

    /// The image embedding of `rgb`, 1×256×64×64: the cached one if `rgb` is the image last encoded,
    /// else the encoder's (which then replaces it in the cache).
    pub fn image_embedding(&mut self, rgb: &RgbImage) -> Result<ArrayView4<'_, f32>, SamError> {
        check_image(rgb)?;
        embed(&mut self.encoder, &mut self.cache, rgb).map(|(e, _)| e.view())
    }

    /// How many times the image encoder has run: a prompt on the image last encoded does not run it.
    pub fn encoder_runs(&self) -> u64 {
        self.cache.encoder_runs()
    }

    /// Forgets the cached embedding, so the next image is encoded even if it is the last one.
    pub fn clear_cache(&mut self) {
        self.cache.clear();
    }

    /// K, the masks the decoder returns per prompt: 4, or 1 for a `--return-single-mask` export.
    pub fn masks_per_prompt(&self) -> usize {
        self.masks_per_prompt
    }
}

/// Loads a four-mask decoder, or failing that a single-mask one; K with it.
///
/// Two tries because a [`Signature`] cannot say "4 or 1": a dynamic K would reject the usual export,
/// whose K is fixed. A second load only happens for a decoder that is not a four-mask one.
fn load_decoder(path: &Path) -> Result<(Model, usize), SamError> {
    match Model::load(path, &decoder_signature(MULTIMASK_COUNT)) {
        Ok(model) => Ok((model, MULTIMASK_COUNT)),
        Err(first @ OnnxError::SignatureMismatch { .. }) => {
            match Model::load(path, &decoder_signature(1)) {
                Ok(model) => Ok((model, 1)),
                // Reported against the usual four-mask signature; the note mentions the other.
                Err(OnnxError::SignatureMismatch { .. }) => Err(SamError::Signature {
                    source: first,
                    note: DECODER_NOTE,
                }),
                Err(e) => Err(SamError::Onnx(e)),
            }
        }
        Err(e) => Err(SamError::Onnx(e)),
    }
}

fn check_image(rgb: &RgbImage) -> Result<(), SamError> {
    let (width, height) = (rgb.width, rgb.height);
    let expected = (width as usize)
        .checked_mul(height as usize)
        .and_then(|n| n.checked_mul(3));
    match expected {
        Some(expected) if rgb.data.len() != expected => Err(SamError::BadImage {
            width,
            height,
            expected,
            actual: rgb.data.len(),
        }),
        None => Err(SamError::BadImage {
            width,
            height,
            expected: usize::MAX,
            actual: rgb.data.len(),
        }),
        Some(0) => Err(SamError::EmptyImage { width, height }),
        Some(_) if resize::preprocess_size(width, height, IMAGE_SIZE).is_none() => {
            Err(SamError::TooElongated { width, height })
        }
        Some(_) => Ok(()),
    }
}

/// The embedding of `rgb` (checked by [`check_image`]), from `cache` or the encoder; `true` if cached.
fn embed<'c>(
    encoder: &mut Model,
    cache: &'c mut EmbeddingCache,
    rgb: &RgbImage,
) -> Result<(&'c Array4<f32>, bool), SamError> {
    cache.get_or_encode(ImageKey::of(rgb), || {
        let (input, _) = input::encoder_input(rgb).ok_or(SamError::TooElongated {
            width: rgb.width,
            height: rgb.height,
        })?;
        let input_name = encoder_input_name(encoder).to_string();
        let mut outputs = encoder
            .run_f32(&[(input_name.as_str(), input.view().into_dyn())])?
            .into_iter();
        let (name, embedding) = outputs.next().ok_or_else(|| SamError::UnexpectedOutput {
            path: encoder.path().to_path_buf(),
            detail: "it returned no image embedding".to_string(),
        })?;
        embedding
            .into_dimensionality::<Ix4>()
            .map_err(|e| SamError::UnexpectedOutput {
                path: encoder.path().to_path_buf(),
                detail: format!("output `{name}`: {e}"),
            })
    })
}

/// The encoder's one input name, as its signature was loaded with.
fn encoder_input_name(encoder: &Model) -> &str {
    encoder
        .signature()
        .inputs
        .first()
        .map_or(ENCODER_INPUT, |spec| spec.name.as_str())
}

/// Runs the decoder; the K mask logits at the image's size (K×H×W) and the K IoU predictions.
fn run_decoder(
    decoder: &mut Model,
    embedding: ArrayView4<'_, f32>,
    points: &DecoderPoints,
    no_mask: ArrayView4<'_, f32>,
    rgb: &RgbImage,
) -> Result<(Array3<f32>, Vec<f32>), SamError> {
    let n = points.len();
    let coords = Array3::from_shape_fn((1, n, 2), |(_, i, j)| points.coords[i][j]);
    let labels = Array2::from_shape_fn((1, n), |(_, i)| points.labels[i]);
    let has_mask = Array1::from_elem(1, 0.0_f32);
    let orig_size = Array1::from(vec![rgb.height as f32, rgb.width as f32]);
    let outputs = decoder.run_f32(&[
        (IMAGE_EMBEDDINGS, embedding.into_dyn()),
        (POINT_COORDS, coords.view().into_dyn()),
        (POINT_LABELS, labels.view().into_dyn()),
        (MASK_INPUT, no_mask.into_dyn()),
        (HAS_MASK_INPUT, has_mask.view().into_dyn()),
        (ORIG_IM_SIZE, orig_size.view().into_dyn()),
    ])?;
    let unexpected = |detail: String| SamError::UnexpectedOutput {
        path: decoder.path().to_path_buf(),
        detail,
    };
    let mut outputs = outputs.into_iter();
    let mut next = |what: &str| -> Result<ArrayD<f32>, SamError> {
        outputs
            .next()
            .map(|(_, a)| a)
            .ok_or_else(|| unexpected(format!("output `{what}` is missing")))
    };
    let masks = next(MASKS)?;
    let iou = next(IOU_PREDICTIONS)?;
    // run_f32 checked the fixed dimensions against the signature; the mask size is the model's to get
    // right, and a wrong one (e.g. orig_im_size read as (w, h)) must not reach the threshold.
    let (h, w) = (rgb.height as usize, rgb.width as usize);
    let k = iou.len();
    let shape = masks.shape().to_vec();
    let masks = masks
        .into_dimensionality::<Ix4>()
        .ok()
        .filter(|m| m.shape() == [1, k, h, w])
        .ok_or_else(|| {
            unexpected(format!(
                "output `{MASKS}` has shape {shape:?}, expected [1, {k}, {h}, {w}] for a {w}×{h} image"
            ))
        })?;
    Ok((
        masks.index_axis_move(Axis(0), 0),
        iou.iter().copied().collect(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signatures_are_the_exported_ones() {
        assert_eq!(
            encoder_signature(ENCODER_INPUT).to_string(),
            "(input_image: f32[1, 3, 1024, 1024]) -> (image_embeddings: f32[1, 256, 64, 64])"
        );
        assert_eq!(
            decoder_signature(4).to_string(),
            "(image_embeddings: f32[1, 256, 64, 64], point_coords: f32[1, ?, 2], \
             point_labels: f32[1, ?], mask_input: f32[1, 1, 256, 256], has_mask_input: f32[1], \
             orig_im_size: f32[2]) -> (masks: f32[1, 4, ?, ?], iou_predictions: f32[1, 4], \
             low_res_masks: f32[1, 4, 256, 256])"
        );
        assert!(decoder_signature(1)
            .to_string()
            .contains("masks: f32[1, 1, ?, ?], iou_predictions: f32[1, 1]"));
    }

    #[test]
    fn images_are_checked_before_anything_runs() {
        let image = |width, height, len| RgbImage {
            width,
            height,
            data: vec![0; len],
        };
        let msg = check_image(&image(4, 2, 23)).unwrap_err().to_string();
        assert_eq!(msg, "RGB image is 4×2, which needs 24 bytes, but has 23");
        assert!(matches!(
            check_image(&image(0, 5, 0)),
            Err(SamError::EmptyImage { .. })
        ));
        assert!(matches!(
            check_image(&image(3000, 1, 9000)),
            Err(SamError::TooElongated { .. })
        ));
        assert!(matches!(
            check_image(&image(u32::MAX, u32::MAX, 3)),
            Err(SamError::BadImage { .. })
        ));
        assert!(check_image(&image(4, 2, 24)).is_ok());
    }

    #[test]
    fn sam_can_move_between_threads() {
        // Plugins keep models inside nodes, which the executor may hand to other threads.
        fn assert_send_sync<T: Send + Sync>() {}
        assert_send_sync::<Sam>();
        assert_send_sync::<SamError>();
    }
}
