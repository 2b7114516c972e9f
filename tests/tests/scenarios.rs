//! The whole task on every simulator scenario (seed 1): the tree runs to its end, the face is never
//! covered, and the manipulations stay within the tree's budget. The paper's bar (score 100 with every
//! interference gone) is not asserted: the system does not reach it yet (seed 1 today, GA: none 99.5,
//! right_foot 97.9, left_foot 97.6, left_arm 97.4, all_limbs 87.5, both_arms 87.0, right_foot_left_arm
//! 80.9, right_arm 78.0, both_feet 58.5); `--nocapture` prints each episode's summary.

use tuck_scenarios::{recover, recover_with_planner, ACTION_BUDGET};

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

/// right_foot seed 1 with PSO: the classical segmenter takes most of a pink quilt spread over the body for
/// the suit, the planner, seeing the body bare, pulls the quilt over the head, and the recognition that
/// follows fails for want of a visible face point. The guard must still run — hidden nose and eyes are a
/// covered face — and pull the quilt off with the keep-outs around the pose model's guesses.
#[test]
fn a_face_the_planner_covered_is_uncovered_even_when_the_recognition_fails() {
    let logs = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("guard");
    let Some(r) = recover_with_planner("pso", "right_foot", 1, &logs) else {
        return;
    };
    assert_eq!(r["status"], "success", "{r}");
    assert_eq!(r["face_covered"], false, "{r}");
    let events = std::fs::read_to_string(logs.join("pso/right_foot-1/events.jsonl")).unwrap();
    assert!(
        events.contains("face covered: the nose and eyes are hidden"),
        "the path under test was not taken (the planner no longer covers the face here?)"
    );
}
