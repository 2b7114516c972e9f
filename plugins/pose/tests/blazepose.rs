//! BlazePose with the committed weights on real photographs (tests/data, see its LICENSE):
//! keypoints where a person put them by eye, landmarks where MediaPipe's own pipeline puts
//! them, a rotated photo, photos without a person, the errors, and the DetectPose node.

mod common;

use std::collections::HashMap;
use std::time::Instant;

use common::{data, load_png, runtime_or_skip};
use tuck_api::{
    Backend, Context, ForwardModel, Keypoints, Node, NodeError, NodeType, Params, RgbImage, Status,
    Value, WHOLEBODY_KEYPOINTS,
};
use tuck_onnx::OnnxError;
use tuck_pose::blazepose::{
    self, default_detector_path, default_landmark_path, wholebody::BLAZEPOSE_TO_WHOLEBODY,
    BLAZEPOSE_HINT,
};
use tuck_pose::{BlazePose, DetectPose, PoseError};

/// astronaut.png is 512 × 512.
const ASTRONAUT_SIZE: f32 = 512.0;
/// Hand-placed tolerance: 6 % of the image side.
const BY_EYE_TOLERANCE: f32 = 0.06 * ASTRONAUT_SIZE;

/// COCO-WholeBody keypoints placed by eye on astronaut.png (zoomed crops with a pixel grid):
/// (index, name, x, y). The pupils and the nose tip are sharp; the shoulders and the right
/// elbow sit inside a bulky suit and are judged from its outline, good to ±15 px or so; the
/// right wrist is where the glove meets the suit's wrist ring. Ears are under the hair and the
/// left elbow and wrist are behind the helmet, so they are not placed.
const BY_EYE: [(usize, &str, f32, f32); 7] = [
    (0, "nose", 225.0, 128.0),
    (1, "left eye", 246.0, 104.0),
    (2, "right eye", 202.0, 101.0),
    (5, "left shoulder", 315.0, 262.0),
    (6, "right shoulder", 105.0, 255.0),
    (8, "right elbow", 55.0, 435.0),
    (10, "right wrist", 155.0, 490.0),
];

/// What MediaPipe 0.10.21's own pipeline (the legacy `solutions.pose`, static image, full
/// model) finds on astronaut.png: BlazePose landmark `[x, y, visibility]`, pixels. Printed by
/// `plugins/pose/scripts/mediapipe_reference.py`.
const MEDIAPIPE_ASTRONAUT: [[f32; 3]; 33] = [
    [222.7, 128.0, 0.999],
    [240.9, 111.3, 0.999],
    [248.9, 112.5, 0.999],
    [256.4, 113.7, 0.998],
    [214.5, 105.7, 0.999],
    [205.0, 103.3, 0.999],
    [196.6, 101.5, 0.999],
    [268.0, 122.8, 0.998],
    [190.4, 107.4, 0.999],
    [233.8, 153.9, 0.999],
    [205.8, 147.7, 1.000],
    [306.2, 256.6, 0.998],
    [112.7, 240.0, 0.998],
    [322.5, 374.9, 0.327],
    [64.6, 413.6, 0.763],
    [326.4, 461.3, 0.126],
    [135.2, 477.3, 0.320],
    [331.4, 496.0, 0.139],
    [158.5, 523.8, 0.272],
    [325.3, 485.2, 0.186],
    [173.4, 503.6, 0.332],
    [318.0, 471.2, 0.195],
    [170.4, 487.4, 0.337],
    [241.9, 501.7, 0.220],
    [128.3, 531.4, 0.265],
    [245.0, 738.6, 0.056],
    [129.8, 741.5, 0.019],
    [237.1, 918.5, 0.008],
    [127.3, 923.6, 0.006],
    [236.7, 946.0, 0.008],
    [121.7, 952.6, 0.009],
    [222.4, 984.5, 0.006],
    [144.1, 981.6, 0.006],
];

fn astronaut() -> RgbImage {
    load_png(&data("astronaut.png"))
}

fn grey(width: u32, height: u32) -> RgbImage {
    RgbImage {
        width,
        height,
        data: vec![128; (width * height * 3) as usize],
    }
}

/// `rgb` turned 90° clockwise: pixel (x, y) moves to (height − 1 − y, x).
fn rotate_clockwise(rgb: &RgbImage) -> RgbImage {
    let (w, h) = (rgb.width as usize, rgb.height as usize);
    let mut data = vec![0; w * h * 3];
    for y in 0..h {
        for x in 0..w {
            let (nx, ny) = (h - 1 - y, x);
            let (src, dst) = ((y * w + x) * 3, (ny * h + nx) * 3);
            data[dst..dst + 3].copy_from_slice(&rgb.data[src..src + 3]);
        }
    }
    RgbImage {
        width: rgb.height,
        height: rgb.width,
        data,
    }
}

fn distance(a: (f32, f32), b: (f32, f32)) -> f32 {
    (a.0 - b.0).hypot(a.1 - b.1)
}

#[test]
fn astronaut_keypoints_land_where_they_were_placed_by_eye() {
    if !runtime_or_skip("astronaut_keypoints_land_where_they_were_placed_by_eye") {
        return;
    }
    let mut bp = BlazePose::load_default().unwrap();
    let rgb = astronaut();
    let start = Instant::now();
    let keypoints = bp.detect(&rgb).unwrap().expect("a person");
    eprintln!("detect() took {:?} (this build's profile)", start.elapsed());
    assert_eq!(keypoints.points.len(), WHOLEBODY_KEYPOINTS);
    let mut worst = 0.0_f32;
    for (k, name, x, y) in BY_EYE {
        let p = keypoints.points[k];
        let error = distance((p.x, p.y), (x, y));
        eprintln!(
            "{name:>14}: ({:6.1}, {:6.1}) vs by eye ({x}, {y}): {error:5.1} px, score {:.3}",
            p.x, p.y, p.score
        );
        assert!(
            error < BY_EYE_TOLERANCE,
            "{name} at ({}, {}), {error:.1} px from ({x}, {y})",
            p.x,
            p.y
        );
        worst = worst.max(error);
    }
    eprintln!("largest error {worst:.1} px (tolerance {BY_EYE_TOLERANCE:.1})");
    // The face and shoulders are in plain view: the model is sure of them.
    for k in [0, 1, 2, 5, 6] {
        assert!(
            keypoints.points[k].score > 0.9,
            "keypoint {k}: {:?}",
            keypoints.points[k]
        );
    }
    // The hips, knees and ankles are below the photo's edge: not visible.
    for k in 11..=16 {
        assert!(
            keypoints.points[k].score < 0.5,
            "keypoint {k}: {:?}",
            keypoints.points[k]
        );
    }
    // Only the mapped keypoints are scored.
    let mapped: Vec<usize> = BLAZEPOSE_TO_WHOLEBODY.iter().map(|&(_, w)| w).collect();
    for (k, p) in keypoints.points.iter().enumerate() {
        if !mapped.contains(&k) {
            assert_eq!(p.score, 0.0, "keypoint {k}");
        }
    }
}

#[test]
fn astronaut_landmarks_match_mediapipes_own_pipeline() {
    if !runtime_or_skip("astronaut_landmarks_match_mediapipes_own_pipeline") {
        return;
    }
    let mut bp = BlazePose::load_default().unwrap();
    let found = bp
        .detect_landmarks(&astronaut())
        .unwrap()
        .expect("a person");
    assert_eq!(found.landmarks.len(), 33);
    assert!(found.pose_presence > 0.9, "{}", found.pose_presence);
    let (mut worst_visible, mut worst_any) = (0.0_f32, 0.0_f32);
    for (i, (lm, [x, y, visibility])) in found.landmarks.iter().zip(MEDIAPIPE_ASTRONAUT).enumerate()
    {
        let error = distance((lm.x, lm.y), (x, y));
        worst_any = worst_any.max(error);
        assert!(
            (lm.visibility - visibility).abs() < 0.05,
            "landmark {i}: visibility {} vs MediaPipe's {visibility}",
            lm.visibility
        );
        // Where MediaPipe is sure of a landmark, the two pipelines must agree to 1 % of the
        // image; only resampling details (OpenCV's fixed-point bilinear) and kernels differ.
        if visibility >= 0.5 {
            worst_visible = worst_visible.max(error);
            assert!(
                error < 0.01 * ASTRONAUT_SIZE,
                "landmark {i}: ({}, {}) vs MediaPipe's ({x}, {y}): {error:.2} px",
                lm.x,
                lm.y
            );
        }
        // The rest (occluded or off the photo, some 500 px off) still follow it closely.
        assert!(error < 0.03 * ASTRONAUT_SIZE, "landmark {i}: {error:.2} px");
    }
    eprintln!(
        "vs MediaPipe: largest difference {worst_visible:.2} px over visible landmarks, \
         {worst_any:.2} px over all 33"
    );
}

#[test]
fn a_rotated_photo_gives_the_rotated_keypoints() {
    if !runtime_or_skip("a_rotated_photo_gives_the_rotated_keypoints") {
        return;
    }
    let mut bp = BlazePose::load_default().unwrap();
    let upright = bp
        .detect_landmarks(&astronaut())
        .unwrap()
        .expect("a person");
    let turned = bp
        .detect_landmarks(&rotate_clockwise(&astronaut()))
        .unwrap()
        .expect("a person, lying");
    // The crop turns with the body: about +90° more than upright (clockwise on screen).
    let turn = turned.roi.rotation - upright.roi.rotation;
    assert!(
        (turn - std::f32::consts::FRAC_PI_2).abs() < 0.2,
        "ROI rotation {} upright, {} turned",
        upright.roi.rotation,
        turned.roi.rotation
    );
    // Turned back, the well-seen landmarks land where the upright photo put them.
    let h = ASTRONAUT_SIZE;
    for i in [0, 2, 5, 7, 8, 9, 10, 11, 12] {
        let t = turned.landmarks[i];
        let back = (t.y, h - 1.0 - t.x);
        let u = upright.landmarks[i];
        let error = distance(back, (u.x, u.y));
        assert!(
            error < BY_EYE_TOLERANCE,
            "landmark {i}: {error:.1} px apart"
        );
    }
}

#[test]
fn photos_without_a_person_find_nobody() {
    if !runtime_or_skip("photos_without_a_person_find_nobody") {
        return;
    }
    let mut bp = BlazePose::load_default().unwrap();
    let brick = load_png(&data("brick.png"));
    assert!(bp.people(&brick).unwrap().is_empty());
    assert_eq!(bp.detect(&brick).unwrap(), None);
    assert_eq!(bp.detect(&grey(640, 480)).unwrap(), None);
    assert_eq!(bp.detect(&grey(0, 0)).unwrap(), None);
    // With no detection threshold at all the grey image still finds no pose: the landmark
    // model's presence gate turns down whatever region the best anchor gives.
    bp.thresholds.detection_score = 0.0;
    let people = bp.people(&grey(640, 480)).unwrap();
    assert!(!people.is_empty());
    assert_eq!(bp.detect(&grey(640, 480)).unwrap(), None);
}

#[test]
fn a_malformed_image_is_an_error() {
    if !runtime_or_skip("a_malformed_image_is_an_error") {
        return;
    }
    let mut bp = BlazePose::load_default().unwrap();
    let short = RgbImage {
        width: 10,
        height: 10,
        data: vec![0; 299],
    };
    let err = bp.detect(&short).unwrap_err();
    assert!(matches!(err, PoseError::BadImage { .. }), "{err}");
    // A region with no size is refused by name.
    let mut roi = blazepose::roi::Roi::letterbox(10, 10).unwrap();
    roi.width = 0.0;
    let err = bp.landmarks(&grey(10, 10), &roi).unwrap_err();
    assert!(matches!(err, PoseError::DegenerateRoi(_)), "{err}");
}

#[test]
fn a_missing_model_names_the_file_and_where_the_models_are() {
    // Checked before ONNX Runtime is touched, so this runs even without the library.
    let err = BlazePose::load("/nope/pose_detection.onnx", default_landmark_path()).unwrap_err();
    assert!(matches!(err, OnnxError::ModelMissing { .. }), "{err:?}");
    let msg = err.to_string();
    assert!(msg.contains("/nope/pose_detection.onnx"), "{msg}");
    assert!(msg.contains(BLAZEPOSE_HINT), "{msg}");
}

#[test]
fn swapped_or_invalid_models_name_the_expected_signature() {
    if !runtime_or_skip("swapped_or_invalid_models_name_the_expected_signature") {
        return;
    }
    let (detector, landmark) = (default_detector_path(), default_landmark_path());
    let err = BlazePose::load(&landmark, &landmark).unwrap_err();
    assert!(
        matches!(err, OnnxError::SignatureMismatch { .. }),
        "{err:?}"
    );
    let msg = err.to_string();
    assert!(msg.contains("pose_landmark_full.onnx"), "{msg}");
    assert!(
        msg.contains("expected: (image: f32[1, 224, 224, 3]) -> (regressors: f32[1, 2254, 12]"),
        "{msg}"
    );
    let msg = BlazePose::load(&detector, &detector)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("image: f32[1, 256, 256, 3]"), "{msg}");
    // DWPose's stand-in detector is a model, but not this one.
    let msg = BlazePose::load(common::fixture("yolox_fixture.onnx"), &landmark)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("input `image` is missing from the model"),
        "{msg}"
    );
    let err = BlazePose::load(data("LICENSE"), &landmark).unwrap_err();
    assert!(matches!(err, OnnxError::ModelInvalid { .. }), "{err:?}");
}

/// The least a node needs to run: ports as a map, no backend.
struct Ports {
    values: HashMap<String, Value>,
    log: Vec<String>,
}

impl Context for Ports {
    fn read(&self, port: &str) -> Result<Option<&Value>, NodeError> {
        Ok(self.values.get(port))
    }
    fn write(&mut self, port: &str, value: Value) -> Result<(), NodeError> {
        self.values.insert(port.to_string(), value);
        Ok(())
    }
    fn backend(&mut self) -> Result<&mut dyn Backend, NodeError> {
        Err(NodeError::Data("no backend in this test".into()))
    }
    fn forward_model(&mut self, name: &str) -> Result<&mut dyn ForwardModel, NodeError> {
        Err(NodeError::Data(format!(
            "no forward model {name} in this test"
        )))
    }
    fn now_s(&self) -> f64 {
        0.0
    }
    fn path(&self) -> &str {
        "test/DetectPose"
    }
    fn log(&mut self, message: &str) {
        self.log.push(message.to_string());
    }
}

/// DetectPose's parameters: the manifest's defaults with `overrides` on top.
fn params(overrides: &[(&str, &str)]) -> Params {
    let mut p = Params::default();
    for spec in DetectPose::manifest().params {
        if let Some(default) = spec.default {
            p.values.insert(spec.name, default);
        }
    }
    for (name, value) in overrides {
        p.values
            .insert(name.to_string(), Value::Text(value.to_string()));
    }
    p
}

fn run_node(node: &mut DetectPose, rgb: RgbImage) -> (Status, Ports) {
    let mut ports = Ports {
        values: HashMap::from([(DetectPose::RGB.to_string(), Value::Rgb(rgb))]),
        log: Vec::new(),
    };
    let status = node.on_start(&mut ports).unwrap();
    (status, ports)
}

#[test]
fn the_node_finds_the_astronaut_and_fails_on_an_empty_scene() {
    if !runtime_or_skip("the_node_finds_the_astronaut_and_fails_on_an_empty_scene") {
        return;
    }
    // Empty paths: the committed models.
    let mut node = DetectPose::create(&params(&[("model", "pose.blazepose")])).unwrap();
    let (status, ports) = run_node(&mut node, astronaut());
    assert_eq!(status, Status::Success);
    let Some(Value::Keypoints(Keypoints { points })) = ports.values.get(DetectPose::KEYPOINTS)
    else {
        panic!("no keypoints written: {:?}", ports.values.keys());
    };
    assert_eq!(points.len(), WHOLEBODY_KEYPOINTS);
    assert!(distance((points[0].x, points[0].y), (225.0, 128.0)) < BY_EYE_TOLERANCE);

    for rgb in [grey(320, 240), load_png(&data("brick.png"))] {
        let (status, ports) = run_node(&mut node, rgb);
        assert_eq!(status, Status::Failure);
        // Nobody seen is written too, so no node downstream judges this frame by the last one's keypoints.
        let Some(Value::Keypoints(Keypoints { points })) = ports.values.get(DetectPose::KEYPOINTS)
        else {
            panic!("no keypoints written: {:?}", ports.values.keys());
        };
        assert_eq!(points.len(), WHOLEBODY_KEYPOINTS);
        assert!(points.iter().all(|p| p.score == 0.0));
        assert_eq!(ports.log, ["no person found"]);
    }
}

#[test]
fn the_node_loads_models_from_given_paths_and_names_a_missing_one() {
    // The error comes before ONNX Runtime is touched.
    let err = DetectPose::create(&params(&[
        ("model", "pose.blazepose"),
        ("blazepose_landmark", "/nowhere/landmark.onnx"),
        ("blazepose_detector", "/nowhere/detector.onnx"),
    ]))
    .err()
    .expect("a missing model is an error");
    let msg = err.to_string();
    assert!(msg.contains("/nowhere/detector.onnx"), "{msg}");
    assert!(msg.contains("plugins/pose/models/blazepose"), "{msg}");
    if !runtime_or_skip("the_node_loads_models_from_given_paths_and_names_a_missing_one") {
        return;
    }
    let detector = default_detector_path();
    let given = DetectPose::create(&params(&[
        ("model", "pose.blazepose"),
        ("blazepose_detector", detector.to_str().unwrap()),
        ("blazepose_landmark", "/nowhere/landmark.onnx"),
    ]));
    let msg = given
        .err()
        .expect("the landmark model is missing")
        .to_string();
    assert!(msg.contains("/nowhere/landmark.onnx"), "{msg}");
}

/// BlazePose's thresholds are DetectPose parameters: each, raised to 1, turns the astronaut BlazePose finds
/// with the defaults into no person (detection score, pose presence) or no keypoint (visibility).
#[test]
fn blazepose_thresholds_are_detect_pose_parameters() {
    if !runtime_or_skip("blazepose_thresholds_are_detect_pose_parameters") {
        return;
    }
    let with = |name: &str, value: f64| {
        let mut p = params(&[("model", "pose.blazepose")]);
        p.values.insert(name.to_string(), Value::Float(value));
        DetectPose::create(&p).unwrap()
    };
    for (name, log) in [
        (DetectPose::BLAZEPOSE_DETECTION_SCORE, "no person found"),
        (DetectPose::BLAZEPOSE_PRESENCE, "no person found"),
        (DetectPose::BLAZEPOSE_VISIBILITY, "no keypoint found"),
    ] {
        let (status, _) = run_node(&mut with(name, 0.0), astronaut());
        assert_eq!(status, Status::Success, "{name} 0");
        let (status, ports) = run_node(&mut with(name, 1.0), astronaut());
        assert_eq!(status, Status::Failure, "{name} 1");
        assert_eq!(ports.log, [log], "{name} 1");
    }
}

/// Whether keypoints `l` and `r` lie in the other order along x than the truth's.
fn left_right_swapped(found: &Keypoints, truth: &Keypoints, l: usize, r: usize) -> bool {
    let x = |k: &Keypoints, i: usize| k.points[i].x;
    (x(found, l) - x(found, r)) * (x(truth, l) - x(truth, r)) < 0.0
}

/// The simulator's infant, face up in its first frame, is a person to BlazePose, the right way round, with
/// its nose found on the drawn nose. Three scenarios (bare, arms on the quilt, all limbs on it) at one seed;
/// `cargo run --release -p tuck-pose --example blazepose_sweep` measures all nine over many seeds.
#[test]
fn blazepose_finds_the_simulated_infant_the_right_way_round() {
    if !runtime_or_skip("blazepose_finds_the_simulated_infant_the_right_way_round") {
        return;
    }
    let registry = tuck_cli::builtins::registry();
    let sim = &registry.backends["sim"].factory;
    let mut model = BlazePose::load_default().unwrap();
    for scenario in ["none", "both_arms", "all_limbs"] {
        let mut backend = sim(&tuck_api::BackendOptions {
            scenario: Some(scenario.into()),
            seed: 1,
            settings: Default::default(),
        })
        .unwrap();
        let obs = backend.observe().unwrap();
        let Some(Value::Keypoints(truth)) = obs.ground_truth.get("keypoints") else {
            panic!("{scenario}: the simulator gave no keypoints");
        };
        let found = model
            .detect(&obs.rgb)
            .unwrap()
            .unwrap_or_else(|| panic!("{scenario}: no person found"));
        for (l, r) in [(5, 6), (11, 12)] {
            assert!(
                !left_right_swapped(&found, truth, l, r),
                "{scenario}: {l} and {r} swapped"
            );
        }
        let nose = distance(
            (found.points[0].x, found.points[0].y),
            (truth.points[0].x, truth.points[0].y),
        );
        // The face is ~45 px across at this camera; the nose within a quarter of it.
        assert!(
            nose < 12.0,
            "{scenario}: nose {nose:.1} px from the drawn one"
        );
    }
}
