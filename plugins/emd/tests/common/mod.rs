//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

use tuck_api::{Grid, GRID_SIZE};

/// The tiny exact-arithmetic stand-ins made by `fixtures/make_fixtures.py`.
pub fn tiny() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures/tiny")
}

/// See [`tuck_onnx::runtime_or_skip`]; a library that is there but fails to load fails the test.
pub fn runtime_or_skip(test: &str) -> bool {
    tuck_onnx::runtime_or_skip(test).unwrap_or_else(|e| panic!("{e}"))
}

/// A grid whose level at cell k is `(k * step) % 32`.
pub fn pattern(step: usize) -> Grid {
    Grid {
        levels: (0..GRID_SIZE * GRID_SIZE)
            .map(|k| ((k * step) % 32) as u8)
            .collect(),
    }
}
