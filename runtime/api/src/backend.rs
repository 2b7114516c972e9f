//! The world a tree acts on: the simulator in process, or a robot over zenoh. Only backends touch the world.

use crate::error::BackendError;
use crate::value::{Camera, DepthImage, Manipulation, RgbImage, Value, Workspace};
use std::collections::BTreeMap;

/// One RGB-D observation.
#[derive(Clone, Debug, PartialEq)]
pub struct Observation {
    pub rgb: RgbImage,
    pub depth: DepthImage,
    pub camera: Camera,
    /// The bed workspace the grid and grid-coordinate manipulations refer to.
    pub workspace: Workspace,
    /// Backend time of the frame, seconds.
    pub stamp_s: f64,
    /// Ground truth, only from backends that have it (the simulator); empty otherwise.
    pub ground_truth: BTreeMap<String, Value>,
}

/// Progress of the manipulation last started.
#[derive(Clone, Debug, PartialEq)]
pub enum Motion {
    /// No manipulation was started, or the last one was stopped.
    Idle,
    Moving {
        progress: f32,
    },
    Done,
    /// The manipulation ended without doing its job (e.g. nothing to grasp); the world is as the backend left it.
    Failed(String),
}

/// What a backend is created from (the `tuck run` flags and the backend's own settings).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BackendOptions {
    pub scenario: Option<String>,
    pub seed: u64,
    pub settings: BTreeMap<String, String>,
}

/// A robot, real or simulated.
///
/// ```
/// use tuck_api::{Backend, BackendError, Manipulation, Motion, Observation};
/// struct Blind;
/// impl Backend for Blind {
///     fn name(&self) -> &str { "blind" }
///     fn observe(&mut self) -> Result<Observation, BackendError> {
///         Err(BackendError::Unavailable("no camera".into()))
///     }
///     fn start(&mut self, _: &Manipulation) -> Result<(), BackendError> {
///         Err(BackendError::Unavailable("no arm".into()))
///     }
///     fn poll(&mut self) -> Result<Motion, BackendError> { Ok(Motion::Idle) }
///     fn stop(&mut self) -> Result<(), BackendError> { Ok(()) }
/// }
/// ```
pub trait Backend: Send {
    fn name(&self) -> &str;
    /// The latest observation taken after every manipulation that has finished.
    fn observe(&mut self) -> Result<Observation, BackendError>;
    /// Starts a manipulation; progress is read with `poll`. Starting while one is moving is an error.
    fn start(&mut self, manipulation: &Manipulation) -> Result<(), BackendError>;
    fn poll(&mut self) -> Result<Motion, BackendError>;
    /// Stops the arm now (halt, Ctrl-C, abort). Must be safe to call at any time, repeatedly.
    fn stop(&mut self) -> Result<(), BackendError>;

    /// A backend that can simulate itself offers its own forward model (the planners' oracle): each call a
    /// fresh one, starting from the world as it is now. Real robots have none.
    fn forward_model(&mut self) -> Option<Box<dyn crate::model::ForwardModel>> {
        None
    }

    /// Figures for the end of an episode (the simulator's score, coverage, …); empty by default.
    fn episode_report(&mut self) -> BTreeMap<String, Value> {
        BTreeMap::new()
    }
}
