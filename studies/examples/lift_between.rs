//! Does lifting the quilt from between the thighs free both legs? A ground-truth study: grasp the quilt
//! at a point on the body axis between the legs, lift it and carry it a little toward the head.
//! `cargo run --release -p tuck-studies --example lift_between -- both_feet SEEDS FIRST_SEED`: for each lift
//! and headward carry, the seeds whose legs it frees and those whose face it covers.
use tuck_api::Limb;
use tuck_sim::backend::{pick_place, GRASP_RADIUS_M};
use tuck_sim::body::Part;
use tuck_sim::world::World;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scenario = args.get(1).map_or("both_feet", |s| s.as_str());
    let seeds: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(16);
    let first: u64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(0);
    let sc = tuck_sim::scenario::load(scenario).unwrap();
    // (t, lift, headward): t runs from the thighs' centres (0, where the primitive grasps) to the shins' (1).
    let variants: Vec<(f32, f32, f32)> = [0.0f32, 0.5]
        .iter()
        .flat_map(|&t| {
            [0.25f32, 0.3, 0.4].iter().flat_map(move |&lift| {
                [0.0f32, 0.15, 0.2, 0.25]
                    .iter()
                    .map(move |&len| (t, lift, len))
            })
        })
        .collect();
    let run_seed = |seed: u64| -> Vec<(bool, f32, bool)> {
        let world = World::from_scenario(&sc, first + seed, Default::default()).unwrap();
        let feet = world.feet_direction();
        let mid = |a: Part, b: Part| {
            let (p, q) = (world.part_centre(a), world.part_centre(b));
            [(p[0] + q[0]) / 2.0, (p[1] + q[1]) / 2.0]
        };
        let (thighs, shins) = (
            mid(Part::LeftThigh, Part::RightThigh),
            mid(Part::LeftShin, Part::RightShin),
        );
        variants
            .iter()
            .map(|&(t, lift, len)| {
                let mut w = world.clone();
                let g = [
                    thighs[0] + t * (shins[0] - thighs[0]),
                    thighs[1] + t * (shins[1] - thighs[1]),
                ];
                let rel = [g[0] - feet[0] * len, g[1] - feet[1] * len];
                if let Some(k) = w.grasp(g[0], g[1], GRASP_RADIUS_M) {
                    w.run(pick_place(k, rel, lift, 0.3));
                }
                let on = w.limbs_on_quilt();
                let freed = !on.contains(&Limb::LeftLeg) && !on.contains(&Limb::RightLeg);
                let c = w.coverage();
                (freed, c.score, c.face_covered)
            })
            .collect()
    };
    let results: Vec<Vec<(bool, f32, bool)>> = std::thread::scope(|s| {
        let odd = s.spawn(|| (1..seeds).step_by(2).map(run_seed).collect::<Vec<_>>());
        let even: Vec<_> = (0..seeds).step_by(2).map(run_seed).collect();
        let odd = odd.join().unwrap();
        even.into_iter()
            .zip(odd.into_iter().map(Some).chain(std::iter::repeat(None)))
            .flat_map(|(e, o)| std::iter::once(e).chain(o))
            .collect()
    });
    for (i, (t, lift, len)) in variants.iter().enumerate() {
        let freed: Vec<usize> = (0..results.len()).filter(|&s| results[s][i].0).collect();
        let score = results.iter().map(|r| r[i].1).sum::<f32>() / results.len() as f32;
        let face: Vec<usize> = (0..results.len()).filter(|&s| results[s][i].2).collect();
        println!(
            "t {t:.1} lift {lift:.2} headward {len:.2}: freed {}/{} mean score {score:.1} face {face:?} seeds {freed:?}",
            freed.len(),
            results.len()
        );
    }
}
