//! Unit-testing a tree's logic with no robot and no simulator: a tree from text (or a file) on a hand-driven
//! clock, ticked to its end, with what each node did kept for the test to read. The core's `Script` and
//! `Check` leaves play the statuses a test asks for and log their lifecycle (`start`, `running`,
//! `halted`).
//!
//! ```
//! use tuck_runtime::testing::TreeTest;
//! use tuck_runtime::{Outcome, Registry};
//!
//! let registry = Registry::with_core();
//! let mut t = TreeTest::from_text(
//!     &registry,
//!     r#"(main: "t", trees: { "t": Fallback([Script(script: "RF"), Script(script: "S")]) })"#,
//! )
//! .unwrap();
//! assert_eq!(t.run(10, 0.1), Outcome::Success);
//! assert_eq!(t.calls("Script[0]"), ["start", "running"]);
//! assert_eq!(t.calls("Script[1]"), ["start"]);
//! assert_eq!(t.exec.ticks(), 2);
//! ```

use crate::exec::clock::ManualClock;
use crate::observer::{Event, NodeState, Recorder};
use crate::tree::{self, Override};
use crate::{ExecOptions, Executor, LoadError, Outcome, Registry};
use std::path::Path;
use tuck_api::{Backend, Status};

/// A tree under test: its executor, every event it produced, and the clock it runs on.
pub struct TreeTest<'r> {
    pub exec: Executor<'r>,
    pub recorder: Recorder,
    pub clock: ManualClock,
}

impl<'r> TreeTest<'r> {
    /// Validates and builds `text` as a tree file (includes resolve against the working directory).
    pub fn from_text(registry: &'r Registry, text: &str) -> Result<Self, LoadError> {
        let raw = tree::parse_header(text, Path::new("<test>.ron"))?;
        Self::build(registry, &raw, None)
    }

    /// [`TreeTest::from_text`] for a file on disk, with parameter overrides as `tuck run --set` applies.
    /// The plugins the file lists are not loaded: register what the tree needs in `registry`.
    pub fn from_file(
        registry: &'r Registry,
        path: &Path,
        overrides: &[Override],
    ) -> Result<Self, LoadError> {
        let mut raw = tree::read_header(path)?;
        for o in overrides {
            tree::overrides::apply(&mut raw, registry, o).map_err(|message| LoadError {
                file: path.to_path_buf(),
                pos: Default::default(),
                message,
            })?;
        }
        Self::build(registry, &raw, None)
    }

    /// [`TreeTest::from_text`] over a backend (a recording fake, say).
    pub fn with_backend(
        registry: &'r Registry,
        text: &str,
        backend: Box<dyn Backend>,
    ) -> Result<Self, LoadError> {
        let raw = tree::parse_header(text, Path::new("<test>.ron"))?;
        Self::build(registry, &raw, Some(backend))
    }

    fn build(
        registry: &'r Registry,
        raw: &tree::RawTree,
        backend: Option<Box<dyn Backend>>,
    ) -> Result<Self, LoadError> {
        let spec = tree::validate(raw, registry)?;
        let recorder = Recorder::default();
        let clock = ManualClock::default();
        let options = ExecOptions {
            backend,
            clock: Box::new(clock.clone()),
            observers: vec![Box::new(recorder.clone())],
        };
        let exec = Executor::new(&spec, registry, options)?;
        Ok(TreeTest {
            exec,
            recorder,
            clock,
        })
    }

    /// Ticks until the run ends (at most `max` ticks), advancing the clock by `dt` after each tick.
    pub fn run(&mut self, max: usize, dt: f64) -> Outcome {
        for _ in 0..max {
            let outcome = self.exec.tick();
            if outcome != Outcome::Running {
                return outcome;
            }
            self.clock.advance(dt);
        }
        Outcome::Running
    }

    /// The log lines of the node whose path ends with `suffix`, in order (a Script's lifecycle).
    pub fn calls(&self, suffix: &str) -> Vec<String> {
        self.recorder
            .events()
            .into_iter()
            .filter_map(|e| match e {
                Event::Log { path, message } if path.ends_with(suffix) => Some(message),
                _ => None,
            })
            .collect()
    }

    /// The states the node whose path ends with `suffix` went to, in order (`Running`, `Success`, …).
    pub fn states(&self, suffix: &str) -> Vec<NodeState> {
        self.recorder
            .transitions()
            .into_iter()
            .filter(|(path, _, _)| path.ends_with(suffix))
            .map(|(_, _, to)| to)
            .collect()
    }

    /// How many times the node whose path ends with `suffix` was started.
    pub fn starts(&self, suffix: &str) -> usize {
        self.recorder
            .transitions()
            .iter()
            .filter(|(path, from, to)| {
                path.ends_with(suffix) && *from == NodeState::Idle && *to != NodeState::Idle
            })
            .count()
    }

    /// The root's status after each tick.
    pub fn tick_statuses(&self) -> Vec<Status> {
        self.recorder
            .events()
            .into_iter()
            .filter_map(|e| match e {
                Event::Tick { status, .. } => Some(status),
                _ => None,
            })
            .collect()
    }
}
