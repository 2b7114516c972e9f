//! The backend against an in-process twin (same protocol, one process): observations after an action show the
//! settled world, a stale camera is an error with its reason, settings are checked.

use std::collections::BTreeMap;
use std::time::Duration;
use tuck_api::{Backend, BackendOptions, Manipulation, Motion, Target, Value};
use tuck_hw::link::LinkOptions;
use tuck_hw::ZenohBackend;
use tuck_sim::SimBackend;
use tuck_twin::{Twin, TwinOptions};

fn twin(robot: &str, fps: f64) -> Twin {
    let mut o = TwinOptions::new("right_arm", 1);
    o.robot = robot.into();
    o.fps = fps;
    o.link = LinkOptions {
        listen: vec!["tcp/127.0.0.1:0".into()],
        ..Default::default()
    };
    Twin::serve(o).unwrap()
}

fn backend(twin: &Twin, robot: &str, extra: &[(&str, &str)]) -> ZenohBackend {
    let mut settings = BTreeMap::from([
        ("connect".to_string(), twin.locators()[0].clone()),
        ("robot".to_string(), robot.to_string()),
    ]);
    for (k, v) in extra {
        settings.insert(k.to_string(), v.to_string());
    }
    ZenohBackend::new(&BackendOptions {
        settings,
        ..Default::default()
    })
    .unwrap()
}

/// Drags the quilt's lower edge further down: a manipulation that moves it.
fn pull() -> Manipulation {
    Manipulation {
        grasp: Target::Grid { x: 32.0, y: 50.0 },
        release: Target::Grid { x: 32.0, y: 60.0 },
        lift_m: 0.1,
        speed_mps: 0.5,
    }
}

fn run_to_end(b: &mut dyn Backend) -> Motion {
    loop {
        match b.poll().unwrap() {
            Motion::Moving { .. } => {}
            end => return end,
        }
    }
}

#[test]
fn an_observation_after_a_manipulation_shows_the_settled_world() {
    let t = twin("post", 5.0);
    let mut b = backend(&t, "post", &[]);
    let before = b.observe().unwrap();
    let pixels = (before.rgb.width * before.rgb.height) as usize;
    assert!(pixels > 0);
    assert_eq!(before.rgb.data.len(), pixels * 3);
    assert_eq!(before.depth.data.len(), pixels);
    b.start(&pull()).unwrap();
    assert!(
        b.start(&pull()).is_err(),
        "a second start while moving is refused"
    );
    assert_eq!(run_to_end(&mut b), Motion::Done);
    let after = b.observe().unwrap();
    assert!(after.stamp_s > before.stamp_s);

    // The same manipulation on the simulator in process: the twin's post-action truth is its world.
    let mut sim = SimBackend::new(&BackendOptions {
        scenario: Some("right_arm".into()),
        seed: 1,
        settings: BTreeMap::new(),
    })
    .unwrap();
    let sim_before = sim.observe().unwrap();
    sim.start(&pull()).unwrap();
    assert_eq!(run_to_end(&mut sim), Motion::Done);
    let sim_after = sim.observe().unwrap();
    let grid = |o: &tuck_api::Observation| o.ground_truth.get("grid").cloned();
    assert_eq!(grid(&before), grid(&sim_before));
    assert_ne!(grid(&before), grid(&after), "the quilt moved");
    assert_eq!(
        grid(&after),
        grid(&sim_after),
        "the frame shows the settled world"
    );
    assert!(matches!(grid(&after), Some(Value::Grid(_))));
    assert_eq!(b.poll().unwrap(), Motion::Idle);
    b.stop().unwrap();
    b.stop().unwrap();
}

#[test]
fn a_stale_camera_is_an_error_that_says_so() {
    // One frame every 4 s: fresh right after it arrives, stale 300 ms later.
    let t = twin("stale", 0.25);
    let mut b = backend(
        &t,
        "stale",
        &[
            ("stale_ms", "200"),
            ("frame_timeout_ms", "300"),
            // Two frame periods and more: the twin drops a frame set a loaded machine cannot send in time.
            ("connect_timeout_ms", "10000"),
            // A robot's camera: a capture would make the twin publish at once, and nothing would be stale.
            ("capture", "off"),
        ],
    );
    b.observe().expect("the first frame is fresh");
    std::thread::sleep(Duration::from_millis(300));
    let e = b.observe().unwrap_err().to_string();
    assert!(
        e.starts_with("timed out: camera stale: the newest frame set (seq ")
            && e.contains("limit 200 ms"),
        "{e}"
    );
}

#[test]
fn settings_are_checked_by_name() {
    let bad = |k: &str, v: &str| {
        ZenohBackend::new(&BackendOptions {
            settings: BTreeMap::from([(k.to_string(), v.to_string())]),
            ..Default::default()
        })
        .err()
        .unwrap()
        .to_string()
    };
    assert!(bad("conect", "tcp/127.0.0.1:1").contains("unknown zenoh setting `conect`"));
    assert!(bad("stale_ms", "soon").contains("stale_ms = `soon`: expected milliseconds"));
    assert!(bad("robot", "a/b").contains("one key chunk"));
    assert!(bad("mode", "router").contains("expected `peer` or `client`"));
    assert!(bad("credentials", "/nowhere/creds").contains("cannot read credentials /nowhere/creds"));
}

#[test]
fn register_adds_the_zenoh_backend() {
    let mut r = tuck_api::Registrar::new("test");
    tuck_hw::register(&mut r).unwrap();
    let mut registry = tuck_runtime::Registry::empty();
    registry.add(r).unwrap();
    assert!(registry.backends.contains_key("zenoh"));
}

#[test]
fn an_arm_that_dies_between_manipulations_is_a_dead_link() {
    let t = twin("gone", 5.0);
    let mut b = backend(&t, "gone", &[]);
    b.observe().unwrap();
    b.start(&pull()).unwrap();
    assert_eq!(run_to_end(&mut b), Motion::Done);
    drop(t);
    // The next request finds no arm: it was there, so the link is down (the run stops), not "unavailable".
    let err = b.start(&pull()).unwrap_err();
    assert!(
        matches!(err, tuck_api::BackendError::LinkDown(_)),
        "{err:?}"
    );
}

#[test]
fn a_twin_that_dies_after_a_frame_is_a_dead_link_not_a_stale_observation() {
    // A frame set from just before the twin died may still be in the cache, fresh by `stale_ms`; the
    // observation must not be served from it with an empty ground truth, as if a real robot answered.
    let t = twin("last_frame", 5.0);
    let mut b = backend(&t, "last_frame", &[("stale_ms", "5000")]);
    let first = b.observe().unwrap();
    assert!(
        !first.ground_truth.is_empty(),
        "the twin answers ground truth"
    );
    drop(t);
    let err = match b.observe() {
        Ok(o) => panic!(
            "observed after the twin died, ground truth with {} keys",
            o.ground_truth.len()
        ),
        Err(e) => e,
    };
    assert!(
        matches!(err, tuck_api::BackendError::LinkDown(_)),
        "{err:?}"
    );
}

/// Whether the peer is a twin is decided once, at connect, from its token: every observation of a twin has
/// ground truth (the first included, however slow its first answer), and a peer without the token (a robot,
/// here a twin serving no truth) is never asked.
#[test]
fn the_peer_is_known_for_a_twin_or_a_robot_from_the_first_frame() {
    let t = twin("kind", 5.0);
    let mut b = backend(&t, "kind", &[]);
    assert!(b.is_twin());
    for _ in 0..3 {
        let obs = b.observe().unwrap();
        assert!(
            obs.ground_truth.contains_key("keypoints"),
            "{:?}",
            obs.ground_truth.keys()
        );
    }

    let mut o = TwinOptions::new("right_arm", 1);
    o.robot = "robotlike".into();
    o.truth = false;
    o.link = LinkOptions {
        listen: vec!["tcp/127.0.0.1:0".into()],
        ..Default::default()
    };
    let robot = Twin::serve(o).unwrap();
    let mut b = backend(&robot, "robotlike", &[]);
    assert!(!b.is_twin());
    let obs = b.observe().unwrap();
    assert!(obs.ground_truth.is_empty());
    assert!(b.episode_report().is_empty());
}
