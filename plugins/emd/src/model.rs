//! [`Emd`]: the three ONNX graphs of one trained model behind tuck-api's [`ForwardModel`].

use std::path::{Path, PathBuf};

use tuck_api::{ForwardModel, Grid, GridAction, Latent, LevelMap, ModelError, GRID_SIZE};
use tuck_onnx::ndarray::{ArrayD, ArrayViewD, IxDyn};
use tuck_onnx::{Model, OnnxError, Signature, TensorSpec};

/// Width of the latent state c (the paper's 1×1024).
pub const LATENT: usize = 1024;
/// Levels per cell; the voxel model's per-cell classes.
pub const LEVELS: usize = tuck_api::GRID_LEVELS as usize;
/// Largest grid coordinate an action may name (cells are 0..=63).
pub const ACTION_MAX: f32 = (GRID_SIZE - 1) as f32;

pub const ENCODER_FILE: &str = "encoder.onnx";
pub const MANIPULATE_FILE: &str = "manipulate.onnx";
pub const DECODER_FILE: &str = "decoder.onnx";
/// Voxel models only: the decoder's per-cell log-probabilities, for the original EM*D loss.
pub const DECODER_LOGP_FILE: &str = "decoder_logp.onnx";

const HINT: &str = "the committed models are in plugins/emd/models/; rebuild them with \
     plugins/emd/training/rebuild.sh (see plugins/emd/README.md)";

/// Which loss a model was trained with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// The paper's revised loss: MSE on levels (eq. 4).
    Depth,
    /// The original EM*D loss: each cell's level as a 32-way one-hot code, cross-entropy.
    Voxel,
}

impl Kind {
    pub fn name(self) -> &'static str {
        match self {
            Kind::Depth => "depth",
            Kind::Voxel => "voxel",
        }
    }

    /// The registered model name, `emd.depth` or `emd.voxel`.
    pub fn model_name(self) -> &'static str {
        match self {
            Kind::Depth => "emd.depth",
            Kind::Voxel => "emd.voxel",
        }
    }
}

fn g() -> Option<usize> {
    Some(GRID_SIZE)
}

pub fn encoder_signature() -> Signature {
    Signature::new(HINT)
        .input(TensorSpec::f32("grid", &[None, g(), g()]))
        .output(TensorSpec::f32("latent", &[None, Some(LATENT)]))
}

pub fn manipulate_signature() -> Signature {
    Signature::new(HINT)
        .input(TensorSpec::f32("latent", &[None, Some(LATENT)]))
        .input(TensorSpec::f32("action", &[None, Some(4)]))
        .output(TensorSpec::f32("next_latent", &[None, Some(LATENT)]))
}

pub fn decoder_signature() -> Signature {
    Signature::new(HINT)
        .input(TensorSpec::f32("latent", &[None, Some(LATENT)]))
        .output(TensorSpec::f32("levels", &[None, g(), g()]))
}

pub fn decoder_logp_signature() -> Signature {
    Signature::new(HINT)
        .input(TensorSpec::f32("latent", &[None, Some(LATENT)]))
        .output(TensorSpec::f32("logp", &[None, Some(LEVELS), g(), g()]))
}

/// The committed models: `plugins/emd/models`, holding `depth/` and `voxel/`.
pub fn default_models_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("models")
}

/// Environment variable naming another models folder (with `depth/` and `voxel/`) for the registered models.
pub const MODELS_ENV: &str = "TUCK_EMD_MODELS";

/// `$TUCK_EMD_MODELS` when set and non-empty, else [`default_models_dir`].
pub fn models_dir() -> PathBuf {
    match std::env::var_os(MODELS_ENV) {
        Some(v) if !v.is_empty() => PathBuf::from(v),
        _ => default_models_dir(),
    }
}

fn load_error(e: OnnxError) -> ModelError {
    ModelError::Load(e.to_string())
}

fn inference_error(e: OnnxError) -> ModelError {
    ModelError::Inference(e.to_string())
}

/// Checks a grid before it is encoded.
pub fn check_grid(grid: &Grid) -> Result<(), ModelError> {
    let cells = GRID_SIZE * GRID_SIZE;
    if grid.levels.len() != cells {
        return Err(ModelError::Input(format!(
            "a grid has {cells} cells ({GRID_SIZE}×{GRID_SIZE}), this one has {}",
            grid.levels.len()
        )));
    }
    if let Some((k, &l)) = grid
        .levels
        .iter()
        .enumerate()
        .find(|(_, &l)| usize::from(l) >= LEVELS)
    {
        return Err(ModelError::Input(format!(
            "grid level {l} at row {}, column {} is out of range 0..={}",
            k / GRID_SIZE,
            k % GRID_SIZE,
            LEVELS - 1
        )));
    }
    Ok(())
}

/// Checks an action: four finite grid coordinates, each in 0..=63.
pub fn check_action(i: usize, a: &GridAction) -> Result<(), ModelError> {
    const NAMES: [&str; 4] = ["g_x", "g_y", "r_x", "r_y"];
    for (name, &v) in NAMES.iter().zip(a) {
        if !v.is_finite() || !(0.0..=ACTION_MAX).contains(&v) {
            return Err(ModelError::Input(format!(
                "action {i}: {name} = {v} is outside the grid (0..={ACTION_MAX} cells); actions are \
                 (g_x, g_y, r_x, r_y) in grid cells"
            )));
        }
    }
    Ok(())
}

fn check_latent(i: usize, l: &Latent) -> Result<(), ModelError> {
    if l.0.len() != LATENT {
        return Err(ModelError::Input(format!(
            "latent {i} has {} values, an EM*D latent has {LATENT} (encode the grid with the same model)",
            l.0.len()
        )));
    }
    if l.0.iter().any(|v| !v.is_finite()) {
        return Err(ModelError::Input(format!(
            "latent {i} has a non-finite value"
        )));
    }
    Ok(())
}

/// One trained EM*D model: encoder, manipulation module and decoder, each an ONNX graph run by ONNX Runtime.
#[derive(Debug)]
pub struct Emd {
    name: String,
    kind: Kind,
    dir: PathBuf,
    encoder: Model,
    manipulate: Model,
    decoder: Model,
    /// Voxel models: per-cell log-probabilities (loaded on first use).
    decoder_logp: Option<Model>,
}

impl Emd {
    /// Loads `dir/{encoder,manipulate,decoder}.onnx`, checking each against its signature.
    pub fn load(dir: &Path, kind: Kind) -> Result<Emd, ModelError> {
        let load =
            |file: &str, sig: &Signature| Model::load(&dir.join(file), sig).map_err(load_error);
        Ok(Emd {
            name: kind.model_name().to_string(),
            kind,
            dir: dir.to_path_buf(),
            encoder: load(ENCODER_FILE, &encoder_signature())?,
            manipulate: load(MANIPULATE_FILE, &manipulate_signature())?,
            decoder: load(DECODER_FILE, &decoder_signature())?,
            decoder_logp: None,
        })
    }

    /// The committed (or `$TUCK_EMD_MODELS`) model of this kind.
    pub fn load_default(kind: Kind) -> Result<Emd, ModelError> {
        Emd::load(&models_dir().join(kind.name()), kind)
    }

    pub fn kind(&self) -> Kind {
        self.kind
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Encodes many grids in one run.
    pub fn encode_batch(&mut self, grids: &[&Grid]) -> Result<Vec<Latent>, ModelError> {
        if grids.is_empty() {
            return Ok(Vec::new());
        }
        for g in grids {
            check_grid(g)?;
        }
        let data: Vec<f32> = grids
            .iter()
            .flat_map(|g| g.levels.iter().map(|&l| f32::from(l)))
            .collect();
        let input = view(&[grids.len(), GRID_SIZE, GRID_SIZE], &data)?;
        let out = self
            .encoder
            .run_f32(&[("grid", input)])
            .map_err(inference_error)?;
        Ok(split(&out[0].1, LATENT).into_iter().map(Latent).collect())
    }

    /// Voxel models: per-cell log-probabilities of each level, `[LEVELS][GRID_SIZE²]` per latent, flattened
    /// level-major. A depth model has none.
    pub fn decode_logp(&mut self, latents: &[Latent]) -> Result<Vec<Vec<f32>>, ModelError> {
        if self.kind != Kind::Voxel {
            return Err(ModelError::Input(
                "only a voxel model has per-cell level probabilities".into(),
            ));
        }
        let data = latent_data(latents)?;
        if latents.is_empty() {
            return Ok(Vec::new());
        }
        if self.decoder_logp.is_none() {
            let path = self.dir.join(DECODER_LOGP_FILE);
            self.decoder_logp =
                Some(Model::load(&path, &decoder_logp_signature()).map_err(load_error)?);
        }
        let model = self
            .decoder_logp
            .as_mut()
            .ok_or_else(|| ModelError::Load(format!("{DECODER_LOGP_FILE} is not loaded")))?;
        let out = model
            .run_f32(&[("latent", view(&[latents.len(), LATENT], &data)?)])
            .map_err(inference_error)?;
        Ok(split(&out[0].1, LEVELS * GRID_SIZE * GRID_SIZE))
    }
}

fn view<'a>(shape: &[usize], data: &'a [f32]) -> Result<ArrayViewD<'a, f32>, ModelError> {
    ArrayViewD::from_shape(IxDyn(shape), data).map_err(|e| ModelError::Input(e.to_string()))
}

fn latent_data(latents: &[Latent]) -> Result<Vec<f32>, ModelError> {
    let mut data = Vec::with_capacity(latents.len() * LATENT);
    for (i, l) in latents.iter().enumerate() {
        check_latent(i, l)?;
        data.extend_from_slice(&l.0);
    }
    Ok(data)
}

/// The rows of a `[B, ...]` output, each `width` values.
fn split(out: &ArrayD<f32>, width: usize) -> Vec<Vec<f32>> {
    let flat = out.as_standard_layout();
    let values = flat.as_slice().unwrap_or(&[]);
    values.chunks_exact(width).map(<[f32]>::to_vec).collect()
}

impl ForwardModel for Emd {
    fn name(&self) -> &str {
        &self.name
    }

    fn encode(&mut self, state: &Grid) -> Result<Latent, ModelError> {
        let mut out = self.encode_batch(&[state])?;
        out.pop()
            .ok_or_else(|| ModelError::Inference("the encoder returned no latent".into()))
    }

    fn manipulate(
        &mut self,
        latents: &[Latent],
        actions: &[GridAction],
    ) -> Result<Vec<Latent>, ModelError> {
        if latents.len() != actions.len() {
            return Err(ModelError::Input(format!(
                "{} latents but {} actions: manipulate pairs them one to one",
                latents.len(),
                actions.len()
            )));
        }
        if latents.is_empty() {
            return Ok(Vec::new());
        }
        for (i, a) in actions.iter().enumerate() {
            check_action(i, a)?;
        }
        let data = latent_data(latents)?;
        let acts: Vec<f32> = actions.iter().flatten().copied().collect();
        let out = self
            .manipulate
            .run_f32(&[
                ("latent", view(&[latents.len(), LATENT], &data)?),
                ("action", view(&[actions.len(), 4], &acts)?),
            ])
            .map_err(inference_error)?;
        Ok(split(&out[0].1, LATENT).into_iter().map(Latent).collect())
    }

    fn decode(&mut self, latents: &[Latent]) -> Result<Vec<LevelMap>, ModelError> {
        if latents.is_empty() {
            return Ok(Vec::new());
        }
        let data = latent_data(latents)?;
        let out = self
            .decoder
            .run_f32(&[("latent", view(&[latents.len(), LATENT], &data)?)])
            .map_err(inference_error)?;
        Ok(split(&out[0].1, GRID_SIZE * GRID_SIZE))
    }
}

/// A predicted level map as a tuck [`Grid`]: each cell rounded and clamped to 0..=31.
pub fn to_grid(levels: &[f32]) -> Grid {
    Grid {
        levels: levels
            .iter()
            .map(|&l| l.round().clamp(0.0, (LEVELS - 1) as f32) as u8)
            .collect(),
    }
}

/// Mean per-cell cross-entropy of level log-probabilities (`[LEVELS][cells]`) against a grid: the original
/// EM*D loss.
pub fn cross_entropy(logp: &[f32], target: &[u8]) -> f64 {
    -target
        .iter()
        .enumerate()
        .map(|(c, &l)| f64::from(logp[usize::from(l).min(LEVELS - 1) * GRID_SIZE * GRID_SIZE + c]))
        .sum::<f64>()
        / target.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grids_are_checked_for_size_and_levels() {
        assert!(check_grid(&Grid::empty()).is_ok());
        let e = check_grid(&Grid {
            levels: vec![0; 10],
        })
        .unwrap_err()
        .to_string();
        assert!(e.contains("4096") && e.contains("10"), "{e}");
        let mut g = Grid::empty();
        g.levels[GRID_SIZE + 2] = 32;
        let e = check_grid(&g).unwrap_err().to_string();
        assert!(e.contains("level 32 at row 1, column 2"), "{e}");
        g.levels[GRID_SIZE + 2] = 31;
        assert!(check_grid(&g).is_ok());
    }

    #[test]
    fn actions_must_be_finite_cells_on_the_grid() {
        assert!(check_action(0, &[0.0, 0.0, 63.0, 63.0]).is_ok());
        assert!(check_action(0, &[31.5, 2.25, 0.0, 62.9]).is_ok());
        for (bad, name) in [
            ([63.01, 0.0, 0.0, 0.0], "g_x"),
            ([0.0, -1.0, 0.0, 0.0], "g_y"),
            ([0.0, 0.0, f32::INFINITY, 0.0], "r_x"),
            ([0.0, 0.0, 0.0, f32::NAN], "r_y"),
        ] {
            let e = check_action(3, &bad).unwrap_err().to_string();
            assert!(
                e.starts_with("invalid input: action 3:") && e.contains(name),
                "{e}"
            );
        }
    }

    #[test]
    fn predictions_round_and_clamp_into_a_grid() {
        let g = to_grid(&[-0.7, 0.49, 0.5, 3.6, 40.0, f32::NAN]);
        assert_eq!(g.levels, [0, 0, 1, 4, 31, 0]);
    }

    #[test]
    fn kinds_name_their_models_and_folders() {
        assert_eq!(Kind::Depth.model_name(), "emd.depth");
        assert_eq!(Kind::Voxel.name(), "voxel");
        assert!(default_models_dir().ends_with("plugins/emd/models"));
    }
}
