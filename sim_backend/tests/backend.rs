//! The `sim` backend through tuck-api's `Backend` trait, as the executor drives it.

use tuck_api::{Backend, BackendOptions, Manipulation, Motion, Target, Value};
use tuck_sim::SimBackend;

fn backend(scenario: &str, seed: u64) -> SimBackend {
    SimBackend::new(&BackendOptions {
        scenario: Some(scenario.into()),
        seed,
        settings: Default::default(),
    })
    .unwrap()
}

fn finish(b: &mut SimBackend) -> Motion {
    for _ in 0..200 {
        match b.poll().unwrap() {
            Motion::Moving { .. } => continue,
            other => return other,
        }
    }
    panic!("the manipulation never finished");
}

#[test]
fn observations_carry_images_camera_workspace_and_ground_truth() {
    let mut b = backend("right_foot_left_arm", 3);
    let obs = b.observe().unwrap();
    let camera = tuck_sim::render::CameraSettings::default();
    assert_eq!(
        (obs.rgb.width, obs.rgb.height),
        (camera.width, camera.height)
    );
    assert_eq!(
        obs.depth.data.len(),
        (camera.width * camera.height) as usize
    );
    let (lo, hi) = obs
        .depth
        .data
        .iter()
        .fold((f32::MAX, f32::MIN), |(lo, hi), d| (lo.min(*d), hi.max(*d)));
    assert!(
        lo > 0.9 && hi <= camera.position[2] as f32 + 0.05,
        "the camera sees the bed everywhere: depth {lo}..{hi}"
    );
    for key in [
        "keypoints",
        "grid",
        "mask/quilt",
        "mask/infant",
        "mask/left_forearm",
        "mask/left_arm",
        "mask/right_leg",
        "limbs_on_quilt",
        "score",
        "face_covered",
        "coverage",
    ] {
        assert!(obs.ground_truth.contains_key(key), "{key}");
    }
    let Some(Value::List(limbs)) = obs.ground_truth.get("limbs_on_quilt") else {
        panic!()
    };
    assert_eq!(limbs.len(), 2);
}

#[test]
fn a_manipulation_in_grid_coordinates_moves_the_quilt_and_a_missed_grasp_leaves_it_alone() {
    let mut b = backend("none", 1);
    let grid = |b: &mut SimBackend| match b.observe().unwrap().ground_truth.remove("grid") {
        Some(Value::Grid(g)) => g,
        other => panic!("{other:?}"),
    };
    let before = grid(&mut b);
    // Grasp a cell the quilt covers (the lowest row with quilt, in the middle), release 12 rows higher.
    let row = (0..64)
        .rev()
        .find(|&r| before.levels[r * 64 + 32] > 0)
        .unwrap() as f64;
    let m = Manipulation {
        grasp: Target::Grid {
            x: 32.0,
            y: row - 2.0,
        },
        release: Target::Grid {
            x: 32.0,
            y: row - 14.0,
        },
        lift_m: 0.15,
        speed_mps: 0.4,
    };
    b.start(&m).unwrap();
    assert_eq!(finish(&mut b), Motion::Done);
    let after = grid(&mut b);
    assert_ne!(before, after, "the quilt moved");

    let miss = Manipulation {
        grasp: Target::World {
            x: 0.44,
            y: 0.44,
            z: 0.0,
        },
        release: Target::World {
            x: 0.0,
            y: 0.0,
            z: 0.0,
        },
        lift_m: 0.15,
        speed_mps: 0.4,
    };
    b.start(&miss).unwrap();
    let Motion::Failed(reason) = finish(&mut b) else {
        panic!("a grasp of the empty corner fails")
    };
    assert!(reason.contains("failed grasp"), "{reason}");
    assert_eq!(grid(&mut b), after, "the quilt is untouched");
}

#[test]
fn stopping_mid_motion_drops_the_quilt_and_reports_the_episode() {
    let mut b = backend("both_arms", 2);
    let m = Manipulation {
        grasp: Target::Grid { x: 32.0, y: 50.0 },
        release: Target::Grid { x: 32.0, y: 20.0 },
        lift_m: 0.15,
        speed_mps: 0.3,
    };
    b.start(&m).unwrap();
    assert!(matches!(b.poll().unwrap(), Motion::Moving { .. }));
    b.stop().unwrap();
    assert_eq!(b.poll().unwrap(), Motion::Idle);
    b.stop().unwrap();
    let report = b.episode_report();
    assert!(matches!(report.get("score"), Some(Value::Float(s)) if (0.0..=100.0).contains(s)));
    assert_eq!(report.get("actions"), Some(&Value::Int(1)));
}

#[test]
fn manipulations_the_arm_cannot_do_are_rejected() {
    let mut b = backend("none", 1);
    let ok = Manipulation {
        grasp: Target::Grid { x: 32.0, y: 50.0 },
        release: Target::Grid { x: 32.0, y: 20.0 },
        lift_m: 0.15,
        speed_mps: 0.3,
    };
    for bad in [
        Manipulation {
            speed_mps: 0.0,
            ..ok.clone()
        },
        Manipulation {
            lift_m: f64::NAN,
            ..ok.clone()
        },
        Manipulation {
            lift_m: 5.0,
            ..ok.clone()
        },
        Manipulation {
            grasp: Target::World {
                x: f64::INFINITY,
                y: 0.0,
                z: 0.0,
            },
            ..ok.clone()
        },
    ] {
        assert!(
            matches!(b.start(&bad), Err(tuck_api::BackendError::Rejected(_))),
            "{bad:?}"
        );
    }
    assert_eq!(b.poll().unwrap(), Motion::Idle, "nothing was started");
}

#[test]
fn non_finite_far_off_and_crawling_manipulations_are_refused_naming_the_field() {
    // Each of these once ran: a NaN release never arrived, a 1000 m carry or a 1e-9 m/s crawl kept the arm
    // (and the twin serving this backend) busy for hours.
    let mut b = backend("none", 1);
    let ok = Manipulation {
        grasp: Target::Grid { x: 32.0, y: 50.0 },
        release: Target::Grid { x: 32.0, y: 20.0 },
        lift_m: 0.15,
        speed_mps: 0.3,
    };
    let world = |x: f64, y: f64| Target::World { x, y, z: 0.0 };
    let cases = [
        (
            Manipulation {
                release: world(f64::NAN, f64::NAN),
                ..ok.clone()
            },
            "release",
        ),
        (
            Manipulation {
                release: Target::Grid {
                    x: f64::INFINITY,
                    y: 3.0,
                },
                ..ok.clone()
            },
            "release",
        ),
        (
            Manipulation {
                release: world(1000.0, 1000.0),
                ..ok.clone()
            },
            "release",
        ),
        (
            Manipulation {
                grasp: world(-3.0, 0.0),
                ..ok.clone()
            },
            "grasp",
        ),
        (
            Manipulation {
                speed_mps: 1e-9,
                ..ok.clone()
            },
            "speed",
        ),
        (
            Manipulation {
                speed_mps: 1e300,
                ..ok.clone()
            },
            "speed",
        ),
        (
            Manipulation {
                lift_m: 1e9,
                ..ok.clone()
            },
            "lift",
        ),
    ];
    for (bad, field) in cases {
        match b.start(&bad) {
            Err(tuck_api::BackendError::Rejected(why)) => assert!(
                why.starts_with(&format!("manipulation refused: {field} ")),
                "{bad:?}: {why}"
            ),
            other => panic!("{bad:?} was not refused: {other:?}"),
        }
    }
    assert_eq!(b.poll().unwrap(), Motion::Idle, "nothing was started");
    // The edge of the reach is still served: a release just past the bed's edge (a quilt pulled over it).
    b.start(&Manipulation {
        release: world(0.0, -0.5),
        ..ok.clone()
    })
    .unwrap();
    assert_eq!(finish(&mut b), Motion::Done);
}

/// The camera's intrinsics and pose are backend settings: a lower, smaller camera gives frames of its size
/// with the mattress nearer; a bad value names the setting.
#[test]
fn the_camera_is_a_setting() {
    let settings = [
        ("camera_width_px", "320"),
        ("camera_height_px", "240"),
        ("camera_hfov_deg", "87"),
        ("camera_vfov_deg", "58"),
        ("camera_z_m", "1.0"),
        ("camera_jitter_m", "0"),
        ("camera_jitter_deg", "0"),
    ];
    let mut b = SimBackend::new(&BackendOptions {
        scenario: Some("none".into()),
        seed: 1,
        settings: settings
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect(),
    })
    .unwrap();
    let obs = b.observe().unwrap();
    assert_eq!((obs.rgb.width, obs.rgb.height), (320, 240));
    let far = obs.depth.data.iter().fold(0.0f32, |m, d| m.max(*d));
    assert!((0.99..1.01).contains(&far), "mattress at {far} m");
    let err = SimBackend::new(&BackendOptions {
        scenario: Some("none".into()),
        seed: 1,
        settings: [("camera_z_m".to_string(), "9".to_string())].into(),
    })
    .err()
    .unwrap();
    assert!(err.to_string().contains("camera_z_m=9"), "{err}");
}
