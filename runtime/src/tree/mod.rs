//! Tree files: RON text → a validated [`TreeFile`] of plain data. Nothing here runs a node; `tuck validate`
//! uses only this half.

mod args;
mod checks;
mod include;
mod load;
pub mod overrides;
pub mod syntax;
mod text;
mod truth;
mod validate;

pub use load::{load, load_with, parse_header, read_header, RawTree};
pub use overrides::Override;
pub use text::MAX_TREE_BYTES;
pub use truth::ground_truth_nodes;
pub use validate::validate;

use std::collections::BTreeMap;
use std::path::PathBuf;
use syntax::Pos;
use tuck_api::{Params, Value};

/// Names the tree format reserves for control nodes; no plugin may register them.
pub const CONTROL_NODES: &[&str] = &[
    "Sequence",
    "Fallback",
    "ReactiveSequence",
    "ReactiveFallback",
    "SequenceWithMemory",
    "Parallel",
    "Inverter",
    "ForceSuccess",
    "ForceFailure",
    "IfThenElse",
    "WhileDoElse",
    "TryCatch",
    "Retry",
    "RetryUntilSuccess",
    "Repeat",
    "Timeout",
    "While",
    "SubTree",
];

/// What happens when a node returns an error (a panic counts as one).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorPolicy {
    /// The node fails, the fault is recorded, the tree goes on (its parents decide what a failure means).
    FailNode,
    /// The whole run stops: running nodes are halted, the backend is stopped, the run ends with `error`.
    AbortTree,
}

/// A validated tree file.
#[derive(Clone, Debug)]
pub struct TreeFile {
    pub path: PathBuf,
    pub main: String,
    pub trees: BTreeMap<String, NodeSpec>,
    /// Plugin libraries, resolved against the tree file's folder.
    pub plugins: Vec<PathBuf>,
    /// Initial values of the main tree's blackboard.
    pub blackboard: BTreeMap<String, Value>,
    pub on_error: ErrorPolicy,
    /// What the checks found questionable but not wrong (`file:line:col: …`): `tuck validate` and
    /// `tuck run` print them.
    pub warnings: Vec<String>,
}

#[derive(Clone, Debug)]
pub struct NodeSpec {
    pub pos: Pos,
    /// `name: "…"` as written on the node: its path segment (instead of `Type[index]`) in the run log,
    /// faults and messages.
    pub name: Option<String>,
    /// `_failure_if`, `_success_if`, `_skip_if`, `_while` as written on the node, in that order.
    pub pre: Vec<Precondition>,
    pub kind: NodeSpecKind,
}

/// A pre-condition attribute: `_skip_if: "{key}"` (or `"!{key}"`), read from a Bool on the blackboard.
#[derive(Clone, Debug, PartialEq)]
pub struct Precondition {
    pub kind: PreKind,
    pub key: String,
    /// Written `"!{key}"`: the condition holds when the entry is false.
    pub negated: bool,
}

/// What a pre-condition does when it holds (for `_while`: when it does not).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PreKind {
    /// Before the node starts: Failure, the node not ticked.
    FailureIf,
    /// Before the node starts: Success, the node not ticked.
    SuccessIf,
    /// Before the node starts: skipped (reported as Success), the node not ticked.
    SkipIf,
    /// Before the node starts and on every tick while it runs: when false, the node is skipped, or halted
    /// and skipped.
    While,
}

impl PreKind {
    pub const ALL: [PreKind; 4] = [
        PreKind::FailureIf,
        PreKind::SuccessIf,
        PreKind::SkipIf,
        PreKind::While,
    ];

    pub fn attribute(self) -> &'static str {
        match self {
            PreKind::FailureIf => "_failure_if",
            PreKind::SuccessIf => "_success_if",
            PreKind::SkipIf => "_skip_if",
            PreKind::While => "_while",
        }
    }
}

#[derive(Clone, Debug)]
pub enum NodeSpecKind {
    Control(Control, Vec<NodeSpec>),
    SubTree {
        id: String,
        remap: BTreeMap<String, Binding>,
    },
    Leaf(LeafSpec),
}

/// Control nodes and their settings; their children sit beside them in [`NodeSpecKind::Control`].
#[derive(Clone, Debug, PartialEq)]
pub enum Control {
    Sequence,
    Fallback,
    ReactiveSequence,
    ReactiveFallback,
    /// Succeeds once `success` children succeeded; fails once `failure` failed.
    Parallel {
        success: usize,
        failure: usize,
    },
    Inverter,
    ForceSuccess,
    ForceFailure,
    /// Up to `attempts` tries of its child until one succeeds.
    Retry {
        attempts: u32,
    },
    /// Its child `times` times in a row, failing at its first failure.
    Repeat {
        times: u32,
    },
    /// Fails (halting its child) when the child is still running after `seconds`.
    Timeout {
        seconds: f64,
    },
    /// Children: [condition, body]. While the condition succeeds, runs the body; succeeds when the condition
    /// fails; fails when the body fails or after `max_iterations` bodies.
    While {
        max_iterations: Option<u32>,
    },
    /// A sequence that remembers where it failed: its next start resumes at the failed child, not the
    /// first (the children before it succeeded already); a halt or a success forgets.
    SequenceWithMemory,
    /// Children: [condition, then, else?]. Ticks the condition until it finishes, then only the branch it
    /// chose (then on success, else on failure; without an else, Failure) until that finishes.
    IfThenElse,
    /// Children: [condition, do, else?]. Reactive: ticks the condition every tick and runs the branch it
    /// chooses now, halting the other if it was running (without an else, Failure when it fails).
    WhileDoElse,
    /// Children: [try, catch]. Runs `try`; when it fails, runs `catch` to its end and then fails (whatever
    /// `catch` returned). With `catch_on_halt`, a halt from its parent while `try` runs gives `catch` one
    /// tick (whatever it leaves running is halted); a stop of the run never starts it.
    TryCatch {
        catch_on_halt: bool,
    },
    /// A node's pre-conditions, wrapped around it by the executor; never written in a tree.
    Guard(Vec<Precondition>),
}

impl Control {
    pub fn name(&self) -> &'static str {
        match self {
            Control::Sequence => "Sequence",
            Control::Fallback => "Fallback",
            Control::ReactiveSequence => "ReactiveSequence",
            Control::ReactiveFallback => "ReactiveFallback",
            Control::Parallel { .. } => "Parallel",
            Control::Inverter => "Inverter",
            Control::ForceSuccess => "ForceSuccess",
            Control::ForceFailure => "ForceFailure",
            Control::Retry { .. } => "Retry",
            Control::Repeat { .. } => "Repeat",
            Control::Timeout { .. } => "Timeout",
            Control::While { .. } => "While",
            Control::SequenceWithMemory => "SequenceWithMemory",
            Control::IfThenElse => "IfThenElse",
            Control::WhileDoElse => "WhileDoElse",
            Control::TryCatch { .. } => "TryCatch",
            Control::Guard(_) => "Guard",
        }
    }
}

/// Where a port (or a subtree's remapped key) gets its value.
#[derive(Clone, Debug, PartialEq)]
pub enum Binding {
    /// A blackboard key, written `"{key}"`.
    Key(String),
    Literal(Value),
}

#[derive(Clone, Debug)]
pub struct LeafSpec {
    pub name: String,
    pub params: Params,
    pub inputs: BTreeMap<String, Binding>,
    /// Output port → blackboard key.
    pub outputs: BTreeMap<String, String>,
}
