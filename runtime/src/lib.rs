//! tuck-runtime: loads RON behaviour trees, checks them against the registered nodes, runs them on bonsai-bt
//! over a backend, and logs every run.
//!
//! - [`tree`]: RON text → validated [`tree::TreeFile`] (what `tuck validate` runs)
//! - [`exec`]: the executor (lowering onto bonsai-bt, ticks, halts, faults)
//! - [`registry`], [`plugin_loader`], [`builtin`]: where nodes, backends and models come from
//! - [`observer`], [`runlog`]: what a run leaves behind
//! - [`run`]: one episode, as `tuck run` does it
//! - [`testing`]: a tree's logic unit-tested on a hand-driven clock

pub mod builtin;
pub mod error;
pub mod exec;
pub mod observer;
pub mod plugin_loader;
pub mod registry;
pub mod run;
pub mod runlog;
pub mod testing;
pub mod tree;

pub use error::{LoadError, PluginError, RunError};
pub use exec::{ExecOptions, Executor, Outcome};
pub use registry::Registry;
