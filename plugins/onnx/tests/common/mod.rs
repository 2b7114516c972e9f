//! Helpers shared by the integration tests.

use std::path::PathBuf;

pub fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(name)
}

/// See [`tuck_onnx::runtime_or_skip`]; a library that is there but fails to load fails the test.
pub fn runtime_or_skip(test: &str) -> bool {
    tuck_onnx::runtime_or_skip(test).unwrap_or_else(|e| panic!("{e}"))
}
