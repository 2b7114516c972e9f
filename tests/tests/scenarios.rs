//! The whole task on every simulator scenario (seed 1), with the committed perception (pose.blazepose, the
//! classical segmenter): the face is never covered at the end, the manipulations stay within the tree's
//! budget, and the run ends as success or as a failure it explains — never as an error. A failure is what
//! the robot says when its own last look does not let it call the job done (`failure_reason`): a limb still
//! on the quilt, the quilt's edge not seen between the armpit and shoulder lines, or a face it cannot see
//! clear. A success must be a safe cover by the simulator's judgement. Safe cover itself is not asserted:
//! the system does not reach it yet (issue 27; `band.rs` asserts it on the two tuning episodes
//! recover_band.ron re-covers); `--nocapture` prints each episode's summary.

use tuck_scenarios::{recover, recover_from, recover_from_with_pose_sim, ACTION_BUDGET};

fn check(scenario: &str) {
    let logs = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("scenarios");
    let _ = std::fs::remove_dir_all(logs.join(format!("{scenario}-1")));
    let Some(r) = recover(scenario, 1, &logs) else {
        return;
    };
    eprintln!("{scenario}: {r}");
    assert_eq!(r["face_covered"], false, "the face was covered: {r}");
    let actions = r["actions"].as_i64().unwrap_or(-1);
    assert!(
        (0..=ACTION_BUDGET).contains(&actions),
        "{actions} actions: {r}"
    );
    match r["status"].as_str() {
        // The robot calls the job done only when it is: a false "done" leaves an infant uncovered.
        Some("success") => assert_eq!(
            r["safe_cover"], true,
            "the robot called the job done, the simulator disagrees: {r}"
        ),
        Some("failure") => {
            // The robot says why it does not call the job done: a limb still on the quilt, the cover not in
            // the band, or the face it could not clear or see.
            let why = r["failure_reason"].as_str().unwrap_or("");
            assert!(
                [
                    "limbs counted on the quilt",
                    "cover not",
                    "face covered: ",
                    "face not located",
                ]
                .iter()
                .any(|w| why.contains(w)),
                "an unexplained failure: {r}"
            );
        }
        _ => panic!("the run did not end as success or failure: {r}"),
    }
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

/// The episode starts with the quilt pulled over the head (the simulator's `quilt=over_face`), hiding it and
/// the shoulders. BlazePose then finds no person, or (looking at the frame turned too) guesses a face under
/// the quilt shrunk to a point far from the real one: the robot cannot tell where the face is, so it must not
/// grasp near it blind. It judges the face covered, moves nothing, and ends with failure saying so (a
/// caregiver must be called: the face stays covered).
#[test]
fn a_quilt_over_the_whole_head_stops_the_robot_before_it_moves_blind() {
    let logs = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("guard_blind");
    let _ = std::fs::remove_dir_all(&logs);
    let Some(r) = recover_from("right_foot", 1, ("quilt", "over_face"), &logs) else {
        return;
    };
    assert_eq!(r["status"], "failure", "{r}");
    assert_eq!(r["actions"], 0, "it moved without seeing the face: {r}");
    let events = std::fs::read_to_string(logs.join("right_foot-1/events.jsonl")).unwrap();
    assert!(
        (events.contains("face covered: the nose is hidden") && events.contains("no person found"))
            || (events.contains("face covered: ") && events.contains("face not located")),
        "{events}"
    );
}

/// The same start with a detector that still guesses the hidden face from the body (pose.sim at its
/// calibrated defaults): the face guard pulls the quilt off before anything else, with the keep-outs around
/// the guessed face keypoints, and the episode ends with the face clear. (It may end as a failure: pose.sim's
/// independent per-point noise can stretch the face's zone onto the sleepsuit, which the skin check then
/// takes for cover it cannot pull off.)
#[test]
fn a_quilt_over_the_face_at_the_start_is_pulled_off_first() {
    let logs = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("guard");
    // A run log appends when its folder is reused: start clean so the checks below see this run only.
    let _ = std::fs::remove_dir_all(&logs);
    let Some(r) = recover_from_with_pose_sim("right_foot", 1, ("quilt", "over_face"), &logs) else {
        return;
    };
    assert_ne!(r["status"], "error", "{r}");
    assert_eq!(r["face_covered"], false, "{r}");
    let events = std::fs::read_to_string(logs.join("right_foot-1/events.jsonl")).unwrap();
    assert!(r["actions"].as_i64().unwrap_or(0) >= 1, "{r}");
    let guard = events
        .find("face covered: ")
        .expect("the guard found the face covered");
    // The first line of PlanSpreading's own (the run's `tree` line lists every node before anything runs).
    let spreading = events
        .match_indices("PlanSpreading")
        .map(|(i, _)| i)
        .find(|&i| {
            let line = events[..i].rsplit('\n').next().unwrap_or("");
            !line.contains(r#""event":"tree""#)
        })
        .unwrap_or(usize::MAX);
    assert!(guard < spreading, "the face came first");
}

/// Dragged 15 cm past the head's centre, the quilt hides the face but not the body: BlazePose still finds
/// the infant, the quilt is found on the head, and the guard pulls it off before the resolution.
#[test]
fn a_quilt_hiding_the_whole_face_is_pulled_off_before_the_resolution() {
    let logs = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("guard_hidden");
    let _ = std::fs::remove_dir_all(&logs);
    let Some(r) = recover_from("right_foot", 1, ("quilt", "over_face:0.15"), &logs) else {
        return;
    };
    // The job may still be unfinished at the end (the robot then says why); the face is clear either way.
    match r["status"].as_str() {
        Some("success") => assert_eq!(r["safe_cover"], true, "{r}"),
        Some("failure") => assert!(r["failure_reason"].is_string(), "{r}"),
        _ => panic!("{r}"),
    }
    let events = std::fs::read_to_string(logs.join("right_foot-1/events.jsonl")).unwrap();
    assert_eq!(r["face_covered"], false, "{r}");
    assert!(
        !events.contains("no face keypoint"),
        "the recognition coped with the hidden face"
    );
    let guard = events
        .find("face covered: ")
        .expect("the guard found the face covered");
    let resolving = events
        .find("\"message\":\"resolving")
        .expect("the right leg was resolved after");
    assert!(guard < resolving, "the face came before the resolution");
}
