//! The planners' oracle: the simulator itself as the forward model. A latent is a handle to a copy of the
//! world; a manipulation runs the real pick-and-place on a copy; decoding reads the true level grid. Exact
//! where the learned model approximates, and thousands of times slower — the ceiling a planner's learned
//! model is measured against.

use crate::backend::{pick_place, GRASP_RADIUS_M};
use crate::world::World;
use tuck_api::{ForwardModel, Grid, GridAction, Latent, LevelMap, ModelError};

/// Lift and speed of the oracle's pick-and-places: `PlanSpreading`'s defaults.
const LIFT_M: f32 = 0.15;
const SPEED_MPS: f32 = 0.3;

pub struct Oracle {
    base: World,
    snapshots: Vec<World>,
}

impl Oracle {
    /// Plans from `world` as it is now.
    pub fn new(world: World) -> Oracle {
        Oracle {
            base: world,
            snapshots: Vec::new(),
        }
    }

    fn snapshot(&self, l: &Latent) -> Result<&World, ModelError> {
        l.0.first()
            .map(|&i| i as usize)
            .and_then(|i| self.snapshots.get(i))
            .ok_or_else(|| ModelError::Input("not a latent of this oracle".into()))
    }
}

/// The world after one grid-cell action (unchanged when no quilt is within reach of the grasp).
fn act(mut world: World, a: &GridAction) -> World {
    let (gx, gy) = world
        .workspace
        .grid_to_world(f64::from(a[0]), f64::from(a[1]));
    let (rx, ry) = world
        .workspace
        .grid_to_world(f64::from(a[2]), f64::from(a[3]));
    if let Some(particle) = world.grasp(gx as f32, gy as f32, GRASP_RADIUS_M) {
        world.run(pick_place(
            particle,
            [rx as f32, ry as f32],
            LIFT_M,
            SPEED_MPS,
        ));
    }
    world
}

impl ForwardModel for Oracle {
    fn name(&self) -> &str {
        "sim.oracle"
    }

    /// The state is the world the oracle was made from (the grid alone cannot hold the cloth's state);
    /// each encode starts a fresh set of copies.
    fn encode(&mut self, _: &Grid) -> Result<Latent, ModelError> {
        self.snapshots = vec![self.base.clone()];
        Ok(Latent(vec![0.0]))
    }

    fn manipulate(
        &mut self,
        latents: &[Latent],
        actions: &[GridAction],
    ) -> Result<Vec<Latent>, ModelError> {
        if latents.len() != actions.len() {
            return Err(ModelError::Input("one action per latent".into()));
        }
        // A non-finite cell is a planner's defect: say so rather than simulate a gripper that never arrives.
        if let Some(bad) = actions.iter().find(|a| !a.iter().all(|v| v.is_finite())) {
            return Err(ModelError::Input(format!(
                "action {bad:?} has a non-finite grid coordinate"
            )));
        }
        let starts: Vec<World> = latents
            .iter()
            .map(|l| self.snapshot(l).cloned())
            .collect::<Result<_, _>>()?;
        let workers = std::thread::available_parallelism().map_or(1, |n| n.get());
        let chunk = starts.len().div_ceil(workers).max(1);
        let mut jobs: Vec<(World, GridAction)> =
            starts.into_iter().zip(actions.iter().copied()).collect();
        // Contiguous parts, one per worker, so the results keep the batch's order.
        let mut parts = Vec::new();
        while !jobs.is_empty() {
            let tail = jobs.split_off(jobs.len().saturating_sub(chunk));
            parts.push(tail);
        }
        parts.reverse();
        let results: Vec<Vec<World>> = std::thread::scope(|s| {
            let handles: Vec<_> = parts
                .into_iter()
                .map(|part| s.spawn(move || part.into_iter().map(|(w, a)| act(w, &a)).collect()))
                .collect();
            handles
                .into_iter()
                .map(|h| {
                    h.join().map_err(|_| {
                        ModelError::Panic("the simulator panicked in a planning copy".into())
                    })
                })
                .collect::<Result<_, _>>()
        })?;
        let first = self.snapshots.len();
        self.snapshots.extend(results.into_iter().flatten());
        Ok((first..self.snapshots.len())
            .map(|i| Latent(vec![i as f32]))
            .collect())
    }

    fn decode(&mut self, latents: &[Latent]) -> Result<Vec<LevelMap>, ModelError> {
        latents
            .iter()
            .map(|l| {
                self.snapshot(l)
                    .map(|w| w.grid().levels.iter().map(|&v| f32::from(v)).collect())
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloth::ClothParams;

    #[test]
    fn a_non_finite_action_is_an_input_error() {
        let world = World::free_cloth(
            ClothParams {
                n: 6,
                ..ClothParams::default()
            },
            [-0.1, -0.1, 0.005],
        )
        .unwrap();
        let mut oracle = Oracle::new(world.clone());
        let latent = oracle.encode(&world.grid()).unwrap();
        let err = oracle
            .manipulate(&[latent], &[[10.0, 10.0, f32::NAN, 3.0]])
            .unwrap_err();
        assert!(
            matches!(err, ModelError::Input(ref m) if m.contains("non-finite")),
            "{err:?}"
        );
    }
}
