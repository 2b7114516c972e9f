//! `tuck run` over zenoh stopped by SIGTERM or SIGHUP mid-manipulation, across processes: the built `tuck`
//! binary is a child; the twin (as `tuck-twin` serves it) and a second peer watching the arm, as an operator
//! would, live in this test process. The signal must do what Ctrl-C does: halt the nodes, stop the arm (idle
//! within 0.5 s, as the second peer sees it), close the log, and exit 128 + the signal's number.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use tuck_hw::link::LinkOptions;
use tuck_hw::protocol::{self, ArmMode, ArmState, Keys};
use tuck_twin::{Twin, TwinOptions};
use zenoh::Wait;

const SCENARIO: &str = "right_arm";
const SEED: u64 = 1;

/// The twin on a free loopback port, its arm paced in real time so that a manipulation lasts seconds.
fn serve_twin(robot: &str) -> (Twin, String) {
    let twin = Twin::serve(TwinOptions {
        robot: robot.into(),
        link: LinkOptions {
            listen: vec!["tcp/127.0.0.1:0".into()],
            ..Default::default()
        },
        pace: 1.0,
        ..TwinOptions::new(SCENARIO, SEED)
    })
    .expect("the twin serves");
    let locator = twin
        .locators()
        .into_iter()
        .find(|l| l.starts_with("tcp/127.0.0.1:"))
        .expect("a loopback locator");
    (twin, locator)
}

/// The arm's state as a second peer sees it: (when it arrived, moving?), in order.
fn watch_arm(
    locator: &str,
    robot: &str,
) -> (
    zenoh::Session,
    zenoh::pubsub::Subscriber<()>,
    mpsc::Receiver<(Instant, bool)>,
) {
    let link = LinkOptions {
        connect: vec![locator.to_string()],
        ..Default::default()
    };
    let session = zenoh::open(link.to_config().unwrap()).wait().unwrap();
    let (tx, rx) = mpsc::channel();
    let subscriber = session
        .declare_subscriber(Keys::new(robot).unwrap().arm_state())
        .callback(move |sample| {
            if let Ok(state) = protocol::decode::<ArmState>(&sample.payload().to_bytes(), "state") {
                let moving = matches!(state.mode, ArmMode::Moving { .. });
                let _ = tx.send((Instant::now(), moving));
            }
        })
        .wait()
        .unwrap();
    (session, subscriber, rx)
}

fn log_dir(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("signals")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn json_file(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// One test at a time: the twin simulates each slice of motion before it looks at an e-stop again, and two
/// twins sharing the cores would stretch that past what is measured.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Runs resolve.ron against a twin, sends `signal` at the arm's first motion, and checks the stop.
fn signal_mid_manipulation(signal: i32, name: &str, exit_code: i32) {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let robot = format!("sig{}", name.to_lowercase());
    let (_twin, locator) = serve_twin(&robot);
    let (_session, _subscriber, states) = watch_arm(&locator, &robot);
    let dir = log_dir(name);
    let tree = Path::new(env!("CARGO_MANIFEST_DIR")).join("../trees/resolve.ron");
    let child = Command::new(env!("CARGO_BIN_EXE_tuck"))
        .args(["run", tree.to_str().unwrap(), "--backend", "zenoh"])
        .args(["--connect", &locator, "--robot", &robot])
        .args(["--scenario", SCENARIO, "--seed", &SEED.to_string()])
        .args(["--tick-ms", "2", "--log", dir.to_str().unwrap(), "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The first motion: bounded, so a run that never moves fails rather than hangs.
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        match states.recv_timeout(left) {
            Ok((_, true)) => break,
            Ok((_, false)) => {}
            Err(_) => {
                let out = child.wait_with_output().unwrap();
                panic!(
                    "the arm never moved; tuck: {:?}\n{}",
                    out.status,
                    String::from_utf8_lossy(&out.stderr)
                );
            }
        }
    }
    // SAFETY: kill(2) on our own child's pid.
    assert_eq!(unsafe { libc::kill(child.id() as i32, signal) }, 0);
    let sent = Instant::now();
    let idle_at = loop {
        match states.recv_timeout(Duration::from_secs(5)) {
            Ok((at, false)) if at >= sent => break at,
            Ok(_) => {}
            Err(_) => panic!("no idle arm state within 5 s of {name}"),
        }
    };
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    eprintln!("{name}: the arm idle {:?} after the signal", idle_at - sent);
    assert!(
        idle_at - sent <= Duration::from_millis(500),
        "the arm was still moving {:?} after {name}; tuck: {stderr}",
        idle_at - sent
    );
    assert_eq!(out.status.code(), Some(exit_code), "{stderr}");
    // The log is closed: the last event is the end, and the summary says the run was interrupted, by what.
    let events = std::fs::read_to_string(dir.join("events.jsonl")).unwrap();
    let last: serde_json::Value = serde_json::from_str(events.lines().last().unwrap()).unwrap();
    assert_eq!(last["event"], "end", "{last}");
    assert_eq!(last["status"], "error", "{last}");
    let summary = json_file(&dir.join("summary.json"));
    assert_eq!(summary["interrupted"], true, "{summary}");
    assert_eq!(summary["signal"], name, "{summary}");
    assert!(
        summary["error"]
            .as_str()
            .unwrap()
            .contains(&format!("interrupted by {name}")),
        "{summary}"
    );
    // The stop was confirmed by the arm (an unconfirmed stop is recorded as a fault).
    assert_eq!(summary["faults"], 0, "{summary}");
}

#[test]
fn sigterm_mid_manipulation_stops_the_arm_closes_the_log_and_exits_143() {
    signal_mid_manipulation(libc::SIGTERM, "SIGTERM", 143);
}

#[test]
fn sighup_mid_manipulation_stops_the_arm_closes_the_log_and_exits_129() {
    signal_mid_manipulation(libc::SIGHUP, "SIGHUP", 129);
}
