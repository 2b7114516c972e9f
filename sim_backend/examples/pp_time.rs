use tuck_sim::cloth::{Cloth, ClothParams, StepParams};
use tuck_sim::manipulate::{Motion, PickPlace};
fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(32);
    let mut best = f64::MAX;
    for _ in 0..5 {
        let mut cloth = Cloth::flat(
            ClothParams {
                n,
                ..ClothParams::default()
            },
            [-0.35, -0.35, 0.005],
        )
        .unwrap();
        let plan = PickPlace {
            particle: 0,
            release: [0.2, 0.2],
            lift_z: 0.15,
            release_z: 0.05,
            speed: 0.3,
            settle_s: 1.5,
            rest_energy: None,
        };
        let t = std::time::Instant::now();
        Motion::start(&mut cloth, plan).run(&mut cloth, &StepParams::default(), &[]);
        best = best.min(t.elapsed().as_secs_f64());
    }
    println!("n={n}: best {best:.4} s");
}
