//! Pull from in front of the legs, or fold from behind them? A ground-truth study over both legs on the
//! quilt: for each of 16 directions (none toward the head), (a) grasp the quilt just in front of the legs
//! and pull it as far as the quilt lies behind them plus a margin, as the `auto` pull does, or (b) grasp
//! the quilt's trailing edge behind the legs and carry it over them to the same margin past their front.
//! `cargo run --release -p tuck-studies --example fold_study -- both_feet SEEDS FIRST_SEED [STEPS…]`: the
//! optional pick-and-places (`GX,GY,RX,RY,LIFT`) are applied first.
use tuck_api::Limb;
use tuck_sim::backend::{pick_place, GRASP_RADIUS_M};
use tuck_sim::world::World;

mod common;

const MARGIN_M: f32 = 0.2;

/// For one direction: the pull from in front frees both legs, the fold does, the quilt behind the legs
/// (metres), the direction's component toward the feet.
type Outcome = (bool, bool, f32, f32);
const LIFT_M: f32 = 0.4;

fn legs_freed(w: &World) -> bool {
    let on = w.limbs_on_quilt();
    !on.contains(&Limb::LeftLeg) && !on.contains(&Limb::RightLeg)
}

/// One outcome per direction not toward the head.
fn study(world: &World) -> Vec<Outcome> {
    let feet = world.feet_direction();
    let legs = common::leg_points(world);
    let mut out = Vec::new();
    for (_, d) in common::pull_directions(feet, 0.3) {
        let band = common::band(world, &legs, d);
        let (lead, behind, trailing) = (band.lead, band.behind(), band.trailing);
        let front = {
            let mut w = world.clone();
            let g = band.at(lead + 0.05);
            let r = common::clip(world, g, band.at(lead + 0.05 + behind + MARGIN_M), 0.03);
            if let Some(p) = w.grasp(g[0], g[1], GRASP_RADIUS_M) {
                w.run(pick_place(p, r, LIFT_M, 0.3));
            }
            legs_freed(&w)
        };
        let fold = {
            let mut w = world.clone();
            let g = band.at(trailing + 0.03);
            let r = common::clip(world, g, band.at(lead + MARGIN_M), 0.03);
            match w.nearest_particle(g[0], g[1]) {
                Some(p) => {
                    w.run(pick_place(p, r, LIFT_M, 0.3));
                    legs_freed(&w)
                }
                None => false,
            }
        };
        out.push((front, fold, behind, common::dot(feet, d)));
    }
    out
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scenario = args.get(1).map_or("both_feet", |s| s.as_str());
    let seeds: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(16);
    let first: u64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(0);
    let sc = match tuck_sim::scenario::load(scenario) {
        Ok(sc) => sc,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    let results: Vec<(u64, Vec<Outcome>)> = common::per_seed(first, seeds, |seed| {
        let mut world = World::from_scenario(&sc, seed, Default::default()).unwrap_or_else(|e| {
            eprintln!("{e}");
            std::process::exit(2);
        });
        common::replay(&mut world, args.iter().skip(4));
        (seed, study(&world))
    });
    let (mut any_front, mut any_fold) = (0, 0);
    for (seed, dirs) in &results {
        let front = dirs.iter().filter(|x| x.0).count();
        let fold = dirs.iter().filter(|x| x.1).count();
        any_front += usize::from(front > 0);
        any_fold += usize::from(fold > 0);
        println!(
            "seed {seed}: the pull from in front frees both legs in {front} of {n} directions, the fold in {fold}",
            n = dirs.len()
        );
    }
    println!(
        "some direction frees both legs: pull from in front {any_front}, fold {any_fold}, of {}",
        results.len()
    );
}
