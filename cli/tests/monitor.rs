//! `tuck monitor` in a real browser: a recorded run (trees/look.ron on the simulator) is served, headless
//! Chromium loads the page, and the tree, the node states and the camera frame must be in what it drew. The
//! screenshot is kept as the test's artifact (target/tmp/monitor/monitor.png).
//!
//! Needs Chromium (`apt-get install chromium`; `.ci/run` installs it) and ONNX Runtime for the pose model
//! (`python3 scripts/fetch_onnxruntime.py`). Without them the test says so and passes, except under CI,
//! where it fails.

mod common;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    ["chromium", "chromium-browser", "google-chrome"]
        .iter()
        .find_map(|name| {
            std::env::var_os("PATH").and_then(|paths| {
                std::env::split_paths(&paths)
                    .map(|d| d.join(name))
                    .find(|p| p.is_file())
            })
        })
}

fn missing(what: &str) {
    assert!(
        std::env::var_os("CI").is_none(),
        "CI must have {what} for the monitor test"
    );
    eprintln!("skipping the monitor browser test: {what} is missing");
}

/// Kills the monitor when the test ends, however it ends.
struct Server(std::process::Child);

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn browse(chromium: &Path, url: &str, out: &Path) -> (String, PathBuf) {
    let profile = out.join("profile");
    let shot = out.join("monitor.png");
    let common = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-dev-shm-usage",
        "--no-first-run",
        "--hide-scrollbars",
        // Virtual time runs the page's fetches and timers to completion before the DOM is read.
        "--virtual-time-budget=8000",
        "--window-size=1200,900",
    ];
    let dom = Command::new(chromium)
        .args(common)
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg("--dump-dom")
        .arg(url)
        .stderr(Stdio::null())
        .output()
        .expect("chromium runs");
    assert!(dom.status.success(), "chromium --dump-dom failed");
    let shot_run = Command::new(chromium)
        .args(common)
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--screenshot={}", shot.display()))
        .arg(url)
        .stderr(Stdio::null())
        .output()
        .expect("chromium runs");
    assert!(shot_run.status.success(), "chromium --screenshot failed");
    (String::from_utf8_lossy(&dom.stdout).into_owned(), shot)
}

#[test]
fn the_monitor_draws_a_recorded_run_in_a_real_browser() {
    let Some(chromium) = chromium() else {
        return missing("Chromium");
    };
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("monitor");
    let _ = std::fs::remove_dir_all(&out);
    std::fs::create_dir_all(&out).unwrap();
    let run_dir = out.join("run");
    let trees = Path::new(env!("CARGO_MANIFEST_DIR")).join("../trees/look.ron");
    let run = common::tuck(&[
        "run",
        trees.to_str().unwrap(),
        "--backend",
        "sim",
        "--scenario",
        "left_arm",
        "--seed",
        "0",
        "--log",
        run_dir.to_str().unwrap(),
        "--log-ticks",
    ]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    if stderr.contains("ONNX Runtime library not found") {
        return missing("ONNX Runtime");
    }
    assert!(run_dir.join("summary.json").exists(), "{stderr}");

    let mut child = Command::new(env!("CARGO_BIN_EXE_tuck"))
        .args([
            "monitor",
            run_dir.to_str().unwrap(),
            "--bind",
            "127.0.0.1:0",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let server = Server(child);
    // The monitor prints its URL once it is listening: no sleeping for readiness.
    let mut line = String::new();
    BufReader::new(stdout).read_line(&mut line).unwrap();
    let url = line
        .split_whitespace()
        .find(|w| w.starts_with("http://127.0.0.1:"))
        .unwrap_or_else(|| panic!("no URL in {line:?}"))
        .to_string();

    let (dom, shot) = browse(&chromium, &url, &out);
    drop(server);

    let events = common::events(&run_dir);
    let nodes: Vec<String> = events
        .iter()
        .find(|e| e["event"] == "tree")
        .and_then(|e| e["nodes"].as_array())
        .expect("a tree line")
        .iter()
        .map(|n| n.as_str().unwrap().to_string())
        .collect();
    assert!(nodes.len() >= 4, "{nodes:?}");
    for path in &nodes {
        assert!(
            dom.contains(&format!("data-path=\"{path}\"")),
            "node {path} is not drawn"
        );
    }
    // Every node that finished is drawn in its last state.
    for e in events.iter().filter(|e| e["event"] == "transition") {
        let path = e["path"].as_str().unwrap();
        let last = events
            .iter()
            .rev()
            .find(|x| x["event"] == "transition" && x["path"] == path)
            .unwrap();
        if e == last {
            let to = last["to"].as_str().unwrap();
            assert!(
                dom.contains(&format!("data-path=\"{path}\" data-status=\"{to}\"")),
                "{path} should show {to}"
            );
        }
    }
    assert!(dom.contains("data-status=\"success\""));
    assert!(
        dom.contains("frame-note\">rgb") || dom.contains(".png</span>"),
        "the camera frame is named"
    );
    let ticks = events.iter().filter(|e| e["event"] == "tick").count();
    assert!(ticks > 0, "--log-ticks wrote tick lines");
    assert!(
        dom.contains(&format!("tick {ticks},")),
        "the page replays to the last tick"
    );
    let png = std::fs::read(&shot).unwrap();
    assert!(
        png.len() > 10_000 && png.starts_with(b"\x89PNG"),
        "screenshot"
    );
}
