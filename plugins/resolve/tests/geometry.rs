//! The grid rebuilt from the simulator's depth image and quilt mask against the simulator's own grid.

use tuck_api::{Backend, BackendOptions, Grid, Mask, Value};
use tuck_resolve::geometry::grid_from_depth;
use tuck_sim::SimBackend;

#[test]
fn the_depth_grid_matches_the_simulators_within_a_level() {
    let (mut abs_err, mut cells, mut inter, mut union) = (0u64, 0u64, 0u64, 0u64);
    for (scenario, seed) in [
        ("none", 0u64),
        ("right_foot_left_arm", 1),
        ("both_arms", 2),
        ("all_limbs", 3),
    ] {
        let mut b = SimBackend::new(&BackendOptions {
            scenario: Some(scenario.into()),
            seed,
            settings: Default::default(),
        })
        .unwrap();
        let obs = b.observe().unwrap();
        let (Some(Value::Mask(quilt)), Some(Value::Grid(truth))) = (
            obs.ground_truth.get("mask/quilt"),
            obs.ground_truth.get("grid"),
        ) else {
            panic!()
        };
        let grid: Grid =
            grid_from_depth(&obs.depth, quilt as &Mask, &obs.camera, &obs.workspace).unwrap();
        for (a, t) in grid.levels.iter().zip(&truth.levels) {
            if *a > 0 && *t > 0 {
                abs_err += u64::from(a.abs_diff(*t));
                cells += 1;
            }
            inter += u64::from(*a > 0 && *t > 0);
            union += u64::from(*a > 0 || *t > 0);
        }
    }
    let mae = abs_err as f64 / cells as f64;
    let iou = inter as f64 / union as f64;
    eprintln!("depth grid vs ground truth: mean |level error| {mae:.2}, occupancy IoU {iou:.3}");
    assert!(mae < 1.0, "mean absolute level error {mae}");
    assert!(
        iou > 0.85,
        "occupancy IoU {iou} (the visible quilt only: limbs and the infant hide parts of it)"
    );
}
