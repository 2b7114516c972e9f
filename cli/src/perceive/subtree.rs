//! The tree's own `perceive` subtree, run as a tree of its own over the simulator: loaded from the tree file,
//! its parameters overridden in memory (`--pose`, `--segment`, …; nothing is written next to the tree), and
//! for one episode ticked to its end, with the observation it took kept for the scoring.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tuck_api::{Backend, BackendError, BackendOptions, Manipulation, Motion, Observation, Value};
use tuck_runtime::observer::Observer;
use tuck_runtime::tree::{LeafSpec, NodeSpec, NodeSpecKind, TreeFile};
use tuck_runtime::{ExecOptions, Executor, Outcome, Registry};

/// The subtree `tuck perceive` runs by default (trees/resolve.ron's name for observe → pose → recognition).
pub const PERCEIVE: &str = "perceive";

const DETECT_POSE: &str = "DetectPose";
const RECOGNIZE: &str = "RecognizeState";
const OBSERVE: &str = "Observe";

/// A perceive subtree never waits on the arm; a run still ticking after this long is stuck.
const MAX_RUN: Duration = Duration::from_secs(300);

/// One parameter of every `node` in the perceive subtree set from a command-line flag.
pub struct Override {
    pub flag: &'static str,
    pub node: &'static str,
    pub param: &'static str,
    pub value: Value,
}

/// The perceive subtree, ready to run, and the blackboard keys it writes what is scored into.
#[derive(Clone)]
pub struct Perceive {
    tree: TreeFile,
    /// The pose model DetectPose runs (after overrides).
    pub pose: String,
    /// The segmenter RecognizeState runs; `None` without a RecognizeState.
    pub segment: Option<String>,
    keys: Keys,
}

#[derive(Clone, Default)]
struct Keys {
    rgb: Option<String>,
    keypoints: String,
    infant: Option<String>,
    quilt: Option<String>,
    quilt_points: Option<String>,
    interferences: Option<String>,
}

/// What one run of the subtree left behind.
pub struct Run {
    /// The observation Observe took (the ground truth included, wired in the tree or not).
    pub observation: Observation,
    /// The subtree's blackboard values by role (`None`: not written, e.g. no person found).
    pub rgb: Option<Value>,
    pub keypoints: Option<Value>,
    pub infant: Option<Value>,
    pub quilt: Option<Value>,
    pub quilt_points: Option<Value>,
    pub interferences: Option<Value>,
    /// The subtree's faults and an error outcome, as messages.
    pub errors: Vec<String>,
    /// From the observation to the end: the perception's time, the render left out.
    pub seconds: f64,
}

/// The leaves of `tree`'s `name` and of every subtree it calls, in tree order (each tree once).
fn leaves<'a>(tree: &'a TreeFile, name: &str, seen: &mut Vec<String>, out: &mut Vec<&'a LeafSpec>) {
    if seen.iter().any(|s| s == name) {
        return;
    }
    seen.push(name.to_string());
    fn walk<'a>(
        tree: &'a TreeFile,
        spec: &'a NodeSpec,
        seen: &mut Vec<String>,
        out: &mut Vec<&'a LeafSpec>,
    ) {
        match &spec.kind {
            NodeSpecKind::Leaf(l) => out.push(l),
            NodeSpecKind::Control(_, children) => {
                for c in children {
                    walk(tree, c, seen, out);
                }
            }
            NodeSpecKind::SubTree { id, .. } => leaves(tree, id, seen, out),
        }
    }
    if let Some(spec) = tree.trees.get(name) {
        walk(tree, spec, seen, out);
    }
}

/// Names of the trees the subtree `name` runs: itself and those it calls.
fn reachable(tree: &TreeFile, name: &str) -> Vec<String> {
    let mut seen = Vec::new();
    leaves(tree, name, &mut seen, &mut Vec::new());
    seen
}

fn leaves_mut<'a>(spec: &'a mut NodeSpec, out: &mut Vec<&'a mut LeafSpec>) {
    match &mut spec.kind {
        NodeSpecKind::Leaf(l) => out.push(l),
        NodeSpecKind::Control(_, children) => {
            for c in children {
                leaves_mut(c, out);
            }
        }
        NodeSpecKind::SubTree { .. } => {}
    }
}

/// `f` on every `node` leaf of the trees `names`; how many there were.
fn each_leaf(
    tree: &mut TreeFile,
    names: &[String],
    node: &str,
    mut f: impl FnMut(&mut LeafSpec),
) -> usize {
    let mut hits = 0;
    for name in names {
        let Some(root) = tree.trees.get_mut(name) else {
            continue;
        };
        let mut found = Vec::new();
        leaves_mut(root, &mut found);
        for leaf in found.into_iter().filter(|l| l.name == node) {
            f(leaf);
            hits += 1;
        }
    }
    hits
}

fn text(leaf: &LeafSpec, param: &str) -> Option<String> {
    match leaf.params.values.get(param) {
        Some(Value::Text(t)) => Some(t.clone()),
        _ => None,
    }
}

impl Perceive {
    /// Loads `path` (its plugins into `registry`), takes its tree `subtree` and applies `overrides`,
    /// each checked as the loader checks a parameter written in the file. `no_depth` unbinds
    /// RecognizeState's depth.
    pub fn load(
        path: &Path,
        subtree: &str,
        registry: &mut Registry,
        overrides: &[Override],
        no_depth: bool,
    ) -> Result<Self, String> {
        let mut tree = tuck_runtime::tree::load(path, registry).map_err(|e| e.to_string())?;
        if !tree.trees.contains_key(subtree) {
            return Err(format!(
                "{}: the tree file has no `{subtree}` tree to run (trees: {}); tuck perceive runs a file's perceive subtree, as trees/resolve.ron defines it (--subtree names another)",
                path.display(),
                tree.trees.keys().cloned().collect::<Vec<_>>().join(", ")
            ));
        }
        let names = reachable(&tree, subtree);
        for o in overrides {
            let spec = registry
                .manifest(o.node)
                .and_then(|m| m.find_param(o.param))
                .ok_or_else(|| {
                    format!(
                        "{}: {} sets {}'s `{}`, which no registered node has",
                        path.display(),
                        o.flag,
                        o.node,
                        o.param
                    )
                })?;
            spec.check(&o.value)
                .map_err(|e| format!("{} {}: {e}", o.flag, show(&o.value)))?;
            if let (Some(kind), Value::Text(word)) = (spec.refers, &o.value) {
                registry
                    .check_reference(kind, word)
                    .map_err(|e| format!("{}: {e}", o.flag))?;
            }
            let value =
                o.value.clone().coerce(spec.ty).ok_or_else(|| {
                    format!("{} {}: expected {}", o.flag, show(&o.value), spec.ty)
                })?;
            let hits = each_leaf(&mut tree, &names, o.node, |leaf| {
                leaf.params
                    .values
                    .insert(o.param.to_string(), value.clone());
            });
            if hits == 0 {
                return Err(format!(
                    "{}: {} sets {}'s `{}`, and the subtree `{subtree}` has no {}",
                    path.display(),
                    o.flag,
                    o.node,
                    o.param,
                    o.node
                ));
            }
        }
        if no_depth {
            each_leaf(&mut tree, &names, RECOGNIZE, |leaf| {
                leaf.inputs.remove("depth");
            });
        }
        tree.main = subtree.to_string();
        let pose_flag = overrides
            .iter()
            .any(|o| o.node == DETECT_POSE && o.param == "model");
        Self::from_tree(tree, path, pose_flag)
    }

    /// Finds what is scored in the subtree and checks that a model reading ground truth gets it.
    /// `pose_flag`: the pose model came from `--pose` (the message about its truth port says so).
    fn from_tree(tree: TreeFile, path: &Path, pose_flag: bool) -> Result<Self, String> {
        let mut all = Vec::new();
        leaves(&tree, &tree.main, &mut Vec::new(), &mut all);
        let output = |leaf: &LeafSpec, port: &str| leaf.outputs.get(port).cloned();
        let Some(pose) = all.iter().rev().find(|l| l.name == DETECT_POSE) else {
            return Err(format!(
                "{}: the subtree `{}` has no DetectPose, so there is no pose to score",
                path.display(),
                tree.main
            ));
        };
        let pose_model = text(pose, "model").unwrap_or_default();
        let keypoints = output(pose, "keypoints").ok_or_else(|| {
            format!(
                "{}: the subtree `{}`'s DetectPose writes its keypoints nowhere",
                path.display(),
                tree.main
            )
        })?;
        // pose.sim (and segment.sim) copy ground truth: without the port they fail on every frame.
        let wants_truth = |leaf: &LeafSpec, what: &str| {
            if leaf.inputs.contains_key("truth") {
                Ok(())
            } else {
                Err(format!(
                    "{}: the subtree `{}`'s {} runs {what}, which reads the simulator's ground truth through its `truth` port, and the tree does not connect it; wire `truth: \"{{truth}}\"` from Observe, or pick another model",
                    path.display(),
                    tree.main,
                    leaf.name
                ))
            }
        };
        if pose_model == "pose.sim" {
            wants_truth(
                pose,
                if pose_flag {
                    "pose.sim (--pose)"
                } else {
                    "pose.sim"
                },
            )?;
        }
        let recognize = all.iter().rev().find(|l| l.name == RECOGNIZE);
        let segment = recognize.and_then(|r| text(r, "segment"));
        if let Some(r) = recognize {
            if segment.as_deref() == Some("segment.sim") {
                wants_truth(r, "segment.sim")?;
            }
            if matches!(r.params.values.get("from_truth"), Some(Value::Bool(true))) {
                wants_truth(r, "from_truth")?;
            }
        }
        let keys = Keys {
            rgb: all
                .iter()
                .find(|l| l.name == OBSERVE)
                .and_then(|l| output(l, "rgb")),
            keypoints,
            infant: recognize.and_then(|r| output(r, "infant_mask")),
            quilt: recognize.and_then(|r| output(r, "quilt_mask")),
            quilt_points: recognize.and_then(|r| output(r, "quilt_points")),
            interferences: recognize.and_then(|r| output(r, "interferences")),
        };
        Ok(Perceive {
            tree,
            pose: pose_model,
            segment,
            keys,
        })
    }

    /// One episode: a fresh `backend` on `scenario` and `seed`, the subtree ticked to its end. An error
    /// here (the tree cannot be built, no observation) voids the episode; the subtree's own faults are in
    /// [`Run::errors`].
    pub fn run(
        &self,
        registry: &Registry,
        backend: &str,
        scenario: &str,
        seed: u64,
        log: Option<Box<dyn Observer>>,
    ) -> Result<Run, String> {
        let entry = registry
            .backends
            .get(backend)
            .ok_or_else(|| format!("unknown backend `{backend}`"))?;
        let inner = (entry.factory)(&BackendOptions {
            scenario: Some(scenario.into()),
            seed,
            settings: BTreeMap::new(),
        })
        .map_err(|e| format!("backend `{backend}`: {e}"))?;
        let seen = Arc::new(Mutex::new(None));
        let options = ExecOptions {
            backend: Some(Box::new(Recording {
                inner,
                seen: seen.clone(),
            })),
            observers: log.into_iter().collect(),
            ..ExecOptions::default()
        };
        let mut exec = Executor::new(&self.tree, registry, options).map_err(|e| e.to_string())?;
        let started = Instant::now();
        let outcome = loop {
            match exec.tick() {
                Outcome::Running if started.elapsed() > MAX_RUN => {
                    exec.stop("the perceive subtree is still running");
                    break Outcome::Error(format!(
                        "the perceive subtree was still running after {} s",
                        MAX_RUN.as_secs()
                    ));
                }
                Outcome::Running => std::thread::sleep(Duration::from_millis(1)),
                done => break done,
            }
        };
        let end = Instant::now();
        let mut errors: Vec<String> = exec
            .faults()
            .iter()
            .map(|f| format!("{}: {}", f.path, f.message))
            .collect();
        if let Outcome::Error(e) = outcome {
            errors.push(e);
        }
        let (observation, observed_at) = seen
            .lock()
            .map_err(|_| "the observation was lost".to_string())?
            .take()
            .ok_or_else(|| match errors.first() {
                Some(e) => format!("the perceive subtree took no observation: {e}"),
                None => "the perceive subtree took no observation (it has no Observe)".into(),
            })?;
        let bb = exec.blackboard();
        let get = |key: &Option<String>| key.as_deref().and_then(|k| bb.by_name(k)).cloned();
        Ok(Run {
            observation,
            rgb: get(&self.keys.rgb),
            keypoints: bb.by_name(&self.keys.keypoints).cloned(),
            infant: get(&self.keys.infant),
            quilt: get(&self.keys.quilt),
            quilt_points: get(&self.keys.quilt_points),
            interferences: get(&self.keys.interferences),
            errors,
            seconds: end.saturating_duration_since(observed_at).as_secs_f64(),
        })
    }
}

/// A value as a flag gave it, for messages.
fn show(v: &Value) -> String {
    match v {
        Value::Text(t) => format!("{t:?}"),
        Value::Float(x) => x.to_string(),
        Value::Int(i) => i.to_string(),
        other => format!("<{}>", other.ty()),
    }
}

/// The backend, passed through, keeping the last observation (with its ground truth) for the scoring: the
/// subtree need not wire `truth` for tuck perceive to score it.
struct Recording {
    inner: Box<dyn Backend>,
    seen: Arc<Mutex<Option<(Observation, Instant)>>>,
}

impl Backend for Recording {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn observe(&mut self) -> Result<Observation, BackendError> {
        let obs = self.inner.observe()?;
        if let Ok(mut seen) = self.seen.lock() {
            *seen = Some((obs.clone(), Instant::now()));
        }
        Ok(obs)
    }
    fn start(&mut self, manipulation: &Manipulation) -> Result<(), BackendError> {
        self.inner.start(manipulation)
    }
    fn poll(&mut self) -> Result<Motion, BackendError> {
        self.inner.poll()
    }
    fn stop(&mut self) -> Result<(), BackendError> {
        self.inner.stop()
    }
    fn forward_model(&mut self) -> Option<Box<dyn tuck_api::ForwardModel>> {
        self.inner.forward_model()
    }
    fn episode_report(&mut self) -> BTreeMap<String, Value> {
        self.inner.episode_report()
    }
}
