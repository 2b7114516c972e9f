//! The executor: a validated [`TreeFile`] lowered onto bonsai-bt (`lower.rs`), ticked, with halts and faults
//! on top.
//!
//! Lowering. Sequence, Fallback, Inverter, ForceSuccess and ForceFailure become bonsai's own `Sequence`,
//! `Select`, `Invert`, `AlwaysSucceed` and `Invert(AlwaysSucceed)`: those never abandon a running child, so
//! bonsai can run them; markers around each tell observers when it starts and how it ends. Every leaf is a
//! `Behavior::Action`. Control nodes that do abandon running children — ReactiveSequence, ReactiveFallback,
//! Parallel, Retry, Repeat, Timeout, While, the branching nodes, TryCatch and a node's pre-conditions — are
//! actions too, each owning one bonsai `BT` per child, so the executor knows exactly which child it stops
//! ticking and halts it at that moment. A SubTree is inlined with its own blackboard scope.
//!
//! Halts. A node that returned `Running` and is no longer ticked gets `on_halted`:
//! - when an engine-run control node abandons a child (a reactive parent re-evaluated, a parallel finished,
//!   a timeout expired), within the same tick and before that parent ticks any other child;
//! - when the tree finishes, is stopped (Ctrl-C, tick budget) or aborts, after the last tick.
//!
//! Order: the running nodes of the abandoned subtree, innermost first (reverse of tree order), so a child
//! stops before the node that started it. Limits: a halted node is not ticked again in the same tick; an
//! error from `on_halted` is recorded as a fault and the remaining halts still happen. A TryCatch with
//! `catch_on_halt` gives its catch one tick when its parent halts it, never when the run is stopped: a
//! stopping robot must not start a clean-up motion.
//!
//! Ticks do bounded work: Retry, Repeat and While finish at most one pass of their child per tick.
//!
//! Faults. A hook's error (a caught panic included) is recorded with the node's path and the node fails; under
//! `on_error: "abort_tree"`, or when the backend reports its link down, the run stops instead: no further node
//! is ticked, running nodes are halted and the backend is told to stop.

pub mod clock;
mod context;
mod control;
mod lower;

use crate::error::LoadError;
use crate::observer::{NodeState, Observer};
use crate::registry::Registry;
use crate::tree::syntax::Pos;
use crate::tree::{Control, ErrorPolicy, TreeFile};
use bonsai_bt::{Event, UpdateArgs, BT};
use clock::{Clock, WallClock};
pub use context::Blackboard;
use context::{Bindings, EntryId, LeafCtx, Resolved, World};
use lower::{Lowering, Scope};
use std::collections::BTreeMap;
use std::path::Path;
use tuck_api::{Backend, BackendError, Node, NodeError, NodeKind, Status, Value};

/// Index of a node in the executor's table (tree order: a node's descendants follow it).
pub type NodeId = usize;

/// What a bonsai action asks of the executor.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Act {
    /// Tick a leaf or an engine-run control node.
    Tick(NodeId),
    /// A bonsai-run composite starts (always succeeds).
    Enter(NodeId),
    /// A bonsai-run composite ends, successfully or not (returns that status).
    Exit(NodeId, bool),
}

/// What the executor is given besides the tree.
pub struct ExecOptions {
    pub backend: Option<Box<dyn Backend>>,
    pub clock: Box<dyn Clock>,
    pub observers: Vec<Box<dyn Observer>>,
}

impl Default for ExecOptions {
    fn default() -> Self {
        ExecOptions {
            backend: None,
            clock: Box::new(WallClock::new()),
            observers: Vec::new(),
        }
    }
}

/// A recorded node error.
#[derive(Clone, Debug, PartialEq)]
pub struct Fault {
    pub t: f64,
    pub path: String,
    pub message: String,
}

/// How a run stands after a tick.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    Running,
    Success,
    Failure,
    /// The run stopped without a verdict: an abort, a dead link or silent robot, a signal, a spent tick budget.
    Error(String),
}

struct Slot {
    path: String,
    /// One past this node's last descendant.
    end: NodeId,
    running: bool,
    kind: SlotKind,
}

enum SlotKind {
    Leaf {
        node: Box<dyn Node>,
        bindings: Bindings,
    },
    Control(ControlSlot),
    /// Sequence, Fallback or a decorator run by bonsai, seen through its markers.
    Composite,
}

struct ControlSlot {
    control: Control,
    children: Vec<Child>,
    state: control::State,
    /// A Guard's pre-condition entries, one per pre-condition; empty otherwise.
    guards: Vec<Resolved>,
}

struct Child {
    bt: Option<BT<Act, ()>>,
    start: NodeId,
    end: NodeId,
}

pub struct Executor<'r> {
    slots: Vec<Slot>,
    root: Option<BT<Act, ()>>,
    world: World<'r>,
    policy: ErrorPolicy,
    ticks: u64,
    abort: Option<String>,
    /// The run is being stopped: halts start no clean-up.
    stopping: bool,
    outcome: Outcome,
    faults: Vec<Fault>,
}

impl<'r> Executor<'r> {
    /// Builds every node of `tree` (a factory error fails the build at the node's position).
    pub fn new(
        tree: &TreeFile,
        registry: &'r Registry,
        options: ExecOptions,
    ) -> Result<Self, LoadError> {
        let mut lowering = Lowering {
            tree,
            registry,
            slots: Vec::new(),
            blackboard: Blackboard::default(),
            instances: BTreeMap::new(),
            uses: Vec::new(),
        };
        let main_scope = Scope {
            prefix: String::new(),
            remap: BTreeMap::new(),
        };
        let root_spec = tree.trees.get(&tree.main).ok_or_else(|| LoadError {
            file: tree.path.clone(),
            pos: Pos::default(),
            message: format!("main tree \"{}\" is not defined", tree.main),
        })?;
        let behavior = lowering.lower(root_spec, &tree.main, &main_scope)?;
        let Lowering {
            slots,
            mut blackboard,
            uses,
            ..
        } = lowering;
        let initial: Vec<(EntryId, Value)> = tree
            .blackboard
            .iter()
            .map(|(k, v)| (blackboard.intern(k.clone()), v.clone()))
            .collect();
        let mut world = World {
            blackboard,
            backend: options.backend,
            registry,
            models: BTreeMap::new(),
            planners: BTreeMap::new(),
            clock: options.clock,
            observers: options.observers,
        };
        for (pos, node, kind, name) in &uses {
            world.prepare(*kind, name).map_err(|message| LoadError {
                file: pos
                    .file
                    .map_or_else(|| tree.path.clone(), Path::to_path_buf),
                pos: *pos,
                message: format!("cannot build {node}: {message}"),
            })?;
        }
        for (id, value) in initial {
            world.set(id, value);
        }
        Ok(Executor {
            slots,
            root: Some(BT::new(behavior, ())),
            world,
            policy: tree.on_error,
            ticks: 0,
            abort: None,
            stopping: false,
            outcome: Outcome::Running,
            faults: Vec::new(),
        })
    }

    /// Ticks the tree once; after the run ended, returns its outcome again without ticking.
    pub fn tick(&mut self) -> Outcome {
        if self.outcome != Outcome::Running {
            return self.outcome.clone();
        }
        self.ticks += 1;
        let status = match self.root.take() {
            Some(mut bt) => {
                let status = self.tick_bt(&mut bt);
                self.root = Some(bt);
                status
            }
            None => Status::Failure,
        };
        let t = self.world.now();
        let ticks = self.ticks;
        for o in &mut self.world.observers {
            o.on_tick(t, ticks, status);
        }
        if let Some(reason) = self.abort.clone() {
            self.stop(&reason);
        } else if status != Status::Running {
            // Nothing should still run here (only engine-run nodes abandon children, and they halt them);
            // the sweep makes sure.
            self.halt_range(0, self.slots.len());
            self.outcome = if status == Status::Success {
                Outcome::Success
            } else {
                Outcome::Failure
            };
        }
        self.outcome.clone()
    }

    /// Stops the run: halts every running node, then tells the backend to stop.
    pub fn stop(&mut self, reason: &str) {
        if matches!(self.outcome, Outcome::Running) {
            self.stopping = true;
            self.halt_range(0, self.slots.len());
            if let Some(backend) = self.world.backend.as_deref_mut() {
                if let Err(e) = backend.stop() {
                    let message = format!("stopping the backend failed: {e}");
                    self.record_fault("", &message);
                }
            }
            self.outcome = Outcome::Error(reason.to_string());
        }
    }

    /// The backend's end-of-episode figures as JSON (empty without a backend).
    pub fn backend_report(&mut self) -> serde_json::Map<String, serde_json::Value> {
        let Some(backend) = self.world.backend.as_deref_mut() else {
            return Default::default();
        };
        backend
            .episode_report()
            .into_iter()
            .map(|(k, v)| (k, plain_json(&v)))
            .collect()
    }

    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    pub fn faults(&self) -> &[Fault] {
        &self.faults
    }

    pub fn outcome(&self) -> &Outcome {
        &self.outcome
    }

    /// The blackboard; entries are named by scope (`key` in the main tree, `id#n/key` in subtrees).
    /// Paths of the leaves that read the simulator's ground truth (declared by the node or by a model it
    /// names), in tree order.
    pub fn ground_truth_nodes(&self) -> Vec<String> {
        self.slots
            .iter()
            .filter(|s| matches!(&s.kind, SlotKind::Leaf { bindings, .. } if bindings.reads_ground_truth))
            .map(|s| s.path.clone())
            .collect()
    }

    pub fn blackboard(&self) -> &Blackboard {
        &self.world.blackboard
    }

    /// The run's clock, seconds: the time its observers see.
    pub fn now(&self) -> f64 {
        self.world.now()
    }

    /// Paths of every node the executor runs itself (leaves and engine-run control nodes), in tree order.
    pub fn node_paths(&self) -> Vec<&str> {
        self.slots
            .iter()
            .filter(|s| Self::observed(s))
            .map(|s| s.path.as_str())
            .collect()
    }

    /// Every slot but a Guard (its checks are attributes of the node it wraps, which has its path).
    fn observed(slot: &Slot) -> bool {
        !matches!(
            &slot.kind,
            SlotKind::Control(ControlSlot {
                control: Control::Guard(_),
                ..
            })
        )
    }

    fn tick_bt(&mut self, bt: &mut BT<Act, ()>) -> Status {
        if bt.is_finished() {
            bt.reset_bt();
        }
        let event: Event = UpdateArgs { dt: 0.0 }.into();
        let result = bt.tick(&event, &mut |args, _| {
            let status = match *args.action {
                Act::Tick(id) => self.tick_slot(id),
                Act::Enter(id) => self.enter(id),
                Act::Exit(id, ok) => self.exit(id, ok),
            };
            (to_bonsai(status), 0.0)
        });
        match result {
            Some((bonsai_bt::Status::Success, _)) => Status::Success,
            Some((bonsai_bt::Status::Running, _)) => Status::Running,
            _ => Status::Failure,
        }
    }

    /// A bonsai-run composite starts.
    fn enter(&mut self, id: NodeId) -> Status {
        if self.abort.is_some() {
            return Status::Failure;
        }
        self.slots[id].running = true;
        self.notify(id, NodeState::Idle, NodeState::Running);
        Status::Success
    }

    /// A bonsai-run composite ends (no transition if it never started: an abort failed it on entry).
    fn exit(&mut self, id: NodeId, ok: bool) -> Status {
        let status = if ok { Status::Success } else { Status::Failure };
        if std::mem::take(&mut self.slots[id].running) {
            self.notify(id, NodeState::Running, status.into());
        }
        status
    }

    fn tick_slot(&mut self, id: NodeId) -> Status {
        if self.abort.is_some() {
            return Status::Failure;
        }
        let was_running = self.slots[id].running;
        let is_control = matches!(self.slots[id].kind, SlotKind::Control(_));
        let observed = Self::observed(&self.slots[id]);
        if is_control && !was_running && observed {
            // A control node starts before its children do; log it in that order.
            self.notify(id, NodeState::Idle, NodeState::Running);
        }
        let result = if is_control {
            self.tick_control(id, was_running)
        } else {
            let hook = |node: &mut dyn Node, ctx: &mut LeafCtx| {
                if was_running {
                    node.on_running(ctx)
                } else {
                    node.on_start(ctx)
                }
            };
            let result = call_leaf(&mut self.slots[id], &mut self.world, hook)
                .unwrap_or_else(|| Err(NodeError::Logic("not a leaf".into())));
            match (result, &self.slots[id].kind) {
                (Ok(Status::Running), SlotKind::Leaf { bindings, .. })
                    if bindings.manifest.kind == NodeKind::Condition =>
                {
                    Err(NodeError::Logic(
                        "a condition returned Running; conditions answer at once".into(),
                    ))
                }
                (result, _) => result,
            }
        };
        let status = match result {
            Ok(status) => status,
            Err(error) => {
                let path = self.slots[id].path.clone();
                self.record_fault(&path, &error.to_string());
                // A dead link, or a robot that stopped answering within its timeout (a frozen process keeps
                // its link up): nothing the tree tries next can work, so the run stops as an error.
                let backend_dead = matches!(
                    error,
                    NodeError::Backend(BackendError::LinkDown(_) | BackendError::Timeout(_))
                );
                if self.policy == ErrorPolicy::AbortTree || backend_dead {
                    self.abort = Some(format!("{path}: {error}"));
                }
                Status::Failure
            }
        };
        self.slots[id].running = status == Status::Running;
        if observed && (status != Status::Running || !(was_running || is_control)) {
            let from = if was_running || is_control {
                NodeState::Running
            } else {
                NodeState::Idle
            };
            self.notify(id, from, status.into());
        }
        status
    }

    /// Halts every running node in `start..end`, innermost first.
    fn halt_range(&mut self, start: NodeId, end: NodeId) {
        for id in (start..end.min(self.slots.len())).rev() {
            if !self.slots[id].running {
                continue;
            }
            if !self.stopping && self.catches_on_halt(id) {
                self.catch_on_halt(id);
            }
            self.slots[id].running = false;
            let observed = Self::observed(&self.slots[id]);
            let slot = &mut self.slots[id];
            let error = match &mut slot.kind {
                SlotKind::Control(c) => {
                    c.reset();
                    None
                }
                SlotKind::Composite => None,
                SlotKind::Leaf { .. } => {
                    call_leaf(slot, &mut self.world, |node, ctx| node.on_halted(ctx).err())
                        .flatten()
                }
            };
            if let Some(e) = error {
                let path = self.slots[id].path.clone();
                self.record_fault(&path, &format!("on_halted: {e}"));
            }
            if observed {
                self.notify(id, NodeState::Running, NodeState::Halted);
            }
        }
    }

    fn notify(&mut self, id: NodeId, from: NodeState, to: NodeState) {
        let t = self.world.now();
        let path = &self.slots[id].path;
        for o in &mut self.world.observers {
            o.on_transition(t, path, from, to);
        }
    }

    fn record_fault(&mut self, path: &str, message: &str) {
        let t = self.world.now();
        for o in &mut self.world.observers {
            o.on_fault(t, path, message);
        }
        self.faults.push(Fault {
            t,
            path: path.to_string(),
            message: message.to_string(),
        });
    }
}

impl ControlSlot {
    fn reset(&mut self) {
        for child in &mut self.children {
            if let Some(bt) = child.bt.as_mut() {
                bt.reset_bt();
            }
        }
        self.state = control::State::Idle;
    }
}

/// Runs `hook` on a leaf's node with a context over its bindings; `None` for a control node.
fn call_leaf<R>(
    slot: &mut Slot,
    world: &mut World,
    hook: impl FnOnce(&mut dyn Node, &mut LeafCtx) -> R,
) -> Option<R> {
    let Slot {
        kind: SlotKind::Leaf { node, bindings },
        path,
        ..
    } = slot
    else {
        return None;
    };
    let mut ctx = LeafCtx {
        world,
        bindings,
        path,
    };
    Some(hook(node.as_mut(), &mut ctx))
}

/// A value as plain JSON: numbers, strings, bools, lists and maps as themselves; anything else tagged.
fn plain_json(v: &Value) -> serde_json::Value {
    match v {
        Value::Bool(b) => serde_json::json!(b),
        Value::Int(i) => serde_json::json!(i),
        Value::Float(x) => serde_json::json!(x),
        Value::Text(s) => serde_json::json!(s),
        Value::List(items) => serde_json::Value::Array(items.iter().map(plain_json).collect()),
        Value::Map(m) => {
            serde_json::Value::Object(m.iter().map(|(k, v)| (k.clone(), plain_json(v))).collect())
        }
        other => serde_json::to_value(other).unwrap_or(serde_json::Value::Null),
    }
}

fn to_bonsai(s: Status) -> bonsai_bt::Status {
    match s {
        Status::Running => bonsai_bt::Status::Running,
        Status::Success => bonsai_bt::Status::Success,
        Status::Failure => bonsai_bt::Status::Failure,
    }
}
