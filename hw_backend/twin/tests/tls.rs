//! The encrypted, authenticated robot link: zenoh TLS with mutual certificates, and zenoh access control on
//! both sides (the robot admits only its operators; tuck admits frames and answers only from the robot).
//! Every certificate is made here, at test time, with rcgen: a CA, the robot's, an operator's, a viewer's
//! (the same CA, not an operator), and a stranger's from another CA that carries the operator's name.

mod common;

use common::*;
use rcgen::{
    BasicConstraints, CertificateParams, DistinguishedName, DnType, ExtendedKeyUsagePurpose, IsCa,
    Issuer, KeyPair, KeyUsagePurpose,
};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;
use tuck_api::{Backend, BackendError, BackendOptions};
use tuck_hw::link::{LinkOptions, TlsFiles};
use tuck_hw::protocol::{self, EStop, ExecuteReply, ExecuteRequest, ExecuteStatus, Keys};
use tuck_hw::ZenohBackend;
use tuck_runtime::run::RunStatus;
use zenoh::handlers::FifoChannelHandler;
use zenoh::query::ConsolidationMode;
use zenoh::Wait;

const ROBOT: &str = "secure";
const ROBOT_NAME: &str = "tuck-robot";

struct Ca {
    pem: String,
    issuer: Issuer<'static, KeyPair>,
}

fn write_private(path: &Path, text: &str) {
    use std::io::Write;
    use std::os::unix::fs::OpenOptionsExt;
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .mode(0o600)
        .open(path)
        .unwrap();
    f.write_all(text.as_bytes()).unwrap();
}

fn ca(name: &str) -> Ca {
    let key = KeyPair::generate().unwrap();
    let mut params = CertificateParams::new(Vec::<String>::new()).unwrap();
    params.distinguished_name = DistinguishedName::new();
    params.distinguished_name.push(DnType::CommonName, name);
    params.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    params.key_usages = vec![
        KeyUsagePurpose::KeyCertSign,
        KeyUsagePurpose::CrlSign,
        KeyUsagePurpose::DigitalSignature,
    ];
    let cert = params.self_signed(&key).unwrap();
    Ca {
        pem: cert.pem(),
        issuer: Issuer::new(params, key),
    }
}

/// A certificate for `common_name`, valid for loopback as a server and as a client, signed by `ca`; written
/// to `dir/<stem>.pem` and `dir/<stem>.key`.
fn leaf(ca: &Ca, common_name: &str, dir: &Path, stem: &str) -> (PathBuf, PathBuf) {
    let key = KeyPair::generate().unwrap();
    let mut params =
        CertificateParams::new(vec!["127.0.0.1".to_string(), "localhost".to_string()]).unwrap();
    params.distinguished_name = DistinguishedName::new();
    params
        .distinguished_name
        .push(DnType::CommonName, common_name);
    params.key_usages = vec![KeyUsagePurpose::DigitalSignature];
    params.extended_key_usages = vec![
        ExtendedKeyUsagePurpose::ServerAuth,
        ExtendedKeyUsagePurpose::ClientAuth,
    ];
    let cert = params.signed_by(&key, &ca.issuer).unwrap();
    let (cert_path, key_path) = (
        dir.join(format!("{stem}.pem")),
        dir.join(format!("{stem}.key")),
    );
    std::fs::write(&cert_path, cert.pem()).unwrap();
    write_private(&key_path, &key.serialize_pem());
    (cert_path, key_path)
}

/// The files one test needs.
struct Pki {
    ca: PathBuf,
    robot: (PathBuf, PathBuf),
    operator: (PathBuf, PathBuf),
    viewer: (PathBuf, PathBuf),
    stranger: (PathBuf, PathBuf),
}

fn pki(dir: &Path) -> Pki {
    let ca_ = ca("tuck test CA");
    let other = ca("another CA");
    let ca_path = dir.join("ca.pem");
    std::fs::write(&ca_path, &ca_.pem).unwrap();
    Pki {
        ca: ca_path,
        robot: leaf(&ca_, ROBOT_NAME, dir, "robot"),
        operator: leaf(&ca_, "operator", dir, "operator"),
        viewer: leaf(&ca_, "viewer", dir, "viewer"),
        stranger: leaf(&other, "operator", dir, "stranger"),
    }
}

/// A twin on TLS with mutual certificates, `operator` its only operator.
fn tls_twin(pki: &Pki, extra: &[&str]) -> (TwinProcess, serde_json::Value) {
    let mut args = vec![
        "--tls-ca",
        pki.ca.to_str().unwrap(),
        "--tls-certificate",
        pki.robot.0.to_str().unwrap(),
        "--tls-private-key",
        pki.robot.1.to_str().unwrap(),
        "--operators",
        "operator",
    ];
    args.extend_from_slice(extra);
    spawn_listening(ROBOT, "right_arm", 1, "tls/127.0.0.1:0", &args)
}

fn backend_settings(twin: &TwinProcess, pki: &Pki, robot_name: &str) -> BTreeMap<String, String> {
    let mut s = twin.settings();
    for (k, v) in [
        ("tls_ca", pki.ca.to_str().unwrap()),
        ("tls_certificate", pki.operator.0.to_str().unwrap()),
        ("tls_private_key", pki.operator.1.to_str().unwrap()),
        ("tls_robot_name", robot_name),
        ("connect_timeout_ms", "2000"),
    ] {
        s.insert(k.into(), v.into());
    }
    s
}

fn backend(settings: BTreeMap<String, String>) -> Result<ZenohBackend, BackendError> {
    ZenohBackend::new(&BackendOptions {
        settings,
        ..Default::default()
    })
}

/// A raw zenoh peer (not the backend): it counts what it receives under `keys` and can query the arm.
struct Peer {
    session: zenoh::Session,
    frames: Arc<AtomicUsize>,
    _subs: Vec<zenoh::pubsub::Subscriber<()>>,
}

impl Peer {
    fn open(config: zenoh::Config, keys: &str) -> Peer {
        let session = zenoh::open(config).wait().unwrap();
        let frames = Arc::new(AtomicUsize::new(0));
        let f = frames.clone();
        let sub = session
            .declare_subscriber(keys.to_string())
            .callback(move |_| {
                f.fetch_add(1, Ordering::SeqCst);
            })
            .wait()
            .unwrap();
        Peer {
            session,
            frames,
            _subs: vec![sub],
        }
    }

    /// Everything the robot has: camera frames, arm state, and anything else under its keys.
    fn with_link(link: LinkOptions) -> Peer {
        Peer::open(link.to_config().unwrap(), &format!("tuck/{ROBOT}/**"))
    }

    /// Sends a valid execute request, waiting `timeout` for replies; they come on the handler.
    fn execute(&self, timeout: Duration) -> FifoChannelHandler<zenoh::query::Reply> {
        let request = ExecuteRequest {
            id: 99,
            grasp: [0.0, -0.2, 0.0],
            release: [0.0, -0.35, 0.0],
            lift_m: 0.1,
            speed_mps: 0.3,
        };
        self.session
            .get(Keys::new(ROBOT).unwrap().execute())
            .payload(protocol::encode(&request))
            .consolidation(ConsolidationMode::None)
            .timeout(timeout)
            .wait()
            .unwrap()
    }

    /// Sends a valid execute request; returns how many replies came back within 2 s.
    fn command_arm(&self) -> usize {
        let replies = self.execute(Duration::from_secs(2));
        std::iter::from_fn(|| replies.recv().ok()).count()
    }
}

/// Takes `n` fresh frame sets through the backend (the time in which strangers could have read frames too).
fn fresh_frames(backend: &mut ZenohBackend, n: usize) {
    let mut last = -1.0;
    let mut fresh = 0;
    while fresh < n {
        let obs = backend
            .observe()
            .unwrap_or_else(|e| panic!("frames for the authorised client: {e}"));
        if obs.stamp_s > last {
            fresh += 1;
            last = obs.stamp_s;
        }
    }
}

fn actions(backend: &mut ZenohBackend) -> Option<tuck_api::Value> {
    backend.episode_report().get("actions").cloned()
}

#[test]
fn only_the_operator_with_a_certificate_from_the_robots_ca_reads_frames_or_commands_the_arm() {
    let dir = tmp("tls_peers");
    let pki = pki(&dir);
    // Real time, so that the arm is still moving when the strangers' e-stops come.
    let (twin, ready) = tls_twin(&pki, &["--fps", "5", "--pace", "1"]);
    assert_eq!(ready["auth"]["required"], true, "{ready}");
    assert_eq!(ready["auth"]["tls"], "mutual", "{ready}");
    assert_eq!(
        ready["auth"]["access_control"],
        serde_json::json!(["operator"])
    );
    let port = twin.locator.rsplit(':').next().unwrap().to_string();

    let plain_tcp = Peer::with_link(LinkOptions {
        connect: vec![format!("tcp/127.0.0.1:{port}")],
        ..Default::default()
    });
    let no_certificate = {
        // Trusts the robot, presents nothing.
        let mut config = LinkOptions {
            connect: vec![twin.locator.clone()],
            ..Default::default()
        }
        .to_config()
        .unwrap();
        config
            .insert_json5(
                "transport/link/tls/root_ca_certificate",
                &serde_json::to_string(pki.ca.to_str().unwrap()).unwrap(),
            )
            .unwrap();
        Peer::open(config, &format!("tuck/{ROBOT}/**"))
    };
    let tls_peer = |cert: &(PathBuf, PathBuf)| {
        Peer::with_link(LinkOptions {
            connect: vec![twin.locator.clone()],
            tls: Some(TlsFiles {
                ca: pki.ca.clone(),
                certificate: cert.0.clone(),
                private_key: cert.1.clone(),
            }),
            ..Default::default()
        })
    };
    let strangers = [
        ("plain TCP", plain_tcp),
        ("TLS without a certificate", no_certificate),
        ("a certificate from another CA", tls_peer(&pki.stranger)),
        (
            "a certificate of the CA that names no operator",
            tls_peer(&pki.viewer),
        ),
    ];

    // No ground truth (each query renders masks, slow on a loaded machine); only frames are counted.
    let mut settings = backend_settings(&twin, &pki, ROBOT_NAME);
    settings.insert("truth".into(), "off".into());
    settings.insert("frame_timeout_ms".into(), "5000".into());
    let mut ok = backend(settings).expect("the operator connects");
    fresh_frames(&mut ok, 10);
    for (who, peer) in &strangers {
        assert_eq!(
            peer.frames.load(Ordering::SeqCst),
            0,
            "{who} read the robot's keys"
        );
    }
    // Each query waits out its timeout, so they go together.
    std::thread::scope(|scope| {
        for (who, peer) in &strangers {
            scope.spawn(move || {
                assert_eq!(peer.command_arm(), 0, "{who} got replies from the arm");
            });
        }
    });
    assert_eq!(
        actions(&mut ok),
        Some(tuck_api::Value::Int(0)),
        "nothing moved"
    );

    // An operator's raw session may command the arm (so the refusals above are about who asked); while the
    // arm moves (in real time), every stranger sends an e-stop, and none reaches it.
    // It reads only the arm state: frames decrypted a third time would load the machine for nothing.
    let operator = Peer::open(
        LinkOptions {
            connect: vec![twin.locator.clone()],
            tls: Some(TlsFiles {
                ca: pki.ca.clone(),
                certificate: pki.operator.0.clone(),
                private_key: pki.operator.1.clone(),
            }),
            ..Default::default()
        }
        .to_config()
        .unwrap(),
        &Keys::new(ROBOT).unwrap().arm_state(),
    );
    await_queryable(&operator.session, Keys::new(ROBOT).unwrap().execute());
    // Long enough for the motion on a loaded machine; the test does not wait it out.
    let replies = operator.execute(Duration::from_secs(60));
    let status = |reply: zenoh::query::Reply| {
        let sample = reply.into_result().expect("a reply, not an error");
        protocol::decode::<ExecuteReply>(&sample.payload().to_bytes(), "reply")
            .unwrap()
            .status
    };
    let first = status(replies.recv().expect("the arm answers the operator"));
    assert_eq!(first, ExecuteStatus::Accepted);
    for (who, peer) in &strangers {
        peer.session
            .put(
                Keys::new(ROBOT).unwrap().estop(),
                protocol::encode(&EStop {
                    reason: who.to_string(),
                }),
            )
            .wait()
            .unwrap();
    }
    let last = std::iter::from_fn(|| replies.recv().ok())
        .map(status)
        .last()
        .expect("a final reply");
    assert!(
        matches!(last, ExecuteStatus::Done { .. }),
        "a stranger's e-stop reached the arm: {last:?}"
    );
    assert_eq!(actions(&mut ok), Some(tuck_api::Value::Int(1)));
    assert!(
        operator.frames.load(Ordering::SeqCst) > 0,
        "the operator reads the arm state"
    );
}

#[test]
fn the_client_takes_frames_only_from_the_robot_certificate_it_was_told() {
    let dir = tmp("tls_pin");
    let pki = pki(&dir);
    let (twin, _) = tls_twin(&pki, &[]);
    // The same robot, but tuck expects another name: its access control drops the robot's frames.
    let e = backend(backend_settings(&twin, &pki, "some-other-robot"))
        .err()
        .expect("no frames from a robot of another name");
    assert!(matches!(e, BackendError::Unavailable(_)), "{e}");
    // And without a name tuck refuses to start (the CA alone would admit any peer it signed).
    let mut settings = backend_settings(&twin, &pki, ROBOT_NAME);
    settings.remove("tls_robot_name");
    let e = backend(settings).err().expect("refused");
    assert!(e.to_string().contains("tls_robot_name"), "{e}");
}

#[test]
fn the_authorised_client_runs_the_resolve_tree_over_tls() {
    let dir = tmp("tls_resolve");
    let pki = pki(&dir);
    // 1 frame set a second (2 MB each, through TLS in a debug build; observations get theirs on capture): the
    // tests beside this one stream too, on as few as 2 cores.
    let (twin, _) = tls_twin(&pki, &["--fps", "1"]);
    let log = dir.join("log");
    let report = run(
        &config(&repo_tree("resolve.ron"), "zenoh", "right_arm", 1, &log),
        registry_with_zenoh(backend_settings(&twin, &pki, ROBOT_NAME)),
        &AtomicBool::new(false),
    );
    let acted = report
        .backend_report
        .get("actions")
        .and_then(|a| a.as_i64())
        .is_some_and(|a| a >= 1);
    if report.status != RunStatus::Success || !acted {
        panic!(
            "{:?} {:?}; {}",
            report.error,
            report.backend_report,
            twin.stop_and_stderr()
        );
    }
    assert_eq!(report.faults, 0);
    assert_log_intact(&log, "success");
}

#[test]
fn tls_set_up_mistakes_stop_the_twin_naming_what_is_wrong() {
    let dir = tmp("tls_mistakes");
    let pki = pki(&dir);
    let base = ["--scenario", "right_arm", "--listen", "tls/127.0.0.1:0"];
    let with = |extra: &[&str]| {
        let mut a = base.to_vec();
        a.extend_from_slice(extra);
        twin_refuses(&a)
    };
    let (ca, cert, key) = (
        pki.ca.to_str().unwrap(),
        pki.robot.0.to_str().unwrap(),
        pki.robot.1.to_str().unwrap(),
    );
    // No operators: any certificate the CA signed would command the arm.
    let (code, err) = with(&[
        "--tls-ca",
        ca,
        "--tls-certificate",
        cert,
        "--tls-private-key",
        key,
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("operators"), "{err}");
    // Part of the TLS files.
    let (code, err) = with(&["--tls-ca", ca, "--operators", "operator"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--tls-private-key"), "{err}");
    // A tls/ endpoint with no TLS set up.
    let (code, err) = with(&[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("mutual TLS"), "{err}");
    // A key file that is no key, an empty certificate: each named.
    let empty = dir.join("empty.pem");
    std::fs::write(&empty, "").unwrap();
    let empty = empty.to_str().unwrap();
    for (named, [ca, cert, key]) in [(cert, [ca, cert, cert]), (empty, [ca, empty, key])] {
        let (code, err) = with(&[
            "--tls-ca",
            ca,
            "--tls-certificate",
            cert,
            "--tls-private-key",
            key,
            "--operators",
            "operator",
        ]);
        assert_eq!(code, Some(2), "{err}");
        assert!(err.contains(named), "{named}: {err}");
    }
}
