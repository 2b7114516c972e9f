//! DetectPose in a tree: pose.sim on the simulator; pose.dwpose with missing weights fails the load by name.

use std::sync::atomic::AtomicBool;
use tuck_runtime::run::{run_episode, RunConfig, RunStatus};

fn run(name: &str, tree: &str) -> tuck_runtime::run::RunReport {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let path = dir.join(format!("pose_{name}.ron"));
    std::fs::write(&path, format!("(main: \"t\", trees: {{ \"t\": {tree} }})")).unwrap();
    let mut c = RunConfig::new(&path);
    c.backend = Some("sim".into());
    c.scenario = Some("right_foot_left_arm".into());
    c.seed = 1;
    c.tick_period = std::time::Duration::ZERO;
    c.log_dir = Some(dir.join("runs").join(format!("pose_{name}")));
    // A run log appends when its folder is reused: the checks below must see this run's lines only.
    if let Some(d) = &c.log_dir {
        let _ = std::fs::remove_dir_all(d);
    }
    run_episode(&c, tuck_cli::builtins::registry(), &AtomicBool::new(false))
}

#[test]
fn pose_sim_writes_noisy_ground_truth_keypoints() {
    let report = run(
        "sim",
        r#"Sequence([Observe(rgb: "{rgb}", truth: "{truth}"), DetectPose(model: "pose.sim", noise_px: 1.5, rgb: "{rgb}", truth: "{truth}", keypoints: "{kp}")])"#,
    );
    assert_eq!(report.status, RunStatus::Success, "{:?}", report.error);
    let log = std::fs::read_to_string(report.log.unwrap().join("events.jsonl")).unwrap();
    assert!(
        log.contains("\"key\":\"kp\",\"t\"") || log.contains("\"key\":\"kp\""),
        "keypoints written"
    );
}

#[test]
fn pose_sim_without_ground_truth_is_a_clear_fault() {
    let report = run(
        "no_truth",
        r#"Sequence([Observe(rgb: "{rgb}"), DetectPose(model: "pose.sim", rgb: "{rgb}", keypoints: "{kp}")])"#,
    );
    assert_eq!(report.status, RunStatus::Failure);
    let summary = std::fs::read_to_string(report.log.unwrap().join("summary.json")).unwrap();
    assert!(summary.contains("pose.sim needs ground truth"), "{summary}");
}

#[test]
fn pose_dwpose_with_missing_weights_fails_the_load_naming_the_file_and_the_fix() {
    let report = run(
        "dwpose_missing",
        r#"Sequence([Observe(rgb: "{rgb}"), DetectPose(model: "pose.dwpose", detector: "/nowhere/yolox_l.onnx", pose: "/nowhere/dw.onnx", rgb: "{rgb}", keypoints: "{kp}")])"#,
    );
    assert_eq!(report.status, RunStatus::Error);
    let error = report.error.unwrap();
    assert!(
        error.contains("/nowhere/yolox_l.onnx")
            && error.contains("DWPose weights cannot be downloaded here"),
        "{error}"
    );
    assert!(
        error.contains(":1:"),
        "the error has the tree position: {error}"
    );
}
