//! Helpers shared by the integration tests.

use std::io::Write;
use std::path::PathBuf;

use tuck_onnx::OnnxError;

pub fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(name)
}

/// True when ONNX Runtime is usable. When the library is simply absent, prints why the calling
/// test is skipped and returns false, so `cargo test` passes on a machine that never fetched it.
/// A library that is there but fails to load is a real failure.
pub fn runtime_or_skip(test: &str) -> bool {
    match tuck_onnx::environment() {
        Ok(_) => true,
        Err(e @ OnnxError::RuntimeMissing { .. }) => {
            // Straight to stderr, bypassing the harness's capture of eprintln!, so the note
            // shows in a normal `cargo test` run.
            let _ = writeln!(std::io::stderr(), "note: skipping {test}: {e}");
            false
        }
        Err(e) => panic!("{e}"),
    }
}
