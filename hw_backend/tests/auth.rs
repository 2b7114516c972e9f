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

    /// Sends a valid execute request; returns how many replies came back.
    fn command_arm(&self, robot: &str) -> usize {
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
            .timeout(Duration::from_secs(2))
            .wait()
            .unwrap();
        std::iter::from_fn(|| replies.recv().ok()).count()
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
    assert!(friend.command_arm("secure") >= 2, "accepted … final");
    let report = ok.episode_report();
    assert_eq!(
        report.get("actions"),
        Some(&tuck_api::Value::Int(1)),
        "{report:?}"
    );
}
