//! The node contract: a lifecycle of three hooks, called by the executor, reading and writing through a
//! [`Context`] the runtime provides.

use crate::backend::Backend;
use crate::error::NodeError;
use crate::manifest::{Manifest, Params, Refers};
use crate::model::ForwardModel;
use crate::perception::Models;
use crate::planner::{SpreadingPlan, SpreadingProblem};
use crate::value::{FromValue, Value};

/// What a tick of a node reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Status {
    Running,
    Success,
    Failure,
}

/// A hook's result: a status, or an error the executor records as a fault (and treats as `Failure`, or
/// aborts the tree, as the tree's `on_error` policy says).
pub type NodeResult = Result<Status, NodeError>;

/// What a node sees of the running tree: its ports, the backend, forward models, the clock, the run log.
///
/// Implemented by the runtime; plugins only call it. Typed helpers live on `dyn Context`:
///
/// ```
/// use tuck_api::{Context, NodeError};
/// fn double(ctx: &mut dyn Context) -> Result<(), NodeError> {
///     let x: f64 = ctx.input("x")?;
///     ctx.output("y", x * 2.0)
/// }
/// ```
pub trait Context {
    /// The value connected to an input port: its literal, or its blackboard entry. `Ok(None)` when the port
    /// is optional and unconnected, or its key has not been written yet.
    fn read(&self, port: &str) -> Result<Option<&Value>, NodeError>;
    /// Writes an output port to the blackboard key it is connected to; a no-op when unconnected.
    fn write(&mut self, port: &str, value: Value) -> Result<(), NodeError>;
    /// The world: an error when the run has no backend.
    fn backend(&mut self) -> Result<&mut dyn Backend, NodeError>;
    /// A registered forward model, created on first use and shared by the whole run.
    fn forward_model(&mut self, name: &str) -> Result<&mut dyn ForwardModel, NodeError>;
    /// Seconds since the run began, on the executor's clock (a manual clock in tests).
    fn now_s(&self) -> f64;
    /// This node's path in the tree, e.g. `main/Sequence/Observe[0]`.
    fn path(&self) -> &str;
    /// The blackboard key an input port is connected to (`None`: a literal, unconnected, or a context
    /// without a blackboard), for messages that must name what the tree wrote.
    fn input_key(&self, port: &str) -> Option<String> {
        let _ = port;
        None
    }
    /// A line for the run log, attributed to this node.
    fn log(&mut self, message: &str);
    /// Runs the registered planner `planner` (created on first use, kept for the run) on `problem` with the
    /// forward model `model` — a registered one, or `"backend"` for the backend's own (the simulator's
    /// oracle). Contexts without planners (test doubles) refuse.
    fn plan_spreading(
        &mut self,
        planner: &str,
        model: &str,
        problem: &SpreadingProblem,
    ) -> Result<SpreadingPlan, NodeError> {
        let _ = (model, problem);
        Err(NodeError::Data(format!(
            "this context runs no planners (asked for `{planner}`)"
        )))
    }
}

impl dyn Context + '_ {
    /// A required typed input; an unset key or a wrong type is a `NodeError::Port` naming the port.
    pub fn input<T: FromValue>(&self, port: &str) -> Result<T, NodeError> {
        self.optional_input(port)?.ok_or_else(|| {
            NodeError::Port(match self.input_key(port) {
                Some(key) => format!("input `{port}` (key `{{{key}}}`) has no value yet"),
                None => format!("input `{port}` has no value yet"),
            })
        })
    }

    /// A typed input that may be absent.
    pub fn optional_input<T: FromValue>(&self, port: &str) -> Result<Option<T>, NodeError> {
        match self.read(port)? {
            None => Ok(None),
            Some(value) => T::from_value(value.clone()).map(Some).ok_or_else(|| {
                NodeError::Port(format!(
                    "input `{port}` must be {}, found {}",
                    T::TY,
                    value.ty()
                ))
            }),
        }
    }

    /// Writes an output port.
    pub fn output(&mut self, port: &str, value: impl Into<Value>) -> Result<(), NodeError> {
        self.write(port, value.into())
    }
}

/// A behaviour-tree leaf. Hooks are called by the executor only:
///
/// - `on_start`: the first tick after the node was idle. One-shot nodes finish here.
/// - `on_running`: every later tick while the last hook returned `Running`.
/// - `on_halted`: the node was `Running` and its parent stopped ticking it (a reactive parent re-evaluated,
///   a timeout, a parallel finished, the tree finished or was stopped). It must stop what `on_start` began.
///   After it the node is idle again and the next tick calls `on_start`.
///
/// ```
/// use tuck_api::{Context, Node, NodeResult, Status};
/// struct Blink { ticks: u32 }
/// impl Node for Blink {
///     fn on_start(&mut self, _: &mut dyn Context) -> NodeResult { self.ticks = 0; Ok(Status::Running) }
///     fn on_running(&mut self, _: &mut dyn Context) -> NodeResult {
///         self.ticks += 1;
///         Ok(if self.ticks == 3 { Status::Success } else { Status::Running })
///     }
/// }
/// ```
pub trait Node: Send {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult;

    fn on_running(&mut self, _ctx: &mut dyn Context) -> NodeResult {
        Err(NodeError::Logic(
            "returned Running from on_start but implements no on_running".into(),
        ))
    }

    fn on_halted(&mut self, _ctx: &mut dyn Context) -> Result<(), NodeError> {
        Ok(())
    }

    /// The planners and forward models this node will call through its [`Context`], by name. The executor
    /// builds each before the first tick, so a missing model file or a broken ONNX Runtime stops the run
    /// before the robot moves instead of failing a node mid-task. `backend` (the backend's own model)
    /// counts as a forward model.
    fn uses(&self) -> Vec<(Refers, String)> {
        Vec::new()
    }
}

/// A node type the registry can describe without an instance and build from parameters.
pub trait NodeType: Node + Sized + 'static {
    fn manifest() -> Manifest;
    /// Builds an instance; `params` holds every parameter of the manifest, defaults filled in and checked.
    fn create(params: &Params) -> Result<Self, NodeError>;

    /// Builds an instance that may use registered perception models (pose models, segmenters): the
    /// runtime calls this one, with its registry. Node types that use none keep the default.
    fn create_with(params: &Params, models: &dyn Models) -> Result<Self, NodeError> {
        let _ = models;
        Self::create(params)
    }
}
