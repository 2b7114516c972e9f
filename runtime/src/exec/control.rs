//! The control nodes the executor runs itself because they abandon running children: reactive sequences and
//! fallbacks, parallel, retry, repeat, timeout, the condition-guarded loop, the two branching nodes,
//! TryCatch and a node's pre-conditions.

use super::context::Resolved;
use super::{ControlSlot, Executor, NodeId, SlotKind};
use crate::tree::{Control, PreKind, Precondition};
use tuck_api::{NodeError, NodeResult, Status, Value};

/// Per-activation state, reset when the node starts, finishes or is halted.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum State {
    Idle,
    /// Parallel: each child's result once it finished.
    Parallel(Vec<Option<Status>>),
    /// Retry: failed attempts; Repeat: successes so far.
    Count(u32),
    /// Timeout: when the child started.
    Since(f64),
    /// While: whether the body is under way, and bodies completed.
    Loop {
        in_body: bool,
        iterations: u32,
    },
    /// IfThenElse: the branch chosen (1 then, 2 else); WhileDoElse: the branch running; TryCatch: 1 once
    /// the catch runs.
    Branch(Option<usize>),
}

impl Executor<'_> {
    pub(super) fn tick_control(&mut self, id: NodeId, was_running: bool) -> NodeResult {
        let Some((control, n)) = self.control_info(id) else {
            return Err(NodeError::Logic("not a control node".into()));
        };
        if !was_running {
            let initial = match control {
                Control::Parallel { .. } => State::Parallel(vec![None; n]),
                Control::Retry { .. } | Control::Repeat { .. } => State::Count(0),
                Control::Timeout { .. } => State::Since(self.world.now()),
                Control::While { .. } => State::Loop {
                    in_body: false,
                    iterations: 0,
                },
                Control::IfThenElse | Control::WhileDoElse | Control::TryCatch { .. } => {
                    State::Branch(None)
                }
                // Where it failed last, kept across activations.
                Control::SequenceWithMemory => match self.state(id) {
                    Some(State::Count(at)) => State::Count(at),
                    _ => State::Count(0),
                },
                _ => State::Idle,
            };
            self.set_state(id, initial);
        }
        let with_memory = control == Control::SequenceWithMemory;
        let status = match control {
            Control::ReactiveSequence => self.reactive(id, n, Status::Failure),
            Control::ReactiveFallback => self.reactive(id, n, Status::Success),
            Control::Parallel { success, failure } => self.parallel(id, n, success, failure),
            Control::Retry { attempts } => self.retry(id, attempts),
            Control::Repeat { times } => self.repeat(id, times),
            Control::Timeout { seconds } => self.timeout(id, seconds, was_running),
            Control::While { max_iterations } => self.while_loop(id, max_iterations),
            Control::SequenceWithMemory => self.sequence_with_memory(id, n),
            Control::IfThenElse => self.if_then_else(id, n),
            Control::WhileDoElse => self.while_do_else(id, n),
            Control::TryCatch { .. } => self.try_catch(id),
            Control::Guard(pre) => self.guard(id, &pre, was_running)?,
            // Lowered onto bonsai; never an executor slot.
            Control::Sequence
            | Control::Fallback
            | Control::Inverter
            | Control::ForceSuccess
            | Control::ForceFailure => {
                return Err(NodeError::Logic(format!(
                    "{} is run by bonsai, not the executor",
                    control.name()
                )))
            }
        };
        let remembers = with_memory && status == Status::Failure;
        if status != Status::Running && !remembers {
            self.set_state(id, State::Idle);
        }
        Ok(status)
    }

    /// Re-ticks children from the first every tick. `decisive` (Failure for a sequence, Success for a
    /// fallback) ends it; a running child halts the running children after it.
    fn reactive(&mut self, id: NodeId, n: usize, decisive: Status) -> Status {
        for i in 0..n {
            match self.tick_child(id, i) {
                Status::Running => {
                    self.halt_children(id, i + 1..n);
                    return Status::Running;
                }
                s if s == decisive => {
                    self.halt_children(id, 0..n);
                    return s;
                }
                _ => {}
            }
        }
        if decisive == Status::Failure {
            Status::Success
        } else {
            Status::Failure
        }
    }

    /// Ticks the unfinished children in order, checking the thresholds after each one that finishes:
    /// once one is met, the children after it are not ticked (a motion begun only to be halted in the
    /// same tick is what a robot must not do) and the running ones are halted.
    fn parallel(&mut self, id: NodeId, n: usize, success: usize, failure: usize) -> Status {
        for i in 0..n {
            if self.parallel_result(id, i).is_some() {
                continue;
            }
            let s = self.tick_child(id, i);
            if s == Status::Running {
                continue;
            }
            if let Some(SlotKind::Control(c)) = self.slots.get_mut(id).map(|s| &mut s.kind) {
                if let State::Parallel(results) = &mut c.state {
                    results[i] = Some(s);
                }
            }
            if let Some(verdict) = self.parallel_verdict(id, n, success, failure) {
                self.halt_children(id, 0..n);
                return verdict;
            }
        }
        Status::Running
    }

    /// Success once `success` children succeeded; failure once `failure` failed or too few are left to
    /// succeed; `None` while undecided.
    fn parallel_verdict(
        &self,
        id: NodeId,
        n: usize,
        success: usize,
        failure: usize,
    ) -> Option<Status> {
        let results: Vec<Option<Status>> = (0..n).map(|i| self.parallel_result(id, i)).collect();
        let count = |want: Status| results.iter().filter(|r| **r == Some(want)).count();
        let (succeeded, failed) = (count(Status::Success), count(Status::Failure));
        if succeeded >= success {
            Some(Status::Success)
        } else if failed >= failure || n - failed < success {
            Some(Status::Failure)
        } else {
            None
        }
    }

    /// From the child it stopped at (running, or failed last time) to the end.
    fn sequence_with_memory(&mut self, id: NodeId, n: usize) -> Status {
        let from = match self.state(id) {
            Some(State::Count(at)) => at as usize,
            _ => 0,
        };
        for i in from.min(n)..n {
            match self.tick_child(id, i) {
                Status::Success => {}
                other => {
                    self.set_state(id, State::Count(i as u32));
                    return other;
                }
            }
        }
        Status::Success
    }

    /// The condition until it finishes, then the branch it chose until that finishes.
    fn if_then_else(&mut self, id: NodeId, n: usize) -> Status {
        let branch = match self.state(id) {
            Some(State::Branch(Some(b))) => b,
            _ => match self.tick_child(id, 0) {
                Status::Running => return Status::Running,
                Status::Success => 1,
                _ if n < 3 => return Status::Failure,
                _ => 2,
            },
        };
        self.set_state(id, State::Branch(Some(branch)));
        self.tick_child(id, branch)
    }

    /// The condition every tick; the branch it chooses now runs, the other is halted if it was running.
    fn while_do_else(&mut self, id: NodeId, n: usize) -> Status {
        let running = match self.state(id) {
            Some(State::Branch(b)) => b,
            _ => None,
        };
        let want = match self.tick_child(id, 0) {
            Status::Running => return Status::Running,
            Status::Success => Some(1),
            _ if n < 3 => None,
            _ => Some(2),
        };
        if let Some(r) = running.filter(|r| Some(*r) != want) {
            self.halt_children(id, r..r + 1);
        }
        let Some(branch) = want else {
            return Status::Failure;
        };
        self.set_state(id, State::Branch(Some(branch)));
        let status = self.tick_child(id, branch);
        if status != Status::Running {
            self.set_state(id, State::Branch(None));
        }
        status
    }

    /// The try branch; once it fails, the catch branch to its end, and then Failure.
    fn try_catch(&mut self, id: NodeId) -> Status {
        if self.state(id) != Some(State::Branch(Some(1))) {
            match self.tick_child(id, 0) {
                Status::Failure => {
                    let path = self.slots[id].path.clone();
                    self.world.log(&path, "try failed; running catch");
                    self.set_state(id, State::Branch(Some(1)));
                }
                other => return other,
            }
        }
        match self.tick_child(id, 1) {
            Status::Running => Status::Running,
            _ => Status::Failure,
        }
    }

    /// Whether halting `id` now gives its catch a tick: a TryCatch with `catch_on_halt` whose try runs.
    pub(super) fn catches_on_halt(&self, id: NodeId) -> bool {
        matches!(
            self.slots.get(id).map(|s| &s.kind),
            Some(SlotKind::Control(ControlSlot {
                control: Control::TryCatch { catch_on_halt: true },
                state,
                ..
            })) if *state != State::Branch(Some(1))
        ) && self.slots[id].running
    }

    /// The catch's one tick on a halt (its try has been halted already: it lies after `id`).
    pub(super) fn catch_on_halt(&mut self, id: NodeId) {
        let path = self.slots[id].path.clone();
        self.world.log(&path, "halted while trying; running catch");
        self.set_state(id, State::Branch(Some(1)));
        if self.tick_child(id, 1) == Status::Running {
            self.world.log(
                &path,
                "catch still running after its one tick on a halt; halted",
            );
            self.halt_children(id, 1..2);
        }
    }

    /// A node's pre-conditions: before it starts, the first that holds decides without ticking it
    /// (`_while` holds when false); while it runs, `_while` alone, halting it when false. A skipped node
    /// reports Success.
    fn guard(&mut self, id: NodeId, pre: &[Precondition], was_running: bool) -> NodeResult {
        for (i, p) in pre.iter().enumerate() {
            if was_running && p.kind != PreKind::While {
                continue;
            }
            let value = self.pre_value(id, i, p)?;
            let verdict = match p.kind {
                PreKind::FailureIf if value => Some((Status::Failure, "failed")),
                PreKind::SuccessIf if value => Some((Status::Success, "succeeded")),
                PreKind::SkipIf if value => Some((Status::Success, "skipped")),
                PreKind::While if !value && was_running => {
                    Some((Status::Success, "halted and skipped"))
                }
                PreKind::While if !value => Some((Status::Success, "skipped")),
                _ => None,
            };
            if let Some((status, what)) = verdict {
                if was_running {
                    self.halt_children(id, 0..1);
                }
                let path = self.slots[id].path.clone();
                let bang = if p.negated { "!" } else { "" };
                self.world.log(
                    &path,
                    &format!(
                        "{what}: {} \"{bang}{{{}}}\" is {value}",
                        p.kind.attribute(),
                        p.key
                    ),
                );
                return Ok(status);
            }
        }
        Ok(self.tick_child(id, 0))
    }

    /// A pre-condition's truth (its entry, negated where written `!`); an unset or non-bool entry is an
    /// error naming the key.
    fn pre_value(&self, id: NodeId, i: usize, p: &Precondition) -> Result<bool, NodeError> {
        let resolved = match self.slots.get(id).map(|s| &s.kind) {
            Some(SlotKind::Control(c)) => c.guards.get(i),
            _ => None,
        };
        let value = match resolved {
            Some(Resolved::Entry(e)) => self.world.blackboard.get(*e),
            Some(Resolved::Literal(v)) => Some(v),
            None => None,
        };
        match value {
            Some(Value::Bool(b)) => Ok(*b != p.negated),
            Some(other) => Err(NodeError::Data(format!(
                "{} reads {{{}}}, which holds {}, not a bool",
                p.kind.attribute(),
                p.key,
                other.ty()
            ))),
            None => Err(NodeError::Data(format!(
                "{} reads {{{}}}, which nothing has written yet",
                p.kind.attribute(),
                p.key
            ))),
        }
    }

    /// A failed attempt restarts on the next tick, so each tick does bounded work and anything above (a
    /// timeout, a reactive guard, Ctrl-C) can step in between attempts.
    fn retry(&mut self, id: NodeId, attempts: u32) -> Status {
        match self.tick_child(id, 0) {
            Status::Failure => {
                let failed = self.bump_count(id);
                if failed >= attempts {
                    return Status::Failure;
                }
                let path = self.slots[id].path.clone();
                self.world.log(
                    &path,
                    &format!("attempt {failed} of {attempts} failed; retrying"),
                );
                Status::Running
            }
            other => other,
        }
    }

    /// One repetition per tick at most, like `retry`.
    fn repeat(&mut self, id: NodeId, times: u32) -> Status {
        match self.tick_child(id, 0) {
            Status::Success if self.bump_count(id) < times => Status::Running,
            other => other,
        }
    }

    /// The child always gets its first tick; the limit is checked on every later one.
    fn timeout(&mut self, id: NodeId, seconds: f64, was_running: bool) -> Status {
        let since = match self.state(id) {
            Some(State::Since(t)) => t,
            _ => self.world.now(),
        };
        let elapsed = self.world.now() - since;
        if was_running && elapsed >= seconds {
            self.halt_children(id, 0..1);
            let path = self.slots[id].path.clone();
            self.world.log(
                &path,
                &format!("timed out after {elapsed:.3} s (limit {seconds} s)"),
            );
            return Status::Failure;
        }
        self.tick_child(id, 0)
    }

    /// At most one body per tick, so a loop of instant nodes cannot hold the tick forever.
    fn while_loop(&mut self, id: NodeId, max_iterations: Option<u32>) -> Status {
        let (mut in_body, iterations) = match self.state(id) {
            Some(State::Loop {
                in_body,
                iterations,
            }) => (in_body, iterations),
            _ => (false, 0),
        };
        if !in_body {
            match self.tick_child(id, 0) {
                Status::Running => return Status::Running,
                Status::Failure => return Status::Success,
                Status::Success => {
                    if max_iterations.is_some_and(|max| iterations >= max) {
                        let path = self.slots[id].path.clone();
                        self.world.log(
                            &path,
                            &format!("loop budget of {iterations} iterations spent"),
                        );
                        return Status::Failure;
                    }
                    in_body = true;
                }
            }
        }
        let status = self.tick_child(id, 1);
        let next = match status {
            Status::Running => State::Loop {
                in_body,
                iterations,
            },
            Status::Success => State::Loop {
                in_body: false,
                iterations: iterations + 1,
            },
            Status::Failure => return Status::Failure,
        };
        self.set_state(id, next);
        Status::Running
    }

    /// Ticks child `i` of control node `id` (restarting it when it had finished).
    pub(super) fn tick_child(&mut self, id: NodeId, i: usize) -> Status {
        let taken = match self.slots.get_mut(id).map(|s| &mut s.kind) {
            Some(SlotKind::Control(c)) => c.children.get_mut(i).and_then(|child| child.bt.take()),
            _ => None,
        };
        let Some(mut bt) = taken else {
            return Status::Failure;
        };
        let status = self.tick_bt(&mut bt);
        if let Some(SlotKind::Control(c)) = self.slots.get_mut(id).map(|s| &mut s.kind) {
            c.children[i].bt = Some(bt);
        }
        status
    }

    /// Halts the running nodes under children `range` of `id` and rewinds those children.
    fn halt_children(&mut self, id: NodeId, range: std::ops::Range<usize>) {
        let spans: Vec<(usize, usize)> = match self.slots.get(id).map(|s| &s.kind) {
            Some(SlotKind::Control(c)) => c
                .children
                .get(range.clone())
                .unwrap_or(&[])
                .iter()
                .map(|k| (k.start, k.end))
                .collect(),
            _ => Vec::new(),
        };
        for (start, end) in spans.into_iter().rev() {
            self.halt_range(start, end);
        }
        if let Some(SlotKind::Control(c)) = self.slots.get_mut(id).map(|s| &mut s.kind) {
            for child in c.children.get_mut(range).unwrap_or(&mut []) {
                if let Some(bt) = child.bt.as_mut() {
                    bt.reset_bt();
                }
            }
        }
    }

    fn control_info(&self, id: NodeId) -> Option<(Control, usize)> {
        match &self.slots.get(id)?.kind {
            SlotKind::Control(c) => Some((c.control.clone(), c.children.len())),
            SlotKind::Leaf { .. } | SlotKind::Composite => None,
        }
    }

    fn state(&self, id: NodeId) -> Option<State> {
        match &self.slots.get(id)?.kind {
            SlotKind::Control(c) => Some(c.state.clone()),
            SlotKind::Leaf { .. } | SlotKind::Composite => None,
        }
    }

    fn set_state(&mut self, id: NodeId, state: State) {
        if let Some(SlotKind::Control(c)) = self.slots.get_mut(id).map(|s| &mut s.kind) {
            c.state = state;
        }
    }

    fn parallel_result(&self, id: NodeId, i: usize) -> Option<Status> {
        match self.slots.get(id).map(|s| &s.kind) {
            Some(SlotKind::Control(ControlSlot {
                state: State::Parallel(results),
                ..
            })) => results.get(i).copied().flatten(),
            _ => None,
        }
    }

    fn bump_count(&mut self, id: NodeId) -> u32 {
        let next = match self.state(id) {
            Some(State::Count(n)) => n + 1,
            _ => 1,
        };
        self.set_state(id, State::Count(next));
        next
    }
}
