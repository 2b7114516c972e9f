//! tuck-api: the contract between tuck's runtime, its plugins and its backends.
//!
//! Kept tiny on purpose (serde and thiserror only): every plugin compiles it, and its types cross dynamic
//! library boundaries, go into run logs and over the wire.

pub mod backend;
pub mod error;
pub mod manifest;
pub mod model;
pub mod node;
pub mod perception;
pub mod planner;
pub mod plugin;
pub mod shared_library;
pub mod value;

pub use backend::{Backend, BackendOptions, Motion, Observation};
pub use error::{BackendError, ModelError, NodeError, RegisterError};
pub use manifest::{Manifest, NodeKind, ParamSpec, Params, PortSpec, Refers, TruthUse};
pub use model::{ForwardModel, GridAction, Latent, LevelMap};
pub use node::{Context, Node, NodeResult, NodeType, Status};
pub use perception::{Frame, Models, PoseModel, Prompt, SegmentFailure, SegmentModel};
pub use planner::{CoverPart, Planner, SpreadingPlan, SpreadingProblem};
pub use plugin::{PluginHeader, Registrar};
pub use value::*;

/// The plugin guides' examples are compiled and run as doctests, so the documented way to write a plugin
/// cannot rot (the planner guide's, which needs tuck-planning, is tuck-planning's).
#[cfg(doctest)]
#[doc = include_str!("../../../docs/guides/plugins.md")]
pub struct PluginGuideDoctests;

#[cfg(doctest)]
#[doc = include_str!("../../../docs/guides/perception-plugin.md")]
pub struct PerceptionGuideDoctests;
