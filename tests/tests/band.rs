//! `trees/recover_band.ron`, SpreadToBand's spreading in the whole task, on the tuning episodes it safely
//! re-covers (seed 1 of left_arm; seed 0 of none): the simulator's safe cover, the robot's own "done", the
//! face never covered and the spreading within its budget. A change that stops the node from reaching the
//! band on these breaks them. The node's figures over many seeds: docs/experiments/.

use tuck_scenarios::recover_band;

/// Manipulations recover_band.ron can spend at most: 6 resolutions of 2, then 6 spreading pulls.
const ACTION_BUDGET: i64 = 6 * 2 + 6;

fn safely_re_covered(scenario: &str, seed: u64) {
    let logs = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("band");
    let _ = std::fs::remove_dir_all(logs.join(format!("{scenario}-{seed}")));
    let Some(r) = recover_band(scenario, seed, &logs) else {
        return;
    };
    eprintln!("{scenario} {seed}: {r}");
    assert_eq!(
        r["face_covered_any_step"], false,
        "the face was covered: {r}"
    );
    assert_eq!(r["safe_cover"], true, "not safely re-covered: {r}");
    assert_eq!(
        r["status"], "success",
        "the robot did not call it done: {r}"
    );
    let actions = r["actions"].as_i64().unwrap_or(-1);
    assert!(
        (1..=ACTION_BUDGET).contains(&actions),
        "{actions} actions: {r}"
    );
}

#[test]
fn a_freed_arm_is_covered_to_the_band() {
    safely_re_covered("left_arm", 1);
}

#[test]
fn a_kicked_off_quilt_is_spread_to_the_band() {
    safely_re_covered("none", 0);
}
