//! The simulator's inner loop: one pick-and-place (`cargo bench -p tuck-sim --bench pick_place`).
//! Prints one JSON line per case: best and median wall time of one core over repeats, plus a stability sweep
//! of random actions (the no-explosion promise at scale).

use rand::{Rng, SeedableRng};
use std::time::Instant;
use tuck_sim::cloth::{Cloth, ClothParams, StepParams};
use tuck_sim::manipulate::{grasp_particle, Motion, PickPlace};

/// The `tuck sim pick-place` default action: corner (0, 0) to (0.2, 0.2), lift 0.15 m at 0.3 m/s, 1.5 s settle.
fn one(n: usize, self_collision: bool, rest_energy: Option<f32>) -> f64 {
    let params = ClothParams {
        n,
        self_collision,
        ..ClothParams::default()
    };
    let half = params.size_m / 2.0;
    let mut cloth = Cloth::flat(params, [-half, -half, 0.005]).unwrap();
    let plan = PickPlace {
        particle: 0,
        release: [0.2, 0.2],
        lift_z: 0.15,
        release_z: 0.05,
        speed: 0.3,
        settle_s: 1.5,
        rest_energy,
    };
    let started = Instant::now();
    Motion::start(&mut cloth, plan)
        .run(&mut cloth, &StepParams::default(), &[])
        .unwrap();
    assert!(cloth.is_finite());
    started.elapsed().as_secs_f64()
}

fn stats(mut times: Vec<f64>) -> (f64, f64) {
    times.sort_by(f64::total_cmp);
    (times[0], times[times.len() / 2])
}

fn random_actions(n: usize, count: usize) -> (f64, f32, f32) {
    let params = ClothParams {
        n,
        ..ClothParams::default()
    };
    let mut cloth = Cloth::flat(params, [-0.35, -0.35, 0.005]).unwrap();
    let step = StepParams::default();
    let mut rng = rand::rngs::StdRng::seed_from_u64(11);
    let (mut max_z, mut max_ke) = (0.0f32, 0.0f32);
    let started = Instant::now();
    for _ in 0..count {
        let target = cloth.pos[rng.random_range(0..cloth.pos.len())];
        let Some(particle) = grasp_particle(&cloth, [target[0], target[1]], 0.03) else {
            continue;
        };
        let plan = PickPlace {
            particle,
            release: [rng.random_range(-0.4..0.4), rng.random_range(-0.4..0.4)],
            lift_z: rng.random_range(0.05..0.2),
            release_z: 0.03,
            speed: rng.random_range(0.2..0.6),
            settle_s: 1.5,
            rest_energy: Some(2e-5),
        };
        Motion::start(&mut cloth, plan)
            .run(&mut cloth, &step, &[])
            .unwrap();
        assert!(cloth.is_finite(), "exploded");
        max_z = max_z.max(cloth.pos.iter().map(|p| p[2]).fold(0.0, f32::max));
        max_ke = max_ke.max(cloth.kinetic_energy());
    }
    (
        started.elapsed().as_secs_f64() / count as f64,
        max_z,
        max_ke,
    )
}

fn main() {
    let repeats = 7;
    for (n, sc, rest, label) in [
        (32, false, None, "n32_no_self_collision"),
        (32, true, None, "n32_self_collision"),
        (32, true, Some(2e-5), "n32_self_collision_settle_to_rest"),
        (48, true, None, "n48_self_collision"),
    ] {
        let (best, median) = stats((0..repeats).map(|_| one(n, sc, rest)).collect());
        println!("{{\"bench\": \"pick_place_{label}\", \"best_s\": {best:.4}, \"median_s\": {median:.4}}}");
    }
    let count = std::env::var("TUCK_BENCH_ACTIONS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1000);
    let (per_action, max_z, max_ke) = random_actions(32, count);
    println!("{{\"bench\": \"random_actions_n32\", \"actions\": {count}, \"mean_s\": {per_action:.4}, \"max_z_m\": {max_z:.3}, \"max_settled_ke_j\": {max_ke:.5}}}");
}
