//! `tuck emd eval|bench` before the CLI wires them:
//!
//!     cargo run --release -p tuck-emd --example emd -- eval [--models DIR] [--data DIR] [--seed N] [--pairs N]
//!     cargo run --release -p tuck-emd --example emd -- bench [--models DIR] [--kind depth|voxel] [--steps N]
//!
//! Progress goes to stderr; the last line of stdout is the JSON result.

use std::path::PathBuf;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let value = |flag: &str| -> Option<String> {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1).cloned())
    };
    let number = |flag: &str| -> Option<u64> {
        value(flag).map(|v| {
            v.parse()
                .unwrap_or_else(|_| panic!("{flag} takes a number"))
        })
    };
    let result = match args.first().map(String::as_str) {
        Some("eval") => {
            let mut a = tuck_emd::EvalArgs::default();
            if let Some(m) = value("--models") {
                a.models = PathBuf::from(m);
            }
            a.data = value("--data").map(PathBuf::from);
            a.seed = number("--seed").unwrap_or(a.seed);
            a.pairs = number("--pairs").map_or(a.pairs, |n| n as usize);
            a.random = number("--random").map_or(a.random, |n| n as usize);
            a.final_covering = number("--final").map_or(a.final_covering, |n| n as usize);
            tuck_emd::eval(&a)
        }
        Some("bench") => {
            let mut a = tuck_emd::BenchArgs::default();
            if let Some(m) = value("--models") {
                a.models = PathBuf::from(m);
            }
            if value("--kind").as_deref() == Some("voxel") {
                a.kind = tuck_emd::Kind::Voxel;
            }
            a.steps = number("--steps").map_or(a.steps, |n| n as usize);
            a.batches = number("--batches").map_or(a.batches, |n| n as usize);
            tuck_emd::bench(&a)
        }
        _ => Err("usage: emd eval|bench [options] (see the example's source)".into()),
    };
    match result {
        Ok(v) => println!("{v}"),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
}
