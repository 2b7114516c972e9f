//! Shared by the end-to-end tests: a `tuck-twin` child process on loopback, runs through `run_episode`, and
//! credentials made at test time.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::AtomicBool;
use std::time::Duration;
use tuck_api::{BackendOptions, Registrar};
use tuck_hw::ZenohBackend;
use tuck_runtime::run::{run_episode, RunConfig, RunReport};
use tuck_runtime::Registry;

/// A `tuck-twin` child listening on a free loopback port; killed on drop.
pub struct TwinProcess {
    pub child: Child,
    pub locator: String,
    pub robot: String,
}

impl TwinProcess {
    /// Starts the twin and waits for its ready line (it is printed once every node is declared).
    pub fn spawn(robot: &str, scenario: &str, seed: u64, extra: &[&str]) -> TwinProcess {
        spawn_listening(robot, scenario, seed, "tcp/127.0.0.1:0", extra).0
    }

    pub fn pid(&self) -> i32 {
        self.child.id() as i32
    }

    /// SIGSTOP / SIGCONT / SIGKILL.
    pub fn signal(&self, signal: i32) {
        // SAFETY: kill(2) on our own child's pid.
        let r = unsafe { libc::kill(self.pid(), signal) };
        assert_eq!(r, 0, "kill({}, {signal})", self.pid());
    }

    /// Settings for a backend that connects to this twin.
    pub fn settings(&self) -> BTreeMap<String, String> {
        BTreeMap::from([
            ("connect".to_string(), self.locator.clone()),
            ("robot".to_string(), self.robot.clone()),
        ])
    }
}

impl Drop for TwinProcess {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A registry with the built-ins and the `zenoh` backend, its settings fixed (the `tuck run` flags that will
/// map onto them are not wired yet).
pub fn registry_with_zenoh(settings: BTreeMap<String, String>) -> Registry {
    let mut registry = tuck_cli::builtins::registry();
    // The built-in `zenoh` backend is replaced by one that adds this test's twin settings.
    registry.backends.remove("zenoh");
    let mut r = Registrar::new("test tuck-hw");
    r.backend(
        "zenoh",
        "tuck-hw under test",
        move |options: &BackendOptions| {
            let mut options = options.clone();
            options.settings.extend(settings.clone());
            ZenohBackend::new(&options)
        },
    )
    .unwrap();
    registry.add(r).unwrap();
    registry
}

pub fn tmp(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("tuck-hw")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

pub fn repo_tree(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join("trees")
        .join(name)
}

pub fn config(tree: &Path, backend: &str, scenario: &str, seed: u64, log: &Path) -> RunConfig {
    let mut c = RunConfig::new(tree);
    c.backend = Some(backend.into());
    c.scenario = Some(scenario.into());
    c.seed = seed;
    // Short, but not zero: a zero period spins a core while the arm moves, and the twin needs it.
    c.tick_period = Duration::from_millis(2);
    c.log_dir = Some(log.to_path_buf());
    c
}

pub fn run(config: &RunConfig, registry: Registry, stop: &AtomicBool) -> RunReport {
    run_episode(config, registry, stop)
}

/// 16 random bytes as hex, from the OS.
pub fn random_secret() -> String {
    let mut bytes = [0u8; 16];
    std::fs::File::open("/dev/urandom")
        .and_then(|mut f| f.read_exact(&mut bytes))
        .expect("/dev/urandom");
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Writes `user:password` to `dir/name` (mode 0600) and returns the path.
pub fn credentials_file(dir: &Path, name: &str, user: &str, password: &str) -> PathBuf {
    use std::io::Write;
    use std::os::unix::fs::OpenOptionsExt;
    let path = dir.join(name);
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .mode(0o600)
        .open(&path)
        .unwrap();
    writeln!(f, "{user}:{password}").unwrap();
    path
}

/// The run log is intact: every event line is JSON, and the summary says how the run ended.
pub fn assert_log_intact(dir: &Path, status: &str) -> serde_json::Value {
    let events = std::fs::read_to_string(dir.join("events.jsonl")).expect("events.jsonl");
    assert!(events.lines().count() >= 2, "start and end at least");
    for line in events.lines() {
        serde_json::from_str::<serde_json::Value>(line)
            .unwrap_or_else(|e| panic!("events.jsonl line is not JSON ({e}): {line}"));
    }
    let last: serde_json::Value = serde_json::from_str(events.lines().last().unwrap()).unwrap();
    assert_eq!(last["event"], "end", "{last}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], status, "{summary}");
    summary
}

/// Like [`TwinProcess::spawn`], listening on `listen` (e.g. `tls/127.0.0.1:0`); also returns the ready line.
pub fn spawn_listening(
    robot: &str,
    scenario: &str,
    seed: u64,
    listen: &str,
    extra: &[&str],
) -> (TwinProcess, serde_json::Value) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_tuck-twin"))
        .args(["--scenario", scenario, "--seed", &seed.to_string()])
        .args(["--robot", robot, "--listen", listen])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("tuck-twin starts");
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .expect("tuck-twin's ready line");
    if line.is_empty() {
        let mut err = String::new();
        let _ = child.stderr.take().unwrap().read_to_string(&mut err);
        panic!("tuck-twin exited before it was ready: {err}");
    }
    let ready: serde_json::Value = serde_json::from_str(&line).expect("a JSON ready line");
    let locator = ready["locators"][0]
        .as_str()
        .expect("a locator")
        .to_string();
    let scheme = listen.split('/').next().unwrap();
    assert!(
        locator.starts_with(&format!("{scheme}/127.0.0.1:")),
        "loopback only: {locator}"
    );
    let twin = TwinProcess {
        child,
        locator,
        robot: robot.into(),
    };
    (twin, ready)
}

/// Runs `tuck-twin ARGS` where it must refuse to start: returns its exit code and stderr. A twin that prints
/// its ready line instead is killed and the test fails.
pub fn twin_refuses(args: &[&str]) -> (Option<i32>, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_tuck-twin"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("tuck-twin starts");
    let mut line = String::new();
    let _ = BufReader::new(child.stdout.take().unwrap()).read_line(&mut line);
    if !line.is_empty() {
        let _ = child.kill();
        let _ = child.wait();
        panic!("tuck-twin {args:?} started: {line}");
    }
    let mut err = String::new();
    let _ = child.stderr.take().unwrap().read_to_string(&mut err);
    let status = child.wait().unwrap();
    (status.code(), err)
}

impl TwinProcess {
    /// Kills the twin (if it still runs) and returns how it ended and what it wrote on stderr, for a failing
    /// test's message.
    pub fn stop_and_stderr(mut self) -> String {
        let before = self.child.try_wait();
        let _ = self.child.kill();
        let mut err = String::new();
        if let Some(mut e) = self.child.stderr.take() {
            let _ = e.read_to_string(&mut err);
        }
        format!("the twin (exit before the kill: {before:?}) said: {err}")
    }
}

/// Waits until `session` knows of a queryable on `key` (up to 10 s): the robot's declarations reach a peer
/// some time after its session opens, and a query sent before that gets zero replies.
pub fn await_queryable(session: &zenoh::Session, key: String) {
    use zenoh::Wait;
    let querier = session.declare_querier(key.clone()).wait().unwrap();
    let listener = querier.matching_listener().wait().unwrap();
    let deadline = std::time::Instant::now() + Duration::from_secs(10);
    while !querier.matching_status().wait().unwrap().matching() {
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        match listener.recv_timeout(left) {
            Ok(Some(_)) => {}
            _ => panic!("no queryable on {key} reached this session within 10 s"),
        }
    }
}
