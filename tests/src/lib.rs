//! Runs `trees/recover.ron` on a simulator scenario, as `tuck run trees/recover.ron --backend sim --json`
//! does, and hands back the last-line JSON.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use tuck_runtime::run::{run_episode, RunConfig};
use tuck_runtime::Registry;

/// Manipulations the tree can spend at most: 6 resolutions of 2, then 3 spreading actions.
pub const ACTION_BUDGET: i64 = 6 * 2 + 3;

/// The episode's summary (its run log under `logs`); `None` when ONNX Runtime is missing (the test says so and passes, as every model
/// test does; CI fetches it).
pub fn recover(scenario: &str, seed: u64, logs: &std::path::Path) -> Option<serde_json::Value> {
    if !tuck_onnx::runtime_or_skip(&format!("recover {scenario}")).ok()? {
        return None;
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut c = RunConfig::new(root.join("trees/recover.ron"));
    c.backend = Some("sim".into());
    c.scenario = Some(scenario.into());
    c.seed = seed;
    c.tick_period = std::time::Duration::ZERO;
    c.log_dir = Some(logs.join(format!("{scenario}-{seed}")));
    let report = run_episode(&c, Registry::with_builtins(), &AtomicBool::new(false));
    Some(report.to_json())
}
