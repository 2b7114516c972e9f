//! Any bytes given to the tree loader yield a tree or a positioned error, never a panic or a hang.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use std::sync::OnceLock;
use tuck_runtime::{tree, Registry};

fuzz_target!(|data: &[u8]| {
    static REGISTRY: OnceLock<Registry> = OnceLock::new();
    let registry = REGISTRY.get_or_init(tuck_cli::builtins::registry);
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(raw) = tree::parse_header(text, Path::new("fuzz.ron")) {
            let _ = tree::validate(&raw, registry);
        }
    }
});
