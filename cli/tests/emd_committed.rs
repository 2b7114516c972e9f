//! The committed models (`models/depth`, `models/voxel`) on a few fresh simulator transitions.
//!
//! Seeds here are never used for training data (training: 1, held-out test: 2; see MODEL_CARD.md).

mod emd_fixtures;

use emd_fixtures::runtime_or_skip;
use tuck_api::ForwardModel;
use tuck_cli::emd::eval::errors;
use tuck_emd::data::Dataset;
use tuck_emd::model::default_models_dir;
use tuck_emd::{Emd, Kind};

fn fresh(seed: u64) -> Dataset {
    let out =
        std::env::temp_dir().join(format!("tuck-emd-committed-{}-{seed}", std::process::id()));
    let config = tuck_sim::datagen::Config {
        part: None,
        out: out.clone(),
        random: 32,
        final_covering: 8,
        seed,
        episodes_per_shard: 1,
        workers: 2,
        cloth: tuck_sim::cloth::ClothParams::default(),
    };
    tuck_sim::datagen::run(&config).unwrap();
    let d = Dataset::load_dir(&out).unwrap();
    std::fs::remove_dir_all(&out).unwrap();
    d
}

#[test]
fn committed_models_beat_the_no_change_baseline_on_fresh_transitions() {
    if !runtime_or_skip("committed_models_beat_the_no_change_baseline_on_fresh_transitions") {
        return;
    }
    let data = fresh(31337);
    assert_eq!(data.len(), 40);
    let mut depth = Emd::load(&default_models_dir().join("depth"), Kind::Depth).unwrap();
    let (d, _) = errors(&mut depth, &data).unwrap();
    assert!(d.mse_no_change > 0.0, "{d:?}");
    // Held-out (MODEL_CARD.md): ratio 0.35, IoU 0.70; on these 40 transitions 0.25 and 0.61.
    assert!(d.ratio() < 0.6, "depth model: {d:?}");
    assert!(d.iou > 0.5, "depth model: {d:?}");
    let mut voxel = Emd::load(&default_models_dir().join("voxel"), Kind::Voxel).unwrap();
    let (v, _) = errors(&mut voxel, &data).unwrap();
    assert!(v.ratio() < 0.6, "voxel model: {v:?}");
}

#[test]
fn committed_models_predict_alike_in_a_batch_and_alone_and_chain() {
    if !runtime_or_skip("committed_models_predict_alike_in_a_batch_and_alone_and_chain") {
        return;
    }
    let state = tuck_cli::emd::bench::sim_state(3).unwrap();
    let plans = tuck_cli::emd::bench::random_plans(5, 6, 2);
    for kind in [Kind::Depth, Kind::Voxel] {
        let mut m = Emd::load_default(kind).unwrap();
        let z = m.encode(&state).unwrap();
        let batch = m.predict(&z, &plans).unwrap();
        for (plan, got) in plans.iter().zip(&batch) {
            let alone = m.predict(&z, std::slice::from_ref(plan)).unwrap();
            let diff = alone[0]
                .iter()
                .zip(got)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0f32, f32::max);
            assert!(diff < 1e-3, "{kind:?}: batch and single differ by {diff}");
            assert!(got
                .iter()
                .all(|l| l.is_finite() && (-2.0..=33.0).contains(l)));
        }
        // Two steps are not one: the second action changes the prediction.
        let first: Vec<Vec<[f32; 4]>> = plans.iter().map(|p| vec![p[0]]).collect();
        let one = m.predict(&z, &first).unwrap();
        assert!(one.iter().zip(&batch).any(|(a, b)| a != b));
    }
}

#[test]
fn the_cautious_model_predicts_the_lower_of_the_two_per_cell() {
    if !runtime_or_skip("the_cautious_model_predicts_the_lower_of_the_two_per_cell") {
        return;
    }
    let state = tuck_cli::emd::bench::sim_state(4).unwrap();
    let plans = tuck_cli::emd::bench::random_plans(4, 7, 2);
    let mut predictions = Vec::new();
    for kind in [Kind::Depth, Kind::Voxel] {
        let mut m = Emd::load_default(kind).unwrap();
        let z = m.encode(&state).unwrap();
        predictions.push(m.predict(&z, &plans).unwrap());
    }
    let mut cautious = tuck_emd::cautious::Cautious::load_default().unwrap();
    let z = cautious.encode(&state).unwrap();
    let got = cautious.predict(&z, &plans).unwrap();
    assert_eq!(got.len(), plans.len());
    let mut lower_than_depth = 0;
    for (i, grid) in got.iter().enumerate() {
        for (k, &l) in grid.iter().enumerate() {
            let (d, v) = (predictions[0][i][k], predictions[1][i][k]);
            assert!(
                (l - d.min(v)).abs() < 1e-3,
                "plan {i} cell {k}: {l} vs {d}, {v}"
            );
            lower_than_depth += usize::from(l < d - 1e-3);
        }
    }
    assert!(lower_than_depth > 0, "the voxel model is lower somewhere");
}
