//! One episode, as `tuck run` does it: load plugins and the tree, make the backend, tick to the end (or to
//! Ctrl-C), and leave a complete run log.

use crate::exec::{ExecOptions, Executor, Outcome};
use crate::observer::{NodeState, Observer};
use crate::registry::Registry;
use crate::runlog::RunLog;
use crate::tree;
use serde_json::json;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Adds `--backend-setting KEY=VALUE` arguments to `settings` (a later key wins); the error names the
/// argument that has no `=`.
pub fn add_backend_settings(
    settings: &mut std::collections::BTreeMap<String, String>,
    args: &[String],
) -> Result<(), String> {
    for kv in args {
        let (k, v) = kv
            .split_once('=')
            .ok_or_else(|| format!("--backend-setting {kv:?} is not KEY=VALUE"))?;
        settings.insert(k.to_string(), v.to_string());
    }
    Ok(())
}
use tuck_api::{BackendOptions, Value};

#[derive(Clone, Debug)]
pub struct RunConfig {
    pub tree: PathBuf,
    /// `None` or `Some("none")`: no backend (trees that never touch the world).
    pub backend: Option<String>,
    pub scenario: Option<String>,
    pub seed: u64,
    pub plugins: Vec<PathBuf>,
    /// The run's log folder; `None`: a fresh timestamped folder under `log_root`.
    pub log_dir: Option<PathBuf>,
    pub log_root: PathBuf,
    /// Pause between ticks while the tree is running.
    pub tick_period: Duration,
    pub max_ticks: Option<u64>,
    /// Print node transitions and log lines to stderr.
    pub verbose: bool,
    /// Record every tick of the root in events.jsonl (`tuck run --log-ticks`).
    pub log_ticks: bool,
    /// Backend settings by name (the zenoh backend's `connect`, `listen`, `robot`, …).
    pub backend_settings: std::collections::BTreeMap<String, String>,
    /// The number of the signal that set the stop flag (0: none yet), so the log and the error can name it;
    /// `tuck run` sets it, library callers that stop a run by other means leave it `None`.
    pub stop_signal: Option<Arc<AtomicUsize>>,
    /// Parameters set on the parsed tree before it is validated (`--planner`, `--set`); the file is not
    /// touched.
    pub overrides: Vec<tree::Override>,
}

impl RunConfig {
    pub fn new(tree: impl Into<PathBuf>) -> Self {
        RunConfig {
            tree: tree.into(),
            backend: None,
            scenario: None,
            seed: 0,
            plugins: Vec::new(),
            log_dir: None,
            log_root: PathBuf::from("runs"),
            tick_period: Duration::from_millis(10),
            max_ticks: None,
            verbose: false,
            log_ticks: false,
            backend_settings: Default::default(),
            stop_signal: None,
            overrides: Vec::new(),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RunStatus {
    Success,
    Failure,
    Error,
}

impl RunStatus {
    pub fn as_str(self) -> &'static str {
        match self {
            RunStatus::Success => "success",
            RunStatus::Failure => "failure",
            RunStatus::Error => "error",
        }
    }

    /// `tuck run`'s exit code: 0 success, 1 failure, 2 error.
    pub fn exit_code(self) -> i32 {
        match self {
            RunStatus::Success => 0,
            RunStatus::Failure => 1,
            RunStatus::Error => 2,
        }
    }
}

#[derive(Clone, Debug)]
pub struct RunReport {
    pub status: RunStatus,
    /// What the backend reports at the end of the episode (the simulator's score, coverage, …).
    pub backend_report: serde_json::Map<String, serde_json::Value>,
    pub ticks: u64,
    pub wall_s: f64,
    pub log: Option<PathBuf>,
    pub error: Option<String>,
    pub faults: usize,
    pub interrupted: bool,
    /// Paths of the tree's nodes that read the simulator's ground truth (empty: the run used none, or the
    /// tree was not built).
    pub ground_truth_nodes: Vec<String>,
    /// When the tree ended in failure: the last thing a node logged before it (`path: message`), which is
    /// why in a tree whose verdict nodes log what they saw.
    pub failure_reason: Option<String>,
}

impl RunReport {
    /// The last line `tuck run --json` prints.
    pub fn to_json(&self) -> serde_json::Value {
        let mut out = json!({
            "status": self.status.as_str(),
            "ticks": self.ticks,
            "wall_s": (self.wall_s * 1e3).round() / 1e3,
            "log": self.log.as_ref().map(|p| p.display().to_string()),
            "faults": self.faults,
            "error": self.error,
            "ground_truth_nodes": self.ground_truth_nodes,
            "failure_reason": self.failure_reason,
        });
        if let serde_json::Value::Object(map) = &mut out {
            map.extend(self.backend_report.clone());
        }
        out
    }
}

/// The run log shared between the executor (as an observer) and the code that opens and closes it.
#[derive(Clone)]
struct SharedLog(Arc<Mutex<RunLog>>);

impl SharedLog {
    fn with(&self, f: impl FnOnce(&mut RunLog)) {
        if let Ok(mut log) = self.0.lock() {
            f(&mut log);
        }
    }
}

impl Observer for SharedLog {
    fn on_transition(&mut self, t: f64, path: &str, from: NodeState, to: NodeState) {
        self.with(|l| l.on_transition(t, path, from, to));
    }
    fn on_write(&mut self, t: f64, key: &str, value: &Value) {
        self.with(|l| l.on_write(t, key, value));
    }
    fn on_fault(&mut self, t: f64, path: &str, message: &str) {
        self.with(|l| l.on_fault(t, path, message));
    }
    fn on_log(&mut self, t: f64, path: &str, message: &str) {
        self.with(|l| l.on_log(t, path, message));
    }
    fn on_tick(&mut self, t: f64, tick: u64, status: tuck_api::Status) {
        self.with(|l| l.on_tick(t, tick, status));
    }
}

/// The last line a node logged, for a failed run's reason.
#[derive(Clone, Default)]
struct LastWords(Arc<Mutex<Option<String>>>);

impl Observer for LastWords {
    fn on_log(&mut self, _t: f64, path: &str, message: &str) {
        if let Ok(mut last) = self.0.lock() {
            *last = Some(format!("{path}: {message}"));
        }
    }
}

/// Faults (warn), node log lines (info) and, when verbose, transitions (debug) as `tracing` events: the
/// application's subscriber decides what is shown, and a span around the run says which episode it is.
struct Console {
    verbose: bool,
}

impl Observer for Console {
    fn on_transition(&mut self, t: f64, path: &str, from: NodeState, to: NodeState) {
        if self.verbose {
            tracing::debug!("[{t:9.3}] {path}: {from:?} → {to:?}");
        }
    }
    fn on_fault(&mut self, t: f64, path: &str, message: &str) {
        tracing::warn!("[{t:9.3}] fault in {path}: {message}");
    }
    fn on_log(&mut self, t: f64, path: &str, message: &str) {
        tracing::info!("[{t:9.3}] {path}: {message}");
    }
}

fn error_report(started: Instant, log: Option<PathBuf>, error: String) -> RunReport {
    RunReport {
        status: RunStatus::Error,
        backend_report: Default::default(),
        ticks: 0,
        wall_s: started.elapsed().as_secs_f64(),
        log,
        error: Some(error),
        faults: 0,
        interrupted: false,
        ground_truth_nodes: Vec::new(),
        failure_reason: None,
    }
}

/// A signal's name, as `kill -l` spells it.
pub fn signal_name(signal: usize) -> String {
    match signal {
        1 => "SIGHUP".into(),
        2 => "SIGINT".into(),
        15 => "SIGTERM".into(),
        n => format!("signal {n}"),
    }
}

/// Refuses a `--log` folder that already holds something: a second run appended to the first's
/// `events.jsonl` (and overwriting its `summary.json`) would make both unreadable. A missing or empty folder
/// is fine.
pub fn check_log_dir_unused(dir: &std::path::Path) -> Result<(), String> {
    match std::fs::read_dir(dir).map(|mut entries| entries.next().is_some()) {
        Ok(true) => Err(format!(
            "the log folder {} is not empty (a run log is never appended to); give --log a new or empty folder, or leave --log out for a fresh one under runs/",
            dir.display()
        )),
        Ok(false) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(format!("the log folder {}: {e}", dir.display())),
    }
}

/// The plugins, the tree and the backend, in that order; the error says which failed and why.
fn prepare(
    config: &RunConfig,
    registry: &mut Registry,
) -> Result<(tree::TreeFile, Option<Box<dyn tuck_api::Backend>>), String> {
    for plugin in &config.plugins {
        crate::plugin_loader::load_plugin(registry, plugin).map_err(|e| e.to_string())?;
    }
    let tree =
        tree::load_with(&config.tree, registry, &config.overrides).map_err(|e| e.to_string())?;
    let backend = match config.backend.as_deref() {
        None | Some("none") => None,
        Some(name) => {
            let Some(entry) = registry.backends.get(name) else {
                let known: Vec<&str> = registry.backends.keys().map(String::as_str).collect();
                return Err(format!(
                    "unknown backend `{name}`; available: none{}",
                    known.iter().map(|k| format!(", {k}")).collect::<String>()
                ));
            };
            let options = BackendOptions {
                scenario: config.scenario.clone(),
                seed: config.seed,
                settings: config.backend_settings.clone(),
            };
            Some((entry.factory)(&options).map_err(|e| format!("backend `{name}`: {e}"))?)
        }
    };
    Ok((tree, backend))
}

/// Closes the log: the `end` event and `summary.json` (the report's JSON with the tree, the faults and how
/// the run was stopped). Every path out of a run whose log exists goes through here.
fn close(
    log: &SharedLog,
    config: &RunConfig,
    report: RunReport,
    faults: &[crate::exec::Fault],
    signal: Option<&str>,
) -> RunReport {
    let faults: Vec<serde_json::Value> = faults
        .iter()
        .map(|f| json!({ "t": f.t, "path": f.path, "message": f.message }))
        .collect();
    let mut summary = report.to_json();
    summary["tree"] = json!(config.tree.display().to_string());
    summary["fault_list"] = json!(faults);
    summary["interrupted"] = json!(report.interrupted);
    if let Some(signal) = signal {
        summary["signal"] = json!(signal);
    }
    log.with(|l| {
        l.line(
            report.wall_s,
            "end",
            json!({ "status": report.status.as_str(), "error": report.error }),
        );
        if let Err(e) = l.write_summary(&summary) {
            tracing::warn!(
                "cannot write {}: {e}",
                l.dir().join("summary.json").display()
            );
        }
        if let Some(e) = l.error() {
            tracing::warn!("the run log lost events: {e}");
        }
    });
    report
}

/// Runs one episode. `stop` is polled between ticks (`tuck run` sets it on SIGINT, SIGTERM and SIGHUP):
/// running nodes are halted, the backend stopped, the log closed.
///
/// The log is opened first, so every run leaves a closed one (`start`, `end`, `summary.json`) — one whose
/// plugin, tree, backend or node could not be made too. Only a log folder that cannot be created leaves none
/// (the error names it).
pub fn run_episode(config: &RunConfig, mut registry: Registry, stop: &AtomicBool) -> RunReport {
    let started = Instant::now();
    let dir = config
        .log_dir
        .clone()
        .unwrap_or_else(|| RunLog::fresh_dir(&config.log_root));
    let log = match RunLog::create(&dir) {
        Ok(l) => SharedLog(Arc::new(Mutex::new(l.with_ticks(config.log_ticks)))),
        Err(e) => {
            return error_report(
                started,
                None,
                format!("cannot create the run log {}: {e}", dir.display()),
            )
        }
    };
    let prepared = prepare(config, &mut registry);
    log.with(|l| {
        l.line(0.0, "start", json!({
            "tree": config.tree.display().to_string(),
            "main": prepared.as_ref().ok().map(|(t, _)| t.main.clone()),
            "backend": config.backend.as_deref().unwrap_or("none"),
            "scenario": config.scenario,
            "seed": config.seed,
            "overrides": config.overrides.iter().map(ToString::to_string).collect::<Vec<_>>(),
            "plugins": registry.loaded.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
            "warnings": prepared.as_ref().ok().map(|(t, _)| t.warnings.clone()),
        }))
    });
    if let Ok((tree, _)) = &prepared {
        for w in &tree.warnings {
            tracing::warn!("{w}");
        }
    }
    let (tree, backend) = match prepared {
        Ok(p) => p,
        Err(e) => return close(&log, config, error_report(started, Some(dir), e), &[], None),
    };
    let last_words = LastWords::default();
    let options = ExecOptions {
        backend,
        observers: vec![
            Box::new(log.clone()),
            Box::new(last_words.clone()),
            Box::new(Console {
                verbose: config.verbose,
            }),
        ],
        ..ExecOptions::default()
    };
    let mut exec = match Executor::new(&tree, &registry, options) {
        Ok(e) => e,
        Err(e) => {
            let report = error_report(started, Some(dir), e.to_string());
            return close(&log, config, report, &[], None);
        }
    };
    // The tree's shape, for whoever reads the log (the monitor draws it): every node's path, in tree order.
    let t = exec.now();
    log.with(|l| l.line(t, "tree", json!({ "nodes": exec.node_paths() })));
    let mut interrupted = false;
    let mut signal = None;
    let outcome = loop {
        if stop.load(Ordering::SeqCst) {
            interrupted = true;
            signal = config
                .stop_signal
                .as_ref()
                .map(|s| s.load(Ordering::SeqCst))
                .filter(|&n| n != 0)
                .map(signal_name);
            let by = signal
                .as_deref()
                .map_or(String::new(), |s| format!(" by {s}"));
            exec.stop(&format!(
                "interrupted{by}: running nodes halted, backend stopped"
            ));
            break exec.outcome().clone();
        }
        if config.max_ticks.is_some_and(|max| exec.ticks() >= max) {
            exec.stop(&format!("tick budget of {} spent", exec.ticks()));
            break exec.outcome().clone();
        }
        match exec.tick() {
            Outcome::Running => std::thread::sleep(config.tick_period),
            done => break done,
        }
    };
    let (status, error) = match outcome {
        Outcome::Success => (RunStatus::Success, None),
        Outcome::Failure => (RunStatus::Failure, None),
        Outcome::Error(e) => (RunStatus::Error, Some(e)),
        Outcome::Running => (RunStatus::Error, Some("stopped while running".into())),
    };
    let backend_report = exec.backend_report();
    let report = RunReport {
        status,
        backend_report,
        ticks: exec.ticks(),
        wall_s: started.elapsed().as_secs_f64(),
        log: Some(dir),
        error,
        faults: exec.faults().len(),
        interrupted,
        ground_truth_nodes: exec.ground_truth_nodes(),
        failure_reason: (status == RunStatus::Failure)
            .then(|| last_words.0.lock().ok().and_then(|l| l.clone()))
            .flatten(),
    };
    close(&log, config, report, exec.faults(), signal.as_deref())
}
