//! tuck-emd: the quilt's forward dynamics Ŝ_{k+1} = D(M(E(S_k), o_k)) (the paper's section III, after
//! EM*D), trained on this project's simulator data and served through tuck-api's [`ForwardModel`].
//!
//! * [`Emd`]: one trained model — `encoder.onnx`, `manipulate.onnx`, `decoder.onnx` — over ONNX Runtime
//!   (via [`tuck_onnx`]), with input checks (grid shape and levels, actions in 0..=63 cells, latent width).
//!   A planner encodes a state once and predicts a whole batch of plans from the latent; a k-step plan
//!   chains the manipulation module k times and decodes once.
//! * Two models are committed in `models/`: `emd.depth` (the paper's revised loss, MSE on levels, eq. 4)
//!   and `emd.voxel` (the original EM*D loss, 32-level one-hot per cell, cross-entropy).
//! * [`PredictPlan`]: a node that writes the predicted grid after a plan to the blackboard.
//! * `tuck emd eval` and `tuck emd bench` measure the models against the simulator (in tuck-cli: a model
//!   plugin does not link the simulator).
//!
//! Training (PyTorch, not needed to build, run or test tuck) lives in `training/`; see the README.
//!
//! [`ForwardModel`]: tuck_api::ForwardModel

pub mod cautious;
pub mod data;
pub mod model;
mod predict_plan;

pub use model::{Emd, Kind};
pub use predict_plan::{grid_action, PredictPlan};

use tuck_api::{RegisterError, Registrar};

/// Registers `emd.depth`, `emd.voxel` and `emd.cautious` (both, the lower prediction per cell; loaded on first use from [`model::models_dir`]: the committed
/// `plugins/emd/models`, or `$TUCK_EMD_MODELS`) and the `PredictPlan` node.
pub fn register(r: &mut Registrar) -> Result<(), RegisterError> {
    r.forward_model(
        Kind::Depth.model_name(),
        "EM*D forward model trained with the paper's depth loss (MSE on levels, eq. 4)",
        || Emd::load_default(Kind::Depth),
    )?;
    r.forward_model(
        Kind::Voxel.model_name(),
        "EM*D forward model trained with the original voxel loss (32-level one-hot, cross-entropy); \
         predicts the expected level",
        || Emd::load_default(Kind::Voxel),
    )?;
    r.forward_model(
        "emd.cautious",
        "emd.depth and emd.voxel together, each cell the lower of their two predictions (a planner cannot exploit one model's optimism)",
        cautious::Cautious::load_default,
    )?;
    r.node::<PredictPlan>()?;
    Ok(())
}
