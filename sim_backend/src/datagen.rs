//! `tuck sim datagen`: the paper's two datasets from this simulator, as `.npz` shards.
//!
//! - random: from a quilt spread over the infant, 4 sequential random grasp/release actions; every
//!   transition (S_k, o_k, S_{k+1}) is recorded. Grasps land on the quilt (a point of it, as the planner's
//!   pruning F(g) ≤ 0 restricts them), releases anywhere in the workspace.
//! - final: a corner or edge point of a well-spread quilt is dragged away in a random direction by a random
//!   distance, then dragged back to where it was; the drag back is the transition.
//!
//! The infant is present in both: the planner plans over a bed with the infant in it, and the grid the
//! camera yields includes the body under the quilt, so the forward model must learn that world.
//! Every transition is stored under the 8 symmetries of the square. Shard k is made from seed + k alone, so
//! a killed run keeps its finished shards and a rerun makes only the missing ones, identically.

use crate::augment;
use crate::cloth::ClothParams;
use crate::manipulate::PickPlace;
use crate::npz;
use crate::scenario::{QuiltPlacement, Scenario};
use crate::world::World;
use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;
use tuck_api::GRID_SIZE;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Random = 0,
    Final = 1,
}

#[derive(Clone, Debug)]
pub struct Config {
    pub out: PathBuf,
    /// Augmented random transitions wanted (rounded up to whole shards).
    pub random: usize,
    /// Augmented final-covering transitions wanted.
    pub final_covering: usize,
    pub seed: u64,
    /// Raw episodes per shard (each random episode gives 4 raw transitions, each final one 1; ×8 stored).
    pub episodes_per_shard: usize,
    pub workers: usize,
    pub cloth: ClothParams,
    /// `Some((i, n))`: make only every n-th shard from the i-th (random shards first, then final), so n
    /// machines make one dataset; their folders' files never clash and copy into one.
    pub part: Option<(usize, usize)>,
}

/// One simulated transition before augmentation: (action, grid before, grid after).
type Raw = ([f32; 4], Vec<u8>, Vec<u8>);

/// One stored transition.
struct Sample {
    before: Vec<u8>,
    action: [f32; 4],
    after: Vec<u8>,
    kind: Kind,
    symmetry: u8,
    episode: i32,
}

/// A quilt spread over the infant from below the neck down, as after a good re-cover (jittered by seed).
pub fn spread() -> Scenario {
    Scenario {
        name: "spread".into(),
        description: "quilt spread over the infant".into(),
        quilt: QuiltPlacement {
            center: (0.0, -0.17),
            rotation_deg: 0.0,
            jitter_m: 0.03,
            jitter_deg: 6.0,
            kicks: 0,
        },
        on_quilt: Vec::new(),
    }
}

fn to_grid(world: &World, x: f32, y: f32) -> (f32, f32) {
    let (c, r) = world.workspace.world_to_grid(f64::from(x), f64::from(y));
    let max = (GRID_SIZE - 1) as f32;
    ((c as f32).clamp(0.0, max), (r as f32).clamp(0.0, max))
}

/// The generator's pick-and-place settings (EM*D's evaluation uses the same).
pub fn plan(particle: usize, release: [f32; 2]) -> PickPlace {
    PickPlace {
        particle,
        release,
        lift_z: 0.15,
        release_z: 0.05,
        speed: 0.4,
        settle_s: 1.5,
        rest_energy: Some(2e-5),
    }
}

/// The raw transitions of one random episode.
fn random_episode(seed: u64, cloth: &ClothParams) -> Result<Vec<Raw>, String> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut world = World::from_scenario(&spread(), seed, cloth.clone())?;
    let mut out = Vec::new();
    for _ in 0..4 {
        let k = rng.random_range(0..world.cloth.pos.len());
        let g = world.cloth.pos[k];
        let Some(particle) = world.grasp(g[0], g[1], 0.03) else {
            continue;
        };
        let g = world.cloth.pos[particle];
        let (rc, rr) = (
            rng.random_range(0.0..(GRID_SIZE - 1) as f32),
            rng.random_range(0.0..(GRID_SIZE - 1) as f32),
        );
        let (rx, ry) = world.workspace.grid_to_world(f64::from(rc), f64::from(rr));
        let before = world.grid().levels;
        world.run(plan(particle, [rx as f32, ry as f32]));
        let (gc, gr) = to_grid(&world, g[0], g[1]);
        out.push(([gc, gr, rc, rr], before, world.grid().levels));
    }
    Ok(out)
}

/// Corners and edge midpoints of an `n`×`n` quilt, (i, j) particle coordinates: where a final-covering
/// episode displaces the quilt.
pub fn edge_points(n: usize) -> [(usize, usize); 8] {
    let last = n - 1;
    [
        (0, 0),
        (0, last),
        (last, 0),
        (last, last),
        (0, last / 2),
        (last, last / 2),
        (last / 2, 0),
        (last / 2, last),
    ]
}

/// The raw transition of one final-covering episode (the drag back).
fn final_episode(seed: u64, cloth: &ClothParams) -> Result<Vec<Raw>, String> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut world = World::from_scenario(&spread(), seed, cloth.clone())?;
    let candidates = edge_points(world.cloth.n());
    let (i, j) = candidates[rng.random_range(0..candidates.len())];
    let k = world.cloth.index(i, j);
    let home = world.cloth.pos[k];
    let angle = rng.random_range(0.0..std::f32::consts::TAU);
    let dist = rng.random_range(0.05..0.3);
    let away = [home[0] + dist * angle.cos(), home[1] + dist * angle.sin()];
    world.run(plan(k, away));
    let here = world.cloth.pos[k];
    let Some(particle) = world.grasp(here[0], here[1], 0.03) else {
        return Ok(Vec::new());
    };
    let g = world.cloth.pos[particle];
    let before = world.grid().levels;
    world.run(plan(particle, [home[0], home[1]]));
    let (gc, gr) = to_grid(&world, g[0], g[1]);
    let (rc, rr) = to_grid(&world, home[0], home[1]);
    Ok(vec![([gc, gr, rc, rr], before, world.grid().levels)])
}

fn shard_path(out: &Path, kind: Kind, index: usize) -> PathBuf {
    let prefix = if kind == Kind::Random {
        "random"
    } else {
        "final"
    };
    out.join(format!("{prefix}_{index:05}.npz"))
}

fn make_shard(config: &Config, kind: Kind, index: usize) -> Result<usize, String> {
    let mut samples = Vec::new();
    for e in 0..config.episodes_per_shard {
        let episode = (index * config.episodes_per_shard + e) as i32;
        // Seeds of the two kinds never coincide, and shard k's seeds depend on k alone.
        let seed = config
            .seed
            .wrapping_mul(1_000_003)
            .wrapping_add((kind as u64) << 40)
            .wrapping_add(episode as u64);
        let raw = match kind {
            Kind::Random => random_episode(seed, &config.cloth)?,
            Kind::Final => final_episode(seed, &config.cloth)?,
        };
        for (action, before, after) in raw {
            for symmetry in 0..8u8 {
                samples.push(Sample {
                    before: augment::transform_grid(symmetry, &before),
                    action: augment::transform_action(symmetry, action),
                    after: augment::transform_grid(symmetry, &after),
                    kind,
                    symmetry,
                    episode,
                });
            }
        }
    }
    let count = samples.len();
    let before: Vec<u8> = samples
        .iter()
        .flat_map(|s| s.before.iter().copied())
        .collect();
    let after: Vec<u8> = samples
        .iter()
        .flat_map(|s| s.after.iter().copied())
        .collect();
    let action: Vec<f32> = samples.iter().flat_map(|s| s.action).collect();
    let kinds: Vec<u8> = samples.iter().map(|s| s.kind as u8).collect();
    let symmetry: Vec<u8> = samples.iter().map(|s| s.symmetry).collect();
    let episode: Vec<i32> = samples.iter().map(|s| s.episode).collect();
    let g = GRID_SIZE;
    npz::write(
        &shard_path(&config.out, kind, index),
        &[
            npz::Array {
                name: "before",
                shape: vec![count, g, g],
                data: npz::Data::U8(&before),
            },
            npz::Array {
                name: "action",
                shape: vec![count, 4],
                data: npz::Data::F32(&action),
            },
            npz::Array {
                name: "after",
                shape: vec![count, g, g],
                data: npz::Data::U8(&after),
            },
            npz::Array {
                name: "kind",
                shape: vec![count],
                data: npz::Data::U8(&kinds),
            },
            npz::Array {
                name: "symmetry",
                shape: vec![count],
                data: npz::Data::U8(&symmetry),
            },
            npz::Array {
                name: "episode",
                shape: vec![count],
                data: npz::Data::I32(&episode),
            },
        ],
    )
    .map_err(|e| e.to_string())?;
    Ok(count)
}

#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    pub shards_made: usize,
    pub shards_kept: usize,
    pub transitions_made: usize,
    pub seconds: f64,
}

/// Where a run is: shards made of those to make, transitions made.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    pub done: usize,
    pub total: usize,
    pub transitions: usize,
}

/// Makes every missing shard with `config.workers` threads.
pub fn run(config: &Config) -> Result<Summary, String> {
    run_with_progress(config, &|_| {})
}

/// [`run`], telling `progress` after each shard (the caller draws it: this crate prints nothing).
pub fn run_with_progress(
    config: &Config,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<Summary, String> {
    std::fs::create_dir_all(&config.out).map_err(|e| format!("{}: {e}", config.out.display()))?;
    let per_shard =
        |kind: Kind| config.episodes_per_shard * 8 * if kind == Kind::Random { 4 } else { 1 };
    let shards = |wanted: usize, kind: Kind| wanted.div_ceil(per_shard(kind).max(1));
    let mut jobs: Vec<(Kind, usize)> = Vec::new();
    let mut kept = 0;
    for kind in [Kind::Random, Kind::Final] {
        let wanted = if kind == Kind::Random {
            config.random
        } else {
            config.final_covering
        };
        for index in 0..shards(wanted, kind) {
            let position = index
                + if kind == Kind::Final {
                    shards(config.random, Kind::Random)
                } else {
                    0
                };
            if config.part.is_some_and(|(i, n)| position % n.max(1) != i) {
                continue;
            }
            if shard_path(&config.out, kind, index).exists() {
                kept += 1;
            } else {
                jobs.push((kind, index));
            }
        }
    }
    write_manifest(config, per_shard(Kind::Random), per_shard(Kind::Final))?;
    let total = jobs.len();
    let next = AtomicUsize::new(0);
    let made = AtomicUsize::new(0);
    let transitions = AtomicUsize::new(0);
    let first_error: Mutex<Option<String>> = Mutex::new(None);
    let started = Instant::now();
    progress(Progress {
        done: 0,
        total,
        transitions: 0,
    });
    std::thread::scope(|scope| {
        for _ in 0..config.workers.max(1) {
            scope.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::SeqCst);
                if k >= total || first_error.lock().map(|e| e.is_some()).unwrap_or(true) {
                    return;
                }
                let (kind, index) = jobs[k];
                match make_shard(config, kind, index) {
                    Ok(count) => {
                        let done = made.fetch_add(1, Ordering::SeqCst) + 1;
                        let t = transitions.fetch_add(count, Ordering::SeqCst) + count;
                        progress(Progress {
                            done,
                            total,
                            transitions: t,
                        });
                    }
                    Err(e) => {
                        if let Ok(mut slot) = first_error.lock() {
                            slot.get_or_insert(e);
                        }
                    }
                }
            });
        }
    });
    if let Some(e) = first_error.into_inner().ok().flatten() {
        return Err(e);
    }
    Ok(Summary {
        shards_made: made.into_inner(),
        shards_kept: kept,
        transitions_made: transitions.into_inner(),
        seconds: started.elapsed().as_secs_f64(),
    })
}

fn write_manifest(
    config: &Config,
    random_per_shard: usize,
    final_per_shard: usize,
) -> Result<(), String> {
    let text = format!(
        "{{\n  \"seed\": {},\n  \"random_transitions\": {},\n  \"final_transitions\": {},\n  \"episodes_per_shard\": {},\n  \"random_per_shard\": {random_per_shard},\n  \"final_per_shard\": {final_per_shard},\n  \"grid\": {GRID_SIZE},\n  \"level_height_m\": {},\n  \"cloth_n\": {},\n  \"infant\": true,\n  \"symmetries\": 8,\n  \"arrays\": {{\"before\": \"u8 [N,64,64]\", \"action\": \"f32 [N,4] (g_x, g_y, r_x, r_y) in grid cells\", \"after\": \"u8 [N,64,64]\", \"kind\": \"u8 0 random, 1 final\", \"symmetry\": \"u8 0..8\", \"episode\": \"i32\"}}\n}}\n",
        config.seed,
        config.random,
        config.final_covering,
        config.episodes_per_shard,
        crate::truth::LEVEL_HEIGHT_M,
        config.cloth.n
    );
    std::fs::write(config.out.join("dataset.json"), text)
        .map_err(|e| format!("{}: {e}", config.out.display()))
}
