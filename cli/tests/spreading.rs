//! `PlanSpreading`'s stopping score: once the cover score seen reaches `stop_at`, it fails without planning
//! (the spreading loop's "done"), and it writes the score it saw either way.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use tuck_runtime::run::{run_episode, RunConfig};

/// One episode on the `none` scenario: perceive, then plan once with `stop_at` (the simulator's own model,
/// so no ONNX Runtime is needed); its Failure is forced to Success so the score seen is logged after.
fn plan_once(name: &str, stop_at: f64) -> (serde_json::Value, String) {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("spreading")
        .join(name);
    std::fs::create_dir_all(&dir).unwrap();
    let tree = dir.join("plan.ron");
    std::fs::write(
        &tree,
        format!(
            r#"(main: "plan", trees: {{ "plan": Sequence([
            Observe(rgb: "{{rgb}}", depth: "{{depth}}", camera: "{{camera}}", workspace: "{{ws}}", truth: "{{truth}}"),
            DetectPose(model: "pose.sim", rgb: "{{rgb}}", truth: "{{truth}}", keypoints: "{{kp}}"),
            RecognizeState(rgb: "{{rgb}}", depth: "{{depth}}", keypoints: "{{kp}}", infant_mask: "{{infant}}", quilt_mask: "{{quilt}}", interferences: "{{i}}"),
            QuiltGrid(depth: "{{depth}}", quilt_mask: "{{quilt}}", camera: "{{camera}}", workspace: "{{ws}}", grid: "{{grid}}"),
            ForceSuccess(PlanSpreading(planner: "random", model: "backend", population: 4, stop_at: {stop_at:.1},
                grid: "{{grid}}", keypoints: "{{kp}}", depth: "{{depth}}", camera: "{{camera}}", workspace: "{{ws}}",
                infant_mask: "{{infant}}", quilt_mask: "{{quilt}}", plan: "{{plan}}", score_seen: "{{seen}}")),
            LogMessage(message: "seen", value: "{{seen}}"),
        ]) }})"#
        ),
    )
    .unwrap();
    let mut c = RunConfig::new(&tree);
    c.backend = Some("sim".into());
    c.scenario = Some("none".into());
    c.tick_period = std::time::Duration::ZERO;
    c.log_dir = Some(dir.join("run"));
    let _ = std::fs::remove_dir_all(dir.join("run"));
    let report = run_episode(&c, tuck_cli::builtins::registry(), &AtomicBool::new(false));
    let events = std::fs::read_to_string(dir.join("run").join("events.jsonl")).unwrap();
    (report.to_json(), events)
}

#[test]
fn spreading_stops_once_the_cover_score_seen_reaches_stop_at() {
    // The `none` scenario starts with the quilt kicked down: a cover score of about 50 seen.
    let (r, events) = plan_once("reached", 10.0);
    assert_eq!(r["status"], "success", "{r}");
    assert!(
        events.contains("reaches stop_at 10.0: done spreading"),
        "{events}"
    );
    assert!(!events.contains(r#""key":"plan""#), "no plan once done");
    let seen: f64 = events
        .split(r#""message":"seen "#)
        .nth(1)
        .and_then(|rest| rest.split('"').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no score seen logged: {events}"));
    assert!(
        events.contains(r#""key":"seen","t""#) && (35.0..65.0).contains(&seen),
        "the score seen (about 50) is written: {seen} in {events}"
    );

    let (r, events) = plan_once("not_reached", 100.0);
    assert_eq!(r["status"], "success", "{r}");
    assert!(!events.contains("done spreading"), "{events}");
    assert!(events.contains(r#""key":"plan""#), "planned: {events}");
}
