//! Loopback figures for the zenoh path, as one JSON line: frame latency (capture stamp → the frame set's last
//! part received by a subscriber) and the arm-query round trip (request → reply), against an in-process twin
//! over TCP on 127.0.0.1 (two sessions, one process, so both ends read the twin's clock).
//!
//! `cargo bench -p tuck-twin --bench loopback` (add `--profile dev` to reuse the test build; dependencies are
//! optimised in it too).

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tuck_api::{Backend, BackendOptions};
use tuck_hw::link::LinkOptions;
use tuck_hw::protocol::{self, ExecuteReply, ExecuteRequest, ExecuteStatus, FrameHeader, Keys};
use tuck_hw::ZenohBackend;
use tuck_twin::{Twin, TwinOptions};
use zenoh::query::ConsolidationMode;
use zenoh::Wait;

fn summary(mut v: Vec<f64>) -> serde_json::Value {
    v.sort_by(f64::total_cmp);
    let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    serde_json::json!({
        "n": v.len(),
        "p50_ms": (q(0.5) * 1e6).round() / 1e3,
        "p95_ms": (q(0.95) * 1e6).round() / 1e3,
        "max_ms": (q(1.0) * 1e6).round() / 1e3,
    })
}

fn main() {
    // `cargo bench` passes `--bench`; nothing to filter.
    let frames_wanted = 100;
    let queries = 300;
    let mut options = TwinOptions::new("right_arm", 1);
    options.robot = "bench".into();
    options.fps = 30.0;
    options.link = LinkOptions {
        listen: vec!["tcp/127.0.0.1:0".into()],
        ..Default::default()
    };
    let twin = Arc::new(Twin::serve(options).expect("twin"));
    let locator = twin.locators()[0].clone();
    let keys = Keys::new("bench").unwrap();
    let client = zenoh::open(
        LinkOptions {
            connect: vec![locator.clone()],
            ..Default::default()
        }
        .to_config()
        .unwrap(),
    )
    .wait()
    .unwrap();

    // Frame latency: the RGB image is published last of a frame set.
    let latencies = Arc::new(Mutex::new(Vec::<f64>::new()));
    let (l, t) = (latencies.clone(), twin.clone());
    let _sub = client
        .declare_subscriber(keys.rgb())
        .callback(move |sample| {
            let now = t.now_ns();
            let Some(a) = sample.attachment() else { return };
            let Ok(h) = protocol::decode::<FrameHeader>(&a.to_bytes(), "header") else {
                return;
            };
            assert_eq!(sample.payload().len(), h.payload_len());
            l.lock()
                .unwrap()
                .push(now.saturating_sub(h.stamp_ns) as f64 * 1e-9);
        })
        .wait()
        .unwrap();
    let started = Instant::now();
    while latencies.lock().unwrap().len() < frames_wanted {
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "frames stopped"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let frame_latency = summary(latencies.lock().unwrap().clone());

    // Arm round trip: requests the arm refuses at once (speed 0), so the figure is the protocol's, not the
    // simulator's; then the time to `Accepted` of real manipulations.
    let round_trip = |speed: f64, id: u64| {
        let request = ExecuteRequest {
            id,
            grasp: [0.0, -0.3, 0.0],
            release: [0.0, -0.4, 0.0],
            lift_m: 0.1,
            speed_mps: speed,
        };
        let t0 = Instant::now();
        let replies = client
            .get(keys.execute())
            .payload(protocol::encode(&request))
            .consolidation(ConsolidationMode::None)
            .timeout(Duration::from_secs(30))
            .wait()
            .unwrap();
        let first = replies.recv().expect("a reply");
        let dt = t0.elapsed().as_secs_f64();
        let reply: ExecuteReply =
            protocol::decode(&first.result().unwrap().payload().to_bytes(), "reply").unwrap();
        // Drain to the final reply before the next request (the arm serves one at a time).
        let mut last = reply.status.clone();
        while let Ok(r) = replies.recv() {
            last = protocol::decode::<ExecuteReply>(
                &r.result().unwrap().payload().to_bytes(),
                "reply",
            )
            .unwrap()
            .status;
        }
        (dt, reply.status, last)
    };
    let mut rejected = Vec::new();
    for id in 0..queries {
        let (dt, first, _) = round_trip(0.0, id);
        assert!(matches!(first, ExecuteStatus::Rejected(_)));
        rejected.push(dt);
    }
    let mut accepted = Vec::new();
    for id in 0..3 {
        let (dt, first, last) = round_trip(0.5, 1000 + id);
        assert_eq!(first, ExecuteStatus::Accepted);
        assert!(last.is_final());
        accepted.push(dt);
    }

    // observe() through the backend with frames flowing (copying a 640×480 RGB-D set, the twin's capture and
    // truth queries included).
    let mut backend = ZenohBackend::new(&BackendOptions {
        settings: [("connect", locator.as_str()), ("robot", "bench")]
            .into_iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect(),
        ..Default::default()
    })
    .unwrap();
    let mut observe = Vec::new();
    let mut observe_no_truth = Vec::new();
    for _ in 0..20 {
        let t0 = Instant::now();
        backend.observe().unwrap();
        observe.push(t0.elapsed().as_secs_f64());
    }
    let mut plain = ZenohBackend::new(&BackendOptions {
        settings: [
            ("connect", locator.as_str()),
            ("robot", "bench"),
            // As from a robot: no ground truth, no twin capture (a render per observation).
            ("truth", "off"),
            ("capture", "off"),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect(),
        ..Default::default()
    })
    .unwrap();
    for _ in 0..20 {
        let t0 = Instant::now();
        plain.observe().unwrap();
        observe_no_truth.push(t0.elapsed().as_secs_f64());
    }
    println!(
        "{}",
        serde_json::json!({
            "transport": "tcp/127.0.0.1, two zenoh peers in one process",
            "frame": "640x480 RGB8 (921600 B) + depth f32 (1228800 B) + info, 30 fps",
            "frame_latency": frame_latency,
            "arm_round_trip_rejected": summary(rejected),
            "arm_round_trip_accepted": summary(accepted),
            "observe_with_truth": summary(observe),
            "observe_without_truth": summary(observe_no_truth),
        })
    );
}
