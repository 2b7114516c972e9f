//! On simulator frames: a limb lying on the quilt is mostly enclosed by the quilt's hull; an arm beside the
//! chest, above a quilt kicked down to the belly, is not.

use tuck_api::{Backend, BackendOptions, Mask, Value};
use tuck_envelopment::{envelopment, mask_hull};
use tuck_sim::SimBackend;

fn masks(scenario: &str, seed: u64) -> std::collections::BTreeMap<String, Value> {
    let mut b = SimBackend::new(&BackendOptions {
        scenario: Some(scenario.into()),
        seed,
        settings: Default::default(),
    })
    .unwrap();
    b.observe().unwrap().ground_truth
}

fn mask<'a>(truth: &'a std::collections::BTreeMap<String, Value>, key: &str) -> &'a Mask {
    match truth.get(key) {
        Some(Value::Mask(m)) => m,
        other => panic!("{key}: {other:?}"),
    }
}

#[test]
fn a_foot_on_the_quilt_is_enveloped_and_an_arm_above_it_is_not() {
    let truth = masks("right_foot", 2);
    let quilt = mask_hull(mask(&truth, "mask/quilt"));
    let foot = envelopment(&mask_hull(mask(&truth, "mask/right_foot")), &quilt);
    assert!(foot > 0.8, "right foot on the quilt: {foot}");

    let truth = masks("none", 2);
    let quilt = mask_hull(mask(&truth, "mask/quilt"));
    let arm = envelopment(&mask_hull(mask(&truth, "mask/left_upper_arm")), &quilt);
    assert!(arm < 0.5, "upper arm above a quilt kicked down: {arm}");
}

fn keypoints(truth: &std::collections::BTreeMap<String, Value>) -> tuck_api::Keypoints {
    match truth.get("keypoints") {
        Some(Value::Keypoints(k)) => k.clone(),
        other => panic!("{other:?}"),
    }
}

/// With ground-truth keypoints and masks, how well the paper's 2-D check finds the limbs lying on the quilt.
/// Measured today: recall 0.90, precision 0.84 over 9 scenarios × 3 seeds. The misses are forearms whose elbow
/// is off the quilt; the false alarms are limbs beside the quilt or emerging from under it inside a concavity
/// of the quilt's hull — a 2-D hull cannot tell "on top" from "beside"; depth can (left for the perception
/// work). The bounds guard against regressions, not the goal.
#[test]
fn the_interference_check_finds_most_limbs_on_the_quilt() {
    let mut report = Vec::new();
    let (mut tp, mut fp, mut fneg) = (0, 0, 0);
    for name in tuck_sim::scenario::names() {
        for seed in 0..3 {
            let truth = masks(name, seed);
            let kp = keypoints(&truth);
            let checks =
                tuck_envelopment::check_limbs(&kp, mask(&truth, "mask/quilt"), 12.0, 0.5, 0.5);
            let found: Vec<String> = checks
                .iter()
                .filter(|c| c.interferes)
                .map(|c| format!("{:?}", c.limb))
                .collect();
            let Some(Value::List(want)) = truth.get("limbs_on_quilt") else {
                panic!()
            };
            let want: Vec<String> = want
                .iter()
                .map(|v| match v {
                    Value::Text(t) => t.clone(),
                    _ => String::new(),
                })
                .collect();
            tp += found.iter().filter(|f| want.contains(f)).count();
            fp += found.iter().filter(|f| !want.contains(f)).count();
            fneg += want.iter().filter(|w| !found.contains(w)).count();
            if found.len() != want.len() || found.iter().any(|f| !want.contains(f)) {
                report.push(format!(
                    "{name} seed {seed}: found {found:?}, truth {want:?}, checks {:?}",
                    checks
                        .iter()
                        .map(|c| (c.limb, c.inside_quilt, (c.envelopment * 100.0).round()))
                        .collect::<Vec<_>>()
                ));
            }
        }
    }
    eprintln!("interference check with ground truth: {tp} found, {fp} false alarms, {fneg} missed");
    for line in &report {
        eprintln!("  {line}");
    }
    let recall = tp as f64 / (tp + fneg) as f64;
    let precision = tp as f64 / (tp + fp) as f64;
    assert!(
        recall >= 0.85 && precision >= 0.8,
        "recall {recall:.2}, precision {precision:.2}"
    );
}

#[test]
fn quilt_prompts_run_from_the_nose_toward_the_feet() {
    let truth = masks("none", 1);
    let kp = keypoints(&truth);
    let (p_in, p_out) =
        tuck_envelopment::quilt_prompt_points(&kp, mask(&truth, "mask/infant"), 15.0, 0.5).unwrap();
    assert!(!p_in.is_empty() && !p_out.is_empty());
    let nose_y = f64::from(kp.points[0].y);
    assert!(
        p_in.iter().chain(&p_out).all(|p| p[1] > nose_y),
        "the head is at the top of the image, the feet below"
    );
    let quilt = mask(&truth, "mask/quilt");
    let on_quilt = p_out
        .iter()
        .filter(|p| quilt.data[p[1] as usize * quilt.width as usize + p[0] as usize] != 0)
        .count();
    assert!(
        on_quilt * 2 > p_out.len(),
        "most P_out points land on the quilt ({on_quilt}/{})",
        p_out.len()
    );
}
