//! How high can a few pick-and-places get the score? A greedy search that scores candidate actions with the
//! simulator itself (the true score, not a grid objective): what a planner with a perfect model and a
//! perfect camera would reach, under the same face keep-outs as `trees/recover.ron` (no grasp within 5 cm,
//! no release within 8 cm of a face keypoint).
//! `cargo run --release -p tuck-studies --example score_ceiling -- SCENARIO SEED CANDIDATES STEPS
//! [GX,GY,RX,RY,LIFT…] [--drag-rule] [--safe]`: the optional pick-and-places (world metres, as a run log's plan
//! writes hold them) are replayed first, so the search starts where a run's resolution left the quilt;
//! `--run=RUN_DIR` replays instead what a recover.ron run executed before its first spreading plan;
//! `--drag-rule` also refuses what Execute's drag rule refuses (`tuck_scene::sweep`: the quilt, each part moved
//! by any share of the pull, within 3 cm of a face keypoint anywhere on the way); `--safe` searches for the job's goal instead of the
//! paper's score: the candidate that leaves the least shortfall from a safe cover (`safe_cover::shortfall`),
//! never one that covers the face, stopping once safely re-covered; its last line is then
//! `safe SCENARIO SEED start F best F at K safe_cover BOOL failed [...]`. The search is greedy over random candidates, so
//! it is a reference, not a bound: a planner can beat it. The last line is
//! `ceiling SCENARIO SEED start S best B at K` (K: the step that first reached B; 0 when no step
//! improved on the start).
use rand::{Rng, SeedableRng};
use tuck_sim::backend::{pick_place, GRASP_RADIUS_M};
use tuck_sim::safe_cover;
use tuck_sim::truth::Coverage;
use tuck_sim::world::World;

mod common;

/// recover.ron's keep-outs around the face keypoints (Execute's grasp default, the tree's release value).
const GRASP_KEEP_OUT_M: f32 = 0.05;
const RELEASE_KEEP_OUT_M: f32 = 0.08;
const DRAG_KEEP_OUT_M: f32 = 0.03;
/// PlanSpreading's default gripper altitude.
const LIFT_M: f32 = 0.15;

fn main() {
    let (flags, args): (Vec<String>, Vec<String>) =
        std::env::args().partition(|a| a.starts_with("--"));
    // Execute's drag rule (tuck_scene::sweep): the quilt dragged by the pull stays 3 cm from the face.
    let drag_rule = flags.iter().any(|f| f == "--drag-rule");
    let safe = flags.iter().any(|f| f == "--safe");
    let scenario = args.get(1).map_or("none", |s| s.as_str());
    let seed: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(0);
    let candidates: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(150);
    let steps: usize = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(3);
    let sc = tuck_sim::scenario::load(scenario).unwrap();
    let mut world = World::from_scenario(&sc, seed, Default::default()).unwrap();
    let logged = flags
        .iter()
        .find_map(|f| f.strip_prefix("--run="))
        .map(|dir| common::executed_before(dir, "loss"));
    common::replay(
        &mut world,
        logged.iter().flatten().chain(args.iter().skip(5)),
    );
    let face: Vec<[f32; 2]> = world
        .body
        .skeleton
        .points
        .iter()
        .filter(|(k, _)| *k <= 4)
        .map(|(_, p)| [p[0], p[1]])
        .collect();
    let clear = |p: [f32; 2], keep_out: f32| {
        face.iter()
            .all(|f| (f[0] - p[0]).hypot(f[1] - p[1]) >= keep_out)
    };
    let face_wide: Vec<[f64; 2]> = face
        .iter()
        .map(|f| [f64::from(f[0]), f64::from(f[1])])
        .collect();
    let drag_clear = |w: &World, d: [f32; 2]| {
        let quilt: Vec<[f64; 2]> = w
            .cloth
            .pos
            .iter()
            .step_by(4)
            .map(|q| [f64::from(q[0]), f64::from(q[1])])
            .collect();
        tuck_scene::sweep::Sweep::new(&[[f64::from(d[0]), f64::from(d[1])]]).clears(
            &quilt,
            &face_wide,
            f64::from(DRAG_KEEP_OUT_M),
        )
    };
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    // What the search maximises, from a state and its coverage (computed once per candidate).
    let objective = |w: &World, c: &Coverage| {
        if safe {
            -safe_cover::shortfall(w)
        } else {
            c.score
        }
    };
    let start = objective(&world, &world.coverage());
    let (mut best_score, mut best_at) = (start, 0);
    println!("{scenario} {seed}: start {start:.1}");
    for step in 0..steps {
        // No shortfall left is a safe cover.
        if safe && best_score >= 0.0 {
            break;
        }
        let n = world.cloth.pos.len();
        let mut actions: Vec<(usize, [f32; 2])> = Vec::with_capacity(candidates);
        // A quilt heaped against the face leaves few pulls the keep-outs allow: the draw stops at a bound.
        let mut draws = 0;
        while actions.len() < candidates && draws < 100 * candidates {
            draws += 1;
            let k = rng.random_range(0..n);
            let p = world.cloth.pos[k];
            let r = rng.random_range(0.05..0.5f32);
            let a = rng.random_range(0.0..std::f32::consts::TAU);
            let release = [
                (p[0] + r * a.cos()).clamp(-0.44, 0.44),
                (p[1] + r * a.sin()).clamp(-0.44, 0.44),
            ];
            if clear([p[0], p[1]], GRASP_KEEP_OUT_M)
                && clear(release, RELEASE_KEEP_OUT_M)
                && (!drag_rule || drag_clear(&world, [release[0] - p[0], release[1] - p[1]]))
            {
                actions.push((k, release));
            }
        }
        if actions.is_empty() {
            println!("  step {}: no pull the keep-outs allow", step + 1);
            break;
        }
        let half = actions.len() / 2;
        let (a, b) = actions.split_at(half);
        let run = |part: &[(usize, [f32; 2])]| -> Vec<(f32, bool, World, [f32; 4])> {
            part.iter()
                .map(|&(k, rel)| {
                    let mut w = world.clone();
                    let p = w.cloth.pos[k];
                    if let Some(g) = w.grasp(p[0], p[1], GRASP_RADIUS_M) {
                        w.run(pick_place(g, rel, LIFT_M, 0.3));
                    }
                    let c = w.coverage();
                    // A face covered on the way is the safe search's to refuse, not to weigh.
                    let value = if safe && c.face_covered {
                        f32::NEG_INFINITY
                    } else {
                        objective(&w, &c)
                    };
                    (value, c.face_covered, w, [p[0], p[1], rel[0], rel[1]])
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
        // A greedy step that makes things worse is not taken (the search stops where it stands).
        if safe && score <= best_score {
            println!("  step {}: no candidate improves {best_score:.3}", step + 1);
            break;
        }
        world = best;
        if score > best_score {
            (best_score, best_at) = (score, step + 1);
        }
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
    if safe {
        let failed = safe_cover::failed(&world, false);
        println!(
            "safe {scenario} {seed} start {:.3} best {:.3} at {best_at} safe_cover {} failed {failed:?}",
            -start,
            -best_score,
            failed.is_empty()
        );
    } else {
        println!("ceiling {scenario} {seed} start {start:.1} best {best_score:.1} at {best_at}");
    }
}
