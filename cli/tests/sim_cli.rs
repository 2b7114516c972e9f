//! `tuck sim pick-place` as a user drives it: a bad manipulation is refused at once, naming the flag.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Runs `tuck sim pick-place ARGS`; every one of these once simulated until killed, so a run that outlives
/// `limit` is killed and fails the test.
fn pick_place(args: &[&str], limit: Duration) -> (Option<i32>, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_tuck"))
        .args(["sim", "pick-place", "--n", "8"])
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if started.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("tuck sim pick-place {args:?} still ran after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut stderr = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut stderr).unwrap();
    (status.code(), stderr)
}

#[test]
fn non_finite_and_far_off_manipulations_exit_2_naming_the_flag() {
    let cases: [(&[&str], &str); 8] = [
        (&["--release", "NaN,NaN"], "--release"),
        (&["--release", "inf,0"], "--release"),
        (&["--release", "1000,1000"], "--release"),
        (&["--speed", "1e-9"], "--speed"),
        (&["--lift", "1e9"], "--lift"),
        (&["--lift", "NaN"], "--lift"),
        (&["--settle", "1e9"], "--settle"),
        (&["--settle", "inf"], "--settle"),
    ];
    for (args, flag) in cases {
        let (code, stderr) = pick_place(args, Duration::from_secs(30));
        assert_eq!(code, Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(flag), "{args:?} names {flag}: {stderr}");
    }
    // The defaults run.
    let (code, stderr) = pick_place(&[], Duration::from_secs(60));
    assert_eq!(code, Some(0), "{stderr}");
}
