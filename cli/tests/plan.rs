//! `tuck plan`: one spreading plan on a resolved quilt, its names checked, every step through the envelope.

mod common;

use common::{last_json_line, tuck};

#[test]
fn plan_with_an_unknown_planner_or_model_is_an_error_naming_it() {
    for (args, why) in [
        (
            ["--planner", "nosuch"],
            "unknown planner `nosuch`; available: cem, ga,",
        ),
        (
            ["--model", "emd.nosuch"],
            "unknown forward model `emd.nosuch`; available: backend, emd.cautious, emd.depth",
        ),
    ] {
        let mut all = vec!["plan", "--scenario", "right_foot", "--json"];
        all.extend(args);
        let out = tuck(&all);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(why), "{args:?}: {stderr}");
    }
}

/// Issue 27's case: a three-step GA plan whose second step the envelope used to refuse after the first
/// had moved. The planner now keeps Execute's rules over the plan's pulls, so every step reaches the arm.
#[test]
fn a_three_step_plan_passes_the_envelope_at_every_step() {
    if !tuck_onnx::runtime_or_skip("a_three_step_plan_passes_the_envelope_at_every_step")
        .unwrap_or_else(|e| panic!("{e}"))
    {
        return;
    }
    let out = tuck(&[
        "plan",
        "--tree",
        concat!(env!("CARGO_MANIFEST_DIR"), "/../trees/plan.ron"),
        "--planner",
        "ga",
        "--steps",
        "3",
        "--scenario",
        "none",
        "--seed",
        "32",
        "--json",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("refused"), "{stderr}");
    assert!(stderr.contains("Execute[3]: step 3 of 3"), "{stderr}");
    let j = last_json_line(&out);
    assert_eq!(j["actions"], 3, "{j}");
    assert_eq!(j["face_covered"], false, "{j}");
}
