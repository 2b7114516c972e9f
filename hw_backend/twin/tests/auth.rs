//! Access control: a twin that requires zenoh user/password authentication serves authenticated peers only.
//! The credentials are made here, at test time.

mod common;

use common::*;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;
use tuck_api::{Backend, BackendError, BackendOptions};
use tuck_hw::link::LinkOptions;
use tuck_hw::protocol::{self, ExecuteRequest, Keys};
use tuck_hw::ZenohBackend;
use zenoh::query::ConsolidationMode;
use zenoh::Wait;

/// A raw zenoh peer (not the backend) that tries to read frames and command the arm.
struct Intruder {
    session: zenoh::Session,
    frames: Arc<AtomicUsize>,
    _sub: zenoh::pubsub::Subscriber<()>,
}

impl Intruder {
    fn connect(locator: &str, robot: &str, credentials: Option<std::path::PathBuf>) -> Intruder {
        let link = LinkOptions {
            connect: vec![locator.into()],
            credentials,
            ..Default::default()
        };
        let session = zenoh::open(link.to_config().unwrap()).wait().unwrap();
        let frames = Arc::new(AtomicUsize::new(0));
        let f = frames.clone();
        let keys = Keys::new(robot).unwrap();
        let _sub = session
            .declare_subscriber(format!("tuck/{}/camera/**", keys.robot))
            .callback(move |_| {
                f.fetch_add(1, Ordering::SeqCst);
            })
            .wait()
            .unwrap();
        Intruder {
            session,
            frames,
            _sub,
        }
    }

    /// Sends a valid execute request; returns how many replies came back within `timeout_s` (a refused peer
    /// waits it out; an accepted one gets its final reply well before on a loaded machine).
    fn command_arm_within(&self, robot: &str, timeout_s: u64) -> usize {
        let request = ExecuteRequest {
            id: 99,
            grasp: [0.0, -0.2, 0.0],
            release: [0.0, -0.35, 0.0],
            lift_m: 0.1,
            speed_mps: 0.3,
        };
        let replies = self
            .session
            .get(Keys::new(robot).unwrap().execute())
            .payload(protocol::encode(&request))
            .consolidation(ConsolidationMode::None)
            .timeout(Duration::from_secs(timeout_s))
            .wait()
            .unwrap();
        std::iter::from_fn(|| replies.recv().ok()).count()
    }

    fn command_arm(&self, robot: &str) -> usize {
        self.command_arm_within(robot, 2)
    }
}

fn backend(
    twin: &TwinProcess,
    credentials: Option<&std::path::Path>,
) -> Result<ZenohBackend, BackendError> {
    let mut settings = twin.settings();
    if let Some(c) = credentials {
        settings.insert("credentials".into(), c.display().to_string());
    }
    settings.insert("connect_timeout_ms".into(), "1500".into());
    ZenohBackend::new(&BackendOptions {
        settings,
        ..Default::default()
    })
}

#[test]
fn unauthenticated_or_wrongly_authenticated_peers_neither_read_frames_nor_command_the_arm() {
    let dir = tmp("auth");
    let password = random_secret();
    let users = credentials_file(&dir, "users", "tuck", &password);
    let good = credentials_file(&dir, "good", "tuck", &password);
    let wrong = credentials_file(&dir, "wrong", "tuck", &random_secret());
    let twin = TwinProcess::spawn(
        "secure",
        "right_arm",
        1,
        &["--users", users.to_str().unwrap(), "--fps", "20"],
    );

    let strangers = [
        Intruder::connect(&twin.locator, "secure", None),
        Intruder::connect(&twin.locator, "secure", Some(wrong.clone())),
    ];

    // The authenticated backend sees frames; while it takes ten fresh ones, the strangers get none.
    let mut ok = backend(&twin, Some(&good)).expect("authenticated backend connects");
    let mut last = -1.0;
    let mut fresh = 0;
    while fresh < 10 {
        let obs = ok.observe().expect("frames for the authenticated peer");
        if obs.stamp_s > last {
            fresh += 1;
            last = obs.stamp_s;
        }
    }
    for (who, s) in ["no credentials", "wrong password"].iter().zip(&strangers) {
        assert_eq!(
            s.frames.load(Ordering::SeqCst),
            0,
            "{who} read camera frames"
        );
        assert_eq!(s.command_arm("secure"), 0, "{who} got replies from the arm");
    }

    // The backend itself, without or with the wrong credentials, cannot connect.
    for creds in [None, Some(wrong.as_path())] {
        let e = backend(&twin, creds).err().expect("refused");
        assert!(
            e.to_string().contains("no zenoh peer reachable"),
            "{creds:?}: {e}"
        );
    }

    // Nothing moved: the twin's simulator counted no manipulation.
    let report = ok.episode_report();
    assert_eq!(
        report.get("actions"),
        Some(&tuck_api::Value::Int(0)),
        "{report:?}"
    );

    // And an authenticated peer can command it (so the refusals above are about authentication).
    let friend = Intruder::connect(&twin.locator, "secure", Some(good));
    await_queryable(&friend.session, Keys::new("secure").unwrap().execute());
    assert!(
        friend.command_arm_within("secure", 60) >= 2,
        "accepted … final"
    );
    let report = ok.episode_report();
    assert_eq!(
        report.get("actions"),
        Some(&tuck_api::Value::Int(1)),
        "{report:?}"
    );
}

/// Users files that hold no usable `user:password` line, as zenoh would read them (it takes an empty one for
/// "no users" and turns authentication off).
fn bad_user_files(dir: &std::path::Path) -> Vec<(&'static str, std::path::PathBuf)> {
    let write = |name: &str, bytes: &[u8]| {
        let p = dir.join(name);
        std::fs::write(&p, bytes).unwrap();
        p
    };
    vec![
        ("empty", write("empty", b"")),
        ("blank", write("blank", b"  \n\n\t\n")),
        ("no colon", write("nocolon", b"tuck\n")),
        ("empty password", write("nopassword", b"tuck:\n")),
        ("empty user", write("nouser", b":secret\n")),
        ("not UTF-8", write("binary", b"tuck:\xff\xfe\n")),
        ("a directory", dir.to_path_buf()),
        ("missing", dir.join("does-not-exist")),
    ]
}

#[test]
fn a_users_file_that_is_empty_blank_unreadable_or_malformed_stops_the_twin_naming_it() {
    let dir = tmp("bad_users");
    for (what, path) in bad_user_files(&dir) {
        let p = path.to_str().unwrap();
        let (code, err) = twin_refuses(&[
            "--scenario",
            "right_arm",
            "--listen",
            "tcp/127.0.0.1:0",
            "--users",
            p,
        ]);
        assert_eq!(code, Some(2), "{what}: {err}");
        assert!(err.contains(p), "{what}: the error names the file: {err}");
    }
    // A users file named by a zenoh config file gets the same checks.
    let config = dir.join("zenoh.json5");
    let empty = dir.join("empty");
    std::fs::write(
        &config,
        format!(
            "{{ transport: {{ auth: {{ usrpwd: {{ dictionary_file: {:?} }} }} }} }}",
            empty.display().to_string()
        ),
    )
    .unwrap();
    let (code, err) = twin_refuses(&[
        "--scenario",
        "right_arm",
        "--listen",
        "tcp/127.0.0.1:0",
        "--config",
        config.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains(empty.to_str().unwrap()), "{err}");
}

#[test]
fn credentials_that_are_empty_blank_unreadable_or_malformed_are_refused_naming_the_file() {
    let dir = tmp("bad_credentials");
    let mut cases = bad_user_files(&dir);
    let two = dir.join("two");
    std::fs::write(&two, "a:b\nc:d\n").unwrap();
    cases.push(("two entries", two));
    for (what, path) in cases {
        let p = path.to_str().unwrap();
        // The client: `tuck run --backend zenoh --credentials FILE` hands the file to the backend as this.
        let settings = std::collections::BTreeMap::from([
            ("connect".to_string(), "tcp/127.0.0.1:9".to_string()),
            ("credentials".to_string(), p.to_string()),
        ]);
        let e = ZenohBackend::new(&BackendOptions {
            settings,
            ..Default::default()
        })
        .err()
        .unwrap_or_else(|| panic!("{what}: the backend started"));
        assert!(matches!(e, BackendError::Rejected(_)), "{what}: {e}");
        assert!(e.to_string().contains(p), "{what}: {e}");
        // The twin, for the links it makes.
        let (code, err) = twin_refuses(&[
            "--scenario",
            "right_arm",
            "--listen",
            "tcp/127.0.0.1:0",
            "--credentials",
            p,
        ]);
        assert_eq!(code, Some(2), "{what}: {err}");
        assert!(err.contains(p), "{what}: {err}");
    }
}

#[test]
fn the_ready_line_says_whether_authentication_is_on() {
    let dir = tmp("ready_auth");
    let users = credentials_file(&dir, "users", "tuck", &random_secret());
    let (open, ready) = spawn_listening("open", "right_arm", 1, "tcp/127.0.0.1:0", &[]);
    assert_eq!(ready["auth"]["required"], false, "{ready}");
    assert_eq!(ready["auth"]["access_control"], serde_json::Value::Null);
    drop(open);
    let (_guarded, ready) = spawn_listening(
        "guarded",
        "right_arm",
        1,
        "tcp/127.0.0.1:0",
        &["--users", users.to_str().unwrap()],
    );
    assert_eq!(ready["auth"]["required"], true, "{ready}");
    assert_eq!(ready["auth"]["users"], users.to_str().unwrap());
    assert_eq!(ready["auth"]["access_control"], serde_json::json!(["tuck"]));
}

#[test]
fn an_open_twin_warns_on_stderr_before_it_is_ready() {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_tuck-twin"))
        .args(["--scenario", "right_arm", "--listen", "tcp/127.0.0.1:0"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    use std::io::BufRead;
    std::io::BufReader::new(child.stderr.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let _ = child.kill();
    let _ = child.wait();
    assert!(
        line.contains("authentication is off"),
        "first stderr line: {line}"
    );
}

#[test]
fn an_authenticated_user_who_is_not_an_operator_neither_reads_frames_nor_commands_the_arm() {
    let dir = tmp("acl_users");
    let (op, viewer) = (random_secret(), random_secret());
    let users = dir.join("users");
    std::fs::write(&users, format!("operator:{op}\nviewer:{viewer}\n")).unwrap();
    let operator = credentials_file(&dir, "operator", "operator", &op);
    let viewer = credentials_file(&dir, "viewer", "viewer", &viewer);
    let (twin, ready) = spawn_listening(
        "acl",
        "right_arm",
        1,
        "tcp/127.0.0.1:0",
        &[
            "--users",
            users.to_str().unwrap(),
            "--operators",
            "operator",
            "--fps",
            "20",
        ],
    );
    assert_eq!(
        ready["auth"]["access_control"],
        serde_json::json!(["operator"])
    );
    let stranger = Intruder::connect(&twin.locator, "acl", Some(viewer));
    // No ground truth (each query renders masks, slow on a loaded machine); only frames are counted.
    let mut settings = twin.settings();
    settings.insert("credentials".into(), operator.display().to_string());
    settings.insert("truth".into(), "off".into());
    settings.insert("frame_timeout_ms".into(), "5000".into());
    let mut ok = ZenohBackend::new(&BackendOptions {
        settings,
        ..Default::default()
    })
    .expect("the operator connects");
    let mut last = -1.0;
    let mut fresh = 0;
    while fresh < 10 {
        let obs = ok.observe().expect("frames for the operator");
        if obs.stamp_s > last {
            fresh += 1;
            last = obs.stamp_s;
        }
    }
    assert_eq!(
        stranger.frames.load(Ordering::SeqCst),
        0,
        "viewer read frames"
    );
    assert_eq!(stranger.command_arm("acl"), 0, "viewer got arm replies");
    let report = ok.episode_report();
    assert_eq!(report.get("actions"), Some(&tuck_api::Value::Int(0)));
}
