//! Shared test support: a scripted node that logs its lifecycle, a recording backend, and helpers that load a
//! tree from text and run it on a hand-driven clock.
#![allow(dead_code)]

use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use tuck_api::{
    Backend, BackendError, Context, Manifest, Manipulation, Motion, Node, NodeError, NodeResult,
    NodeType, Observation, Params, Registrar, Status, Ty, Value,
};
use tuck_runtime::exec::clock::ManualClock;
use tuck_runtime::observer::{Event, Recorder};
use tuck_runtime::{tree, ExecOptions, Executor, Outcome, Registry};

/// `Echo(input: ..., output: "{key}")`: copies its input to its output.
pub struct Echo;

impl NodeType for Echo {
    fn manifest() -> Manifest {
        Manifest::action("Echo", "copies input to output")
            .input("input", Ty::Any, "value")
            .output("output", Ty::Any, "copy")
    }
    fn create(_: &Params) -> Result<Self, NodeError> {
        Ok(Echo)
    }
}

impl Node for Echo {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        let v: Value = ctx.input("input")?;
        ctx.output("output", v)?;
        Ok(Status::Success)
    }
}

/// `Takes(rgb: "{img}", n: 1, model: "m")`: a node with a typed input, an int input, a required parameter
/// and a ranged one, for validation tests.
pub struct Takes;

impl NodeType for Takes {
    fn manifest() -> Manifest {
        Manifest::action("Takes", "validation fixture")
            .input("rgb", Ty::Rgb, "an image")
            .optional_input("n", Ty::Int, "a count")
            .output("out", Ty::Int, "an output")
            .required_param("model", Ty::Text, "a model id")
            .param("rate", 0.5, "a rate")
            .range(0.0, 1.0)
    }
    fn create(_: &Params) -> Result<Self, NodeError> {
        Ok(Takes)
    }
}

impl Node for Takes {
    fn on_start(&mut self, _: &mut dyn Context) -> NodeResult {
        Ok(Status::Success)
    }
}

/// Records what the executor asks of the world.
#[derive(Clone, Default)]
pub struct RecordingBackend {
    pub calls: Arc<Mutex<Vec<String>>>,
}

impl Backend for RecordingBackend {
    fn name(&self) -> &str {
        "recording"
    }
    fn observe(&mut self) -> Result<Observation, BackendError> {
        Err(BackendError::Unavailable("no camera in tests".into()))
    }
    fn start(&mut self, _: &Manipulation) -> Result<(), BackendError> {
        self.calls.lock().unwrap().push("start".into());
        Ok(())
    }
    fn poll(&mut self) -> Result<Motion, BackendError> {
        Ok(Motion::Idle)
    }
    fn stop(&mut self) -> Result<(), BackendError> {
        self.calls.lock().unwrap().push("stop".into());
        Ok(())
    }
}

pub fn register_test_nodes(r: &mut Registrar) -> Result<(), tuck_api::RegisterError> {
    r.node::<Echo>()?;
    r.node::<Takes>()?;
    Ok(())
}

/// Built-ins plus the test nodes.
pub fn registry() -> Registry {
    let mut registry = tuck_cli::builtins::registry();
    let mut r = Registrar::new("tests");
    register_test_nodes(&mut r).unwrap();
    registry.add(r).unwrap();
    registry
}

/// Writes `text` to a fresh file under the target dir's tmp folder and returns its path.
pub fn tree_file(name: &str, text: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("trees");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.ron"));
    std::fs::write(&path, text).unwrap();
    path
}

/// Wraps one tree as a whole file with `main: "t"`.
pub fn single(tree: &str) -> String {
    format!("(\n    main: \"t\",\n    trees: {{\n        \"t\": {tree},\n    }},\n)\n")
}

pub struct Run<'r> {
    pub exec: Executor<'r>,
    pub recorder: Recorder,
    pub clock: ManualClock,
    pub backend: RecordingBackend,
}

/// Loads a tree and builds an executor with a recorder, a manual clock and a recording backend.
pub fn start<'r>(registry: &'r Registry, name: &str, text: &str) -> Run<'r> {
    let path = tree_file(name, text);
    let raw = tree::read_header(&path).unwrap_or_else(|e| panic!("{e}"));
    let spec = tree::validate(&raw, registry).unwrap_or_else(|e| panic!("{e}"));
    let recorder = Recorder::default();
    let clock = ManualClock::default();
    let backend = RecordingBackend::default();
    let options = ExecOptions {
        backend: Some(Box::new(backend.clone())),
        clock: Box::new(clock.clone()),
        observers: vec![Box::new(recorder.clone())],
    };
    let exec = Executor::new(&spec, registry, options).unwrap_or_else(|e| panic!("{e}"));
    Run {
        exec,
        recorder,
        clock,
        backend,
    }
}

impl Run<'_> {
    /// Ticks until the run ends (at most `max` ticks), advancing the clock by `dt` after each tick.
    pub fn until_done(&mut self, max: usize, dt: f64) -> Outcome {
        for _ in 0..max {
            let outcome = self.exec.tick();
            if outcome != Outcome::Running {
                return outcome;
            }
            self.clock.advance(dt);
        }
        Outcome::Running
    }

    /// `"path: message"` of every log line, in order (Script nodes log their lifecycle).
    pub fn lifecycle(&self) -> Vec<String> {
        self.recorder
            .events()
            .into_iter()
            .filter_map(|e| match e {
                Event::Log { path, message } => Some(format!("{path}: {message}")),
                _ => None,
            })
            .collect()
    }

    /// Lifecycle lines of the node whose path ends with `suffix`.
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
}

/// The `tuck` binary with `args`, waited for.
pub fn tuck(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_tuck"))
        .args(args)
        .output()
        .unwrap()
}

pub fn last_json_line(out: &std::process::Output) -> serde_json::Value {
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout.lines().last().unwrap_or_else(|| {
        panic!(
            "no stdout; stderr: {}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    serde_json::from_str(line).unwrap_or_else(|e| panic!("last line is not JSON ({e}): {line}"))
}

pub fn log_dir(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("runs")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

pub fn events(dir: &std::path::Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(dir.join("events.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("bad JSONL line {l}: {e}")))
        .collect()
}
