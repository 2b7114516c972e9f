//! `eval` and `errors` on the tiny exact fixtures, with a hand-made dataset (no simulator needed).

mod emd_fixtures;

use std::path::{Path, PathBuf};

use emd_fixtures::{runtime_or_skip, tiny};
use tuck_cli::emd::eval::errors;
use tuck_cli::emd::EvalArgs;
use tuck_emd::data::Dataset;
use tuck_emd::{Emd, Kind};
use tuck_sim::npz;

const CELLS: usize = 64 * 64;

/// A models root whose depth/ and voxel/ are the fixtures, with a metrics.json naming a training seed.
fn models_root(name: &str, train_seed: u64) -> PathBuf {
    let root = std::env::temp_dir().join(format!("tuck-emd-{name}-{}", std::process::id()));
    for kind in ["depth", "voxel"] {
        let dir = root.join(kind);
        std::fs::create_dir_all(&dir).unwrap();
        for f in [
            "encoder.onnx",
            "manipulate.onnx",
            "decoder.onnx",
            "decoder_logp.onnx",
        ] {
            std::fs::copy(tiny().join(f), dir.join(f)).unwrap();
        }
        std::fs::write(
            dir.join("metrics.json"),
            format!("{{\"train_data_seed\": {train_seed}}}"),
        )
        .unwrap();
    }
    root
}

/// Two transitions on a grid that repeats every 16 rows (what the fixture encoder keeps): the first action
/// sums to 100 (the fixture adds 1 level everywhere) and the quilt did rise by one; the second sums to 0
/// (the fixture predicts no change) but the quilt rose by two.
fn write_data(dir: &Path) {
    std::fs::create_dir_all(dir).unwrap();
    let base: Vec<u8> = (0..CELLS).map(|c| ((c % 1024) % 7) as u8).collect();
    let before: Vec<u8> = base.iter().chain(&base).copied().collect();
    let after: Vec<u8> = base
        .iter()
        .map(|l| l + 1)
        .chain(base.iter().map(|l| l + 2))
        .collect();
    let action = [25.0f32, 25.0, 25.0, 25.0, 0.0, 0.0, 0.0, 0.0];
    let kind = [0u8, 1];
    npz::write(
        &dir.join("final_00000.npz"),
        &[
            npz::Array {
                name: "before",
                shape: vec![2, 64, 64],
                data: npz::Data::U8(&before),
            },
            npz::Array {
                name: "action",
                shape: vec![2, 4],
                data: npz::Data::F32(&action),
            },
            npz::Array {
                name: "after",
                shape: vec![2, 64, 64],
                data: npz::Data::U8(&after),
            },
            npz::Array {
                name: "kind",
                shape: vec![2],
                data: npz::Data::U8(&kind),
            },
        ],
    )
    .unwrap();
}

#[test]
fn errors_are_exact_on_a_known_model() {
    if !runtime_or_skip("errors_are_exact_on_a_known_model") {
        return;
    }
    let dir = std::env::temp_dir().join(format!("tuck-emd-evaldata-{}", std::process::id()));
    write_data(&dir);
    let data = Dataset::load_dir(&dir).unwrap();
    let mut m = Emd::load(&tiny(), Kind::Depth).unwrap();
    let (all, finals) = errors(&mut m, &data).unwrap();
    // Transition 1: predicted exactly. Transition 2: two levels off everywhere (error 4), baseline 4.
    assert_eq!(all.transitions, 2);
    assert!((all.mse - 2.0).abs() < 1e-6, "{all:?}");
    assert!((all.mse_no_change - 2.5).abs() < 1e-6, "{all:?}");
    assert!((all.ratio() - 0.8).abs() < 1e-6);
    assert!((all.mean_abs_cm - 0.5).abs() < 1e-6, "{all:?}"); // mean |err| 1 level = 0.5 cm
    assert_eq!(finals.transitions, 1);
    assert!((finals.mse - 4.0).abs() < 1e-6 && (finals.ratio() - 1.0).abs() < 1e-6);
    // After (levels ≥ 1 everywhere) and prediction both cover the whole grid in transition 1; in transition
    // 2 the prediction is `before`, which is 0 on one cell in seven.
    let zeros = (0..CELLS).filter(|c| (c % 1024) % 7 == 0).count();
    let want = (2 * CELLS - zeros) as f64 / (2 * CELLS) as f64;
    assert!((all.iou - want).abs() < 1e-9, "{} vs {want}", all.iou);

    let root = models_root("eval", 1);
    let args = EvalArgs {
        models: root.clone(),
        data: Some(dir.clone()),
        pairs: 0,
        ..EvalArgs::default()
    };
    let v = tuck_cli::emd::eval(&args).unwrap();
    for key in ["mse", "mse_no_change", "ratio", "mean_abs_cm", "iou"] {
        assert!(v[key].is_number(), "{key} missing: {v}");
    }
    assert!((v["ratio"].as_f64().unwrap() - 0.8).abs() < 1e-6);
    assert_eq!(v["voxel"]["ratio"], v["ratio"]);
    assert_eq!(v["transitions"], 2);
    assert_eq!(v["final_transitions"], 1);
    std::fs::remove_dir_all(&dir).unwrap();
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn the_training_seed_is_refused_for_a_generated_held_out_set() {
    if !runtime_or_skip("the_training_seed_is_refused_for_a_generated_held_out_set") {
        return;
    }
    let root = models_root("seed", 4242);
    let args = EvalArgs {
        models: root.clone(),
        seed: 4242,
        ..EvalArgs::default()
    };
    let e = tuck_cli::emd::eval(&args).unwrap_err();
    assert!(e.contains("seed 4242") && e.contains("training"), "{e}");
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn the_dataset_reads_back_what_the_simulator_writes() {
    let dir = std::env::temp_dir().join(format!("tuck-emd-npz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let n = 3;
    let before: Vec<u8> = (0..n * (64 * 64)).map(|k| (k % 31) as u8).collect();
    let after: Vec<u8> = (0..n * (64 * 64)).map(|k| ((k / 7) % 31) as u8).collect();
    let action: Vec<f32> = (0..n * 4).map(|k| k as f32 * 1.5).collect();
    let kind = vec![0u8, 1, 0];
    let g = 64;
    npz::write(
        &dir.join("random_00000.npz"),
        &[
            npz::Array {
                name: "before",
                shape: vec![n, g, g],
                data: npz::Data::U8(&before),
            },
            npz::Array {
                name: "action",
                shape: vec![n, 4],
                data: npz::Data::F32(&action),
            },
            npz::Array {
                name: "after",
                shape: vec![n, g, g],
                data: npz::Data::U8(&after),
            },
            npz::Array {
                name: "kind",
                shape: vec![n],
                data: npz::Data::U8(&kind),
            },
        ],
    )
    .unwrap();
    let d = Dataset::load_dir(&dir).unwrap();
    assert_eq!(d.len(), 3);
    assert_eq!(d.before, before);
    assert_eq!(d.after(2), &after[2 * (64 * 64)..]);
    assert_eq!(d.action[1], [6.0, 7.5, 9.0, 10.5]);
    assert_eq!(d.kind, kind);
    std::fs::remove_dir_all(&dir).unwrap();
}
