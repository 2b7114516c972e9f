//! Does one more pull per interfering limb, after a resolution run, free what is left? Ground truth only.
//! `cargo run --release -p tuck-studies --example finish_study -- SCENARIO SEED LIMBS [GX,GY,RX,RY,LIFT…]`
//! (LIMBS: `left_arm+right_leg`…; the pick-and-places are the run's executed plan steps, world metres, as
//! its run log's `plan` writes hold them): replays the run, then for each of 12 rules (grasp the quilt
//! nearest the hand or foot, off the body; pull toward the feet, outward or away from the limb; 8 or 15 cm;
//! lift 3 or 15 cm) pulls once per limb and prints how many limbs still lie on the quilt (`F`: the face
//! covered).
use tuck_api::Limb;
use tuck_sim::backend::pick_place;
use tuck_sim::body::{Part, PARTS};
use tuck_sim::geometry::Shape;
use tuck_sim::world::World;

mod common;

fn off_body(world: &World, q: [f32; 3]) -> bool {
    PARTS.iter().all(|&p| match world.body.shape(p) {
        Shape::Capsule { a, b, radius } => {
            let (ab, aq) = ([b[0] - a[0], b[1] - a[1]], [q[0] - a[0], q[1] - a[1]]);
            let t = ((ab[0] * aq[0] + ab[1] * aq[1]) / (ab[0] * ab[0] + ab[1] * ab[1]).max(1e-9))
                .clamp(0.0, 1.0);
            let d = ((aq[0] - t * ab[0]).powi(2) + (aq[1] - t * ab[1]).powi(2)).sqrt();
            d > radius + 0.01
        }
        other => {
            let (lo, hi) = other.aabb();
            q[0] < lo[0] - 0.01 || q[0] > hi[0] + 0.01 || q[1] < lo[1] - 0.01 || q[1] > hi[1] + 0.01
        }
    })
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let sc = tuck_sim::scenario::load(&args[1]).unwrap();
    let seed: u64 = args[2].parse().unwrap();
    let limbs: Vec<Limb> = args[3]
        .split('+')
        .filter_map(|l| match l {
            "left_arm" => Some(Limb::LeftArm),
            "right_arm" => Some(Limb::RightArm),
            "left_leg" => Some(Limb::LeftLeg),
            "right_leg" => Some(Limb::RightLeg),
            _ => None,
        })
        .collect();
    let mut world = World::from_scenario(&sc, seed, Default::default()).unwrap();
    common::replay(&mut world, args.iter().skip(4));
    let torso = world.part_centre(Part::Torso);
    let feet = world.feet_direction();
    let before: Vec<Limb> = world.limbs_on_quilt();
    let mut line = format!("{} {} left {:?}:", args[1], seed, before);
    for dir in ["feet", "out", "away"] {
        for len in [0.08f32, 0.15] {
            for lift in [0.03f32, 0.15] {
                let mut w = world.clone();
                for &limb in &limbs {
                    let end = match limb {
                        Limb::LeftArm => Part::LeftHand,
                        Limb::RightArm => Part::RightHand,
                        Limb::LeftLeg => Part::LeftFoot,
                        Limb::RightLeg => Part::RightFoot,
                    };
                    let e = w.part_centre(end);
                    let Some(k) = (0..w.cloth.pos.len())
                        .filter(|&k| off_body(&w, w.cloth.pos[k]))
                        .min_by(|&i, &j| {
                            let d = |k: usize| {
                                (w.cloth.pos[k][0] - e[0]).powi(2)
                                    + (w.cloth.pos[k][1] - e[1]).powi(2)
                            };
                            d(i).total_cmp(&d(j))
                        })
                    else {
                        continue;
                    };
                    let g = w.cloth.pos[k];
                    let side = {
                        // outward: away from the body's midline through head and torso
                        let rel = [e[0] - torso[0], e[1] - torso[1]];
                        let across = [-feet[1], feet[0]];
                        let s = (rel[0] * across[0] + rel[1] * across[1]).signum();
                        [across[0] * s, across[1] * s]
                    };
                    let d = match dir {
                        "feet" => feet,
                        "out" => side,
                        _ => {
                            let v = [g[0] - e[0], g[1] - e[1]];
                            let n = (v[0] * v[0] + v[1] * v[1]).sqrt().max(1e-6);
                            [v[0] / n, v[1] / n]
                        }
                    };
                    let r = [
                        (g[0] + d[0] * len).clamp(-0.44, 0.44),
                        (g[1] + d[1] * len).clamp(-0.44, 0.44),
                    ];
                    w.run(pick_place(k, r, lift, 0.3));
                }
                let after = w.limbs_on_quilt();
                let c = w.coverage();
                line += &format!(
                    " {dir}/{len}/{lift}={}{}",
                    after.len(),
                    if c.face_covered { "F" } else { "" }
                );
            }
        }
    }
    println!("{line}");
}
