//! Ground truth declared: which nodes read the simulator's truth (`tuck validate`, `tuck run --json`), the
//! runtime refusing a read by a node that did not declare it, and pose models and segmenters named in a tree
//! checked against the registry with "did you mean".

use std::path::PathBuf;
use std::process::Command;
use std::sync::atomic::AtomicBool;
use tuck_api::{
    Context, Manifest, Node, NodeError, NodeResult, NodeType, Params, Registrar, Status, Ty,
};
use tuck_runtime::run::{run_episode, RunConfig};
use tuck_runtime::{tree, Registry};

fn write_tree(name: &str, body: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("ground_truth");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.ron"));
    std::fs::write(&path, format!("(main: \"t\", trees: {{ \"t\": {body} }})")).unwrap();
    path
}

fn run(path: &PathBuf, registry: Registry) -> serde_json::Value {
    let mut c = RunConfig::new(path);
    c.backend = Some("sim".into());
    c.scenario = Some("right_foot_left_arm".into());
    c.seed = 3;
    c.tick_period = std::time::Duration::ZERO;
    let log = path.with_extension("runs");
    let _ = std::fs::remove_dir_all(&log);
    c.log_dir = Some(log);
    run_episode(&c, registry, &AtomicBool::new(false)).to_json()
}

const SIM_TREE: &str = r#"Sequence([
    Observe(rgb: "{rgb}", depth: "{depth}", truth: "{truth}"),
    DetectPose(model: "pose.sim", rgb: "{rgb}", truth: "{truth}", keypoints: "{kp}"),
    Segment(segment: "segment.sim", rgb: "{rgb}", truth: "{truth}", positive: "{kp}", mask: "{m}"),
    Segment(segment: "segment.classical", rgb: "{rgb}", depth: "{depth}", positive: "{kp}", mask: "{m2}"),
])"#;

#[test]
fn the_nodes_that_read_ground_truth_are_listed_by_their_tree_paths() {
    let path = write_tree("sim", SIM_TREE);
    let mut registry = tuck_cli::builtins::registry();
    let t = tree::load(&path, &mut registry).unwrap();
    let listed = tree::ground_truth_nodes(&t, &registry);
    assert_eq!(
        listed,
        ["t/DetectPose[1]", "t/Segment[2]"],
        "pose.sim and segment.sim read truth, segment.classical does not"
    );
    // The run reports the same paths (the executor's), on its --json line.
    let j = run(&path, tuck_cli::builtins::registry());
    assert_eq!(j["status"], "success", "{j}");
    assert_eq!(j["ground_truth_nodes"], serde_json::json!(listed), "{j}");
}

#[test]
fn a_tree_with_blazepose_and_the_classical_segmenter_reads_no_ground_truth() {
    let path = write_tree(
        "real",
        r#"Sequence([
            Observe(rgb: "{rgb}", depth: "{depth}", truth: "{truth}"),
            DetectPose(model: "pose.blazepose", rgb: "{rgb}", truth: "{truth}", keypoints: "{kp}"),
            RecognizeState(segment: "segment.classical", rgb: "{rgb}", depth: "{depth}", truth: "{truth}",
                           keypoints: "{kp}", interferences: "{i}"),
        ])"#,
    );
    let mut registry = tuck_cli::builtins::registry();
    let t = tree::load(&path, &mut registry).unwrap();
    assert!(tree::ground_truth_nodes(&t, &registry).is_empty());
    // `{truth}` still connected to both: a warning each, at the node, saying to disconnect it.
    assert_eq!(t.warnings.len(), 2, "{:?}", t.warnings);
    for (w, node) in t.warnings.iter().zip(["DetectPose", "RecognizeState"]) {
        assert!(
            w.contains(&format!("`{{truth}}` carries the simulator's ground truth, which {node} here does not read as configured")) && w.contains("disconnect it"),
            "{w}"
        );
    }
    // An ablation switch makes the same node a reader.
    let ablation = write_tree(
        "ablation",
        r#"Sequence([
            Observe(rgb: "{rgb}", truth: "{truth}"),
            DetectPose(model: "pose.blazepose", rgb: "{rgb}", keypoints: "{kp}"),
            RecognizeState(from_truth: true, rgb: "{rgb}", truth: "{truth}", keypoints: "{kp}", interferences: "{i}"),
        ])"#,
    );
    let t = tree::load(&ablation, &mut registry).unwrap();
    assert_eq!(
        tree::ground_truth_nodes(&t, &registry),
        ["t/RecognizeState[2]"]
    );
    if !tuck_onnx::runtime_or_skip(
        "a_tree_with_blazepose_and_the_classical_segmenter_reads_no_ground_truth",
    )
    .unwrap()
    {
        return;
    }
    // Connected but never read: BlazePose and the classical segmenter look at the image only.
    let j = run(&path, tuck_cli::builtins::registry());
    assert_eq!(j["ground_truth_nodes"], serde_json::json!([]), "{j}");
    assert_ne!(j["status"], "error", "{j}");
}

#[test]
fn tuck_validate_lists_the_nodes_that_read_ground_truth() {
    let out = Command::new(env!("CARGO_BIN_EXE_tuck"))
        .args(["validate"])
        .arg(write_tree("validate", SIM_TREE))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    assert!(
        stdout.contains("ground truth: read by 2 node(s):\n  t/DetectPose[1]\n  t/Segment[2]\n"),
        "{stdout}"
    );
    let out = Command::new(env!("CARGO_BIN_EXE_tuck"))
        .args(["validate"])
        .arg(write_tree(
            "validate_none",
            r#"Sequence([Observe(rgb: "{rgb}"), DetectPose(model: "pose.blazepose", rgb: "{rgb}", keypoints: "{kp}")])"#,
        ))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("ground truth: read by no node"), "{stdout}");
}

#[test]
fn misspelt_pose_models_and_segmenters_are_refused_when_the_tree_loads() {
    for (body, needle) in [
        (
            r#"DetectPose(model: "pose.blazpose", rgb: "{rgb}", keypoints: "{kp}")"#,
            "unknown pose model `pose.blazpose` (did you mean `pose.blazepose`?)",
        ),
        (
            r#"Segment(segment: "segment.clasical", rgb: "{rgb}", positive: "{kp}", mask: "{m}")"#,
            "unknown segmenter `segment.clasical` (did you mean `segment.classical`?)",
        ),
        (
            r#"RecognizeState(segment: "segment.simm", rgb: "{rgb}", keypoints: "{kp}", interferences: "{i}")"#,
            "unknown segmenter `segment.simm` (did you mean `segment.sim`?)",
        ),
    ] {
        let path = write_tree("misspelt", body);
        let e = tree::load(&path, &mut tuck_cli::builtins::registry())
            .unwrap_err()
            .to_string();
        assert!(e.contains(needle), "{needle:?} not in {e}");
        assert!(e.contains("available: "), "{e}");
    }
}

/// Reads its `map` input; declares ground truth only when built as [`Declared`].
struct ReadsMap;

fn reads_map(name: &str) -> Manifest {
    Manifest::action(name, "reads a map").optional_input("map", Ty::Map, "any map")
}

impl NodeType for ReadsMap {
    fn manifest() -> Manifest {
        reads_map("ReadsMap")
    }
    fn create(_: &Params) -> Result<Self, NodeError> {
        Ok(ReadsMap)
    }
}

impl Node for ReadsMap {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        ctx.read("map")?;
        Ok(Status::Success)
    }
}

struct Declared;

impl NodeType for Declared {
    fn manifest() -> Manifest {
        reads_map("ReadsTruth").uses_ground_truth()
    }
    fn create(_: &Params) -> Result<Self, NodeError> {
        Ok(Declared)
    }
}

impl Node for Declared {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        ReadsMap.on_start(ctx)
    }
}

fn with_readers() -> Registry {
    let mut registry = tuck_cli::builtins::registry();
    let mut r = Registrar::new("test");
    r.node::<ReadsMap>().unwrap();
    r.node::<Declared>().unwrap();
    registry.add(r).unwrap();
    registry
}

#[test]
fn a_node_that_does_not_declare_ground_truth_cannot_read_it() {
    let undeclared = write_tree(
        "undeclared",
        r#"Sequence([Observe(rgb: "{rgb}", truth: "{truth}"), ReadsMap(map: "{truth}")])"#,
    );
    let j = run(&undeclared, with_readers());
    assert_eq!(j["status"], "failure", "{j}");
    assert_eq!(j["faults"], 1, "{j}");
    let summary =
        std::fs::read_to_string(PathBuf::from(j["log"].as_str().unwrap()).join("summary.json"))
            .unwrap();
    assert!(
        summary.contains("the simulator's ground truth, but the node does not declare reading it"),
        "{summary}"
    );
    assert_eq!(j["ground_truth_nodes"], serde_json::json!([]), "{j}");

    // The same read from a node whose manifest declares it, and a truth-free map for the undeclared one.
    let declared = write_tree(
        "declared",
        r#"Sequence([Observe(rgb: "{rgb}", truth: "{truth}"), ReadsTruth(map: "{truth}"), ReadsMap(map: "{other}")])"#,
    );
    let j = run(&declared, with_readers());
    assert_eq!(j["status"], "success", "{j}");
    assert_eq!(
        j["ground_truth_nodes"],
        serde_json::json!(["t/ReadsTruth[1]"]),
        "{j}"
    );
}
