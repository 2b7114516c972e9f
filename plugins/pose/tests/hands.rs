//! The hand stage (src/blazepose/hands.rs) with the committed hand model on camera.png (tests/data,
//! CC0): two hands in dark gloves on a camcorder, which MediaPipe's own pipelines (Holistic and Hands)
//! do not take for hands, and neither does tuck's; and on astronaut.png's gloves at the photo's
//! bottom edge (the regions reach past it: the border is replicated). Below the presence gate the stage is compared,
//! pass by pass, with MediaPipe's own calculators on the same regions (numbers from
//! `plugins/pose/scripts/mediapipe_reference.py`).

mod common;

use common::{data, load_png, runtime_or_skip};
use tuck_api::{Keypoints, NodeType, Params, Value};
use tuck_onnx::OnnxError;
use tuck_pose::blazepose::hands::{
    self, default_hand_path, roi_from_hand, roi_from_pose, HandModel, Side, HAND_HINT,
    POSE_ROI_SCALE,
};
use tuck_pose::blazepose::landmarks::Landmark;
use tuck_pose::blazepose::roi::Roi;
use tuck_pose::blazepose::{default_landmark_path, wholebody};
use tuck_pose::{BlazePose, DetectPose};

/// One pass of the stage as MediaPipe ran it: region `[centre x, centre y, side, rotation]`
/// (pixels, radians), hand presence, the 21 points in pixels.
struct Pass {
    roi: [f32; 4],
    presence: f32,
    points: [[f32; 2]; 21],
}

impl Pass {
    fn roi(&self) -> Roi {
        let [x, y, side, rotation] = self.roi;
        Roi {
            center: [x, y],
            width: side,
            height: side,
            rotation,
        }
    }
}

const MEDIAPIPE_ASTRONAUT_LEFT: [Pass; 2] = [
    Pass {
        roi: [327.32, 488.78, 109.78, 3.107],
        presence: 0.0026,
        points: [
            [328.6, 457.7],
            [322.3, 463.8],
            [318.8, 475.9],
            [320.0, 486.2],
            [324.7, 494.4],
            [316.8, 489.4],
            [316.7, 504.0],
            [318.4, 510.5],
            [320.4, 510.7],
            [320.8, 490.5],
            [320.3, 505.1],
            [322.2, 510.0],
            [323.9, 510.2],
            [325.2, 489.8],
            [323.2, 503.4],
            [324.0, 507.6],
            [324.7, 508.0],
            [328.9, 489.1],
            [328.4, 501.0],
            [328.7, 505.6],
            [330.1, 507.2],
        ],
    },
    Pass {
        roi: [324.14, 486.23, 96.1, -2.9091],
        presence: 0.0029,
        points: [
            [325.6, 456.7],
            [329.2, 462.6],
            [331.6, 474.3],
            [333.8, 482.9],
            [335.6, 489.3],
            [320.8, 484.0],
            [317.8, 496.5],
            [317.5, 504.1],
            [317.8, 506.8],
            [318.7, 484.4],
            [315.6, 497.1],
            [316.1, 504.1],
            [316.3, 507.0],
            [317.5, 483.6],
            [313.8, 495.0],
            [314.0, 500.6],
            [313.3, 503.2],
            [316.4, 482.6],
            [314.6, 492.8],
            [315.9, 497.9],
            [317.2, 500.5],
        ],
    },
];
const MEDIAPIPE_ASTRONAUT_RIGHT: [Pass; 2] = [
    Pass {
        roi: [168.43, 510.3, 187.3, 2.3538],
        presence: 0.0039,
        points: [
            [129.9, 470.3],
            [153.2, 467.3],
            [174.7, 476.6],
            [187.3, 489.6],
            [187.3, 501.7],
            [182.6, 496.1],
            [194.5, 513.0],
            [197.5, 521.6],
            [196.9, 525.3],
            [176.8, 506.1],
            [184.7, 522.3],
            [187.6, 527.9],
            [188.3, 531.7],
            [165.0, 511.6],
            [173.5, 525.8],
            [175.2, 531.7],
            [173.0, 537.2],
            [149.3, 515.9],
            [158.4, 527.9],
            [161.7, 534.7],
            [162.8, 539.3],
        ],
    },
    Pass {
        roi: [164.78, 500.96, 154.45, 2.2225],
        presence: 0.0064,
        points: [
            [137.7, 472.0],
            [156.7, 466.2],
            [171.6, 471.5],
            [177.2, 480.3],
            [170.1, 490.9],
            [176.3, 487.2],
            [181.7, 501.7],
            [181.7, 510.6],
            [178.7, 515.5],
            [172.7, 496.6],
            [172.6, 510.9],
            [172.4, 516.0],
            [170.0, 518.7],
            [165.2, 503.0],
            [164.5, 516.0],
            [162.6, 521.6],
            [157.3, 525.8],
            [154.7, 507.6],
            [154.0, 518.8],
            [153.9, 525.6],
            [152.2, 529.9],
        ],
    },
];
const MEDIAPIPE_CAMERA_LEFT: [Pass; 2] = [
    Pass {
        roi: [417.96, 192.15, 95.58, 1.2725],
        presence: 0.0006,
        points: [
            [393.1, 202.6],
            [399.2, 201.4],
            [407.8, 199.4],
            [413.3, 197.4],
            [417.2, 198.7],
            [416.1, 194.2],
            [424.8, 190.6],
            [428.0, 189.9],
            [430.1, 188.8],
            [417.2, 194.1],
            [423.8, 190.8],
            [424.5, 192.6],
            [424.5, 193.8],
            [416.2, 195.6],
            [421.7, 192.2],
            [421.9, 193.7],
            [422.1, 193.8],
            [415.2, 198.1],
            [418.7, 195.9],
            [421.1, 196.5],
            [422.6, 196.0],
        ],
    },
    Pass {
        roi: [412.63, 196.79, 67.69, 1.2409],
        presence: 0.0012,
        points: [
            [394.9, 203.1],
            [397.5, 203.0],
            [404.1, 200.2],
            [408.3, 198.1],
            [412.1, 198.3],
            [411.6, 198.3],
            [419.1, 195.5],
            [424.7, 194.7],
            [429.8, 193.9],
            [413.8, 197.1],
            [420.5, 196.1],
            [426.1, 196.6],
            [430.4, 197.3],
            [414.2, 197.3],
            [421.6, 196.0],
            [428.0, 196.9],
            [433.0, 197.3],
            [413.4, 198.3],
            [419.6, 198.0],
            [425.6, 198.7],
            [430.0, 198.9],
        ],
    },
];
const MEDIAPIPE_CAMERA_RIGHT: [Pass; 2] = [
    Pass {
        roi: [283.21, 192.2, 152.21, 0.7051],
        presence: 0.0064,
        points: [
            [262.2, 236.5],
            [262.6, 217.2],
            [268.8, 198.2],
            [274.0, 184.5],
            [279.7, 176.8],
            [292.2, 192.5],
            [305.3, 181.0],
            [304.9, 174.3],
            [300.1, 170.8],
            [295.7, 197.1],
            [303.8, 178.3],
            [298.0, 169.9],
            [288.8, 168.6],
            [298.0, 204.3],
            [307.3, 188.0],
            [302.3, 185.0],
            [295.4, 187.0],
            [298.9, 211.9],
            [305.8, 199.0],
            [304.4, 194.2],
            [301.8, 193.1],
        ],
    },
    Pass {
        roi: [285.08, 199.82, 142.63, 0.7079],
        presence: 0.0177,
        points: [
            [269.1, 238.1],
            [271.9, 217.5],
            [277.4, 199.3],
            [281.0, 185.2],
            [285.2, 175.5],
            [302.9, 195.9],
            [317.8, 184.3],
            [318.1, 174.6],
            [313.8, 168.2],
            [302.6, 200.9],
            [304.1, 179.1],
            [292.1, 169.2],
            [279.3, 167.2],
            [299.7, 207.4],
            [299.9, 189.9],
            [290.0, 187.0],
            [281.6, 189.2],
            [296.3, 214.9],
            [293.3, 201.1],
            [287.4, 198.2],
            [283.8, 199.4],
        ],
    },
];

/// The stage's points on a region MediaPipe used lie within this of MediaPipe's, pixels. The
/// regions are 68–187 px across; the crops differ only in resampling (OpenCV's fixed-point
/// bilinear against tuck's), and on a glove the model is unsure, so its points move more with
/// a grey level than on a hand.
const POINT_TOLERANCE_PX: f32 = 3.0;
/// The second region from the first pass's points: centre and side within this, pixels.
const ROI_TOLERANCE_PX: f32 = 3.0;
/// The first region from MediaPipe's pose points: within this of MediaPipe's calculators',
/// pixels (the points are printed to 0.1 px).
const POSE_ROI_TOLERANCE_PX: f32 = 0.3;

/// MediaPipe's own pose on camera.png (the reference script's `camera.png:` landmarks 15–20):
/// (landmark, x, y, visibility).
const MEDIAPIPE_CAMERA_HAND_POSE: [(usize, f32, f32, f32); 6] = [
    (15, 395.1, 199.2, 0.781),
    (16, 258.6, 221.2, 0.949),
    (17, 410.2, 195.7, 0.711),
    (18, 289.5, 205.6, 0.908),
    (19, 421.8, 190.4, 0.713),
    (20, 280.1, 185.5, 0.905),
];

fn camera() -> tuck_api::RgbImage {
    load_png(&data("camera.png"))
}

fn distance(a: [f32; 2], b: [f32; 2]) -> f32 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn assert_roi_close(got: &Roi, want: &Roi, tolerance: f32, what: &str) {
    let centre = distance(got.center, want.center);
    let side = (got.width - want.width).abs();
    let turn = (got.rotation - want.rotation).abs();
    eprintln!("{what}: centre {centre:.2} px, side {side:.2} px, rotation {turn:.4} rad off");
    assert!(
        centre < tolerance && side < tolerance && turn < 0.05,
        "{what}: {got:?} vs MediaPipe's {want:?}"
    );
    assert_eq!(got.width, got.height, "{what}: square");
}

#[test]
fn the_hand_stage_matches_mediapipes_calculators_on_the_same_regions() {
    if !runtime_or_skip("the_hand_stage_matches_mediapipes_calculators_on_the_same_regions") {
        return;
    }
    let mut model = HandModel::load(default_hand_path()).unwrap();
    for (name, photo, passes) in [
        ("camera left", "camera.png", &MEDIAPIPE_CAMERA_LEFT),
        ("camera right", "camera.png", &MEDIAPIPE_CAMERA_RIGHT),
        ("astronaut left", "astronaut.png", &MEDIAPIPE_ASTRONAUT_LEFT),
        (
            "astronaut right",
            "astronaut.png",
            &MEDIAPIPE_ASTRONAUT_RIGHT,
        ),
    ] {
        let rgb = load_png(&data(photo));
        let mut worst = 0.0_f32;
        for (n, pass) in passes.iter().enumerate() {
            let found = model.run(&rgb, &pass.roi()).unwrap();
            assert!(
                (found.presence - pass.presence).abs() < 0.01,
                "{name} pass {n}: presence {} vs {}",
                found.presence,
                pass.presence
            );
            assert!(found.presence < hands::HAND_PRESENCE, "a glove, not a hand");
            for (k, (got, want)) in found.points.iter().zip(pass.points).enumerate() {
                let error = distance(*got, want);
                worst = worst.max(error);
                assert!(
                    error < POINT_TOLERANCE_PX,
                    "{name} pass {n} point {k}: {got:?} vs MediaPipe's {want:?}: {error:.2} px"
                );
            }
            if n == 0 {
                let next = roi_from_hand(&found.points).expect("a region");
                assert_roi_close(
                    &next,
                    &passes[1].roi(),
                    ROI_TOLERANCE_PX,
                    &format!("{name} second region"),
                );
            }
        }
        eprintln!("{name}: points within {worst:.2} px of MediaPipe's");
    }
}

/// The first regions from MediaPipe's pose points are MediaPipe's calculators' (no model
/// needed). Tuck's own pose puts this photo's hand points elsewhere than MediaPipe's (the
/// first regions' centres 10 and 19 px apart, the right one 211 px across against 152: the
/// two pose pipelines are compared on astronaut.png only, in tests/blazepose.rs), so from it
/// only this is asked: MediaPipe's first region's centre lies inside tuck's first crop.
#[test]
fn the_first_regions_come_from_the_pose_as_mediapipes() {
    let mut pose = vec![
        Landmark {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            visibility: 0.0,
            presence: 0.0,
        };
        33
    ];
    for (k, x, y, visibility) in MEDIAPIPE_CAMERA_HAND_POSE {
        pose[k] = Landmark {
            x,
            y,
            visibility,
            ..pose[k]
        };
    }
    let sides = [
        (Side::Left, &MEDIAPIPE_CAMERA_LEFT),
        (Side::Right, &MEDIAPIPE_CAMERA_RIGHT),
    ];
    for (side, passes) in sides {
        let roi = roi_from_pose(&pose, side, POSE_ROI_SCALE).expect("a visible wrist");
        assert_roi_close(
            &roi,
            &passes[0].roi(),
            POSE_ROI_TOLERANCE_PX,
            &format!("{side:?} first region"),
        );
    }
    if !runtime_or_skip("the_first_regions_come_from_the_pose_as_mediapipes") {
        return;
    }
    let mut bp = BlazePose::load_default().unwrap();
    let tucks = bp.detect_landmarks(&camera()).unwrap().expect("a person");
    for (side, passes) in sides {
        let roi = roi_from_pose(&tucks.landmarks, side, POSE_ROI_SCALE).expect("a visible wrist");
        let want = passes[0].roi();
        let off = distance(roi.center, want.center);
        eprintln!(
            "{side:?} from tuck's pose: centre {off:.1} px off, side {} vs {}",
            roi.width, want.width
        );
        // MediaPipe's first region's centre lies inside tuck's first crop.
        assert!(off < 0.5 * roi.width, "{side:?}: {roi:?} vs {want:?}");
    }
}

/// Holistic and Hands find no hand on camera.png or astronaut.png (the reference script prints
/// `None` for each): nor does the stage, and the keypoints are BlazePose's alone.
#[test]
fn no_hand_is_found_where_mediapipe_finds_none() {
    if !runtime_or_skip("no_hand_is_found_where_mediapipe_finds_none") {
        return;
    }
    let mut plain = BlazePose::load_default().unwrap();
    let mut with_hands = BlazePose::load_default().unwrap();
    with_hands.load_hands(default_hand_path()).unwrap();
    for photo in ["camera.png", "astronaut.png"] {
        let rgb = load_png(&data(photo));
        let pose = with_hands
            .detect_landmarks(&rgb)
            .unwrap()
            .expect("a person");
        assert!(with_hands.hands(&rgb, &pose).unwrap().is_empty(), "{photo}");
        assert_eq!(
            with_hands.detect(&rgb).unwrap(),
            plain.detect(&rgb).unwrap(),
            "{photo}"
        );
        // Only BlazePose's mapped points are scored; none of the 40 finger points is.
        let keypoints = with_hands.detect(&rgb).unwrap().unwrap();
        let mapped: Vec<usize> = wholebody::BLAZEPOSE_TO_WHOLEBODY
            .iter()
            .map(|&(_, w)| w)
            .collect();
        for k in (91..133).filter(|k| !mapped.contains(k)) {
            assert_eq!(keypoints.points[k].score, 0.0, "{photo}: keypoint {k}");
        }
    }
}

/// With the presence threshold at 0 the stage keeps whatever the model puts on camera.png's
/// gloves, on the hands' keypoints, scored by the presence.
#[test]
fn a_zero_threshold_fills_both_hands() {
    if !runtime_or_skip("a_zero_threshold_fills_both_hands") {
        return;
    }
    let mut bp = BlazePose::load_default().unwrap();
    bp.load_hands(default_hand_path()).unwrap();
    *bp.hand_presence_mut().unwrap() = 0.0;
    let rgb = camera();
    let pose = bp.detect_landmarks(&rgb).unwrap().unwrap();
    let found = bp.hands(&rgb, &pose).unwrap();
    assert_eq!(
        found.iter().map(|(s, _)| *s).collect::<Vec<_>>(),
        [Side::Left, Side::Right]
    );
    let Keypoints { points } = bp.detect(&rgb).unwrap().unwrap();
    for (side, hand) in &found {
        let first = side.first_keypoint();
        for k in 0..21 {
            let p = points[first + k];
            assert_eq!([p.x, p.y], hand.points[k], "{side:?} point {k}");
            assert_eq!(p.score, hand.presence);
        }
    }
}

#[test]
fn a_missing_hand_model_names_the_file_and_where_the_model_is() {
    // Checked before ONNX Runtime is touched, so this runs without the library.
    let err = HandModel::load("/nope/hand_landmark_full.onnx").unwrap_err();
    assert!(matches!(err, OnnxError::ModelMissing { .. }), "{err:?}");
    let msg = err.to_string();
    assert!(msg.contains("/nope/hand_landmark_full.onnx"), "{msg}");
    assert!(msg.contains(HAND_HINT), "{msg}");
    // Through the node: the tree's path, named.
    let mut p = hands_params();
    p.values.insert(
        DetectPose::BLAZEPOSE_HAND_LANDMARK.into(),
        Value::Text("/nowhere/hand.onnx".into()),
    );
    if !runtime_or_skip("a_missing_hand_model_names_the_file_and_where_the_model_is") {
        return;
    }
    let msg = DetectPose::create(&p)
        .err()
        .expect("a missing hand model is an error")
        .to_string();
    assert!(msg.contains("/nowhere/hand.onnx"), "{msg}");
    assert!(msg.contains("plugins/pose/models/blazepose"), "{msg}");
}

#[test]
fn another_model_in_its_place_names_the_expected_signature() {
    if !runtime_or_skip("another_model_in_its_place_names_the_expected_signature") {
        return;
    }
    let msg = HandModel::load(default_landmark_path())
        .unwrap_err()
        .to_string();
    assert!(msg.contains("pose_landmark_full.onnx"), "{msg}");
    assert!(msg.contains("hand_flag: f32[1, 1]"), "{msg}");
}

#[test]
fn the_node_builds_pose_blazepose_hands_by_name() {
    if !runtime_or_skip("the_node_builds_pose_blazepose_hands_by_name") {
        return;
    }
    let p = hands_params();
    assert!(DetectPose::create(&p).is_ok());
}

/// DetectPose's defaults, the model `pose.blazepose_hands`.
fn hands_params() -> Params {
    let mut p = Params::default();
    for spec in DetectPose::manifest().params {
        if let Some(default) = spec.default {
            p.values.insert(spec.name, default);
        }
    }
    p.values
        .insert("model".into(), Value::Text("pose.blazepose_hands".into()));
    p
}
