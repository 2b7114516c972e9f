//! The whole pipeline against the stand-in models in `fixtures/` (see `make_fixtures.py`):
//! fixed detector and SimCC outputs with known answers, so these tests check the decoding and
//! every coordinate transform, not a network.

mod common;

use common::{fixture, runtime_or_skip};
use tuck_api::{RgbImage, WHOLEBODY_KEYPOINTS};
use tuck_onnx::OnnxError;
use tuck_pose::{DwPose, PersonBox, PoseError, WEIGHTS_HINT};

/// Boxes the detector fixture encodes, in the pixels of a 1000×600 image (letterbox ratio
/// 0.64); BOXES_IN_1000x600 in make_fixtures.py.
const A: [f32; 4] = [250.0, 80.0, 650.0, 560.0];
const B: [f32; 4] = [262.0, 92.0, 662.0, 572.0];
const C: [f32; 4] = [700.0, 300.0, 900.0, 580.0];
const D: [f32; 4] = [50.0, 50.0, 200.0, 200.0];
const E: [f32; 4] = [100.0, 350.0, 250.0, 590.0];
const SCORE_A: f32 = 0.9 * 0.95;
const SCORE_B: f32 = 0.8 * 0.9;
const SCORE_C: f32 = 0.7 * 0.8;
/// The car's person score: objectness × class-0 score.
const SCORE_D: f32 = 0.95 * 0.1;
const SCORE_E: f32 = 0.5 * 0.5;

fn grey(width: u32, height: u32) -> RgbImage {
    RgbImage {
        width,
        height,
        data: vec![128; (width * height * 3) as usize],
    }
}

fn fixtures() -> DwPose {
    DwPose::load(
        fixture("yolox_fixture.onnx"),
        fixture("dwpose_fixture.onnx"),
    )
    .unwrap()
}

/// Within a hundredth of a pixel: only f32 rounding separates the result from the answer.
fn assert_box(got: &PersonBox, corners: [f32; 4], scale: f32, score: f32) {
    let want = corners.map(|v| v * scale);
    let have = [got.x0, got.y0, got.x1, got.y1];
    for (h, w) in have.iter().zip(want) {
        assert!((h - w).abs() < 0.01, "box {have:?}, expected {want:?}");
    }
    assert!(
        (got.score - score).abs() < 1e-6,
        "score {}, expected {score}",
        got.score
    );
}

#[test]
fn person_boxes_come_back_in_image_pixels_best_first() {
    if !runtime_or_skip("person_boxes_come_back_in_image_pixels_best_first") {
        return;
    }
    let mut dw = fixtures();
    // B overlaps A (IoU 0.90) and scores lower: NMS drops it. The car D and the faint E fall
    // under the 0.3 threshold.
    let people = dw.people(&grey(1000, 600)).unwrap();
    assert_eq!(people.len(), 2, "{people:?}");
    assert_box(&people[0], A, 1.0, SCORE_A);
    assert_box(&people[1], C, 1.0, SCORE_C);
}

#[test]
fn the_letterbox_is_undone_for_other_image_shapes() {
    if !runtime_or_skip("the_letterbox_is_undone_for_other_image_shapes") {
        return;
    }
    let mut dw = fixtures();
    // The fixture's output does not depend on the image, so its boxes, fixed in detector
    // pixels, land at (1000×600 pixels) × 0.64 / ratio.
    for (w, h, ratio) in [(1280, 720, 0.5), (600, 1000, 0.64), (320, 320, 2.0)] {
        let people = dw.people(&grey(w, h)).unwrap();
        assert_eq!(people.len(), 2, "{w}×{h}: {people:?}");
        assert_box(&people[0], A, 0.64 / ratio, SCORE_A);
        assert_box(&people[1], C, 0.64 / ratio, SCORE_C);
    }
}

#[test]
fn nms_is_what_removes_the_overlapping_box() {
    if !runtime_or_skip("nms_is_what_removes_the_overlapping_box") {
        return;
    }
    let mut dw = fixtures();
    dw.thresholds.nms_iou = 0.95;
    let people = dw.people(&grey(1000, 600)).unwrap();
    assert_eq!(people.len(), 3, "{people:?}");
    assert_box(&people[0], A, 1.0, SCORE_A);
    assert_box(&people[1], B, 1.0, SCORE_B);
    assert_box(&people[2], C, 1.0, SCORE_C);
}

#[test]
fn the_score_is_objectness_times_the_person_class_score() {
    if !runtime_or_skip("the_score_is_objectness_times_the_person_class_score") {
        return;
    }
    let mut dw = fixtures();
    // Low enough for E and the car's weak person score, still above the noise (< 0.04).
    dw.thresholds.score = 0.05;
    let people = dw.people(&grey(1000, 600)).unwrap();
    assert_eq!(people.len(), 4, "{people:?}");
    assert_box(&people[0], A, 1.0, SCORE_A);
    assert_box(&people[1], C, 1.0, SCORE_C);
    assert_box(&people[2], E, 1.0, SCORE_E);
    assert_box(&people[3], D, 1.0, SCORE_D);
}

/// Per keypoint k: (x bin, x peak, y bin, y peak), as `pose_peaks()` in make_fixtures.py.
fn pose_peaks(k: usize) -> (usize, f32, usize, f32) {
    let (bx, by) = ((7 + 4 * k) % 576, (5 + 5 * k) % 768);
    let (vx, vy) = match k {
        1 => (1.5, 1.5),
        132 => (-0.001, -0.001),
        _ => (0.30 + 0.005 * k as f32, 0.95 - 0.004 * k as f32),
    };
    (bx, vx, by, vy)
}

#[test]
fn keypoints_come_back_through_the_crop_affine() {
    if !runtime_or_skip("keypoints_come_back_through_the_crop_affine") {
        return;
    }
    let mut dw = fixtures();
    let keypoints = dw.detect(&grey(1000, 600)).unwrap().expect("a person");
    assert_eq!(keypoints.points.len(), WHOLEBODY_KEYPOINTS);
    // Person A, 400×480 centred on (450, 320), padded ×1.25 to 500×600; 500 > 600 × 0.75, so
    // the height grows to 500 / 0.75. Crop pixel p ↦ p / [288, 384] × scale + centre − scale/2.
    let (scale_w, scale_h) = (500.0, 500.0 / 0.75);
    for (k, kp) in keypoints.points.iter().enumerate() {
        let (bx, _, by, _) = pose_peaks(k);
        let x = (bx as f32 / 2.0) / 288.0 * scale_w + 450.0 - scale_w / 2.0;
        let y = (by as f32 / 2.0) / 384.0 * scale_h + 320.0 - scale_h / 2.0;
        assert!(
            (kp.x - x).abs() < 1e-3 && (kp.y - y).abs() < 1e-3,
            "keypoint {k}: ({}, {}), expected ({x}, {y})",
            kp.x,
            kp.y
        );
    }
    // Spot check by hand: keypoint 10 peaks at x bin 47, y bin 55 → crop (23.5, 27.5).
    let kp = keypoints.points[10];
    assert!((kp.x - (23.5 * 500.0 / 288.0 + 200.0)).abs() < 1e-3);
    assert!((kp.y - (27.5 * (2000.0 / 3.0) / 384.0 + 320.0 - 1000.0 / 3.0)).abs() < 1e-3);
}

#[test]
fn keypoint_scores_are_the_smaller_maximum_clamped_to_the_unit_interval() {
    if !runtime_or_skip("keypoint_scores_are_the_smaller_maximum_clamped_to_the_unit_interval") {
        return;
    }
    let mut dw = fixtures();
    let keypoints = dw.detect(&grey(1000, 600)).unwrap().expect("a person");
    for (k, kp) in keypoints.points.iter().enumerate() {
        let (_, vx, _, vy) = pose_peaks(k);
        let want = vx.min(vy).clamp(0.0, 1.0);
        assert!(
            (kp.score - want).abs() < 1e-6,
            "keypoint {k}: {} vs {want}",
            kp.score
        );
    }
    assert_eq!(keypoints.points[1].score, 1.0);
    assert_eq!(keypoints.points[132].score, 0.0);
    // Below k = 73 the x maximum is the smaller one, from there the y maximum.
    assert!((keypoints.points[0].score - 0.30).abs() < 1e-6);
    assert!((keypoints.points[131].score - (0.95 - 0.004 * 131.0)).abs() < 1e-6);
}

#[test]
fn keypoints_in_a_given_tall_box() {
    if !runtime_or_skip("keypoints_in_a_given_tall_box") {
        return;
    }
    let mut dw = fixtures();
    // 100×400 padded to 125×500: too narrow for 3:4, so the width grows to 375.
    let person = PersonBox {
        x0: 100.0,
        y0: 50.0,
        x1: 200.0,
        y1: 450.0,
        score: 1.0,
    };
    let keypoints = dw.keypoints(&grey(1000, 600), &person).unwrap();
    let (bx, _, by, _) = pose_peaks(20);
    let kp = keypoints.points[20];
    let x = (bx as f32 / 2.0) / 288.0 * 375.0 + 150.0 - 375.0 / 2.0;
    let y = (by as f32 / 2.0) / 384.0 * 500.0 + 250.0 - 250.0;
    assert!((kp.x - x).abs() < 1e-3 && (kp.y - y).abs() < 1e-3, "{kp:?}");

    // A zero-width box still crops (its width comes from the height); a point does not.
    let sliver = PersonBox {
        x1: 100.0,
        ..person
    };
    assert!(dw.keypoints(&grey(1000, 600), &sliver).is_ok());
    let point = PersonBox {
        x1: 100.0,
        y1: 50.0,
        ..person
    };
    let err = dw.keypoints(&grey(1000, 600), &point).unwrap_err();
    assert!(matches!(err, PoseError::DegenerateBox(_)), "{err}");
}

#[test]
fn no_person_is_none() {
    if !runtime_or_skip("no_person_is_none") {
        return;
    }
    // Only the car and the faint person, both under the threshold.
    let mut dw = DwPose::load(
        fixture("yolox_no_person.onnx"),
        fixture("dwpose_fixture.onnx"),
    )
    .unwrap();
    assert_eq!(dw.detect(&grey(1000, 600)).unwrap(), None);
    assert!(dw.people(&grey(64, 48)).unwrap().is_empty());
}

#[test]
fn empty_and_malformed_images() {
    if !runtime_or_skip("empty_and_malformed_images") {
        return;
    }
    let mut dw = fixtures();
    assert_eq!(dw.detect(&grey(0, 0)).unwrap(), None);
    let short = RgbImage {
        width: 10,
        height: 10,
        data: vec![0; 299],
    };
    let err = dw.detect(&short).unwrap_err();
    assert!(matches!(err, PoseError::BadImage { .. }), "{err}");
    assert_eq!(
        err.to_string(),
        "RGB image is 10×10, which needs 300 bytes, but has 299"
    );
}

#[test]
fn a_missing_detector_names_the_file_and_where_to_get_weights() {
    // Checked before ONNX Runtime is touched, so this runs even without the library.
    let err = DwPose::load("/nope/yolox_l.onnx", fixture("dwpose_fixture.onnx")).unwrap_err();
    assert!(
        matches!(err, PoseError::Onnx(OnnxError::ModelMissing { .. })),
        "{err:?}"
    );
    let msg = err.to_string();
    assert!(msg.contains("/nope/yolox_l.onnx"), "{msg}");
    assert!(msg.contains(WEIGHTS_HINT), "{msg}");
    assert!(msg.contains("DWPose release"), "{msg}");
}

#[test]
fn a_missing_pose_model_names_the_file() {
    if !runtime_or_skip("a_missing_pose_model_names_the_file") {
        return;
    }
    let err = DwPose::load(fixture("yolox_fixture.onnx"), "/nope/dw-ll_ucoco_384.onnx")
        .unwrap_err()
        .to_string();
    assert!(err.contains("/nope/dw-ll_ucoco_384.onnx"), "{err}");
    assert!(err.contains(WEIGHTS_HINT), "{err}");
}

#[test]
fn models_swapped_or_invalid_are_clear_errors() {
    if !runtime_or_skip("models_swapped_or_invalid_are_clear_errors") {
        return;
    }
    let pose = fixture("dwpose_fixture.onnx");
    let detector = fixture("yolox_fixture.onnx");

    let err = DwPose::load(&pose, &pose).unwrap_err();
    assert!(
        matches!(err, PoseError::Onnx(OnnxError::SignatureMismatch { .. })),
        "{err:?}"
    );
    let msg = err.to_string();
    assert!(msg.contains("dwpose_fixture.onnx"), "{msg}");
    assert!(
        msg.contains("input `images` is missing from the model"),
        "{msg}"
    );
    assert!(msg.contains("images: f32[1, 3, 640, 640]"), "{msg}");

    let msg = DwPose::load(&detector, &detector).unwrap_err().to_string();
    assert!(
        msg.contains("input `input` is missing from the model"),
        "{msg}"
    );

    let script = fixture("make_fixtures.py");
    let err = DwPose::load(&script, &pose).unwrap_err();
    assert!(
        matches!(err, PoseError::Onnx(OnnxError::ModelInvalid { .. })),
        "{err:?}"
    );
}
