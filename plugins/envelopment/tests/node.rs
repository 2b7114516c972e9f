//! RecognizeState and HasInterferences in a tree on the simulator, with pose.sim and segment.sim.

use std::sync::atomic::AtomicBool;
use tuck_runtime::run::{run_episode, RunConfig, RunStatus};

fn run(name: &str, scenario: &str, tree: &str) -> tuck_runtime::run::RunReport {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let path = dir.join(format!("recognize_{name}.ron"));
    std::fs::write(&path, format!("(main: \"t\", trees: {{ \"t\": {tree} }})")).unwrap();
    let mut c = RunConfig::new(&path);
    c.backend = Some("sim".into());
    c.scenario = Some(scenario.into());
    c.seed = 1;
    c.tick_period = std::time::Duration::ZERO;
    c.log_dir = Some(dir.join("runs").join(format!("recognize_{name}")));
    // A run log appends when its folder is reused: the checks below must see this run's lines only.
    if let Some(d) = &c.log_dir {
        let _ = std::fs::remove_dir_all(d);
    }
    run_episode(&c, tuck_cli::builtins::registry(), &AtomicBool::new(false))
}

const PERCEIVE: &str = r#"Observe(rgb: "{rgb}", depth: "{depth}", truth: "{truth}"),
    DetectPose(model: "pose.sim", rgb: "{rgb}", truth: "{truth}", keypoints: "{kp}"),
    RecognizeState(segment: "segment.sim", rgb: "{rgb}", depth: "{depth}", truth: "{truth}", keypoints: "{kp}",
                   infant_mask: "{infant}", quilt_mask: "{quilt}", interferences: "{interferences}")"#;

#[test]
fn a_foot_on_the_quilt_is_an_interference_and_a_quilt_kicked_down_has_none() {
    let tree =
        format!(r#"Sequence([{PERCEIVE}, HasInterferences(interferences: "{{interferences}}")])"#);
    let report = run("foot", "right_foot", &tree);
    assert_eq!(report.status, RunStatus::Success, "{:?}", report.error);
    let log = std::fs::read_to_string(report.log.unwrap().join("events.jsonl")).unwrap();
    assert!(log.contains("interferences: [\\\"RightLeg\\\"]"), "{log}");

    let report = run("none", "none", &tree);
    assert_eq!(report.status, RunStatus::Failure, "{:?}", report.error);
}

#[test]
fn the_segment_node_answers_a_prompt() {
    let tree = r#"Sequence([Observe(rgb: "{rgb}", depth: "{depth}", truth: "{truth}"),
        DetectPose(model: "pose.sim", rgb: "{rgb}", truth: "{truth}", keypoints: "{kp}"),
        Segment(segment: "segment.sim", rgb: "{rgb}", truth: "{truth}", positive: "{kp}", mask: "{m}")])"#;
    let report = run("segment", "none", tree);
    assert_eq!(report.status, RunStatus::Success, "{:?}", report.error);
}

#[test]
fn segment_sam_with_missing_weights_fails_the_load_naming_the_file() {
    let tree = r#"Sequence([Observe(rgb: "{rgb}", truth: "{truth}"), DetectPose(model: "pose.sim", rgb: "{rgb}", truth: "{truth}", keypoints: "{kp}"),
        Segment(segment: "segment.sam", sam_encoder: "/nowhere/sam_encoder.onnx", sam_decoder: "/nowhere/sam_decoder.onnx", rgb: "{rgb}", positive: "{kp}", mask: "{m}")])"#;
    let report = run("sam_missing", "none", tree);
    assert_eq!(report.status, RunStatus::Error);
    let error = report.error.unwrap();
    assert!(error.contains("/nowhere/sam_encoder.onnx"), "{error}");
}
