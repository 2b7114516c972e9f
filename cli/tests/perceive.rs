//! `tuck perceive` as a user drives it: the tree's own perceive subtree, its models overridden from the
//! command line, and the pose error against the simulator's ground truth.

use serde_json::Value as Json;
use std::path::PathBuf;
use std::process::{Command, Output};

fn tuck(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tuck"))
        .args(args)
        .output()
        .unwrap()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn last_json_line(out: &Output) -> Json {
    assert!(out.status.success(), "{}", stderr(out));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout.lines().last().expect("stdout");
    serde_json::from_str(line).unwrap_or_else(|e| panic!("last line is not JSON ({e}): {line}"))
}

/// A tree file whose only tree is a perceive subtree: `pose` is DetectPose's arguments besides its ports,
/// `truth` whether the ground truth is wired to DetectPose and RecognizeState.
fn perceive_tree(name: &str, pose: &str, truth: bool) -> PathBuf {
    let t = if truth { "truth: \"{truth}\", " } else { "" };
    let text = format!(
        r#"(
    main: "perceive",
    trees: {{
        "perceive": Sequence([
            Observe(rgb: "{{rgb}}", depth: "{{depth}}", camera: "{{camera}}", workspace: "{{workspace}}", truth: "{{truth}}"),
            DetectPose({pose}, rgb: "{{rgb}}", {t}keypoints: "{{kp}}"),
            RecognizeState(
                segment: "segment.classical", rgb: "{{rgb}}", depth: "{{depth}}", {t}keypoints: "{{kp}}",
                infant_mask: "{{infant}}", quilt_mask: "{{quilt}}", interferences: "{{interferences}}",
            ),
        ]),
    }},
)
"#
    );
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("perceive_trees");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.ron"));
    std::fs::write(&path, text).unwrap();
    path
}

fn err_px(j: &Json, field: &str) -> f64 {
    j["pose_error_px"][field]
        .as_f64()
        .unwrap_or_else(|| panic!("pose_error_px.{field}: {j}"))
}

#[test]
fn pose_sim_reports_zero_error_without_noise_and_about_its_sigma_with_it() {
    // A tree of its own: the committed trees stop wiring ground truth (issue 26 item 5).
    // pose.sim with every error set to 0: the perfect oracle.
    let tree = perceive_tree(
        "sim",
        "model: \"pose.sim\", noise_px: 0.0, hidden_noise_px: 0.0, dropout: 0.0, swap_rate: 0.0",
        true,
    );
    let base = [
        tree.to_str().unwrap(),
        "--scenario",
        "right_foot",
        "--first-seed",
        "3",
        "--seeds",
        "2",
        "--json",
    ];
    let j = last_json_line(&tuck(
        &[&["perceive"][..], &base, &["--pose", "pose.sim"]].concat(),
    ));
    assert_eq!(j["frames"], 2, "{j}");
    assert_eq!(j["pose"], "pose.sim", "{j}");
    assert_eq!(j["pose_found"], 1.0, "{j}");
    assert_eq!(j["lr_swaps"], 0, "{j}");
    // The truth's own points: every error exactly 0, the hidden ones (a foot under the quilt) too.
    for field in [
        "visible_median",
        "visible_p95",
        "hidden_median",
        "hidden_p95",
    ] {
        assert_eq!(err_px(&j, field), 0.0, "{field}: {j}");
    }
    assert!(j["pose_points"]["visible"].as_u64().unwrap() >= 20, "{j}");
    assert!(j["pose_points"]["hidden"].as_u64().unwrap() >= 2, "{j}");

    // Gaussian noise of σ = 4 px per axis: the median distance is about 1.18 σ.
    let noisy = last_json_line(&tuck(
        &[
            &["perceive"][..],
            &base,
            &["--pose", "pose.sim", "--noise-px", "4"],
        ]
        .concat(),
    ));
    let (median, p95) = (
        err_px(&noisy, "visible_median"),
        err_px(&noisy, "visible_p95"),
    );
    assert!((2.5..8.0).contains(&median), "{noisy}");
    assert!(p95 > median && p95 < 20.0, "{noisy}");
    assert_eq!(noisy["lr_swaps"], 0, "{noisy}");
    assert_eq!(noisy["pose_found"], 1.0, "{noisy}");
}

#[test]
fn without_a_tree_argument_the_committed_resolve_tree_runs() {
    let out = Command::new(env!("CARGO_BIN_EXE_tuck"))
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
        .args(["perceive", "--scenario", "none", "--json"])
        .output()
        .unwrap();
    let j = last_json_line(&out);
    assert_eq!(j["tree"], "trees/resolve.ron", "{j}");
    assert_eq!(j["subtree"], "perceive", "{j}");
    assert_eq!(j["frames"], 1, "{j}");
    assert!(j["pose_found"].is_number(), "{j}");
    assert!(j["lr_swaps"].is_number(), "{j}");
}

#[test]
fn a_scenario_where_no_person_is_found_prints_counts_not_nan() {
    // Every keypoint dropped: DetectPose finds nobody on any frame.
    let tree = perceive_tree("nobody", "model: \"pose.sim\", dropout: 1.0", true);
    let out = tuck(&[
        "perceive",
        tree.to_str().unwrap(),
        "--scenario",
        "right_foot",
        "--seeds",
        "2",
        "--json",
    ]);
    let j = last_json_line(&out);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let row = stdout
        .lines()
        .find(|l| l.starts_with("| right_foot |"))
        .unwrap_or_else(|| panic!("no row: {stdout}"));
    assert!(row.contains("| 0/2 |"), "{row}");
    assert!(!stdout.contains("NaN"), "{stdout}");
    assert!(!row.split('|').any(|cell| cell.contains("inf")), "{row}");
    assert_eq!(j["frames"], 2, "{j}");
    assert_eq!(j["pose_found"], 0.0, "{j}");
    assert!(j["pose_error_px"]["visible_median"].is_null(), "{j}");
    assert_eq!(j["lr_swaps"], 0, "{j}");
    // Nothing recognised: the right leg on the quilt is missed on both frames.
    assert_eq!(j["recognised"], 0, "{j}");
    assert_eq!(j["missed"], 2, "{j}");
    assert_eq!(j["recall"], 0.0, "{j}");
}

#[test]
fn a_tree_without_a_perceive_subtree_is_an_error_naming_the_file() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("perceive_trees");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("no_perceive.ron");
    std::fs::write(
        &path,
        "(main: \"wait\", trees: { \"wait\": Wait(seconds: 0.0) })\n",
    )
    .unwrap();
    let out = tuck(&["perceive", path.to_str().unwrap(), "--scenario", "none"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains(path.to_str().unwrap()), "{err}");
    assert!(err.contains("no `perceive` tree"), "{err}");

    // --subtree names another tree of the file: one with no DetectPose has nothing to score.
    let out = tuck(&[
        "perceive",
        path.to_str().unwrap(),
        "--subtree",
        "wait",
        "--scenario",
        "none",
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("`wait` has no DetectPose"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn pose_and_segment_override_the_models_the_tree_names() {
    // pose.sim's errors set to 0 for the override below.
    let tree = perceive_tree(
        "blazepose",
        "model: \"pose.blazepose\", noise_px: 0.0, hidden_noise_px: 0.0, dropout: 0.0, swap_rate: 0.0",
        true,
    );
    let tree = tree.to_str().unwrap();
    let run = |extra: &[&str]| {
        last_json_line(&tuck(
            &[
                &[
                    "perceive",
                    tree,
                    "--scenario",
                    "left_arm",
                    "--seed",
                    "2",
                    "--json",
                ][..],
                extra,
            ]
            .concat(),
        ))
    };
    let own = run(&[]);
    assert_eq!(own["pose"], "pose.blazepose", "{own}");
    let j = run(&["--pose", "pose.sim", "--segment", "segment.sim"]);
    assert_eq!(j["pose"], "pose.sim", "{j}");
    assert_eq!(j["segment"], "segment.sim", "{j}");
    // Only the truth's own keypoints and masks score exactly 0 px and IoU 1.
    assert_eq!(err_px(&j, "visible_median"), 0.0, "{j}");
    assert_eq!(j["infant_iou"], 1.0, "{j}");
    assert_eq!(j["quilt_iou"], 1.0, "{j}");
    assert_eq!(
        j["truth_interferences"],
        serde_json::json!(["left_arm"]),
        "{j}"
    );
}

#[test]
fn pose_sim_on_a_tree_that_does_not_wire_truth_says_so() {
    let tree = perceive_tree("no_truth", "model: \"pose.blazepose\"", false);
    let out = tuck(&[
        "perceive",
        tree.to_str().unwrap(),
        "--scenario",
        "none",
        "--pose",
        "pose.sim",
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(
        err.contains("pose.sim (--pose)") && err.contains("`truth` port"),
        "{err}"
    );

    let bad = tuck(&[
        "perceive",
        tree.to_str().unwrap(),
        "--scenario",
        "none",
        "--pose",
        "pose.simm",
    ]);
    assert_eq!(bad.status.code(), Some(2));
    let err = stderr(&bad);
    assert!(err.contains("--pose") && err.contains("pose.simm"), "{err}");
}

/// Tuning seed 202, right_foot: BlazePose puts the right leg's knee at the top of the shin lying on the quilt
/// and its ankle beside the quilt, so the lift at its points says "under". The shin is seen apart from the
/// body, ringed by the quilt: `resolve_high_lift.ron`'s island cue lists the leg from it.
#[test]
fn a_shin_seen_on_the_quilt_apart_from_the_body_lists_its_leg() {
    if !tuck_onnx::runtime_or_skip("a_shin_seen_on_the_quilt_apart_from_the_body_lists_its_leg")
        .unwrap()
    {
        return;
    }
    let committed = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../trees/resolve_high_lift.ron"
    ))
    .unwrap();
    assert!(
        committed.contains("island_px: 40.0"),
        "the committed tree's island cue"
    );
    let run = |island: &str| {
        let tree = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("island-{island}.ron"));
        std::fs::write(
            &tree,
            committed.replace("island_px: 40.0", &format!("island_px: {island}")),
        )
        .unwrap();
        let out = tuck(&[
            "perceive",
            tree.to_str().unwrap(),
            "--subtree",
            "perceive_edges",
            "--scenario",
            "right_foot",
            "--first-seed",
            "202",
            "--json",
        ]);
        last_json_line(&out)
    };
    let with = run("40.0");
    assert_eq!(with["recognised"], 1, "{with}");
    let without = run("0.0");
    assert_eq!(without["missed"], 1, "the other cues miss it: {without}");
}
