//! A manipulation no arm can do, sent to the twin, is refused with the reason, and the twin serves the next
//! one: one crawl or far-off carry used to keep it busy for hours and answer every later request "busy".

use std::collections::BTreeMap;
use tuck_api::{Backend, BackendOptions, Manipulation, Motion, Target};
use tuck_hw::link::LinkOptions;
use tuck_hw::ZenohBackend;
use tuck_twin::{Twin, TwinOptions};

#[test]
fn the_twin_refuses_what_the_arm_cannot_do_and_stays_free() {
    let mut o = TwinOptions::new("right_arm", 1);
    o.robot = "bounds".into();
    o.fps = 5.0;
    o.link = LinkOptions {
        listen: vec!["tcp/127.0.0.1:0".into()],
        ..Default::default()
    };
    let twin = Twin::serve(o).unwrap();
    let mut b = ZenohBackend::new(&BackendOptions {
        settings: BTreeMap::from([
            ("connect".to_string(), twin.locators()[0].clone()),
            ("robot".to_string(), "bounds".to_string()),
        ]),
        ..Default::default()
    })
    .unwrap();
    let pull = Manipulation {
        grasp: Target::Grid { x: 32.0, y: 50.0 },
        release: Target::Grid { x: 32.0, y: 60.0 },
        lift_m: 0.1,
        speed_mps: 0.5,
    };
    let world = |x: f64, y: f64| Target::World { x, y, z: 0.0 };
    for (bad, field) in [
        (
            Manipulation {
                speed_mps: 1e-9,
                ..pull.clone()
            },
            "speed",
        ),
        (
            Manipulation {
                release: world(1000.0, 1000.0),
                ..pull.clone()
            },
            "release",
        ),
        (
            Manipulation {
                lift_m: 1e9,
                ..pull.clone()
            },
            "lift",
        ),
    ] {
        match b.start(&bad) {
            Err(tuck_api::BackendError::Rejected(why)) => {
                assert!(why.contains(&format!("refused: {field} ")), "{why}")
            }
            other => panic!("{bad:?} was not refused: {other:?}"),
        }
    }
    b.start(&pull).unwrap();
    let end = loop {
        match b.poll().unwrap() {
            Motion::Moving { .. } => {}
            end => break end,
        }
    };
    assert_eq!(end, Motion::Done, "the arm was free for the next request");
}
