//! How high can three pick-and-places get the score from a scenario's start? A greedy search that
//! scores candidate actions with the simulator itself (the true score, not a grid objective).
//! `cargo run --release -p tuck-sim --example score_ceiling -- none 0 150 3`
use rand::{Rng, SeedableRng};
use tuck_sim::backend::{pick_place, GRASP_RADIUS_M};
use tuck_sim::world::World;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scenario = args.get(1).map_or("none", |s| s.as_str());
    let seed: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(0);
    let candidates: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(150);
    let steps: usize = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(3);
    let sc = tuck_sim::scenario::load(scenario).unwrap();
    let mut world = World::from_scenario(&sc, seed, Default::default()).unwrap();
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    println!("{scenario} {seed}: start {:.1}", world.coverage().score);
    for step in 0..steps {
        let n = world.cloth.pos.len();
        let actions: Vec<(usize, [f32; 2])> = (0..candidates)
            .map(|_| {
                let k = rng.random_range(0..n);
                let p = world.cloth.pos[k];
                let r = rng.random_range(0.05..0.5f32);
                let a = rng.random_range(0.0..std::f32::consts::TAU);
                (k, [p[0] + r * a.cos(), p[1] + r * a.sin()])
            })
            .collect();
        let half = actions.len() / 2;
        let (a, b) = actions.split_at(half);
        let run = |part: &[(usize, [f32; 2])]| -> Vec<(f32, bool, World, [f32; 4])> {
            part.iter()
                .map(|&(k, rel)| {
                    let mut w = world.clone();
                    let p = w.cloth.pos[k];
                    if let Some(g) = w.grasp(p[0], p[1], GRASP_RADIUS_M) {
                        w.run(pick_place(g, rel, 0.15, 0.3));
                    }
                    let c = w.coverage();
                    (c.score, c.face_covered, w, [p[0], p[1], rel[0], rel[1]])
                })
                .collect()
        };
        let mut results = std::thread::scope(|s| {
            let h = s.spawn(|| run(a));
            let mut r = run(b);
            r.extend(h.join().unwrap());
            r
        });
        results.sort_by(|x, y| y.0.total_cmp(&x.0));
        let (score, face, best, act) = results.swap_remove(0);
        world = best;
        let parts: Vec<String> = world
            .coverage()
            .parts
            .iter()
            .filter(|(_, &f)| f < 0.9)
            .map(|(p, f)| format!("{}:{:.2}", p.name(), f))
            .collect();
        println!(
            "  step {}: {score:.1} face {face} grasp ({:.2},{:.2}) → ({:.2},{:.2}) short: {}",
            step + 1,
            act[0],
            act[1],
            act[2],
            act[3],
            parts.join(" ")
        );
    }
}
