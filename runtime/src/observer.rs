//! Observers see what the executor does — node transitions, blackboard writes, faults, log lines — and never
//! change it. The run log and the test recorder are observers.

use serde::Serialize;
use std::sync::{Arc, Mutex};
use tuck_api::{Status, Value};

/// A node's state as observers see it. `Halted` is a transition target only: the node is idle after it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum NodeState {
    Idle,
    Running,
    Success,
    Failure,
    Halted,
}

impl From<Status> for NodeState {
    fn from(s: Status) -> Self {
        match s {
            Status::Running => NodeState::Running,
            Status::Success => NodeState::Success,
            Status::Failure => NodeState::Failure,
        }
    }
}

/// Every hook has a no-op default; `()` observes nothing. Times are seconds on the executor's clock.
pub trait Observer: Send {
    fn on_transition(&mut self, _t: f64, _path: &str, _from: NodeState, _to: NodeState) {}
    /// `key` is scope-qualified: `kp` in the main tree, `resolve#1/kp` inside a subtree instance.
    fn on_write(&mut self, _t: f64, _key: &str, _value: &Value) {}
    fn on_fault(&mut self, _t: f64, _path: &str, _message: &str) {}
    fn on_log(&mut self, _t: f64, _path: &str, _message: &str) {}
    fn on_tick(&mut self, _t: f64, _tick: u64, _status: Status) {}
}

impl Observer for () {}

/// One observed event, as the [`Recorder`] keeps it.
#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    Transition {
        path: String,
        from: NodeState,
        to: NodeState,
    },
    Write {
        key: String,
        value: Value,
    },
    Fault {
        path: String,
        message: String,
    },
    Log {
        path: String,
        message: String,
    },
    Tick {
        tick: u64,
        status: Status,
    },
}

/// Keeps every event in memory; clone it before handing it to the executor and read it afterwards.
#[derive(Clone, Default)]
pub struct Recorder {
    pub events: Arc<Mutex<Vec<Event>>>,
}

impl Recorder {
    pub fn events(&self) -> Vec<Event> {
        self.events.lock().map(|e| e.clone()).unwrap_or_default()
    }

    /// `(path, from, to)` of every transition, in order.
    pub fn transitions(&self) -> Vec<(String, NodeState, NodeState)> {
        self.events()
            .into_iter()
            .filter_map(|e| match e {
                Event::Transition { path, from, to } => Some((path, from, to)),
                _ => None,
            })
            .collect()
    }

    fn push(&self, e: Event) {
        if let Ok(mut events) = self.events.lock() {
            events.push(e);
        }
    }
}

impl Observer for Recorder {
    fn on_transition(&mut self, _t: f64, path: &str, from: NodeState, to: NodeState) {
        self.push(Event::Transition {
            path: path.into(),
            from,
            to,
        });
    }
    fn on_write(&mut self, _t: f64, key: &str, value: &Value) {
        self.push(Event::Write {
            key: key.into(),
            value: value.clone(),
        });
    }
    fn on_fault(&mut self, _t: f64, path: &str, message: &str) {
        self.push(Event::Fault {
            path: path.into(),
            message: message.into(),
        });
    }
    fn on_log(&mut self, _t: f64, path: &str, message: &str) {
        self.push(Event::Log {
            path: path.into(),
            message: message.into(),
        });
    }
    fn on_tick(&mut self, _t: f64, tick: u64, status: Status) {
        self.push(Event::Tick { tick, status });
    }
}
