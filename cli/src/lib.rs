//! tuck-cli: the `tuck` application — every built-in plugin registered over the runtime, and the commands
//! (`run`, `eval`, `perceive`, `plan`, `replay`, `monitor`, `sim`, `emd`) in the binary.
//!
//! The runtime links no plugin; this crate is where the product is assembled. Tests and tools that want
//! the product's nodes, backends and models take [`builtins::registry`].

pub mod builtins;
pub mod emd;
pub mod monitor;
