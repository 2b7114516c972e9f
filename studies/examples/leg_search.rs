//! Which single pick-and-place frees the legs? A random search over grasps near the resting legs,
//! directions, lengths and lift heights, judged by the simulator's ground truth (no perception).
//! `cargo run --release -p tuck-studies --example leg_search -- both_feet 0 200 [GX,GY,RX,RY,LIFT…]`: the
//! optional pick-and-places (world metres) are applied first, to search from the state a run left.
use rand::{Rng, SeedableRng};
use tuck_api::Limb;
use tuck_sim::backend::{pick_place, GRASP_RADIUS_M};
use tuck_sim::body::Part;
use tuck_sim::world::World;

mod common;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scenario = args.get(1).map_or("both_feet", |s| s.as_str());
    let seed: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(0);
    let candidates: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(200);
    let sc = tuck_sim::scenario::load(scenario).unwrap();
    let mut world = World::from_scenario(&sc, seed, Default::default()).unwrap();
    common::replay(&mut world, args.iter().skip(4));
    println!("start: {:?} on the quilt", world.quilt_under_parts());
    let torso = world.part_centre(Part::Torso);
    let feet = world.feet_direction();
    let legs: Vec<[f32; 2]> = [
        Part::LeftShin,
        Part::RightShin,
        Part::LeftFoot,
        Part::RightFoot,
    ]
    .iter()
    .map(|&p| world.part_centre(p))
    .collect();
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let n = world.cloth.pos.len();
    let near: Vec<usize> = (0..n)
        .filter(|&k| {
            let p = world.cloth.pos[k];
            legs.iter()
                .any(|l| ((p[0] - l[0]).powi(2) + (p[1] - l[1]).powi(2)).sqrt() < 0.25)
        })
        .collect();
    let actions: Vec<(usize, f32, f32, f32)> = (0..candidates)
        .map(|_| {
            (
                near[rng.random_range(0..near.len())],
                rng.random_range(0.0..std::f32::consts::TAU),
                rng.random_range(0.1..0.5f32),
                [0.03f32, 0.15, 0.3][rng.random_range(0..3)],
            )
        })
        .collect();
    let run = |part: &[(usize, f32, f32, f32)]| -> Vec<(bool, f32, bool, String)> {
        part.iter()
            .map(|&(k, a, len, lift)| {
                let mut w = world.clone();
                let p = w.cloth.pos[k];
                let rel = [p[0] + len * a.cos(), p[1] + len * a.sin()];
                if let Some(g) = w.grasp(p[0], p[1], GRASP_RADIUS_M) {
                    w.run(pick_place(g, rel, lift, 0.3));
                }
                let on = w.limbs_on_quilt();
                let freed = !on.contains(&Limb::LeftLeg) && !on.contains(&Limb::RightLeg);
                let c = w.coverage();
                // Direction relative to the body: along = toward the feet, across = to the infant's side.
                let along = a.cos() * feet[0] + a.sin() * feet[1];
                let across = -a.cos() * feet[1] + a.sin() * feet[0];
                let rel_grasp = [p[0] - torso[0], p[1] - torso[1]];
                let ga = rel_grasp[0] * feet[0] + rel_grasp[1] * feet[1];
                let gx = -rel_grasp[0] * feet[1] + rel_grasp[1] * feet[0];
                let desc = format!(
                    "grasp (along {ga:+.2}, across {gx:+.2}) dir (along {along:+.2}, across {across:+.2}) len {len:.2} lift {lift:.2}"
                );
                (freed, c.score, c.face_covered, desc)
            })
            .collect()
    };
    let half = actions.len() / 2;
    let (a, b) = actions.split_at(half);
    let mut results = std::thread::scope(|s| {
        let h = s.spawn(|| run(a));
        let mut r = run(b);
        r.extend(h.join().unwrap());
        r
    });
    let freed = results.iter().filter(|r| r.0 && !r.2).count();
    println!(
        "{scenario} {seed}: start {:.1}, {freed}/{candidates} single actions free both legs",
        world.coverage().score
    );
    results.retain(|r| r.0 && !r.2);
    results.sort_by(|x, y| y.1.total_cmp(&x.1));
    for r in results.iter().take(6) {
        println!("  {:.1} {}", r.1, r.3);
    }
}
