//! Runs `trees/recover.ron` on a simulator scenario, as `tuck run trees/recover.ron --backend sim --json`
//! does, and hands back the last-line JSON.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use tuck_runtime::run::{run_episode, RunConfig};

/// Manipulations the tree can spend at most: 6 resolutions of 2, then 3 spreading actions.
pub const ACTION_BUDGET: i64 = 6 * 2 + 3;

/// The committed trees' folder.
fn trees() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../trees")
}

/// The episode's summary (its run log under `logs`); `None` when ONNX Runtime is missing (the test says so and
/// passes, as every model test does), except under CI, where that panics as a broken library always does.
pub fn recover(scenario: &str, seed: u64, logs: &std::path::Path) -> Option<serde_json::Value> {
    run(&trees().join("recover.ron"), scenario, seed, &[], logs)
}

/// The same with `trees/recover_band.ron` (SpreadToBand's model-free spreading in place of the planner).
pub fn recover_band(
    scenario: &str,
    seed: u64,
    logs: &std::path::Path,
) -> Option<serde_json::Value> {
    run(&trees().join("recover_band.ron"), scenario, seed, &[], logs)
}

/// The same from a start state the simulator sets up (a backend setting, e.g. `("quilt", "over_face")`).
pub fn recover_from(
    scenario: &str,
    seed: u64,
    setting: (&str, &str),
    logs: &std::path::Path,
) -> Option<serde_json::Value> {
    run(
        &trees().join("recover.ron"),
        scenario,
        seed,
        &[setting],
        logs,
    )
}

/// [`recover_from`] with the committed perception's pose model swapped for pose.sim at its calibrated
/// defaults (the simulator's skeleton with BlazePose-like errors; a face under the quilt still gets guessed
/// keypoints, as from a detector that finds a person by its body): `trees/resolve.ron`'s perceive subtree
/// edited to wire the ground truth to DetectPose, written under `logs` with `recover.ron` including it.
pub fn recover_from_with_pose_sim(
    scenario: &str,
    seed: u64,
    setting: (&str, &str),
    logs: &std::path::Path,
) -> Option<serde_json::Value> {
    let trees = trees();
    let resolve = std::fs::read_to_string(trees.join("resolve.ron")).ok()?;
    let edits = [
        (
            r#"Observe(rgb: "{rgb}", depth: "{depth}", camera: "{camera}", workspace: "{workspace}")"#,
            r#"Observe(rgb: "{rgb}", depth: "{depth}", camera: "{camera}", workspace: "{workspace}", truth: "{truth}")"#,
        ),
        (
            r#"DetectPose(model: "pose.blazepose", rgb: "{rgb}", keypoints: "{kp}")"#,
            r#"DetectPose(model: "pose.sim", rgb: "{rgb}", truth: "{truth}", keypoints: "{kp}")"#,
        ),
    ];
    let mut edited = resolve;
    for (from, to) in edits {
        assert!(edited.contains(from), "resolve.ron has no {from}");
        edited = edited.replace(from, to);
    }
    std::fs::create_dir_all(logs).ok()?;
    let resolve_path = logs.join("resolve-pose-sim.ron");
    std::fs::write(&resolve_path, edited).ok()?;
    let recover = including(
        &std::fs::read_to_string(trees.join("recover.ron")).ok()?,
        &resolve_path,
    );
    let tree = logs.join("recover-pose-sim.ron");
    std::fs::write(&tree, recover).ok()?;
    run(&tree, scenario, seed, &[setting], logs)
}

/// `recover.ron`'s text with its include of `resolve.ron` pointing at `resolve` instead (so a copy written
/// elsewhere still finds it).
fn including(recover: &str, resolve: &std::path::Path) -> String {
    recover.replace(
        r#"include: ["resolve.ron"]"#,
        &format!(r#"include: [{resolve:?}]"#),
    )
}

fn run(
    tree: &std::path::Path,
    scenario: &str,
    seed: u64,
    settings: &[(&str, &str)],
    logs: &std::path::Path,
) -> Option<serde_json::Value> {
    // A library that is there but broken fails the test (as does a missing one under CI): only a machine
    // that never fetched ONNX Runtime skips.
    let test = format!("recover {scenario}");
    if !tuck_onnx::runtime_or_skip(&test).unwrap_or_else(|e| panic!("{test}: {e}")) {
        return None;
    }
    let mut c = RunConfig::new(tree);
    c.backend = Some("sim".into());
    c.scenario = Some(scenario.into());
    c.seed = seed;
    for (k, v) in settings {
        c.backend_settings.insert(k.to_string(), v.to_string());
    }
    c.tick_period = std::time::Duration::ZERO;
    c.log_dir = Some(logs.join(format!("{scenario}-{seed}")));
    let report = run_episode(&c, tuck_cli::builtins::registry(), &AtomicBool::new(false));
    Some(report.to_json())
}
