//! `tuck emd eval`: held-out errors of the committed models, and the paper's Fig. 5a check.

use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use serde_json::{json, Value};
use tuck_api::{ForwardModel, Grid, GridAction, Latent, GRID_LEVEL_M, GRID_SIZE};
use tuck_sim::cloth::ClothParams;
use tuck_sim::datagen::{edge_points, plan, spread};
use tuck_sim::world::World;

use tuck_emd::data::Dataset;
use tuck_emd::model::{cross_entropy, default_models_dir, Emd, Kind};

const CELLS: usize = GRID_SIZE * GRID_SIZE;
/// Transitions per model run.
const BATCH: usize = 64;

/// What `tuck emd eval` does.
#[derive(Clone, Debug, PartialEq)]
pub struct EvalArgs {
    /// Folder holding `depth/` and `voxel/` (the committed `plugins/emd/models` by default).
    pub models: PathBuf,
    /// A `tuck sim datagen` folder to evaluate on; `None`: generate a fresh held-out set with `seed`.
    pub data: Option<PathBuf>,
    /// Seed of the generated held-out set and of the Fig. 5a pairs. Refused when it is the seed the
    /// models' training data was made with.
    pub seed: u64,
    /// Generated set: augmented random transitions (rounded up to whole shards of 128).
    pub random: usize,
    /// Generated set: augmented final-covering transitions (rounded up to whole shards of 32).
    pub final_covering: usize,
    /// Fig. 5a: reasonable/unreasonable action pairs to simulate (0 skips the check).
    pub pairs: usize,
    /// Simulator threads.
    pub workers: usize,
}

impl Default for EvalArgs {
    fn default() -> Self {
        EvalArgs {
            models: default_models_dir(),
            data: None,
            seed: 9001,
            random: 384,
            final_covering: 128,
            pairs: 48,
            workers: std::thread::available_parallelism().map_or(1, |n| n.get()),
        }
    }
}

/// Errors of one model on a dataset, in level units (one level = `GRID_LEVEL_M`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Errors {
    pub transitions: usize,
    /// Mean squared level error of the prediction.
    pub mse: f64,
    /// The same for the no-change baseline Ŝ_{k+1} = S_k.
    pub mse_no_change: f64,
    pub mean_abs_cm: f64,
    /// Intersection over union of the quilt's footprint (level ≥ 0.5 predicted, ≥ 1 true).
    pub iou: f64,
}

impl Errors {
    pub fn ratio(&self) -> f64 {
        self.mse / self.mse_no_change.max(1e-12)
    }

    pub fn to_json(&self) -> Value {
        json!({
            "transitions": self.transitions,
            "mse": self.mse,
            "mse_no_change": self.mse_no_change,
            "ratio": self.ratio(),
            "mean_abs_cm": self.mean_abs_cm,
            "iou": self.iou,
        })
    }
}

#[derive(Default)]
struct Sums {
    n: usize,
    se: f64,
    se0: f64,
    ae: f64,
    inter: u64,
    union: u64,
}

impl Sums {
    fn add(&mut self, before: &[u8], after: &[u8], pred: &[f32]) {
        self.n += 1;
        for ((&b, &a), &p) in before.iter().zip(after).zip(pred) {
            let (a, b, p) = (f64::from(a), f64::from(b), f64::from(p));
            self.se += (p - a).powi(2);
            self.se0 += (b - a).powi(2);
            self.ae += (p - a).abs();
            let (po, ao) = (p >= 0.5, a >= 0.5);
            self.inter += u64::from(po && ao);
            self.union += u64::from(po || ao);
        }
    }

    fn errors(&self) -> Errors {
        let cells = (self.n * CELLS).max(1) as f64;
        Errors {
            transitions: self.n,
            mse: self.se / cells,
            mse_no_change: self.se0 / cells,
            mean_abs_cm: self.ae / cells * GRID_LEVEL_M * 100.0,
            iou: self.inter as f64 / self.union.max(1) as f64,
        }
    }
}

fn grid(levels: &[u8]) -> Grid {
    Grid {
        levels: levels.to_vec(),
    }
}

/// One-step predictions Ŝ_{k+1} = D(M(E(S_k), o_k)) for every transition of `data`, scored against S_{k+1}:
/// all transitions, then the final-covering ones alone.
pub fn errors(model: &mut Emd, data: &Dataset) -> Result<(Errors, Errors), String> {
    let mut all = Sums::default();
    let mut finals = Sums::default();
    for start in (0..data.len()).step_by(BATCH) {
        let idx: Vec<usize> = (start..(start + BATCH).min(data.len())).collect();
        let grids: Vec<Grid> = idx.iter().map(|&i| grid(data.before(i))).collect();
        let refs: Vec<&Grid> = grids.iter().collect();
        let latents = model.encode_batch(&refs).map_err(|e| e.to_string())?;
        let actions: Vec<GridAction> = idx.iter().map(|&i| data.action[i]).collect();
        let next = model
            .manipulate(&latents, &actions)
            .map_err(|e| e.to_string())?;
        let preds = model.decode(&next).map_err(|e| e.to_string())?;
        for (&i, p) in idx.iter().zip(&preds) {
            all.add(data.before(i), data.after(i), p);
            if data.kind[i] == 1 {
                finals.add(data.before(i), data.after(i), p);
            }
        }
    }
    Ok((all.errors(), finals.errors()))
}

/// Consecutive transitions (i, j) of one episode: S_{k+1} of i is S_k of j. Datagen stores an episode's
/// steps in order, each under the 8 symmetries, so the next step of transition i is i + 8.
pub fn chains(data: &Dataset) -> Vec<(usize, usize)> {
    (0..data.len().saturating_sub(8))
        .map(|i| (i, i + 8))
        .filter(|&(i, j)| data.kind[i] == 0 && data.kind[j] == 0 && data.after(i) == data.before(j))
        .collect()
}

/// Two-step rollouts Ŝ_{k+2} = D(M(M(E(S_k), o_k), o_{k+1})) — the manipulation module chained in latent
/// space — scored against the simulator's S_{k+2}; the baseline is S_k.
pub fn two_step_errors(model: &mut Emd, data: &Dataset) -> Result<Errors, String> {
    let pairs = chains(data);
    let mut sums = Sums::default();
    for batch in pairs.chunks(BATCH) {
        let grids: Vec<Grid> = batch.iter().map(|&(i, _)| grid(data.before(i))).collect();
        let refs: Vec<&Grid> = grids.iter().collect();
        let mut latents = model.encode_batch(&refs).map_err(|e| e.to_string())?;
        for step in 0..2 {
            let actions: Vec<GridAction> = batch
                .iter()
                .map(|&(i, j)| data.action[if step == 0 { i } else { j }])
                .collect();
            latents = model
                .manipulate(&latents, &actions)
                .map_err(|e| e.to_string())?;
        }
        let preds = model.decode(&latents).map_err(|e| e.to_string())?;
        for (&(i, j), p) in batch.iter().zip(&preds) {
            sums.add(data.before(i), data.after(j), p);
        }
    }
    Ok(sums.errors())
}

/// The seed the training data of the model in `dir` was made with, from its `metrics.json`.
fn training_seeds(dir: &Path) -> Vec<u64> {
    let Ok(text) = std::fs::read_to_string(dir.join("metrics.json")) else {
        return Vec::new();
    };
    let Ok(v) = serde_json::from_str::<Value>(&text) else {
        return Vec::new();
    };
    v.get("train_data_seed")
        .and_then(Value::as_u64)
        .into_iter()
        .collect()
}

/// Makes a held-out set with the simulator, in a temporary folder that is removed afterwards.
pub fn generate(
    seed: u64,
    random: usize,
    final_covering: usize,
    workers: usize,
) -> Result<Dataset, String> {
    let out = std::env::temp_dir().join(format!("tuck-emd-eval-{}-{seed}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let config = tuck_sim::datagen::Config {
        part: None,
        out: out.clone(),
        random,
        final_covering,
        seed,
        episodes_per_shard: 4,
        workers: workers.max(1),
        cloth: ClothParams::default(),
    };
    let result = tuck_sim::datagen::run(&config).and_then(|_| Dataset::load_dir(&out));
    let _ = std::fs::remove_dir_all(&out);
    result
}

/// `tuck emd eval`. The returned object's top-level `mse`, `mse_no_change`, `ratio`, `mean_abs_cm` and
/// `iou` are the depth model's one-step errors; `voxel` holds the same for the voxel model, `*_final` the
/// final-covering transitions alone, `*_two_step` two chained steps, and `fig5a` the ranking check.
pub fn eval(args: &EvalArgs) -> Result<Value, String> {
    let depth_dir = args.models.join(Kind::Depth.name());
    let voxel_dir = args.models.join(Kind::Voxel.name());
    let mut depth = Emd::load(&depth_dir, Kind::Depth).map_err(|e| e.to_string())?;
    let mut voxel = Emd::load(&voxel_dir, Kind::Voxel).map_err(|e| e.to_string())?;

    let (data, source) = match &args.data {
        Some(dir) => (Dataset::load_dir(dir)?, json!(dir.display().to_string())),
        None => {
            let used: Vec<u64> = training_seeds(&depth_dir)
                .into_iter()
                .chain(training_seeds(&voxel_dir))
                .collect();
            if used.contains(&args.seed) {
                return Err(format!(
                    "seed {} made the models' training data; evaluate on another seed",
                    args.seed
                ));
            }
            eprintln!(
                "generating a held-out set with seed {} ({} random + {} final-covering transitions)",
                args.seed, args.random, args.final_covering
            );
            (
                generate(args.seed, args.random, args.final_covering, args.workers)?,
                json!(format!("generated, seed {}", args.seed)),
            )
        }
    };
    if data.is_empty() {
        return Err("the evaluation set has no transitions".into());
    }
    let (d_all, d_final) = errors(&mut depth, &data)?;
    let (v_all, v_final) = errors(&mut voxel, &data)?;
    let finals = data.kind.iter().filter(|&&k| k == 1).count();
    let d_two = two_step_errors(&mut depth, &data)?;
    let v_two = two_step_errors(&mut voxel, &data)?;

    let fig5a = if args.pairs > 0 {
        eprintln!("Fig. 5a: simulating {} action pairs", args.pairs);
        fig5a(&mut depth, &mut voxel, args.seed, args.pairs, args.workers)?
    } else {
        Value::Null
    };

    let d = d_all.to_json();
    let mut out = json!({
        "model": depth_dir.display().to_string(),
        "data": source,
        "transitions": data.len(),
        "final_transitions": finals,
        "mse": d["mse"],
        "mse_no_change": d["mse_no_change"],
        "ratio": d["ratio"],
        "mean_abs_cm": d["mean_abs_cm"],
        "iou": d["iou"],
        "depth_final": d_final.to_json(),
        "depth_two_step": d_two.to_json(),
        "voxel": v_all.to_json(),
        "voxel_final": v_final.to_json(),
        "voxel_two_step": v_two.to_json(),
    });
    out["fig5a"] = fig5a;
    Ok(out)
}

/// One Fig. 5a case: the desired (well-spread) grid, the disturbed grid, a reasonable covering action
/// (drag the displaced corner back home) and an unreasonable one (drag it on, as far again, away from
/// home; clamped to the grid), with what the simulator makes of each.
pub struct Pair {
    pub desired: Vec<u8>,
    pub state: Vec<u8>,
    pub reasonable: GridAction,
    pub unreasonable: GridAction,
    pub reasonable_after: Vec<u8>,
    pub unreasonable_after: Vec<u8>,
}

fn to_cell(world: &World, p: [f32; 2]) -> [f32; 2] {
    let (c, r) = world
        .workspace
        .world_to_grid(f64::from(p[0]), f64::from(p[1]));
    let m = (GRID_SIZE - 1) as f64;
    [c.clamp(0.0, m) as f32, r.clamp(0.0, m) as f32]
}

/// A world whose quilt corner was dragged away: the grid before the drag (the desired state), the corner's
/// home and the particle a gripper takes there now.
struct Disturbed {
    world: World,
    desired: Vec<u8>,
    home: [f32; 2],
    particle: usize,
}

/// Whether a world point lies on the grid, a cell clear of its edges (actions there are what they say).
fn on_grid(world: &World, p: [f32; 2]) -> bool {
    let (c, r) = world
        .workspace
        .world_to_grid(f64::from(p[0]), f64::from(p[1]));
    let m = (GRID_SIZE - 2) as f64;
    (1.0..=m).contains(&c) && (1.0..=m).contains(&r)
}

/// The world of `seed` after a corner or edge point of its well-spread quilt was dragged away (as the data
/// generator's final-covering episodes do); `None` when the corner's home, where it is dragged or where it
/// ends lies off the grid, or the corner cannot be grasped after the drag.
fn disturbed(seed: u64) -> Result<Option<Disturbed>, String> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut world = World::from_scenario(&spread(), seed, ClothParams::default())?;
    let desired = world.grid().levels;
    let candidates = edge_points(world.cloth.n());
    let (i, j) = candidates[rng.random_range(0..candidates.len())];
    let k = world.cloth.index(i, j);
    let home = world.cloth.pos[k];
    let angle = rng.random_range(0.0..std::f32::consts::TAU);
    let dist = rng.random_range(0.08..0.2);
    let (dx, dy) = (dist * angle.cos(), dist * angle.sin());
    let away = [home[0] + dx, home[1] + dy];
    if !on_grid(&world, [home[0], home[1]]) || !on_grid(&world, away) {
        return Ok(None);
    }
    world.run(plan(k, away));
    let here = world.cloth.pos[k];
    let Some(particle) = world.grasp(here[0], here[1], 0.03) else {
        return Ok(None);
    };
    let g = world.cloth.pos[particle];
    if !on_grid(&world, [g[0], g[1]]) {
        return Ok(None);
    }
    Ok(Some(Disturbed {
        world,
        desired,
        home: [home[0], home[1]],
        particle,
    }))
}

/// Simulates one Fig. 5a pair; `None` when the corner cannot be grasped after the drag.
pub fn make_pair(seed: u64) -> Result<Option<Pair>, String> {
    let Some(Disturbed {
        mut world,
        desired,
        home,
        particle,
    }) = disturbed(seed)?
    else {
        return Ok(None);
    };
    let state = world.grid().levels;
    let g = world.cloth.pos[particle];
    let g2 = [g[0], g[1]];
    // Continue the way it was dragged, as far again: the corner ends farther from home.
    let on = [2.0 * g[0] - home[0], 2.0 * g[1] - home[1]];
    let (gc, hc, oc) = (
        to_cell(&world, g2),
        to_cell(&world, home),
        to_cell(&world, on),
    );
    world.run(plan(particle, home));
    let reasonable_after = world.grid().levels;
    // Same start again (the simulator is deterministic from the seed), the other action.
    let Some(again) = disturbed(seed)? else {
        return Ok(None);
    };
    let mut world2 = again.world;
    if world2.grid().levels != state || again.particle != particle {
        return Err(format!(
            "seed {seed}: the simulator did not replay the same disturbed state"
        ));
    }
    let release = world2
        .workspace
        .grid_to_world(f64::from(oc[0]), f64::from(oc[1]));
    world2.run(plan(particle, [release.0 as f32, release.1 as f32]));
    Ok(Some(Pair {
        desired,
        state,
        reasonable: [gc[0], gc[1], hc[0], hc[1]],
        unreasonable: [gc[0], gc[1], oc[0], oc[1]],
        reasonable_after,
        unreasonable_after: world2.grid().levels,
    }))
}

fn mse_u8(a: &[u8], b: &[u8]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(&x, &y)| (f64::from(x) - f64::from(y)).powi(2))
        .sum::<f64>()
        / a.len() as f64
}

fn mse_pred(p: &[f32], target: &[u8]) -> f64 {
    p.iter()
        .zip(target)
        .map(|(&x, &y)| (f64::from(x) - f64::from(y)).powi(2))
        .sum::<f64>()
        / p.len() as f64
}

/// `count` pairs from consecutive seeds derived from `seed` (trying at most 8 × `count` seeds), simulated
/// on `workers` threads.
fn pairs_in_parallel(seed: u64, count: usize, workers: usize) -> Result<Vec<Pair>, String> {
    let base = seed.wrapping_mul(1_000_003).wrapping_add(7 << 40);
    let next = std::sync::atomic::AtomicU64::new(0);
    let made = std::sync::atomic::AtomicUsize::new(0);
    let attempts = 8 * count as u64;
    let results: Vec<Result<Vec<(u64, Pair)>, String>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..workers.max(1))
            .map(|_| {
                s.spawn(|| {
                    let mut out = Vec::new();
                    loop {
                        use std::sync::atomic::Ordering::SeqCst;
                        let k = next.fetch_add(1, SeqCst);
                        if k >= attempts || made.load(SeqCst) >= count {
                            return Ok(out);
                        }
                        if let Some(p) = make_pair(base.wrapping_add(k))? {
                            made.fetch_add(1, SeqCst);
                            out.push((k, p));
                        }
                    }
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err("a simulator thread panicked".into()))
            })
            .collect()
    });
    let mut all = Vec::new();
    for r in results {
        all.extend(r?);
    }
    // The same pairs whatever the thread timing: the first `count` seeds that gave one.
    all.sort_by_key(|(k, _)| *k);
    all.truncate(count);
    Ok(all.into_iter().map(|(_, p)| p).collect())
}

/// For each pair where the simulator agrees that the reasonable action ends nearer the desired state, does
/// each loss rank the reasonable action's predicted outcome better? `depth`: MSE of the depth model's
/// prediction; `voxel`: cross-entropy of the voxel model's per-cell level distribution. Gaps are the mean
/// of (loss(unreasonable) − loss(reasonable)) / loss(reasonable).
pub fn fig5a(
    depth: &mut Emd,
    voxel: &mut Emd,
    seed: u64,
    count: usize,
    workers: usize,
) -> Result<Value, String> {
    let pairs = pairs_in_parallel(seed, count, workers)?;
    let kept: Vec<&Pair> = pairs
        .iter()
        .filter(|p| {
            mse_u8(&p.reasonable_after, &p.desired) < mse_u8(&p.unreasonable_after, &p.desired)
        })
        .collect();
    let mut depth_wins = 0;
    let mut voxel_wins = 0;
    let mut voxel_mse_wins = 0;
    let (mut depth_gap, mut voxel_gap) = (0.0, 0.0);
    let (mut truth_r, mut truth_u) = (0.0, 0.0);
    for p in &kept {
        truth_r += mse_u8(&p.reasonable_after, &p.desired);
        truth_u += mse_u8(&p.unreasonable_after, &p.desired);
        let plans = [vec![p.reasonable], vec![p.unreasonable]];
        let z = depth.encode(&grid(&p.state)).map_err(|e| e.to_string())?;
        let d = depth.predict(&z, &plans).map_err(|e| e.to_string())?;
        let (dr, du) = (mse_pred(&d[0], &p.desired), mse_pred(&d[1], &p.desired));
        depth_wins += usize::from(dr < du);
        depth_gap += (du - dr) / dr.max(1e-12);

        let z = voxel.encode(&grid(&p.state)).map_err(|e| e.to_string())?;
        let next: Vec<Latent> = voxel
            .manipulate(&[z.clone(), z], &[p.reasonable, p.unreasonable])
            .map_err(|e| e.to_string())?;
        let logp = voxel.decode_logp(&next).map_err(|e| e.to_string())?;
        let (vr, vu) = (
            cross_entropy(&logp[0], &p.desired),
            cross_entropy(&logp[1], &p.desired),
        );
        voxel_wins += usize::from(vr < vu);
        voxel_gap += (vu - vr) / vr.max(1e-12);
        let lv = voxel.decode(&next).map_err(|e| e.to_string())?;
        voxel_mse_wins += usize::from(mse_pred(&lv[0], &p.desired) < mse_pred(&lv[1], &p.desired));
    }
    let n = kept.len().max(1) as f64;
    Ok(json!({
        "pairs_simulated": pairs.len(),
        "pairs": kept.len(),
        "truth_mse_reasonable": truth_r / n,
        "truth_mse_unreasonable": truth_u / n,
        "depth_mse_prefers_reasonable": depth_wins as f64 / n,
        "voxel_ce_prefers_reasonable": voxel_wins as f64 / n,
        "voxel_mse_prefers_reasonable": voxel_mse_wins as f64 / n,
        "depth_mse_gap": depth_gap / n,
        "voxel_ce_gap": voxel_gap / n,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use tuck_emd::model::LEVELS;

    #[test]
    fn chains_link_a_step_to_the_next_under_the_same_symmetry() {
        // Two steps of one random episode under 8 symmetries, datagen's order: step 0 (8), step 1 (8).
        let mut d = Dataset::default();
        for step in 0..2u8 {
            for sym in 0..8u8 {
                d.before.extend(vec![10 * step + sym; CELLS]);
                d.after.extend(vec![10 * (step + 1) + sym; CELLS]);
                d.action.push([0.0; 4]);
                d.kind.push(0);
            }
        }
        assert_eq!(chains(&d), (0..8).map(|i| (i, i + 8)).collect::<Vec<_>>());
        // A final-covering transition is never part of a chain.
        d.kind[3] = 1;
        assert_eq!(chains(&d).len(), 7);
    }

    #[test]
    fn cross_entropy_reads_the_target_levels_probability() {
        let mut logp = vec![-10.0f32; LEVELS * CELLS];
        let target: Vec<u8> = (0..CELLS).map(|c| (c % 32) as u8).collect();
        for (c, &l) in target.iter().enumerate() {
            logp[usize::from(l) * CELLS + c] = -0.25;
        }
        assert!((cross_entropy(&logp, &target) - 0.25).abs() < 1e-9);
    }
}
