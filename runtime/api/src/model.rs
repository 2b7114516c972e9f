//! Forward models of the quilt (EM*D and friends), served to planners.

use crate::error::ModelError;
use crate::value::Grid;

/// An encoded quilt state.
#[derive(Clone, Debug, PartialEq)]
pub struct Latent(pub Vec<f32>);

/// The paper's action o = (g_x, g_y, r_x, r_y) in grid cells, each 0..=63.
pub type GridAction = [f32; 4];

/// A predicted grid: `GRID_SIZE²` continuous levels, row-major (planners compare these with a desired grid).
pub type LevelMap = Vec<f32>;

/// Ŝ_{k+1} = D(M(E(S_k), o_k)). Encode a state once, then predict many candidate plans from its latent; a
/// k-step plan chains the manipulation module in latent space and decodes once.
///
/// ```
/// use tuck_api::{ForwardModel, Grid, GridAction, Latent, LevelMap, ModelError};
/// struct Still;
/// impl ForwardModel for Still {
///     fn name(&self) -> &str { "still" }
///     fn encode(&mut self, s: &Grid) -> Result<Latent, ModelError> {
///         Ok(Latent(s.levels.iter().map(|&l| l as f32).collect()))
///     }
///     fn manipulate(&mut self, l: &[Latent], _: &[GridAction]) -> Result<Vec<Latent>, ModelError> {
///         Ok(l.to_vec())
///     }
///     fn decode(&mut self, l: &[Latent]) -> Result<Vec<LevelMap>, ModelError> {
///         Ok(l.iter().map(|x| x.0.clone()).collect())
///     }
/// }
/// let mut m = Still;
/// let z = m.encode(&Grid::empty()).unwrap();
/// let out = m.predict(&z, &[vec![[1.0, 2.0, 3.0, 4.0]; 2]]).unwrap();
/// assert_eq!(out[0].len(), 64 * 64);
/// ```
pub trait ForwardModel: Send {
    fn name(&self) -> &str;
    fn encode(&mut self, state: &Grid) -> Result<Latent, ModelError>;
    /// One manipulation-module step per pair `(latents[i], actions[i])`.
    fn manipulate(
        &mut self,
        latents: &[Latent],
        actions: &[GridAction],
    ) -> Result<Vec<Latent>, ModelError>;
    fn decode(&mut self, latents: &[Latent]) -> Result<Vec<LevelMap>, ModelError>;

    /// The final state of each plan (all plans the same length), starting from `state`. The default chains
    /// `manipulate` step by step over the whole batch and decodes once.
    fn predict(
        &mut self,
        state: &Latent,
        plans: &[Vec<GridAction>],
    ) -> Result<Vec<LevelMap>, ModelError> {
        let Some(steps) = plans.first().map(Vec::len) else {
            return Ok(Vec::new());
        };
        if plans.iter().any(|p| p.len() != steps) {
            return Err(ModelError::Input(
                "all plans in a batch must have the same length".into(),
            ));
        }
        let mut latents = vec![state.clone(); plans.len()];
        for k in 0..steps {
            let actions: Vec<GridAction> = plans.iter().map(|p| p[k]).collect();
            latents = self.manipulate(&latents, &actions)?;
        }
        self.decode(&latents)
    }
}
