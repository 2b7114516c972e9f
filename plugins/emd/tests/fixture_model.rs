//! `Emd` over the tiny exact fixtures: batching, ordering, chaining and input checks through ONNX Runtime.

mod common;

use common::{pattern, runtime_or_skip, tiny};
use tuck_api::{ForwardModel, Grid, Latent, ModelError, GRID_SIZE};
use tuck_emd::{Emd, Kind};

const CELLS: usize = GRID_SIZE * GRID_SIZE;

/// What the fixtures compute for a plan from `grid`: cell c is grid[c % 1024] + Σ actions / 100.
fn expected(grid: &Grid, plan: &[[f32; 4]]) -> Vec<f32> {
    let shift: f32 = plan.iter().flatten().sum::<f32>() / 100.0;
    (0..CELLS)
        .map(|c| f32::from(grid.levels[c % 1024]) + shift)
        .collect()
}

fn close(a: &[f32], b: &[f32]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-4)
}

#[test]
fn predict_chains_every_step_for_every_plan_in_order() {
    if !runtime_or_skip("predict_chains_every_step_for_every_plan_in_order") {
        return;
    }
    let mut m = Emd::load(&tiny(), Kind::Depth).unwrap();
    let grid = pattern(7);
    let z = m.encode(&grid).unwrap();
    assert_eq!(z.0.len(), 1024);
    assert_eq!(z.0[5], f32::from(grid.levels[5]));
    let plans = vec![
        vec![
            [1.0, 2.0, 3.0, 4.0],
            [10.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 63.0],
        ],
        vec![[63.0, 63.0, 63.0, 63.0], [0.0; 4], [5.5, 0.0, 0.0, 0.0]],
        vec![[0.0; 4]; 3],
    ];
    let out = m.predict(&z, &plans).unwrap();
    assert_eq!(out.len(), 3);
    for (plan, got) in plans.iter().zip(&out) {
        assert!(close(got, &expected(&grid, plan)), "plan {plan:?}");
    }
    // Chaining by hand gives the same as predict.
    let mut l = vec![z.clone()];
    for step in &plans[0] {
        l = m.manipulate(&l, &[*step]).unwrap();
    }
    assert!(close(&m.decode(&l).unwrap()[0], &out[0]));
}

#[test]
fn batched_encoding_keeps_grids_apart() {
    if !runtime_or_skip("batched_encoding_keeps_grids_apart") {
        return;
    }
    let mut m = Emd::load(&tiny(), Kind::Depth).unwrap();
    let (a, b) = (pattern(3), pattern(11));
    let both = m.encode_batch(&[&a, &b]).unwrap();
    assert_eq!(both[0], m.encode(&a).unwrap());
    assert_eq!(both[1], m.encode(&b).unwrap());
    assert_ne!(both[0], both[1]);
    assert!(m.encode_batch(&[]).unwrap().is_empty());
    assert!(m.predict(&both[0], &[]).unwrap().is_empty());
}

#[test]
fn bad_inputs_are_refused_with_what_is_wrong() {
    if !runtime_or_skip("bad_inputs_are_refused_with_what_is_wrong") {
        return;
    }
    let mut m = Emd::load(&tiny(), Kind::Depth).unwrap();
    let small = Grid {
        levels: vec![0; 32 * 32],
    };
    let e = m.encode(&small).unwrap_err();
    assert!(
        matches!(&e, ModelError::Input(s) if s.contains("4096") && s.contains("1024")),
        "{e}"
    );
    let mut high = pattern(1);
    high.levels[64 * 3 + 9] = 40;
    let e = m.encode(&high).unwrap_err().to_string();
    assert!(e.contains("level 40 at row 3, column 9"), "{e}");

    let z = m.encode(&pattern(1)).unwrap();
    let e = m
        .manipulate(std::slice::from_ref(&z), &[[1.0, 2.0, 64.0, 0.0]])
        .unwrap_err()
        .to_string();
    assert!(e.contains("r_x = 64") && e.contains("0..=63"), "{e}");
    let e = m
        .manipulate(std::slice::from_ref(&z), &[[f32::NAN, 0.0, 0.0, 0.0]])
        .unwrap_err()
        .to_string();
    assert!(e.contains("g_x = NaN"), "{e}");
    let e = m
        .manipulate(std::slice::from_ref(&z), &[[0.0, -0.5, 0.0, 0.0]])
        .unwrap_err()
        .to_string();
    assert!(e.contains("g_y = -0.5"), "{e}");
    let e = m
        .manipulate(&[z.clone(), z.clone()], &[[0.0; 4]])
        .unwrap_err()
        .to_string();
    assert!(e.contains("2 latents but 1 actions"), "{e}");
    let e = m.decode(&[Latent(vec![0.0; 10])]).unwrap_err().to_string();
    assert!(e.contains("10 values") && e.contains("1024"), "{e}");
    let e = m
        .predict(&z, &[vec![[0.0; 4]], vec![[0.0; 4], [0.0; 4]]])
        .unwrap_err()
        .to_string();
    assert!(e.contains("same length"), "{e}");
    // The edges of the grid are valid actions.
    assert!(m.manipulate(&[z], &[[0.0, 63.0, 63.0, 0.0]]).is_ok());
}

#[test]
fn voxel_log_probabilities_come_from_their_own_graph() {
    if !runtime_or_skip("voxel_log_probabilities_come_from_their_own_graph") {
        return;
    }
    let mut voxel = Emd::load(&tiny(), Kind::Voxel).unwrap();
    let grid = pattern(5);
    let z = voxel.encode(&grid).unwrap();
    let logp = voxel.decode_logp(std::slice::from_ref(&z)).unwrap();
    assert_eq!(logp[0].len(), 32 * CELLS);
    // Fixture: logp[l, c] = -|l - level(c)|, so the cross-entropy against the encoded grid itself is 0 and
    // against a grid one level off everywhere is 1.
    assert_eq!(tuck_emd::model::cross_entropy(&logp[0], &grid.levels), 0.0);
    let shifted: Vec<u8> = grid
        .levels
        .iter()
        .map(|&l| if l < 31 { l + 1 } else { 30 })
        .collect();
    assert!((tuck_emd::model::cross_entropy(&logp[0], &shifted) - 1.0).abs() < 1e-9);
    let mut depth = Emd::load(&tiny(), Kind::Depth).unwrap();
    assert!(depth.decode_logp(&[z]).is_err());
}

#[test]
fn a_missing_or_mismatched_graph_fails_the_load_by_name() {
    let dir = std::env::temp_dir().join(format!("tuck-emd-missing-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let e = Emd::load(&dir, Kind::Depth).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, ModelError::Load(_)), "{msg}");
    assert!(
        msg.contains("encoder.onnx") && msg.contains("plugins/emd/models"),
        "{msg}"
    );
    if runtime_or_skip("a_missing_or_mismatched_graph_fails_the_load_by_name") {
        // The decoder standing in for the encoder: wrong input name and shape.
        for f in ["manipulate.onnx", "decoder.onnx"] {
            std::fs::copy(tiny().join(f), dir.join(f)).unwrap();
        }
        std::fs::copy(tiny().join("decoder.onnx"), dir.join("encoder.onnx")).unwrap();
        let msg = Emd::load(&dir, Kind::Depth).unwrap_err().to_string();
        assert!(
            msg.contains("encoder.onnx") && msg.contains("grid"),
            "{msg}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
