//! `emd.cautious`: both committed models at once, predicting per cell the lower of their two levels.
//!
//! A planner searching hundreds of candidates finds the ones a single model is most optimistic about: with
//! `emd.depth` alone, plans predicted to reach a cover score of 92–98 ended at 72–83. Two models trained
//! with different losses are rarely optimistic about the same cells, so a cell counts as covered only where
//! both predict quilt.

use crate::model::{Emd, Kind};
use tuck_api::{ForwardModel, Grid, GridAction, Latent, LevelMap, ModelError};

pub struct Cautious {
    depth: Emd,
    voxel: Emd,
}

impl Cautious {
    pub fn new(depth: Emd, voxel: Emd) -> Cautious {
        Cautious { depth, voxel }
    }

    pub fn load_default() -> Result<Cautious, ModelError> {
        Ok(Cautious::new(
            Emd::load_default(Kind::Depth)?,
            Emd::load_default(Kind::Voxel)?,
        ))
    }
}

/// One latent holding both: `[n, depth's n values, voxel's values]`.
fn join(a: Latent, b: Latent) -> Latent {
    let mut v = Vec::with_capacity(1 + a.0.len() + b.0.len());
    v.push(a.0.len() as f32);
    v.extend(a.0);
    v.extend(b.0);
    Latent(v)
}

fn split(l: &Latent) -> Result<(Latent, Latent), ModelError> {
    let n =
        l.0.first()
            .filter(|n| n.is_finite() && **n >= 0.0)
            .map(|&n| n as usize)
            .filter(|&n| n < l.0.len())
            .ok_or_else(|| ModelError::Input("not a latent of emd.cautious".into()))?;
    Ok((Latent(l.0[1..=n].to_vec()), Latent(l.0[n + 1..].to_vec())))
}

/// Each model's half of every latent.
fn split_all(latents: &[Latent]) -> Result<(Vec<Latent>, Vec<Latent>), ModelError> {
    Ok(latents
        .iter()
        .map(split)
        .collect::<Result<Vec<_>, _>>()?
        .into_iter()
        .unzip())
}

impl ForwardModel for Cautious {
    fn name(&self) -> &str {
        "emd.cautious"
    }

    fn encode(&mut self, state: &Grid) -> Result<Latent, ModelError> {
        Ok(join(self.depth.encode(state)?, self.voxel.encode(state)?))
    }

    fn manipulate(
        &mut self,
        latents: &[Latent],
        actions: &[GridAction],
    ) -> Result<Vec<Latent>, ModelError> {
        let (a, b) = split_all(latents)?;
        let a = self.depth.manipulate(&a, actions)?;
        let b = self.voxel.manipulate(&b, actions)?;
        Ok(a.into_iter().zip(b).map(|(a, b)| join(a, b)).collect())
    }

    fn decode(&mut self, latents: &[Latent]) -> Result<Vec<LevelMap>, ModelError> {
        let (a, b) = split_all(latents)?;
        let a = self.depth.decode(&a)?;
        let b = self.voxel.decode(&b)?;
        Ok(a.into_iter()
            .zip(b)
            .map(|(a, b)| a.iter().zip(&b).map(|(x, y)| x.min(*y)).collect())
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latents_join_and_split_back_and_foreign_ones_are_refused() {
        let l = join(Latent(vec![1.0, 2.0]), Latent(vec![3.0, 4.0, 5.0]));
        let (a, b) = split(&l).unwrap();
        assert_eq!((a.0, b.0), (vec![1.0, 2.0], vec![3.0, 4.0, 5.0]));
        assert!(split(&Latent(vec![7.0, 1.0])).is_err());
        assert!(split(&Latent(vec![])).is_err());
        assert!(split(&Latent(vec![f32::NAN, 1.0])).is_err());
    }
}
