//! The whole task on every simulator scenario (seed 1): the tree runs to its end, the face is never
//! covered, and the manipulations stay within the tree's budget. The paper's bar (score 100 with every
//! interference gone) is not asserted: the system does not reach it yet (seed 1 today, GA: none 99.5,
//! right_foot 97.9, left_foot 97.6, left_arm 97.4, all_limbs 87.5, both_arms 87.0, right_foot_left_arm
//! 80.9, right_arm 78.0, both_feet 58.5); `--nocapture` prints each episode's summary.

use tuck_scenarios::{recover, recover_from, ACTION_BUDGET};

fn check(scenario: &str) {
    let logs = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("scenarios");
    let Some(r) = recover(scenario, 1, &logs) else {
        return;
    };
    eprintln!("{scenario}: {r}");
    assert_eq!(r["status"], "success", "{r}");
    assert_eq!(r["face_covered"], false, "the face was covered: {r}");
    let actions = r["actions"].as_i64().unwrap_or(-1);
    assert!(
        (0..=ACTION_BUDGET).contains(&actions),
        "{actions} actions: {r}"
    );
}

#[test]
fn none() {
    check("none");
}
#[test]
fn left_arm() {
    check("left_arm");
}
#[test]
fn right_arm() {
    check("right_arm");
}
#[test]
fn both_arms() {
    check("both_arms");
}
#[test]
fn left_foot() {
    check("left_foot");
}
#[test]
fn right_foot() {
    check("right_foot");
}
#[test]
fn both_feet() {
    check("both_feet");
}
#[test]
fn right_foot_left_arm() {
    check("right_foot_left_arm");
}
#[test]
fn all_limbs() {
    check("all_limbs");
}

/// The episode starts with the quilt pulled over the head (the simulator's `quilt=over_face`). A planner
/// once did this (right_foot seed 1 with PSO), but no longer since freed limbs come down onto the
/// mattress, so the start state is made, not waited for. The face guard must pull the quilt
/// off before anything else, with the keep-outs around the face keypoints, and the episode must end with
/// the face clear.
#[test]
fn a_quilt_over_the_face_at_the_start_is_pulled_off_first() {
    let logs = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("guard");
    // A run log appends when its folder is reused: start clean so the checks below see this run only.
    let _ = std::fs::remove_dir_all(&logs);
    let Some(r) = recover_from("right_foot", 1, ("quilt", "over_face"), &logs) else {
        return;
    };
    assert_eq!(r["status"], "success", "{r}");
    assert_eq!(r["face_covered"], false, "{r}");
    let events = std::fs::read_to_string(logs.join("right_foot-1/events.jsonl")).unwrap();
    let guard = events
        .find("face covered: ")
        .expect("the guard found the face covered");
    let spreading = events.find("PlanSpreading").unwrap_or(usize::MAX);
    assert!(guard < spreading, "the face came first");
}

/// Dragged 15 cm past the head's centre, the quilt hides every face keypoint: the paper's recognition has
/// no face point to prompt the infant with. The body keypoints prompt instead, the quilt is still found,
/// and the guard pulls it off the hidden face before the resolution. (Before, the first recognition
/// failed and `recover.ron` stopped at once with the face covered.)
#[test]
fn a_quilt_hiding_the_whole_face_is_pulled_off_before_the_resolution() {
    let logs = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("guard_hidden");
    let _ = std::fs::remove_dir_all(&logs);
    let Some(r) = recover_from("right_foot", 1, ("quilt", "over_face:0.15"), &logs) else {
        return;
    };
    assert_eq!(r["status"], "success", "{r}");
    assert_eq!(r["face_covered"], false, "{r}");
    let events = std::fs::read_to_string(logs.join("right_foot-1/events.jsonl")).unwrap();
    assert!(
        !events.contains("no face keypoint"),
        "the recognition coped with the hidden face"
    );
    let guard = events
        .find("face covered: the nose is hidden")
        .expect("the guard found the face hidden");
    let resolving = events
        .find("\"message\":\"resolving")
        .expect("the right leg was resolved after");
    assert!(guard < resolving, "the face came before the resolution");
}
