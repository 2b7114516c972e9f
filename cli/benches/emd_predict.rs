//! `cargo bench -p tuck-emd`: batch-64 predictions per second from one encoded state, for both committed
//! models (needs ONNX Runtime: `python3 scripts/fetch_onnxruntime.py`).

fn main() {
    if !tuck_onnx::runtime_or_skip("the tuck-emd bench").unwrap_or_else(|e| panic!("{e}")) {
        return;
    }
    for kind in [tuck_emd::Kind::Depth, tuck_emd::Kind::Voxel] {
        for steps in [1, 3] {
            let args = tuck_cli::emd::BenchArgs {
                kind,
                steps,
                ..Default::default()
            };
            match tuck_cli::emd::bench(&args) {
                Ok(v) => println!("{v}"),
                Err(e) => panic!("{e}"),
            }
        }
    }
}
