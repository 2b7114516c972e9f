//! The resolution primitives with perception in the loop: the committed resolutions with the perfect pose
//! oracle (`trees/ablations/resolve_pose_oracle.ron`, `resolve_high_lift_pose_oracle.ron`: pose.sim with no
//! error, the classical segmenter) on the simulator free a limb from the quilt — ground truth decides —
//! without covering the face. The oracle keeps each pinned episode about its primitive, not about the pose
//! detector's misses (those are measured by `tuck eval` on the committed trees).

use std::sync::atomic::AtomicBool;
use tuck_runtime::run::{run_episode, RunConfig};

/// A tree file of the project's `trees/`.
fn committed(file: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../trees")
        .join(file)
}

/// One episode of `trees/ablations/resolve_pose_oracle.ron`, logged in `runs/resolve-SCENARIO-SEED`.
fn resolve(scenario: &str, seed: u64) -> serde_json::Value {
    let log = format!("resolve-{scenario}-{seed}");
    run(
        &committed("ablations/resolve_pose_oracle.ron"),
        scenario,
        seed,
        &log,
    )
}

/// One episode of `trees/ablations/resolve_high_lift_pose_oracle.ron`, logged in
/// `runs/resolve_high_lift-SCENARIO-SEED`.
fn high_lift(scenario: &str, seed: u64) -> serde_json::Value {
    let log = format!("resolve_high_lift-{scenario}-{seed}");
    run(
        &committed("ablations/resolve_high_lift_pose_oracle.ron"),
        scenario,
        seed,
        &log,
    )
}

/// One episode of `trees/ablations/resolve_high_lift_pose_oracle.ron` as it was before the legs' grasp moved ahead
/// ([`BEFORE_AHEAD`]), logged in `runs/high-lift-before-ahead-SCENARIO-SEED`.
fn high_lift_before_ahead(scenario: &str, seed: u64) -> serde_json::Value {
    let log = format!("high-lift-before-ahead-{scenario}-{seed}");
    run_edits(
        "ablations/resolve_high_lift_pose_oracle.ron",
        &BEFORE_AHEAD,
        scenario,
        seed,
        &log,
    )
}

/// [`high_lift_before_ahead`] without `keep_seen` (nor `retry_hidden`, which also resolves limbs out of
/// view), logged in `runs/high-lift-unseen-SCENARIO-SEED`.
fn high_lift_without_keep_seen(scenario: &str, seed: u64) -> serde_json::Value {
    let log = format!("high-lift-unseen-{scenario}-{seed}");
    let edit = (
        "keep_seen: true, retry_hidden: true,",
        "keep_seen: false, retry_hidden: false,",
    );
    run_edits(
        "ablations/resolve_high_lift_pose_oracle.ron",
        &on_the_tree_before_ahead(&[edit]),
        scenario,
        seed,
        &log,
    )
}

/// One episode of a committed tree with one edit (`from` → `to`, which must occur), written to
/// `LOG.ron` (one file per test: tests run in parallel) and logged in `runs/LOG`.
fn run_edited(
    file: &str,
    edit: (&str, &str),
    scenario: &str,
    seed: u64,
    log: &str,
) -> serde_json::Value {
    run_edits(file, &[edit], scenario, seed, log)
}

/// [`run_edited`] with several edits in turn, each of which must occur.
fn run_edits(
    file: &str,
    edits: &[(&str, &str)],
    scenario: &str,
    seed: u64,
    log: &str,
) -> serde_json::Value {
    let mut edited = std::fs::read_to_string(committed(file)).unwrap();
    for (from, to) in edits {
        let before = edited.clone();
        edited = edited.replace(from, to);
        assert_ne!(before, edited, "{from:?} is not in {file}");
    }
    let tree = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("{log}.ron"));
    std::fs::write(&tree, edited).unwrap();
    run(&tree, scenario, seed, log)
}

/// The legs' one grasp back to 5 cm in front of them, no least travel, five tries in nine rounds: the
/// tree before `leg_ahead_m` and `min_travel_m`. The episodes pinned below from before those were found on
/// it; the grasp 15 cm ahead takes the legs' pulls other ways.
const BEFORE_AHEAD: [(&str, &str); 3] = [
    ("leg_ahead_m: 0.15, min_travel_m: 0.08, ", ""),
    ("max_tries: 9,", "max_tries: 5,"),
    ("max_iterations: 14,", "max_iterations: 9,"),
];

/// [`BEFORE_AHEAD`], then `edits`.
fn on_the_tree_before_ahead<'a>(edits: &[(&'a str, &'a str)]) -> Vec<(&'a str, &'a str)> {
    let mut all = BEFORE_AHEAD.to_vec();
    all.extend_from_slice(edits);
    all
}

/// Both doubt tests on kept sightings off: PlanResolution's `keep_seen_doubt_px` and the loop's
/// `also_doubt_px` (the tree before they were added).
const KEEP_EVERY_SIGHTING: [(&str, &str); 2] = [
    ("keep_seen_doubt_px: 10.0,", "keep_seen_doubt_px: 0.0,"),
    ("also_doubt_px: 10.0,", "also_doubt_px: 0.0,"),
];

/// `edits` on the tree as it was before `leg_ahead_m`, `legs_union` and the doubt tests on kept sightings
/// (`keep_seen_doubt_px`, `also_doubt_px`): the episodes pinned below for the retries and the five
/// tries were found on it, and those switches change which pulls the legs get.
fn on_the_tree_before_union<'a>(edits: &[(&'a str, &'a str)]) -> Vec<(&'a str, &'a str)> {
    let mut all = BEFORE_AHEAD.to_vec();
    all.push(("legs_union: true,", "legs_union: false,"));
    all.extend_from_slice(&KEEP_EVERY_SIGHTING);
    all.extend_from_slice(edits);
    all
}

/// The two calls of the face guard in `trees/ablations/resolve_high_lift_pose_oracle.ron` (before the loop and
/// in its body), to be edited out: the episodes pinned before it was added ran without it.
fn face_guard_calls() -> Vec<String> {
    [12, 20]
        .iter()
        .map(|&indent| {
            let pad = " ".repeat(indent);
            format!(
                "{pad}ForceSuccess(SubTree(id: \"guard_face\", remap: {{\n\
                 {pad}    \"rgb\": \"{{rgb}}\", \"depth\": \"{{depth}}\", \"camera\": \"{{camera}}\", \"workspace\": \"{{workspace}}\",\n\
                 {pad}    \"truth\": \"{{truth}}\", \"kp\": \"{{kp}}\", \"infant\": \"{{infant}}\", \"quilt\": \"{{quilt}}\",\n\
                 {pad}    \"interferences\": \"{{interferences}}\",\n\
                 {pad}}})),\n"
            )
        })
        .collect()
}

/// [`run_edits`] on `trees/ablations/resolve_high_lift_pose_oracle.ron` with its face guard edited out first.
fn run_without_face_guard(
    edits: &[(&str, &str)],
    scenario: &str,
    seed: u64,
    log: &str,
) -> serde_json::Value {
    let calls = face_guard_calls();
    let mut all: Vec<(&str, &str)> = calls.iter().map(|c| (c.as_str(), "")).collect();
    all.extend_from_slice(edits);
    run_edits(
        "ablations/resolve_high_lift_pose_oracle.ron",
        &all,
        scenario,
        seed,
        log,
    )
}

/// One episode of `trees/ablations/resolve_high_lift_pose_oracle.ron` without its face guard, logged in
/// `runs/high-lift-no-face-guard-SCENARIO-SEED`.
fn high_lift_without_face_guard(scenario: &str, seed: u64) -> serde_json::Value {
    let log = format!("high-lift-no-face-guard-{scenario}-{seed}");
    run_without_face_guard(&[], scenario, seed, &log)
}

/// One episode of `tree`, logged in `runs/LOG`.
fn run(tree: &std::path::Path, scenario: &str, seed: u64, log: &str) -> serde_json::Value {
    let mut c = RunConfig::new(tree);
    c.backend = Some("sim".into());
    c.scenario = Some(scenario.into());
    c.seed = seed;
    c.tick_period = std::time::Duration::ZERO;
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    c.log_dir = Some(dir.join("runs").join(log));
    let report = run_episode(&c, tuck_cli::builtins::registry(), &AtomicBool::new(false));
    report.to_json()
}

/// The events of the last run logged in `runs/NAME` (the folder is reused between test runs, and a run
/// log appends).
fn last_run_events(name: &str) -> String {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("runs")
        .join(name);
    let events = std::fs::read_to_string(dir.join("events.jsonl")).unwrap();
    let start = events.rfind(r#""event":"start""#).unwrap_or(0);
    events[start..].to_string()
}

fn assert_freed(scenario: &str, seed: u64, limbs: &[&str], max_actions: i64) -> serde_json::Value {
    let r = resolve(scenario, seed);
    assert_result_freed(&r, limbs, max_actions);
    r
}

/// `limbs` lay on the quilt at the start, none at the end, the face uncovered, in 1..=max_actions.
fn assert_result_freed(r: &serde_json::Value, limbs: &[&str], max_actions: i64) {
    assert_eq!(r["interferences_initial"], serde_json::json!(limbs), "{r}");
    assert_eq!(
        r["interferences_final"],
        serde_json::json!([]),
        "still on the quilt: {r}"
    );
    assert_eq!(r["face_covered"], serde_json::json!(false), "{r}");
    let actions = r["actions"].as_i64().unwrap();
    assert!(
        (1..=max_actions).contains(&actions),
        "{actions} manipulations: {r}"
    );
}

#[test]
fn a_foot_on_the_quilt_is_freed_by_the_pull_with_the_least_quilt_behind_it() {
    // Freed by the first primitive (2 manipulations); the recognition then takes the right leg, lying
    // beside the moved quilt's edge, for an interference, and the loop spends its 2 tries on it
    // (measured: 6 in all; 8 before `max_tries`).
    assert_freed("left_foot", 3, &["left_leg"], 6);
}

#[test]
fn a_limb_first_seen_after_a_resolution_gets_max_tries_new() {
    // resolve.ron with `max_tries_new: 1`: left_foot seed 15, the right leg, flagged only once the left
    // leg's pull moved the quilt next to it, gets one resolution instead of two (6 manipulations without
    // the setting).
    let edit = (
        "head_penalty_m: 0.5,",
        "head_penalty_m: 0.5, max_tries_new: 1,",
    );
    let r = run_edited(
        "ablations/resolve_pose_oracle.ron",
        edit,
        "left_foot",
        15,
        "resolve-new1-left_foot-15",
    );
    assert_eq!(r["interferences_final"], serde_json::json!([]), "{r}");
    assert_eq!(r["actions"], serde_json::json!(4), "{r}");
    let events = last_run_events("resolve-new1-left_foot-15");
    assert_eq!(
        events.matches(r#""message":"resolving RightLeg""#).count(),
        1,
        "one try"
    );
}

#[test]
fn an_arm_on_the_quilt_is_freed_by_dragging_both_sides_downward() {
    assert_freed("right_arm", 0, &["right_arm"], 2);
}

#[test]
fn both_feet_on_the_quilt_get_one_pull_that_clears_both() {
    // Measured over both_feet seeds 0–9, before freed limbs came down onto the mattress: 5 freed; one
    // leg at a time, 3. This seed: both legs freed by the first plan's two grasps (seed 6 until the
    // cloth's self-contact friction held a layer over a pinned vertex: it now takes 4).
    assert_freed("both_feet", 9, &["left_leg", "right_leg"], 2);
    let events = last_run_events("resolve-both_feet-9");
    assert!(
        events.contains("LeftLeg+RightLeg: 2 manipulations"),
        "the first resolution plans for both legs"
    );
}

#[test]
fn the_leg_is_freed_before_the_arm_so_the_arms_drag_cannot_hide_it() {
    // right_foot_left_arm × 16 seeds, measured before freed limbs came down onto the mattress: legs
    // first frees 13, arms first 7 (the arm's drag toward the feet folds the quilt over the right leg,
    // which then goes unseen). This seed: the leg's pull, then the arm's drag, free both. (Seed 3 until
    // the infant's new look and camera: there the left arm goes unseen after the leg's pull and the loop
    // ends with it on the quilt.)
    let r = assert_freed("right_foot_left_arm", 13, &["left_arm", "right_leg"], 4);
    let events = last_run_events("resolve-right_foot_left_arm-13");
    let leg = events
        .find("resolving RightLeg")
        .expect("the leg is resolved");
    let arm = events.find("resolving LeftArm").unwrap_or(usize::MAX);
    assert!(leg < arm, "legs first: {r}");
}

#[test]
fn a_limb_still_seen_after_max_tries_is_given_up_and_the_loop_ends() {
    // both_feet seed 12: one pull for both legs, one more for the left leg, which is still seen on the
    // quilt (and lies on it); with max_tries 2 the loop stops there instead of spending its budget of 6
    // on it.
    let r = resolve("both_feet", 12);
    assert_eq!(r["status"], serde_json::json!("success"), "{r}");
    assert_eq!(r["actions"], serde_json::json!(4), "{r}");
    let events = last_run_events("resolve-both_feet-12");
    let given_up = events
        .lines()
        .rfind(|l| l.contains(r#""key":"given_up""#))
        .expect("PlanResolution writes given_up");
    assert!(given_up.contains("LeftLeg"), "{given_up}");
}

#[test]
fn the_high_lift_tree_peels_the_quilt_from_under_both_feet_in_one_manipulation() {
    // both_feet seed 5: resolve.ron's 15 cm, two-grasp pull takes 6 manipulations here; lifted 40 cm with
    // one grasp, the quilt comes out from under both legs (8 interference scenarios × 16 seeds: 105 of
    // 128 freed at 0.91 manipulations per limb, against 88 at 1.90). Without `keep_seen`: the first
    // recognition also takes the left arm (on no quilt) for an interference, and with `keep_seen` the
    // right leg, hidden after the lift, gets one more pull.
    let r = high_lift_without_keep_seen("both_feet", 5);
    assert_result_freed(&r, &["left_leg", "right_leg"], 1);
    let events = last_run_events("high-lift-unseen-both_feet-5");
    assert!(events.contains(r#""lift_m":0.4"#), "the legs' lift");
}

#[test]
fn a_leg_its_pull_left_hidden_under_the_quilt_is_resolved_again() {
    // both_feet seed 6: the legs' pull leaves the left leg hidden under the quilt, still on it, so the
    // recognition lists nothing. With `retry_hidden` the leg is pulled again from its last sighting and
    // freed; without, the loop ends with it on the quilt (8 interference scenarios × 32 seeds: 220 of 255
    // freed against 215). (Seed 23 until the infant's new look and camera.)
    // The edge retry off, as when the retry was measured (on this seed it only adds a third pull, for the
    // quilt's edge at the left leg). Both the loop's `edge_px` and PlanResolution's `retry_edge_px`.
    let edge_off = ("edge_px: 10.0,", "edge_px: 0.0,");
    let r = run_edits(
        "ablations/resolve_high_lift_pose_oracle.ron",
        &on_the_tree_before_union(&[edge_off]),
        "both_feet",
        6,
        "high-lift-no-edge-both_feet-6",
    );
    assert_result_freed(&r, &["left_leg", "right_leg"], 2);
    let events = last_run_events("high-lift-no-edge-both_feet-6");
    assert!(
        events.contains("hidden after its resolution: LeftLeg"),
        "the hidden leg was resolved again"
    );
    let edit = ("retry_hidden: true,", "retry_hidden: false,");
    let r = run_edits(
        "ablations/resolve_high_lift_pose_oracle.ron",
        &on_the_tree_before_union(&[edit]),
        "both_feet",
        6,
        "high-lift-no-recheck-both_feet-6",
    );
    assert_eq!(
        r["interferences_final"],
        serde_json::json!(["left_leg"]),
        "{r}"
    );
    assert_eq!(r["actions"], serde_json::json!(1), "{r}");
}

#[test]
fn a_leg_still_on_the_quilt_after_three_pulls_is_pulled_again() {
    // both_feet seed 62: the legs' pull leaves the left leg seen on the quilt; it is pulled again, then
    // twice more for the quilt's edge still at it (the edge retry), and the fourth pull frees it. With
    // the three tries the tree had before, the loop gives it up, still on the quilt (8 interference
    // scenarios × seeds 0–47: 352 of 383 freed with five, against 340 with three). (Seed 3 until the
    // infant's new look and camera.)
    let r = run_edits(
        "ablations/resolve_high_lift_pose_oracle.ron",
        &on_the_tree_before_union(&[]),
        "both_feet",
        62,
        "high-lift-before-union-both_feet-62",
    );
    assert_result_freed(&r, &["left_leg", "right_leg"], 4);
    assert_eq!(r["actions"], serde_json::json!(4), "{r}");
    let three = ("max_tries: 5,", "max_tries: 3,");
    let r = run_edits(
        "ablations/resolve_high_lift_pose_oracle.ron",
        &on_the_tree_before_union(&[three]),
        "both_feet",
        62,
        "high-lift-three-tries-both_feet-62",
    );
    assert_eq!(
        r["interferences_final"],
        serde_json::json!(["left_leg"]),
        "{r}"
    );
    assert_eq!(r["actions"], serde_json::json!(3), "{r}");
    let events = last_run_events("high-lift-three-tries-both_feet-62");
    assert!(
        events
            .lines()
            .any(|l| l.contains(r#""key":"given_up""#) && l.contains(r#"{"Text":"LeftLeg"}"#)),
        "the left leg was given up"
    );
}

#[test]
fn both_arms_seen_get_one_drag_each_in_one_plan() {
    // One drag per arm planned one arm at a time: the left arm's drag can pull the quilt down past both
    // hands but leave its edge under the right hand, where it goes unseen and the loop ends. Planned
    // together, the right arm gets its own drag (8 interference scenarios × 16 seeds, measured before
    // freed limbs came down onto the mattress: both_arms freed in 13 of 16, against 11 one arm at a
    // time and 9 with the paper's paired drags, whose second grasp mostly found no quilt left where the
    // first had pulled it from). This seed: both arms seen, freed by the one plan.
    let r = high_lift("both_arms", 2);
    assert_result_freed(&r, &["left_arm", "right_arm"], 2);
    assert_eq!(r["actions"], serde_json::json!(2), "one drag per arm: {r}");
    let events = last_run_events("resolve_high_lift-both_arms-2");
    assert!(
        events.contains("LeftArm+RightArm: 2 manipulations"),
        "one plan, one drag per arm"
    );
}

#[test]
fn a_limb_seen_on_the_quilt_is_resolved_even_after_it_drops_out_of_view() {
    // all_limbs seed 12: all four limbs are seen; the legs' one long pull frees the right arm too but
    // moves the quilt so that the left hand, still on it, is no longer seen. Without `keep_seen` the loop
    // ends there with the arm on the quilt (1 manipulation); with it the arm gets its drag from its last
    // sighting (then the edge retry pulls the left leg once more: 3 in all). (Seed 3 until the infant's
    // new look and camera: there the hidden left leg is pulled again instead, and no drag comes from a
    // kept sighting.)
    let r = high_lift_before_ahead("all_limbs", 12);
    assert_result_freed(&r, &["left_arm", "right_arm", "left_leg", "right_leg"], 3);
    let events = last_run_events("high-lift-before-ahead-all_limbs-12");
    assert!(
        events.contains("out of view, not yet resolved: LeftArm"),
        "the arm was resolved from its last sighting"
    );
    let r = high_lift_without_keep_seen("all_limbs", 12);
    assert_eq!(
        r["interferences_final"],
        serde_json::json!(["left_arm"]),
        "out of view, the arm was taken for freed: {r}"
    );
}

#[test]
fn a_limb_its_resolution_left_with_the_quilts_edge_under_its_foot_is_resolved_again() {
    // all_limbs seed 3: after the legs' pull and the arms' drag the recognition no longer lists the left
    // leg, but its foot lies on the quilt's edge (within 10 px of the mask); pulled again, it is freed.
    // Without the edge retry the loop ends with the left leg on the quilt (8 interference scenarios × 32
    // seeds: 225 of 255 freed against 220). (Seed 9 until the cloth's self-contact friction held a layer
    // over a pinned vertex: there the pulls now free the left leg without the retry.)
    let r = run_edits(
        "ablations/resolve_high_lift_pose_oracle.ron",
        &on_the_tree_before_union(&[]),
        "all_limbs",
        3,
        "high-lift-before-union-all_limbs-3",
    );
    assert_eq!(r["interferences_final"], serde_json::json!([]), "{r}");
    let events = last_run_events("high-lift-before-union-all_limbs-3");
    assert!(
        events.contains(
            "the quilt's edge still at its hand, foot or shin after its resolution: LeftLeg"
        ),
        "the left leg was resolved again for the edge at its foot"
    );
    // Both the loop's `edge_px` and PlanResolution's `retry_edge_px`.
    let edge_off = ("edge_px: 10.0,", "edge_px: 0.0,");
    let r = run_edits(
        "ablations/resolve_high_lift_pose_oracle.ron",
        &on_the_tree_before_union(&[edge_off]),
        "all_limbs",
        3,
        "high-lift-no-edge-all_limbs-3",
    );
    assert_eq!(
        r["interferences_final"],
        serde_json::json!(["left_leg"]),
        "{r}"
    );
}

/// The committed `resolve_high_lift.ron` frees `limb` with one drag; with `edit` (a recognition cue
/// turned off) the limb is not seen and stays on the quilt, no action taken.
fn one_drag_frees_only_with_the_cue(scenario: &str, seed: u64, limb: &str, edit: (&str, &str)) {
    let r = high_lift(scenario, seed);
    assert_result_freed(&r, &[limb], 1);
    let log = format!("high-lift-without-cue-{scenario}-{seed}");
    let r = run_edited(
        "ablations/resolve_high_lift_pose_oracle.ron",
        edit,
        scenario,
        seed,
        &log,
    );
    assert_eq!(r["interferences_final"], serde_json::json!([limb]), "{r}");
    assert_eq!(r["actions"], serde_json::json!(0), "{r}");
}

#[test]
fn a_forearm_coming_out_from_under_the_quilts_edge_onto_it_is_dragged() {
    // left_arm seed 13: the quilt's top edge hides the elbow, the wrist lies on the cloth (hull 1.0,
    // support 0.53) but stands only 1.4 cm above the quilt bunched at the edge, so the lift test alone
    // missed it and the loop ended with no action. `emerging_min` lists it.
    let off = ("emerging_min: 0.4,", "emerging_min: 0.0,");
    one_drag_frees_only_with_the_cue("left_arm", 13, "left_arm", off);
}

#[test]
fn an_arm_along_the_quilts_top_edge_with_its_wrist_at_the_cloth_is_dragged() {
    // right_arm seed 56: the arm lies at the quilt's top edge, outside the quilt's hull (0.06, under the
    // 0.15 gate) though it stands 3.7 cm above the cloth beside it; its wrist is 8.7 px from the quilt.
    // `hand_at_edge_px: 10` lets it past the hull gate.
    let off = ("hand_at_edge_px: 10.0,", "hand_at_edge_px: 0.0,");
    one_drag_frees_only_with_the_cue("right_arm", 56, "right_arm", off);
}

#[test]
#[ignore = "no episode since the infant's new look and camera: both_arms seeds 0-299 searched without the face guard; on the one seed whose right arm is dragged twice (268) its first drag already frees both arms, so without the edge retries it is freed too"]
fn a_hand_left_on_the_quilts_edge_past_the_wrist_is_dragged_again() {
    // both_arms seed 6: only the right arm is seen; its drag frees the left arm too but leaves the right
    // hand (no hand keypoint seen: the retry looks at its guessed centre, half a forearm past the wrist)
    // within 10 px of the quilt's edge, and the edge retry drags it again: freed in 2. Without the edge
    // retries the loop ends after the first drag with the right arm on the quilt. Without the face guard,
    // as on seed 21, where this was first pinned (the guard pulls the quilt from the head first there;
    // since the cloth's self-contact friction held a layer over a pinned vertex, the left arm's first
    // drag frees it). Seed 6 no longer shows it since the infant's new look and camera (see the ignore).
    let r = high_lift_without_face_guard("both_arms", 6);
    assert_result_freed(&r, &["left_arm", "right_arm"], 2);
    let events = last_run_events("high-lift-no-face-guard-both_arms-6");
    assert_eq!(
        events.matches("resolving RightArm").count(),
        2,
        "the right arm resolved twice"
    );
    // Both edge retries off: PlanResolution's `retry_edge_px` and the loop's `edge_px`.
    let r = run_without_face_guard(
        &[
            ("retry_edge_px: 10.0,", "retry_edge_px: 0.0,"),
            (
                r#"quilt_mask: "{quilt}", edge_px: 10.0,"#,
                r#"quilt_mask: "{quilt}", edge_px: 0.0,"#,
            ),
        ],
        "both_arms",
        6,
        "high-lift-no-edge-retry-both_arms-6",
    );
    assert_eq!(
        r["interferences_final"],
        serde_json::json!(["right_arm"]),
        "{r}"
    );
}

#[test]
fn a_leg_left_with_the_quilts_edge_under_its_shin_is_pulled_again_with_the_shin_retry() {
    // both_feet seed 100: the legs' pull hides the left leg, which is pulled again (`retry_hidden`) and
    // once more for the quilt's edge at it; then, no longer seen on the quilt, it has
    // the quilt's edge under its shin, away from its foot, and the loop ends after those three pulls. The
    // shin retry (`retry_shin_px`, `shin_px`: 14 px from the knee-ankle line; off in the committed tree,
    // which it did not improve on fresh seeds) pulls it again: seen on the quilt after that pull, it is
    // pulled once more and freed in 5. (Seed 9 until the infant's new look and camera.)
    let r = run_edits(
        "ablations/resolve_high_lift_pose_oracle.ron",
        &on_the_tree_before_union(&[]),
        "both_feet",
        100,
        "high-lift-before-union-both_feet-100",
    );
    assert_eq!(
        r["interferences_final"],
        serde_json::json!(["left_leg"]),
        "{r}"
    );
    assert_eq!(r["actions"], serde_json::json!(3), "{r}");
    let r = run_edits(
        "ablations/resolve_high_lift_pose_oracle.ron",
        &on_the_tree_before_union(&[
            (
                "retry_edge_px: 10.0,",
                "retry_edge_px: 10.0, retry_shin_px: 14.0,",
            ),
            (
                r#"quilt_mask: "{quilt}", edge_px: 10.0,"#,
                r#"quilt_mask: "{quilt}", edge_px: 10.0, shin_px: 14.0,"#,
            ),
        ]),
        "both_feet",
        100,
        "high-lift-shin-retry-both_feet-100",
    );
    assert_result_freed(&r, &["left_leg", "right_leg"], 6);
    let events = last_run_events("high-lift-shin-retry-both_feet-100");
    assert!(
        events.contains(
            "the quilt's edge still at its hand, foot or shin after its resolution: LeftLeg"
        ),
        "the shin retry"
    );
}

#[test]
#[ignore = "no episode since the infant's new look and camera: both_feet seeds 0-299 searched (those whose first recognition lists the left arm, freed in 3 before the legs' grasp moved ahead: with every sighting kept, none ends with the right leg alone on the quilt)"]
fn an_arm_seen_away_from_the_quilt_after_the_legs_pull_is_not_dragged_for() {
    // both_feet seed 61: the first frame also lists the left arm (a false alarm: no arm lies on the
    // quilt). The legs' pull and two more for the right leg free both legs, the arm's sighting dropped
    // by the doubt tests. Kept regardless (the tree before `keep_seen_doubt_px`), the arm is dragged for
    // after the right leg's second pull, and that drag moves the quilt back under the right leg, which two
    // more pulls leave on it. (Seed 408 until the cloth's self-contact friction held a layer over a
    // pinned vertex: the kept sighting's drag now leaves both legs free there. On 408 `keep_seen_min:
    // 0.55`, off in the tree, also dropped the sighting; on this seed it does not, so it is not tested.)
    // Seed 61 no longer shows it since the infant's new look and camera (see the ignore).
    let r = high_lift_before_ahead("both_feet", 61);
    assert_result_freed(&r, &["left_leg", "right_leg"], 3);
    let events = last_run_events("high-lift-before-ahead-both_feet-61");
    assert!(
        !events.contains("out of view, not yet resolved: LeftArm"),
        "the arm's sighting was dropped"
    );
    let r = run_edits(
        "ablations/resolve_high_lift_pose_oracle.ron",
        &on_the_tree_before_ahead(&KEEP_EVERY_SIGHTING),
        "both_feet",
        61,
        "high-lift-keep-every-sighting-both_feet-61",
    );
    assert_eq!(
        r["interferences_final"],
        serde_json::json!(["right_leg"]),
        "{r}"
    );
    let events = last_run_events("high-lift-keep-every-sighting-both_feet-61");
    assert!(
        events.contains("resolving LeftArm"),
        "the arm's sighting was kept and dragged for"
    );
}

#[test]
#[ignore = "no episode since the infant's new look and camera: all_limbs seeds 0-289 searched without legs_union; of the five whose second resolution is the legs' second pull (RightLeg+LeftLeg: 49, 67, 173, 197, 275) only 173 drags the left arm, and there its sighting is kept before that pull, not after"]
fn a_kept_sighting_dropped_while_the_arm_lay_free_is_dragged_for_once_a_pull_puts_its_hand_back() {
    // all_limbs seed 23: the legs' pull frees all four limbs (ground truth), but hides the left leg; its
    // second pull moves the quilt back under the left arm. The arm's sighting, kept, is judged again on
    // that frame and by the loop's condition too, and, after one more pull for the edge at the left foot,
    // the arm's drag frees it. That drag moves the quilt under the left leg, which one more pull frees.
    // (Seed 217 until the cloth's self-contact friction held a layer over a pinned vertex: no pull there
    // puts the left hand back on the quilt now.) Seed 23 no longer shows it since the infant's new look
    // and camera (see the ignore).
    // Without `legs_union`, on which this episode was found (with it the legs' pulls take other ways).
    let r = run_edits(
        "ablations/resolve_high_lift_pose_oracle.ron",
        &on_the_tree_before_ahead(&[("legs_union: true,", "legs_union: false,")]),
        "all_limbs",
        23,
        "high-lift-no-union-all_limbs-23",
    );
    assert_result_freed(&r, &["left_arm", "right_arm", "left_leg", "right_leg"], 5);
    let events = last_run_events("high-lift-no-union-all_limbs-23");
    assert_eq!(events.matches("resolving LeftArm").count(), 1, "one drag");
    // The second resolution is the left leg's second pull (planned as RightLeg+LeftLeg).
    let second_leg_pull = events
        .match_indices(r#""message":"resolving "#)
        .nth(1)
        .unwrap()
        .0;
    assert!(
        events[second_leg_pull..].starts_with(r#""message":"resolving RightLeg+LeftLeg""#),
        "the legs' second pull"
    );
    let kept = events
        .find("out of view, not yet resolved: LeftArm")
        .unwrap();
    assert!(
        kept > second_leg_pull,
        "the arm was doubted only after the leg's second pull"
    );
}

#[test]
fn a_legs_retry_that_also_clears_the_other_leg_does_not_put_the_quilt_back_under_it() {
    // both_feet seed 5: after the legs' pull the right leg is hidden and is pulled again (`retry_hidden`).
    // With `legs_union` the left leg's pixels join that pull's (it was seen on the quilt), and the way
    // chosen drags no quilt toward either leg: freed in 2. Planned for the right leg alone, the pull
    // leaves the quilt under the right leg, unseen there, and the loop ends with it on the quilt. (Seed
    // 128 until the infant's new look and camera: there it is the left leg that is pulled again.)
    let r = high_lift_before_ahead("both_feet", 5);
    assert_result_freed(&r, &["left_leg", "right_leg"], 2);
    let events = last_run_events("high-lift-before-ahead-both_feet-5");
    assert!(
        events.contains("the pull also clears LeftLeg, seen on the quilt before"),
        "the union"
    );
    let r = run_edits(
        "ablations/resolve_high_lift_pose_oracle.ron",
        &on_the_tree_before_ahead(&[("legs_union: true,", "legs_union: false,")]),
        "both_feet",
        5,
        "high-lift-no-union-both_feet-5",
    );
    assert_eq!(
        r["interferences_final"],
        serde_json::json!(["right_leg"]),
        "{r}"
    );
}

#[test]
fn the_legs_quilt_grasped_farther_in_front_of_them_comes_out_from_under_both() {
    // both_feet seed 39: the legs' pull grasped 15 cm in front of them (`leg_ahead_m`) leaves the left
    // leg hidden under the quilt, and the second pull, for both legs, leaves both free. Grasped 5 cm in
    // front, as before, the legs' pull also hides the left leg, but its second pull leaves it on the
    // quilt, unseen, and the loop ends (README, "The legs' grasp farther ahead"). (Seed 14 until the
    // infant's new look and camera: the grasp 5 cm in front now frees both there too.)
    let r = high_lift("both_feet", 39);
    assert_result_freed(&r, &["left_leg", "right_leg"], 2);
    let r = high_lift_before_ahead("both_feet", 39);
    assert_eq!(
        r["interferences_final"],
        serde_json::json!(["left_leg"]),
        "{r}"
    );
}

#[test]
#[ignore = "no episode since the infant's new proportions and camera: no left_arm seed in 0-999 starts with the face covered by ground truth (FaceCovered fires on 9 of them, 615 included, on quilt at the head that the truth does not count as covering the face), nor any seed 0-100 of the eight other scenarios"]
fn a_face_the_quilt_covers_from_the_start_is_uncovered_first() {
    // left_arm seed 615 starts with the quilt's top edge over the face. The recognition lists nothing
    // (the forearm on the quilt goes unseen), so the loop alone never acts and the face stays covered;
    // the face guard pulls the quilt back toward the feet before anything else. Seed 615 no longer
    // starts so since the infant's new proportions and camera (see the ignore).
    let r = high_lift("left_arm", 615);
    assert_eq!(r["face_covered"], serde_json::json!(false), "{r}");
    let events = last_run_events("resolve_high_lift-left_arm-615");
    assert!(events.contains(r#"/uncover""#), "the face guard planned");
    let r = high_lift_without_face_guard("left_arm", 615);
    assert_eq!(r["face_covered"], serde_json::json!(true), "{r}");
    assert_eq!(r["actions"], serde_json::json!(0), "{r}");
}
