//! The EM*D tests' helpers: tuck-emd's tiny exact fixtures and the ONNX Runtime check.
#![allow(dead_code)]

use std::path::PathBuf;

/// The tiny exact-arithmetic stand-ins made by `plugins/emd/fixtures/make_fixtures.py`.
pub fn tiny() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../plugins/emd/fixtures/tiny")
}

/// See [`tuck_onnx::runtime_or_skip`]; a library that is there but fails to load fails the test.
pub fn runtime_or_skip(test: &str) -> bool {
    tuck_onnx::runtime_or_skip(test).unwrap_or_else(|e| panic!("{e}"))
}
