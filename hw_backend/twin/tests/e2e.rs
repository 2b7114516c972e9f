//! End to end, across processes, on loopback: `tuck-twin` children driven by trees through `run_episode` with the
//! `zenoh` backend.

mod common;

use common::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tuck_api::{Backend, BackendOptions, Manipulation, Motion, Target};
use tuck_hw::protocol::{self, ArmMode, ArmState, Keys};
use tuck_hw::ZenohBackend;
use tuck_runtime::run::RunStatus;
use tuck_sim::SimBackend;
use zenoh::Wait;

const SCENARIO: &str = "right_arm";
const SEED: u64 = 1;

/// A plain zenoh session (no credentials) connected to `locator`, listening nowhere.
fn watcher_session(locator: &str) -> zenoh::Session {
    let link = tuck_hw::link::LinkOptions {
        connect: vec![locator.to_string()],
        ..Default::default()
    };
    zenoh::open(link.to_config().unwrap()).wait().unwrap()
}

/// Calls `act` once, the first time the twin's arm reports it is moving.
fn on_first_motion(
    session: &zenoh::Session,
    robot: &str,
    act: impl Fn() + Send + Sync + 'static,
) -> zenoh::pubsub::Subscriber<()> {
    let fired = AtomicBool::new(false);
    session
        .declare_subscriber(Keys::new(robot).unwrap().arm_state())
        .callback(move |sample| {
            let Ok(state) = protocol::decode::<ArmState>(&sample.payload().to_bytes(), "state")
            else {
                return;
            };
            if matches!(state.mode, ArmMode::Moving { .. }) && !fired.swap(true, Ordering::SeqCst) {
                act();
            }
        })
        .wait()
        .unwrap()
}

/// One pass of the resolve tree's work, without its loop: perceive, plan, execute.
fn perceive_plan_execute(dir: &std::path::Path) -> std::path::PathBuf {
    let tree = r#"(main: "t", trees: { "t": Sequence([
        Observe(rgb: "{rgb}", depth: "{depth}", camera: "{camera}", workspace: "{workspace}", truth: "{truth}"),
        DetectPose(model: "pose.sim", rgb: "{rgb}", truth: "{truth}", keypoints: "{kp}"),
        RecognizeState(
            segment: "segment.classical", rgb: "{rgb}", depth: "{depth}", truth: "{truth}", keypoints: "{kp}",
            infant_mask: "{infant}", quilt_mask: "{quilt}", interferences: "{interferences}",
        ),
        PlanResolution(
            interferences: "{interferences}", keypoints: "{kp}", depth: "{depth}", camera: "{camera}",
            quilt_mask: "{quilt}", infant_mask: "{infant}", workspace: "{workspace}", plan: "{plan}",
            limb: "{limb}", side_offset_m: 0.05, overshoot_m: 0.15, pull_m: 0.3, lift_m: 0.15,
        ),
        Execute(plan: "{plan}", keypoints: "{kp}", depth: "{depth}", camera: "{camera}", workspace: "{workspace}"),
    ]) })"#;
    let path = dir.join("perceive_plan_execute.ron");
    std::fs::write(&path, tree).unwrap();
    path
}

fn faults(summary: &serde_json::Value) -> String {
    summary["fault_list"].to_string()
}

#[test]
fn the_resolve_tree_over_zenoh_scores_as_on_the_simulator() {
    let dir = tmp("same_score");
    let tree = repo_tree("resolve.ron");
    let sim = run(
        &config(&tree, "sim", SCENARIO, SEED, &dir.join("sim")),
        tuck_cli::builtins::registry(),
        &AtomicBool::new(false),
    );
    // The robot's verdict (success, or failure saying why), never an error; the same over zenoh.
    assert_ne!(sim.status, RunStatus::Error, "{:?}", sim.error);

    let twin = TwinProcess::spawn("same", SCENARIO, SEED, &[]);
    let started = Instant::now();
    let over = run(
        &config(&tree, "zenoh", SCENARIO, SEED, &dir.join("zenoh")),
        registry_with_zenoh(twin.settings()),
        &AtomicBool::new(false),
    );
    eprintln!(
        "sim {:.2} s, over zenoh {:.2} s",
        sim.wall_s,
        started.elapsed().as_secs_f64()
    );
    assert_eq!(over.status, sim.status, "{:?}", over.error);
    assert_eq!(over.failure_reason, sim.failure_reason);
    assert_eq!(over.faults, 0);
    for key in [
        "score",
        "actions",
        "face_covered",
        "coverage",
        "interferences_final",
    ] {
        assert_eq!(
            over.backend_report.get(key),
            sim.backend_report.get(key),
            "{key}: zenoh {:?} vs sim {:?}",
            over.backend_report,
            sim.backend_report
        );
    }
    assert!(
        sim.backend_report["actions"].as_i64().unwrap() >= 1,
        "the tree acted"
    );
}

/// Runs a manipulation to its end.
fn act(b: &mut dyn Backend, m: &Manipulation) -> Motion {
    b.start(m).unwrap();
    loop {
        match b.poll().unwrap() {
            Motion::Moving { .. } => std::thread::sleep(Duration::from_millis(1)),
            end => return end,
        }
    }
}

/// The simulator draws fresh sensor noise for every frame it renders, one per observation in process. Over the
/// twin each observation must get that same frame: two looks at one world are two frames, and two manipulations
/// with no look between them do not use a frame up. (The twin once counted its stream's renders instead: the
/// second look got the first frame again, the look after two manipulations one frame ahead.)
#[test]
fn each_observation_over_zenoh_is_the_frame_the_simulator_renders_for_it() {
    let twin = TwinProcess::spawn("frames", SCENARIO, SEED, &[]);
    let settings = twin.settings();
    let mut over = ZenohBackend::new(&BackendOptions {
        settings,
        ..Default::default()
    })
    .unwrap();
    let mut sim = SimBackend::new(&BackendOptions {
        scenario: Some(SCENARIO.into()),
        seed: SEED,
        settings: Default::default(),
    })
    .unwrap();
    let pull = |y: f64| Manipulation {
        grasp: Target::Grid { x: 32.0, y },
        release: Target::Grid {
            x: 32.0,
            y: y + 6.0,
        },
        lift_m: 0.1,
        speed_mps: 0.5,
    };
    let mut frames = Vec::new();
    for step in ["look", "look", "pull", "pull", "look", "look"] {
        if step == "look" {
            let (a, b) = (sim.observe().unwrap(), over.observe().unwrap());
            assert!(
                a.rgb == b.rgb && a.depth.data == b.depth.data,
                "look #{}: the twin's frame is not the simulator's",
                frames.len() + 1
            );
            assert_eq!(a.ground_truth, b.ground_truth);
            frames.push(a.rgb);
        } else {
            let y = 48.0 + frames.len() as f64;
            assert_eq!(act(&mut sim, &pull(y)), act(&mut over, &pull(y)));
        }
    }
    assert_ne!(frames[0], frames[1], "a second look draws fresh noise");
    assert_eq!(sim.episode_report(), over.episode_report());
}

/// The write events of a run log, each as its key and what was written (an inline value, or the bytes of the
/// file it went to), leaving out the planner's wall time.
fn writes(log: &std::path::Path) -> Vec<(String, serde_json::Value)> {
    let events = std::fs::read_to_string(log.join("events.jsonl")).expect("events.jsonl");
    events
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|e| e["event"] == "write" && e["key"] != "plan_s")
        .map(|e| {
            let key = e["key"].as_str().unwrap().to_string();
            let what = match e["file"].as_str() {
                Some(file) => serde_json::json!(std::fs::read(log.join(file)).unwrap()),
                None => e["value"].clone(),
            };
            (key, what)
        })
        .collect()
}

/// `trees/recover.ron` (the whole task) in process and over zenoh against `tuck-twin`: the same episode, frame
/// for frame, plan for plan, score for score. `false` when ONNX Runtime is missing (the test is skipped).
fn recover_is_the_same_over_zenoh(scenario: &str, seed: u64) -> bool {
    if !tuck_onnx::runtime_or_skip(&format!("recover over zenoh on {scenario}")).unwrap() {
        return false;
    }
    let dir = tmp(&format!("recover_{scenario}_{seed}"));
    let tree = repo_tree("recover.ron");
    let sim = run(
        &config(&tree, "sim", scenario, seed, &dir.join("sim")),
        tuck_cli::builtins::registry(),
        &AtomicBool::new(false),
    );
    // The robot's verdict (success, or failure saying why), never an error; the same over zenoh.
    assert_ne!(sim.status, RunStatus::Error, "{:?}", sim.error);
    let twin = TwinProcess::spawn(&format!("recover-{scenario}"), scenario, seed, &[]);
    let over = run(
        &config(&tree, "zenoh", scenario, seed, &dir.join("zenoh")),
        registry_with_zenoh(twin.settings()),
        &AtomicBool::new(false),
    );
    assert_eq!(over.status, sim.status, "{:?}", over.error);
    assert_eq!(over.failure_reason, sim.failure_reason);
    assert_eq!(over.faults, sim.faults, "{scenario}");
    let figures = |r: &tuck_runtime::run::RunReport| {
        let mut f = r.backend_report.clone();
        // Wall time and the log folder are the run's, not the episode's.
        f.retain(|k, _| !["wall_s", "log"].contains(&k.as_str()));
        f
    };
    assert_eq!(
        figures(&over),
        figures(&sim),
        "{scenario}: over zenoh (left) vs in process (right)"
    );
    assert!(sim.backend_report["actions"].as_i64().unwrap() >= 1);
    // Every frame, recognition, plan and prediction, in order: where the two part, the first one says how.
    let (in_process, over_zenoh) = (writes(&dir.join("sim")), writes(&dir.join("zenoh")));
    for (i, (a, b)) in in_process.iter().zip(&over_zenoh).enumerate() {
        assert!(
            a == b,
            "{scenario}: write #{i} differs: `{}` in process, `{}` over zenoh{}",
            a.0,
            b.0,
            if a.1.is_array() {
                String::new()
            } else {
                format!(" ({} against {})", a.1, b.1)
            }
        );
    }
    assert_eq!(in_process.len(), over_zenoh.len(), "{scenario}: writes");
    true
}

/// The case the twin once got wrong: its frames counted toward the simulator's sensor noise whenever its stream
/// rendered, not once per observation, and the episode parted at the first spreading action (65.9 over
/// zenoh against 80.9 in process).
#[test]
fn the_whole_task_over_zenoh_is_the_episode_in_process() {
    recover_is_the_same_over_zenoh("right_foot_left_arm", 1);
}

/// Every scenario, one seed each: 6.5 minutes in a test build on two busy cores (about 3.5 in release), too long
/// for CI, which runs the one above. Run it with
/// `cargo test --release -p tuck-twin --test e2e -- --ignored every_scenario`.
#[test]
#[ignore = "minutes: cargo test --release -p tuck-twin --test e2e -- --ignored every_scenario"]
fn the_whole_task_over_zenoh_is_the_episode_in_process_on_every_scenario() {
    for scenario in tuck_sim::scenario::names() {
        if !recover_is_the_same_over_zenoh(scenario, 1) {
            return;
        }
    }
}

#[test]
fn killing_the_twin_mid_action_stops_the_run_with_link_down_and_a_whole_log() {
    let dir = tmp("killed");
    let twin = TwinProcess::spawn("killed", SCENARIO, SEED, &["--pace", "1"]);
    let pid = twin.pid();
    let watcher = watcher_session(&twin.locator);
    let _sub = on_first_motion(&watcher, "killed", move || {
        // SAFETY: kill(2) on the twin child's pid.
        unsafe { libc::kill(pid, libc::SIGKILL) };
    });
    let started = Instant::now();
    let report = run(
        &config(&repo_tree("resolve.ron"), "zenoh", SCENARIO, SEED, &dir),
        registry_with_zenoh(twin.settings()),
        &AtomicBool::new(false),
    );
    assert_eq!(report.status, RunStatus::Error, "{report:?}");
    assert_eq!(report.status.exit_code(), 2);
    let error = report.error.clone().unwrap();
    assert!(
        error.contains("Execute") && error.contains("link down"),
        "{error}"
    );
    assert!(started.elapsed() < Duration::from_secs(30));
    let summary = assert_log_intact(&dir, "error");
    assert!(
        summary["error"].as_str().unwrap().contains("link down"),
        "{summary}"
    );
}

#[test]
fn a_frozen_twin_is_a_timeout_not_a_hang() {
    let dir = tmp("frozen");
    let twin = Arc::new(TwinProcess::spawn(
        "frozen",
        SCENARIO,
        SEED,
        &["--pace", "1"],
    ));
    let watcher = watcher_session(&twin.locator);
    let t = twin.clone();
    let _sub = on_first_motion(&watcher, "frozen", move || t.signal(libc::SIGSTOP));
    let mut settings = twin.settings();
    settings.insert("progress_timeout_ms".into(), "1000".into());
    settings.insert("frame_timeout_ms".into(), "1000".into());
    let started = Instant::now();
    let report = run(
        &config(&repo_tree("resolve.ron"), "zenoh", SCENARIO, SEED, &dir),
        registry_with_zenoh(settings),
        &AtomicBool::new(false),
    );
    let wall = started.elapsed();
    twin.signal(libc::SIGKILL);
    // A robot that stopped answering is as dead as a dropped link: the run stops as an error (exit 2), not a
    // failure of the task.
    assert_eq!(report.status, RunStatus::Error, "{report:?}");
    assert_eq!(report.status.exit_code(), 2);
    let summary = assert_log_intact(&dir, "error");
    let f = faults(&summary);
    // Frozen before or after the arm accepted: either timeout, never a hang.
    assert!(
        (f.contains("timed out: no word from the arm for")
            || f.contains("timed out: the arm did not accept"))
            && f.contains("Execute"),
        "{f}"
    );
    assert!(wall < Duration::from_secs(30), "{wall:?}");
}

#[test]
fn a_robot_without_an_arm_node_is_unavailable() {
    let dir = tmp("no_arm");
    let twin = TwinProcess::spawn("noarm", SCENARIO, SEED, &["--no-arm"]);
    let tree = perceive_plan_execute(&dir);
    let report = run(
        &config(&tree, "zenoh", SCENARIO, SEED, &dir.join("log")),
        registry_with_zenoh(twin.settings()),
        &AtomicBool::new(false),
    );
    assert_eq!(report.status, RunStatus::Failure, "{report:?}");
    assert_eq!(report.faults, 1, "{report:?}");
    let f = faults(&assert_log_intact(&dir.join("log"), "failure"));
    assert!(
        f.contains("unavailable: no arm answers on tuck/noarm/arm/execute"),
        "{f}"
    );
}

#[test]
fn no_twin_at_all_is_an_error_within_seconds() {
    let dir = tmp("no_twin");
    // A loopback port nobody listens on.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let settings = std::collections::BTreeMap::from([(
        "connect".to_string(),
        format!("tcp/127.0.0.1:{port}"),
    )]);
    let started = Instant::now();
    let report = run(
        &config(&repo_tree("resolve.ron"), "zenoh", SCENARIO, SEED, &dir),
        registry_with_zenoh(settings),
        &AtomicBool::new(false),
    );
    let wall = started.elapsed();
    assert_eq!(report.status, RunStatus::Error);
    assert_eq!(report.status.exit_code(), 2);
    let error = report.error.unwrap();
    assert!(
        error.contains("backend `zenoh`: link down: no zenoh peer reachable within 3000 ms")
            && error.contains(&format!("tcp/127.0.0.1:{port}")),
        "{error}"
    );
    assert!(wall < Duration::from_secs(6), "{wall:?}");
}

#[test]
fn ctrl_c_mid_action_e_stops_the_arm_and_it_confirms() {
    let dir = tmp("ctrl_c");
    let twin = TwinProcess::spawn("ctrlc", SCENARIO, SEED, &["--pace", "1"]);
    let watcher = watcher_session(&twin.locator);
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let _sub = on_first_motion(&watcher, "ctrlc", move || s.store(true, Ordering::SeqCst));
    let started = Instant::now();
    let report = run(
        &config(&repo_tree("resolve.ron"), "zenoh", SCENARIO, SEED, &dir),
        registry_with_zenoh(twin.settings()),
        &stop,
    );
    assert!(report.interrupted, "{report:?}");
    assert_eq!(report.status, RunStatus::Error);
    // The stop was confirmed (a failed or unconfirmed stop is recorded as a fault).
    assert_eq!(report.faults, 0, "{report:?}");
    // Interrupted at the first motion, well before a paced manipulation could finish.
    assert!(started.elapsed() < Duration::from_secs(20));
    // The twin counted the one manipulation it started, and is idle again.
    assert_eq!(report.backend_report["actions"], 1, "{report:?}");
    assert_log_intact(&dir, "error");
}
