//! The whole recognition on simulator frames with the ground-truth segmenter (`segment.sim`) and
//! ground-truth keypoints, so what is measured is the recognition logic itself; and its handling of bad
//! input. The classical segmenter's numbers come from `tuck perceive --scenario all` (see the README).

use std::collections::BTreeMap;
use tuck_api::{Backend, BackendOptions, Keypoints, Observation, Value};
use tuck_envelopment::{recognize, RecognizeError, RecognizeParams};
use tuck_segment::{Frame, Segmenter};
use tuck_sim::SimBackend;

fn observe(scenario: &str, seed: u64) -> Observation {
    SimBackend::new(&BackendOptions {
        scenario: Some(scenario.into()),
        seed,
        settings: BTreeMap::new(),
    })
    .unwrap()
    .observe()
    .unwrap()
}

fn keypoints(o: &Observation) -> Keypoints {
    match o.ground_truth.get("keypoints") {
        Some(Value::Keypoints(k)) => k.clone(),
        other => panic!("{other:?}"),
    }
}

fn truth_limbs(o: &Observation) -> Vec<String> {
    match o.ground_truth.get("limbs_on_quilt") {
        Some(Value::List(l)) => l
            .iter()
            .map(|v| match v {
                Value::Text(t) => t.clone(),
                other => panic!("{other:?}"),
            })
            .collect(),
        other => panic!("{other:?}"),
    }
}

/// The recognition with depth, ground-truth masks and default parameters; the limbs it finds.
fn recognize_with_truth_masks(o: &Observation) -> (tuck_envelopment::Recognition, Vec<String>) {
    let frame = Frame {
        rgb: &o.rgb,
        depth: Some(&o.depth),
        truth: Some(&o.ground_truth),
    };
    let r = recognize(
        &frame,
        &keypoints(o),
        &mut Segmenter::Sim,
        &RecognizeParams::default(),
    )
    .unwrap();
    let found = r
        .interferences
        .iter()
        .map(|i| format!("{:?}", i.limb))
        .collect();
    (r, found)
}

/// Measured: 9 scenarios × seeds 0..8 give precision 0.94, recall 0.94 with depth (7 false alarms, 7
/// misses of 112; before the lift was also measured along the bones: 5 and 10); seeds 0..3 here. The misses are hands resting at the quilt's edge, the false alarms
/// arms lying along its top edge — cases where the simulator's contact test and the picture disagree.
#[test]
fn with_depth_the_recognition_finds_the_limbs_on_the_quilt_with_few_false_alarms() {
    let (mut tp, mut fp, mut fneg) = (0, 0, 0);
    for name in tuck_sim::scenario::names() {
        for seed in 0..3 {
            let o = observe(name, seed);
            let (r, found) = recognize_with_truth_masks(&o);
            let want = truth_limbs(&o);
            tp += found.iter().filter(|f| want.contains(f)).count();
            fp += found.iter().filter(|f| !want.contains(f)).count();
            fneg += want.iter().filter(|w| !found.contains(w)).count();
            for i in &r.interferences {
                let mask = i.mask.as_ref().expect("an interference mask");
                assert!(
                    mask.data.iter().any(|&v| v != 0),
                    "{name} {seed}: empty limb mask"
                );
                assert!(i.lowest.iter().all(|v| v.is_finite()));
            }
        }
    }
    let precision = tp as f64 / (tp + fp) as f64;
    let recall = tp as f64 / (tp + fneg) as f64;
    eprintln!(
        "precision {precision:.2}, recall {recall:.2} ({tp} found, {fp} false, {fneg} missed)"
    );
    assert!(
        precision >= 0.9 && recall >= 0.85,
        "precision {precision:.2}, recall {recall:.2}"
    );
}

/// left_arm seed 2: only the wrist of the forearm on the quilt's edge is a keypoint there, and the quilt
/// bunched against it stands nearly as high (lift 4 mm); halfway up the forearm it stands clear.
#[test]
fn a_forearm_on_the_quilts_edge_is_found_by_its_lift_along_the_bone() {
    let o = observe("left_arm", 2);
    assert_eq!(truth_limbs(&o), vec!["LeftArm".to_string()]);
    let (r, found) = recognize_with_truth_masks(&o);
    assert_eq!(found, vec!["LeftArm".to_string()], "lift {:?}", r.lift);
}

#[test]
fn without_a_face_or_with_broken_depth_the_recognition_says_so_or_copes() {
    let o = observe("right_foot", 1);
    let mut kp = keypoints(&o);
    let frame = Frame {
        rgb: &o.rgb,
        depth: Some(&o.depth),
        truth: Some(&o.ground_truth),
    };
    // Hidden: the pose model still guesses where (a low score), as pose.sim and DWPose do.
    let mut no_face = kp.clone();
    for k in &mut no_face.points[..5] {
        k.score = 0.1;
    }
    let paper_only = RecognizeParams {
        face_hidden_fallback: false,
        ..RecognizeParams::default()
    };
    assert!(matches!(
        recognize(&frame, &no_face, &mut Segmenter::Sim, &paper_only),
        Err(RecognizeError::NoFace)
    ));
    // By default the body keypoints still seen prompt for the infant instead, and the quilt is found.
    let r = recognize(
        &frame,
        &no_face,
        &mut Segmenter::Sim,
        &RecognizeParams::default(),
    )
    .expect("the body keypoints prompt for the infant");
    assert!(r.infant.data.contains(&1) && r.quilt.data.contains(&1));
    // Nothing of the infant seen (the quilt over all of it): an empty infant, the quilt still found down
    // the guessed body axis.
    let mut nothing_seen = kp.clone();
    for k in &mut nothing_seen.points {
        k.score = 0.2;
    }
    let r = recognize(
        &frame,
        &nothing_seen,
        &mut Segmenter::Sim,
        &RecognizeParams::default(),
    )
    .expect("the quilt is found without the infant");
    assert!(!r.infant.data.contains(&1) && r.quilt.data.contains(&1));
    assert!(r.interferences.is_empty(), "no limb is seen to lie on it");
    // Depth with holes (NaN and zero readings, as a real sensor gives) still yields a recognition.
    let mut depth = o.depth.clone();
    for (i, d) in depth.data.iter_mut().enumerate() {
        match i % 7 {
            0 => *d = f32::NAN,
            1 => *d = 0.0,
            _ => {}
        }
    }
    let holed = Frame {
        depth: Some(&depth),
        ..frame
    };
    let r = recognize(
        &holed,
        &kp,
        &mut Segmenter::Sim,
        &RecognizeParams::default(),
    )
    .unwrap();
    assert!(r
        .interferences
        .iter()
        .any(|i| i.limb == tuck_api::Limb::RightLeg));
    // Non-finite keypoints are ignored, not a panic.
    kp.points[15].x = f32::NAN;
    kp.points[16].y = f32::INFINITY;
    recognize(
        &frame,
        &kp,
        &mut Segmenter::Sim,
        &RecognizeParams::default(),
    )
    .unwrap();
}

/// The ablation lists the ground truth's limbs, a hidden one (its keypoints scored under `min_score`)
/// included, and says what it needs when there is no ground truth.
#[test]
fn from_truth_lists_the_ground_truths_limbs_even_hidden_ones_and_needs_the_truth() {
    let o = observe("right_foot_left_arm", 1);
    let mut truth = truth_limbs(&o);
    truth.sort();
    assert_eq!(truth, ["LeftArm", "RightLeg"]);
    let mut kp = keypoints(&o);
    for &k in tuck_envelopment::limb_points(tuck_api::Limb::RightLeg) {
        kp.points[k].score = 0.2;
    }
    let frame = Frame {
        rgb: &o.rgb,
        depth: Some(&o.depth),
        truth: Some(&o.ground_truth),
    };
    let names = |params: &RecognizeParams| {
        let r = recognize(&frame, &kp, &mut Segmenter::Sim, params).unwrap();
        let mut found: Vec<String> = r
            .interferences
            .iter()
            .map(|i| format!("{:?}", i.limb))
            .collect();
        found.sort();
        found
    };
    assert!(
        !names(&RecognizeParams::default()).contains(&"RightLeg".to_string()),
        "the hidden leg is not seen"
    );
    let ablation = RecognizeParams {
        from_truth: true,
        ..RecognizeParams::default()
    };
    assert_eq!(names(&ablation), truth);
    let no_truth = Frame {
        truth: None,
        ..frame
    };
    assert!(matches!(
        recognize(&no_truth, &kp, &mut Segmenter::Sim, &ablation),
        Err(RecognizeError::NoTruth)
    ));
}
