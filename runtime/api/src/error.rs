//! Errors per layer. Each says what went wrong in words a tree author or plugin author can act on.

use thiserror::Error;

/// A node failed at construction or tick time; the executor adds the node's path before recording it.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum NodeError {
    /// A parameter is missing or has the wrong type (caught at load time when the manifest is honest).
    #[error("{0}")]
    Param(String),
    /// A port could not be read or written: unset key, wrong type, unknown port.
    #[error("{0}")]
    Port(String),
    /// The data the node got makes its job impossible (empty mask, grid of the wrong size, …).
    #[error("{0}")]
    Data(String),
    /// The backend refused or failed.
    #[error("backend: {0}")]
    Backend(#[from] BackendError),
    /// A forward model refused or failed.
    #[error("model: {0}")]
    Model(#[from] ModelError),
    /// The node's code panicked; the guard compiled into its plugin caught it.
    #[error("panicked: {0}")]
    Panic(String),
    /// The node broke its own contract (e.g. returned `Running` without an `on_running`).
    #[error("{0}")]
    Logic(String),
}

/// The world could not be observed or acted on.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum BackendError {
    /// The link to the robot (or its twin) is down; the arm has been told to stop where possible.
    #[error("link down: {0}")]
    LinkDown(String),
    /// A reply or frame did not arrive in time.
    #[error("timed out: {0}")]
    Timeout(String),
    /// No node answers for a part of the robot (e.g. no arm is connected).
    #[error("unavailable: {0}")]
    Unavailable(String),
    /// The request itself is invalid (outside the workspace, unknown scenario, …).
    #[error("rejected: {0}")]
    Rejected(String),
    /// The backend's code panicked; the guard caught it.
    #[error("panicked: {0}")]
    Panic(String),
    #[error("{0}")]
    Other(String),
}

/// A forward model could not encode or predict.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum ModelError {
    /// The model file is missing or unreadable; the message names the path and how to get one.
    #[error("{0}")]
    Load(String),
    /// The input has the wrong shape or range.
    #[error("invalid input: {0}")]
    Input(String),
    #[error("inference failed: {0}")]
    Inference(String),
    #[error("panicked: {0}")]
    Panic(String),
}

/// A plugin could not register.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum RegisterError {
    #[error("{kind} `{name}` is registered twice by this plugin")]
    Duplicate { kind: &'static str, name: String },
    #[error("manifest of `{name}` is invalid: {reason}")]
    InvalidManifest { name: String, reason: String },
    #[error("register() panicked: {0}")]
    Panic(String),
}
