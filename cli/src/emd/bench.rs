//! `tuck emd bench`: predictions per second for a batch from one encoded state.

use std::path::PathBuf;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use serde_json::{json, Value};
use tuck_api::{ForwardModel, Grid, GridAction};
use tuck_sim::cloth::ClothParams;

use tuck_emd::model::{default_models_dir, Emd, Kind, ACTION_MAX};

/// What `tuck emd bench` does.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchArgs {
    /// Folder holding `depth/` and `voxel/` (the committed `plugins/emd/models` by default).
    pub models: PathBuf,
    pub kind: Kind,
    /// Plans predicted per call (the planner's population).
    pub batch: usize,
    /// Steps per plan (1: one manipulation; more chains the manipulation module).
    pub steps: usize,
    /// Timed batches, after `warmup` untimed ones.
    pub batches: usize,
    pub warmup: usize,
    /// Seed of the simulated state and of the random actions.
    pub seed: u64,
}

impl Default for BenchArgs {
    fn default() -> Self {
        BenchArgs {
            models: default_models_dir(),
            kind: Kind::Depth,
            batch: 64,
            steps: 1,
            batches: 100,
            warmup: 5,
            seed: 0,
        }
    }
}

/// Random plans of `steps` actions each, every coordinate in 0..=63.
pub fn random_plans(seed: u64, count: usize, steps: usize) -> Vec<Vec<GridAction>> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    (0..count)
        .map(|_| {
            (0..steps)
                .map(|_| std::array::from_fn(|_| rng.random_range(0.0..=ACTION_MAX)))
                .collect()
        })
        .collect()
}

/// A quilt spread over the infant, from the simulator.
pub fn sim_state(seed: u64) -> Result<Grid, String> {
    let scenario = tuck_sim::scenario::load("none")?;
    let world = tuck_sim::world::World::from_scenario(&scenario, seed, ClothParams::default())?;
    Ok(world.grid())
}

/// `tuck emd bench`: encodes one simulated state, then times `predict` on `batch` plans from its latent.
/// `states_per_s` counts predicted final states (plans), whatever their length.
pub fn bench(args: &BenchArgs) -> Result<Value, String> {
    if args.batch == 0 || args.steps == 0 || args.batches == 0 {
        return Err("batch, steps and batches must be at least 1".into());
    }
    let dir = args.models.join(args.kind.name());
    let mut model = Emd::load(&dir, args.kind).map_err(|e| e.to_string())?;
    let state = sim_state(args.seed)?;
    let latent = model.encode(&state).map_err(|e| e.to_string())?;
    let plans = random_plans(args.seed, args.batch, args.steps);
    for _ in 0..args.warmup {
        model.predict(&latent, &plans).map_err(|e| e.to_string())?;
    }
    let mut times = Vec::with_capacity(args.batches);
    let start = Instant::now();
    for _ in 0..args.batches {
        let t = Instant::now();
        let out = model.predict(&latent, &plans).map_err(|e| e.to_string())?;
        times.push(t.elapsed().as_secs_f64());
        if out.len() != args.batch {
            return Err(format!(
                "{} predictions for {} plans",
                out.len(),
                args.batch
            ));
        }
    }
    let total = start.elapsed().as_secs_f64();
    times.sort_by(f64::total_cmp);
    let states = (args.batch * args.batches) as f64;
    Ok(json!({
        "model": args.kind.model_name(),
        "batch": args.batch,
        "steps": args.steps,
        "batches": args.batches,
        "ms_per_batch_median": times[times.len() / 2] * 1e3,
        "seconds": total,
        "states_per_s": states / total,
    }))
}
