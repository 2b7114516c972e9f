//! The run log records every node's transitions, bonsai-run composites included, and with `log_ticks` every
//! tick of the root, so a run can be replayed tick by tick.

use std::sync::atomic::AtomicBool;
use tuck_runtime::run::{run_episode, RunConfig, RunStatus};
use tuck_runtime::Registry;

fn events(dir: &std::path::Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(dir.join("events.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn run(name: &str, log_ticks: bool) -> Vec<serde_json::Value> {
    let root = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).unwrap();
    let tree = root.join("t.ron");
    std::fs::write(
        &tree,
        r#"(main: "t", trees: { "t": Sequence([Inverter(Check(script: "F")), Script(name: "a", script: "RRS")]) })"#,
    )
    .unwrap();
    let config = RunConfig {
        log_dir: Some(root.join("log")),
        tick_period: std::time::Duration::ZERO,
        log_ticks,
        ..RunConfig::new(&tree)
    };
    let report = run_episode(&config, Registry::with_core(), &AtomicBool::new(false));
    assert_eq!(report.status, RunStatus::Success, "{report:?}");
    events(&root.join("log"))
}

fn transitions(events: &[serde_json::Value], path: &str) -> Vec<(String, String)> {
    events
        .iter()
        .filter(|e| e["event"] == "transition" && e["path"] == path)
        .map(|e| {
            (
                e["from"].as_str().unwrap().into(),
                e["to"].as_str().unwrap().into(),
            )
        })
        .collect()
}

#[test]
fn composites_log_their_transitions_and_ticks_come_with_log_ticks() {
    let with = run("tick_log_on", true);
    let pair = |a: &str, b: &str| (a.to_string(), b.to_string());
    assert_eq!(
        transitions(&with, "t"),
        vec![pair("idle", "running"), pair("running", "success")],
        "the root Sequence"
    );
    assert_eq!(
        transitions(&with, "t/Inverter[0]"),
        vec![pair("idle", "running"), pair("running", "success")]
    );
    let ticks: Vec<(u64, String)> = with
        .iter()
        .filter(|e| e["event"] == "tick")
        .map(|e| {
            (
                e["tick"].as_u64().unwrap(),
                e["status"].as_str().unwrap().into(),
            )
        })
        .collect();
    assert_eq!(
        ticks,
        vec![
            (1, "running".into()),
            (2, "running".into()),
            (3, "success".into())
        ]
    );
    // A tick's line follows its transitions: the root's success comes before tick 3's line.
    let at = |pred: &dyn Fn(&serde_json::Value) -> bool| with.iter().position(pred).unwrap();
    assert!(
        at(&|e| e["event"] == "transition" && e["path"] == "t" && e["to"] == "success")
            < at(&|e| e["event"] == "tick" && e["tick"] == 3)
    );

    let without = run("tick_log_off", false);
    assert!(without.iter().all(|e| e["event"] != "tick"));
    assert_eq!(transitions(&without, "t").len(), 2);
}
