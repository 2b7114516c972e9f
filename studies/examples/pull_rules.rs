//! Which rule picks the legs' pull? For both legs on the quilt, every `auto`-like pull (16 directions,
//! none toward the head; grasped in front of the legs, carried the quilt behind them plus a margin,
//! clipped to the bed) is tried on the ground truth, once from the starting state and once more from the
//! state that the current rule's pull left when it did not free both legs. One CSV row per pull, for
//! scoring direction rules offline.
//! `cargo run --release -p tuck-studies --example pull_rules -- both_feet SEEDS FIRST_SEED > rows.csv`
use tuck_api::Limb;
use tuck_sim::backend::{pick_place, GRASP_RADIUS_M};
use tuck_sim::world::World;

mod common;

/// A study knob from the environment (`NAME=value`), or its default.
fn knob(name: &str, default: f32) -> f32 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// The pull's settings, from the environment: `MARGIN` past the quilt behind the legs, `LIFT`, `SPEED`,
/// and the grasp's distance in front of the legs, `OFFSET` (metres, m/s).
#[derive(Clone, Copy)]
struct Knobs {
    margin: f32,
    lift: f32,
    speed: f32,
    offset: f32,
}

impl Knobs {
    fn from_env() -> Knobs {
        Knobs {
            margin: knob("MARGIN", 0.2),
            lift: knob("LIFT", 0.4),
            speed: knob("SPEED", 0.3),
            offset: knob("OFFSET", 0.05),
        }
    }
}

struct Pull {
    k: usize,
    behind: f32,
    length: f32,
    travel: f32,
    along: f32,
    across: f32,
    release_edge: f32,
    grasp: [f32; 2],
    release: [f32; 2],
    /// Legs still on the quilt after the pull.
    left: usize,
    face: bool,
}

fn legs_left(w: &World) -> usize {
    let on = w.limbs_on_quilt();
    usize::from(on.contains(&Limb::LeftLeg)) + usize::from(on.contains(&Limb::RightLeg))
}

fn pulls(world: &World, knobs: Knobs) -> Vec<Pull> {
    let feet = world.feet_direction();
    let legs = common::leg_points(world);
    let ws = &world.workspace;
    let half = (ws.size / 2.0) as f32;
    let (cx, cy) = (ws.center_x as f32, ws.center_y as f32);
    let mut out = Vec::new();
    for (k, d) in common::pull_directions(feet, 0.2) {
        let band = common::band(world, &legs, d);
        let behind = band.behind();
        let g = band.at(band.lead + knobs.offset);
        let length = behind + knobs.margin;
        let r = common::clip(world, g, band.at(band.lead + knobs.offset + length), 0.02);
        let travel = ((r[0] - g[0]).powi(2) + (r[1] - g[1]).powi(2)).sqrt();
        let release_edge = (half - (r[0] - cx).abs()).min(half - (r[1] - cy).abs());
        let mut w = world.clone();
        if let Some(p) = w.grasp(g[0], g[1], GRASP_RADIUS_M) {
            w.run(pick_place(p, r, knobs.lift, knobs.speed));
        }
        out.push(Pull {
            k,
            behind,
            length,
            travel,
            along: common::dot(d, feet),
            across: -d[0] * feet[1] + d[1] * feet[0],
            release_edge,
            grasp: g,
            release: r,
            left: legs_left(&w),
            face: w.coverage().face_covered,
        });
    }
    out
}

/// The rule of `pull_clear` on these measures: the least quilt behind, a headward pull counted longer,
/// a clipped one longer still.
fn current_rule(p: &Pull) -> f32 {
    p.behind + 0.5 * (-p.along).max(0.0) + 3.0 * (p.length - p.travel)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scenario = args.get(1).map_or("both_feet", |s| s.as_str());
    let seeds: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(16);
    let first: u64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(0);
    let sc = tuck_sim::scenario::load(scenario).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2);
    });
    let knobs = Knobs::from_env();
    let run_seed = |seed: u64| {
        let world = World::from_scenario(&sc, seed, Default::default()).unwrap_or_else(|e| {
            eprintln!("{e}");
            std::process::exit(2);
        });
        let torso = world.part_centre(tuck_sim::body::Part::Torso);
        let feet = world.feet_direction();
        let legs = common::leg_points(&world);
        let lc = legs
            .iter()
            .fold([0.0, 0.0], |a, p| [a[0] + p[0], a[1] + p[1]]);
        let lc = [lc[0] / legs.len() as f32, lc[1] / legs.len() as f32];
        let legs_across = -(lc[0] - torso[0]) * feet[1] + (lc[1] - torso[1]) * feet[0];
        let mut rows = Vec::new();
        let start = pulls(&world, knobs);
        let chosen = start
            .iter()
            .min_by(|a, b| current_rule(a).total_cmp(&current_rule(b)));
        let retry = match chosen {
            Some(c) if c.left > 0 => {
                let mut w = world.clone();
                if let Some(p) = w.grasp(c.grasp[0], c.grasp[1], GRASP_RADIUS_M) {
                    w.run(pick_place(p, c.release, knobs.lift, knobs.speed));
                }
                (legs_left(&w) > 0).then(|| pulls(&w, knobs))
            }
            _ => None,
        };
        for (stage, set) in [(0, Some(start)), (1, retry)] {
            for p in set.into_iter().flatten() {
                rows.push(format!(
                    "{seed},{stage},{},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{},{},{}",
                    p.k, p.behind, p.length, p.travel, p.along, p.across, p.release_edge,
                    legs_across, p.grasp[0], p.grasp[1], p.release[0],
                    u8::from(p.left == 0), p.left, u8::from(p.face)
                ));
            }
        }
        rows
    };
    println!("seed,stage,k,behind,length,travel,along,across,release_edge,legs_across,gx,gy,rx,freed,left,face");
    let rows: Vec<String> = common::per_seed(first, seeds, run_seed)
        .into_iter()
        .flatten()
        .collect();
    for r in rows {
        println!("{r}");
    }
}
