//! `ZenohBackend`: tuck's `Backend` over the robot's zenoh nodes (see `PROTOCOL.md`).
//!
//! Frames arrive on subscriber callbacks and are assembled into frame sets (RGB, depth, info of one `seq`);
//! `observe` hands out the newest set that is fresh and was captured after the last manipulation settled.
//! A manipulation is one query whose replies stream in (`Accepted`, `Progress`…, a final status); `poll` drains
//! them without blocking and watches for silence.

use crate::link::{endpoint_list, Access, LinkOptions, TlsFiles};
use crate::protocol::{
    self, ArmMode, ArmState, CameraInfo, Capture, EStop, Encoding, ExecuteReply, ExecuteRequest,
    ExecuteStatus, FrameHeader, Keys, Report, Truth, TruthRequest,
};
use crate::twin_query;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};
use tuck_api::{
    Backend, BackendError, BackendOptions, DepthImage, Manipulation, Motion, Observation, RgbImage,
    Target, Value,
};
use zenoh::handlers::FifoChannelHandler;
use zenoh::qos::CongestionControl;
use zenoh::query::{ConsolidationMode, Reply};
use zenoh::sample::{Sample, SampleKind};
use zenoh::{Session, Wait};

/// Every setting the `zenoh` backend reads from `BackendOptions.settings`.
pub const SETTINGS: &[(&str, &str)] = &[
    (
        "robot",
        "robot id: keys live under tuck/<robot>/ (default `robot`)",
    ),
    (
        "connect",
        "comma-separated endpoints to connect to, e.g. tcp/127.0.0.1:7447",
    ),
    (
        "listen",
        "comma-separated endpoints to listen on (default: none)",
    ),
    (
        "config",
        "a zenoh JSON5 config file, read first (TLS, routers, …)",
    ),
    ("mode", "`peer` (default) or `client`"),
    (
        "multicast",
        "`true` turns multicast scouting on (default off)",
    ),
    (
        "credentials",
        "a file holding one `user:password` line (zenoh usrpwd auth)",
    ),
    (
        "tls_ca",
        "TLS (tls/ endpoints) with mutual certificates: the CA the robot's certificate must be signed by (PEM)",
    ),
    (
        "tls_certificate",
        "this client's certificate (PEM), signed by the CA the robot trusts; its common name must be one of the robot's operators",
    ),
    ("tls_private_key", "the private key of tls_certificate (PEM)"),
    (
        "tls_robot_name",
        "the common name of the robot's certificate: only that peer may publish frames and answer (required with TLS)",
    ),
    (
        "connect_timeout_ms",
        "how long to wait for the first frame set when the backend is created (3000)",
    ),
    (
        "frame_timeout_ms",
        "how long observe waits for a fresh frame set (2000)",
    ),
    (
        "stale_ms",
        "a frame set older than this (host receive time) is stale (1000)",
    ),
    (
        "accept_timeout_ms",
        "how long the arm has to accept or reject a request (2000)",
    ),
    (
        "progress_timeout_ms",
        "longest silence of the arm while it moves (2000)",
    ),
    ("action_timeout_ms", "longest manipulation (120000)"),
    (
        "stop_timeout_ms",
        "how long stop waits for the arm to confirm (2000)",
    ),
    (
        "truth",
        "`auto` (default): ask a twin for ground truth; `off`: never",
    ),
    (
        "capture",
        "`auto` (default): ask a twin for a fresh capture per observation, as the simulator renders one in process; `off`: take the newest streamed frame",
    ),
];

#[derive(Clone, Debug, PartialEq)]
pub struct ZenohSettings {
    pub robot: String,
    pub link: LinkOptions,
    pub connect_timeout: Duration,
    pub frame_timeout: Duration,
    pub stale: Duration,
    pub accept_timeout: Duration,
    pub progress_timeout: Duration,
    pub action_timeout: Duration,
    pub stop_timeout: Duration,
    pub truth: bool,
    pub capture: bool,
}

impl ZenohSettings {
    pub fn from_settings(settings: &BTreeMap<String, String>) -> Result<ZenohSettings, String> {
        for key in settings.keys() {
            if !SETTINGS.iter().any(|(k, _)| k == key) {
                let known: Vec<&str> = SETTINGS.iter().map(|(k, _)| *k).collect();
                return Err(format!(
                    "unknown zenoh setting `{key}`; known: {}",
                    known.join(", ")
                ));
            }
        }
        let get = |k: &str| settings.get(k).map(String::as_str);
        let ms = |k: &str, default: u64| -> Result<Duration, String> {
            match get(k) {
                None => Ok(Duration::from_millis(default)),
                Some(v) => v
                    .trim()
                    .parse::<u64>()
                    .map(Duration::from_millis)
                    .map_err(|_| format!("{k} = `{v}`: expected milliseconds")),
            }
        };
        let multicast = match get("multicast") {
            None | Some("false") => false,
            Some("true") => true,
            Some(v) => return Err(format!("multicast = `{v}`: expected true or false")),
        };
        let truth = match get("truth") {
            None | Some("auto") => true,
            Some("off") => false,
            Some(v) => return Err(format!("truth = `{v}`: expected auto or off")),
        };
        let capture = match get("capture") {
            None | Some("auto") => true,
            Some("off") => false,
            Some(v) => return Err(format!("capture = `{v}`: expected auto or off")),
        };
        let robot = get("robot").unwrap_or("robot").to_string();
        Keys::new(&robot)?;
        let path = |k: &str| get(k).map(PathBuf::from);
        let (tls, access) = match (
            path("tls_ca"),
            path("tls_certificate"),
            path("tls_private_key"),
        ) {
            (None, None, None) => {
                if get("tls_robot_name").is_some() {
                    return Err(
                        "tls_robot_name needs tls_ca, tls_certificate and tls_private_key".into(),
                    );
                }
                (None, None)
            }
            (Some(ca), Some(certificate), Some(private_key)) => {
                let robot_name = get("tls_robot_name").ok_or(
                    "tls_robot_name is required with TLS: the common name of the robot's certificate (the CA alone would admit any peer it signed, and zenoh's TLS also trusts the Web PKI roots)",
                )?;
                (
                    Some(TlsFiles {
                        ca,
                        certificate,
                        private_key,
                    }),
                    Some(Access::Client {
                        robot: robot.clone(),
                        robot_name: robot_name.to_string(),
                    }),
                )
            }
            _ => {
                return Err(
                    "TLS needs all three of tls_ca, tls_certificate and tls_private_key".into(),
                )
            }
        };
        Ok(ZenohSettings {
            robot,
            link: LinkOptions {
                config: get("config").map(PathBuf::from),
                connect: get("connect").map(endpoint_list).unwrap_or_default(),
                listen: get("listen").map(endpoint_list).unwrap_or_default(),
                mode: get("mode").map(String::from),
                multicast,
                credentials: get("credentials").map(PathBuf::from),
                users: None,
                tls,
                access,
            },
            connect_timeout: ms("connect_timeout_ms", 3000)?,
            frame_timeout: ms("frame_timeout_ms", 2000)?,
            stale: ms("stale_ms", 1000)?,
            accept_timeout: ms("accept_timeout_ms", 2000)?,
            progress_timeout: ms("progress_timeout_ms", 2000)?,
            action_timeout: ms("action_timeout_ms", 120_000)?,
            stop_timeout: ms("stop_timeout_ms", 2000)?,
            truth,
            capture,
        })
    }
}

/// Said once a process: a backend with neither credentials nor a TLS certificate trusts whatever answers.
fn warn_unauthenticated() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        eprintln!("warning: zenoh backend without authentication (no credentials, no TLS certificate): it will drive any robot that answers, and an authenticating robot will refuse it");
    });
}

/// One capture: RGB, depth and calibration with the same `seq`.
#[derive(Clone, Debug)]
struct FrameSet {
    seq: u64,
    stamp_ns: u64,
    rgb: Arc<RgbImage>,
    depth: Arc<DepthImage>,
    info: CameraInfo,
    received: Instant,
}

#[derive(Default)]
struct Incoming {
    rgb: Option<(FrameHeader, Arc<RgbImage>)>,
    depth: Option<(FrameHeader, Arc<DepthImage>)>,
    info: Option<CameraInfo>,
    latest: Option<FrameSet>,
    camera_alive: bool,
    /// A twin's token (see [`Keys::twin_alive`]) is present.
    twin_alive: bool,
    arm_alive: bool,
    /// The arm's liveliness token was seen at least once this session.
    arm_seen: bool,
    arm_state: Option<ArmState>,
    /// The last malformed message, for error messages.
    garbage: Option<String>,
}

impl Incoming {
    /// Completes a frame set when all three parts of one `seq` are in.
    fn assemble(&mut self) -> bool {
        let (Some((hr, rgb)), Some((hd, depth)), Some(info)) = (&self.rgb, &self.depth, &self.info)
        else {
            return false;
        };
        if hr.seq != hd.seq || hr.seq != info.seq {
            return false;
        }
        if self.latest.as_ref().is_some_and(|l| l.seq >= hr.seq) {
            return false;
        }
        self.latest = Some(FrameSet {
            seq: hr.seq,
            stamp_ns: hr.stamp_ns,
            rgb: rgb.clone(),
            depth: depth.clone(),
            info: info.clone(),
            received: Instant::now(),
        });
        true
    }
}

#[derive(Default)]
struct Shared {
    state: Mutex<Incoming>,
    changed: Condvar,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Incoming> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
    fn update(&self, f: impl FnOnce(&mut Incoming)) {
        f(&mut self.lock());
        self.changed.notify_all();
    }
}

/// The manipulation in flight.
struct InFlight {
    id: u64,
    replies: FifoChannelHandler<Reply>,
    last_word: Instant,
    progress: f32,
}

pub struct ZenohBackend {
    settings: ZenohSettings,
    keys: Keys,
    session: Session,
    shared: Arc<Shared>,
    _subscribers: Vec<zenoh::pubsub::Subscriber<()>>,
    motion: Option<InFlight>,
    /// A final status that came as the first reply, for the next poll.
    pending: Option<ExecuteStatus>,
    next_id: u64,
    /// Frames must be stamped at or after this (robot clock) to show the world after the last manipulation.
    settled_ns: u64,
    /// Set once the camera was seen: its liveliness token going away is then a dead link.
    saw_camera: bool,
    /// The peer is a twin (its token was present when the first frame came): decided once at connect, so
    /// a twin slow to answer a query is never taken for a real robot, and a real robot is never asked.
    twin: bool,
}

fn sample_bytes(sample: &Sample) -> Vec<u8> {
    sample.payload().to_bytes().into_owned()
}

fn header_of(sample: &Sample, expect: Encoding) -> Result<FrameHeader, String> {
    let attachment = sample
        .attachment()
        .ok_or_else(|| format!("{} without a frame header attachment", sample.key_expr()))?;
    let header: FrameHeader = protocol::decode(&attachment.to_bytes(), "frame header")
        .map_err(|e| format!("{}: {e}", sample.key_expr()))?;
    if header.encoding != expect {
        return Err(format!(
            "{}: encoding {:?}, expected {expect:?}",
            sample.key_expr(),
            header.encoding
        ));
    }
    if header.payload_len() != sample.payload().len() {
        return Err(format!(
            "{}: header says {}×{} ({} bytes), payload has {} bytes",
            sample.key_expr(),
            header.width,
            header.height,
            header.payload_len(),
            sample.payload().len()
        ));
    }
    Ok(header)
}

impl ZenohBackend {
    pub fn new(options: &BackendOptions) -> Result<ZenohBackend, BackendError> {
        let settings =
            ZenohSettings::from_settings(&options.settings).map_err(BackendError::Rejected)?;
        ZenohBackend::with_settings(settings)
    }

    pub fn with_settings(settings: ZenohSettings) -> Result<ZenohBackend, BackendError> {
        let keys = Keys::new(&settings.robot).map_err(BackendError::Rejected)?;
        let (config, auth) = settings
            .link
            .config_and_auth()
            .map_err(BackendError::Rejected)?;
        if auth.is_open() {
            warn_unauthenticated();
        }
        let session = zenoh::open(config)
            .wait()
            .map_err(|e| BackendError::LinkDown(format!("cannot open the zenoh session: {e}")))?;
        let shared = Arc::new(Shared::default());
        let declare_err = |what: &str, e: zenoh::Error| {
            BackendError::LinkDown(format!("cannot subscribe to {what}: {e}"))
        };
        let mut subscribers = Vec::new();
        {
            let s = shared.clone();
            let sub = session
                .declare_subscriber(keys.rgb())
                .callback(move |sample| {
                    let parsed = header_of(&sample, Encoding::Rgb8).map(|h| {
                        let image = RgbImage {
                            width: h.width,
                            height: h.height,
                            data: sample_bytes(&sample),
                        };
                        (h, Arc::new(image))
                    });
                    s.update(|st| match parsed {
                        Ok(frame) => {
                            st.rgb = Some(frame);
                            st.assemble();
                        }
                        Err(e) => st.garbage = Some(e),
                    });
                })
                .wait()
                .map_err(|e| declare_err(&keys.rgb(), e))?;
            subscribers.push(sub);
        }
        {
            let s = shared.clone();
            let sub = session
                .declare_subscriber(keys.depth())
                .callback(move |sample| {
                    let parsed = header_of(&sample, Encoding::DepthF32Le).and_then(|h| {
                        let data = protocol::depth_from_bytes(&sample.payload().to_bytes())
                            .ok_or("depth payload is not whole f32s")?;
                        let image = DepthImage {
                            width: h.width,
                            height: h.height,
                            data,
                        };
                        Ok((h, Arc::new(image)))
                    });
                    s.update(|st| match parsed {
                        Ok(frame) => {
                            st.depth = Some(frame);
                            st.assemble();
                        }
                        Err(e) => st.garbage = Some(e),
                    });
                })
                .wait()
                .map_err(|e| declare_err(&keys.depth(), e))?;
            subscribers.push(sub);
        }
        {
            let s = shared.clone();
            let sub = session
                .declare_subscriber(keys.info())
                .callback(move |sample| {
                    let parsed: Result<CameraInfo, _> =
                        protocol::decode(&sample_bytes(&sample), "camera info");
                    s.update(|st| match parsed {
                        Ok(info) => {
                            st.info = Some(info);
                            st.assemble();
                        }
                        Err(e) => st.garbage = Some(format!("{}: {e}", sample.key_expr())),
                    });
                })
                .wait()
                .map_err(|e| declare_err(&keys.info(), e))?;
            subscribers.push(sub);
        }
        {
            let s = shared.clone();
            let sub = session
                .declare_subscriber(keys.arm_state())
                .callback(move |sample| {
                    if let Ok(state) = protocol::decode(&sample_bytes(&sample), "arm state") {
                        s.update(|st| st.arm_state = Some(state));
                    }
                })
                .wait()
                .map_err(|e| declare_err(&keys.arm_state(), e))?;
            subscribers.push(sub);
        }
        {
            let s = shared.clone();
            let (camera, arm, twin) = (keys.camera_alive(), keys.arm_alive(), keys.twin_alive());
            let sub = session
                .liveliness()
                .declare_subscriber(format!("tuck/{}/*/alive", keys.robot))
                .history(true)
                .callback(move |sample| {
                    let alive = sample.kind() == SampleKind::Put;
                    let key = sample.key_expr().as_str().to_string();
                    s.update(|st| {
                        if key == camera {
                            st.camera_alive = alive;
                        } else if key == twin {
                            st.twin_alive = alive;
                        } else if key == arm {
                            st.arm_alive = alive;
                            st.arm_seen |= alive;
                        }
                    });
                })
                .wait()
                .map_err(|e| declare_err("liveliness", e))?;
            subscribers.push(sub);
        }
        let mut backend = ZenohBackend {
            settings,
            keys,
            session,
            shared,
            _subscribers: subscribers,
            motion: None,
            pending: None,
            next_id: 1,
            settled_ns: 0,
            saw_camera: false,
            twin: false,
        };
        backend.wait_for_camera()?;
        Ok(backend)
    }

    /// The first frame set, within `connect_timeout`; otherwise an error that says what is missing.
    fn wait_for_camera(&mut self) -> Result<(), BackendError> {
        let deadline = Instant::now() + self.settings.connect_timeout;
        let mut st = self.shared.lock();
        while st.latest.is_none() {
            let now = Instant::now();
            if now >= deadline {
                break;
            }
            st = self
                .shared
                .changed
                .wait_timeout(st, deadline - now)
                .unwrap_or_else(|p| p.into_inner())
                .0;
        }
        if st.latest.is_some() {
            self.saw_camera = true;
            self.twin = st.twin_alive;
            drop(st);
            if !self.twin {
                self.twin = self.ask_for_twin_token()?;
                // The token was found by asking before the subscriber delivered it: record it, or the
                // first twin query that meets a queryable not yet declared here would take the twin for
                // gone (seen under load: "the twin gives no ground truth … (1 queries)" at once).
                if self.twin {
                    self.shared.update(|st| st.twin_alive = true);
                }
            }
            return Ok(());
        }
        let garbage = st.garbage.clone();
        let camera_alive = st.camera_alive;
        drop(st);
        let peers = self.session.info().peers_zid().wait().count()
            + self.session.info().routers_zid().wait().count();
        let ms = self.settings.connect_timeout.as_millis();
        let connect = if self.settings.link.connect.is_empty() {
            "no connect endpoints given".to_string()
        } else {
            format!("connect: {}", self.settings.link.connect.join(", "))
        };
        Err(match (peers, garbage) {
            (_, Some(g)) => BackendError::Rejected(format!("the camera's messages are unreadable: {g}")),
            (0, None) => BackendError::LinkDown(format!(
                "no zenoh peer reachable within {ms} ms ({connect}): is the robot or tuck-twin running there, and are the credentials right?"
            )),
            (n, None) => BackendError::Unavailable(format!(
                "connected to {n} zenoh node(s) but no camera frames on tuck/{}/camera/* within {ms} ms (camera liveliness token {})",
                self.keys.robot,
                if camera_alive { "present" } else { "absent" }
            )),
        })
    }

    /// Whether a twin's token exists, asked outright: the twin declares it before its first frame, so its
    /// declaration has normally arrived with that frame; this covers one that has not.
    fn ask_for_twin_token(&self) -> Result<bool, BackendError> {
        let replies = self
            .session
            .liveliness()
            .get(self.keys.twin_alive())
            .timeout(self.settings.connect_timeout.min(Duration::from_secs(1)))
            .wait()
            .map_err(|e| BackendError::LinkDown(format!("cannot ask for a twin's token: {e}")))?;
        Ok(replies.recv().is_ok_and(|r| r.result().is_ok()))
    }

    /// How long a twin gets to answer a capture or ground-truth query: it renders first, and on a loaded
    /// machine that can take seconds; no safety hangs on either.
    fn twin_timeout(&self) -> Duration {
        self.settings.frame_timeout.max(Duration::from_secs(10))
    }

    fn send_estop(&self, reason: &str) -> Result<(), BackendError> {
        self.session
            .put(
                self.keys.estop(),
                protocol::encode(&EStop {
                    reason: reason.into(),
                }),
            )
            .congestion_control(CongestionControl::Block)
            .priority(zenoh::qos::Priority::RealTime)
            .express(true)
            .wait()
            .map_err(|e| BackendError::LinkDown(format!("cannot send the e-stop: {e}")))
    }

    fn arm_alive(&self) -> bool {
        self.shared.lock().arm_alive
    }

    /// Asks one of the twin's queryables, again while it is there (see `twin_query`).
    fn ask_twin(
        &self,
        key: &str,
        payload: Option<&[u8]>,
    ) -> Result<twin_query::Asked, zenoh::Error> {
        twin_query::ask(&self.session, key, payload, self.twin_timeout(), &|| {
            self.shared.lock().twin_alive
        })
    }

    /// World coordinates of a target; grid targets use the workspace of the latest camera info.
    fn world_point(&self, t: &Target) -> Result<[f64; 3], BackendError> {
        match *t {
            Target::World { x, y, z } => Ok([x, y, z]),
            Target::Grid { x, y } => {
                let st = self.shared.lock();
                let info = st.latest.as_ref().map(|l| l.info.clone()).ok_or_else(|| {
                    BackendError::Unavailable(
                        "no camera info yet: grid targets need the workspace".into(),
                    )
                })?;
                let (wx, wy) = info.workspace.grid_to_world(x, y);
                Ok([wx, wy, 0.0])
            }
        }
    }

    /// Asks a twin for a fresh capture (see `twin.rs`, "Captures"); returns the first frame-set `seq` that shows
    /// it, or `None` from a real robot (no twin answers), or when the twin cannot capture now (the arm moving):
    /// the streamed frames are then served as from a robot.
    fn capture(&mut self) -> Result<Option<u64>, BackendError> {
        if !self.settings.capture || !self.twin {
            return Ok(None);
        }
        let asked = self
            .ask_twin(&self.keys.twin_capture(), None)
            .map_err(|e| BackendError::LinkDown(format!("cannot ask for a capture: {e}")))?;
        let Some(reply) = asked.reply else {
            return Err(BackendError::LinkDown(format!(
                "the twin gives no capture ({}): it is gone or did not answer within {} s ({} queries)",
                self.keys.twin_capture(),
                self.twin_timeout().as_secs(),
                asked.tries
            )));
        };
        // An error reply: the twin cannot capture now (the arm moving); the streamed frames serve.
        let Ok(sample) = reply.result() else {
            return Ok(None);
        };
        let capture: Capture = protocol::decode(&sample_bytes(sample), "capture")
            .map_err(|e| BackendError::Other(e.to_string()))?;
        Ok(Some(capture.from_seq))
    }

    fn truth_of(&mut self, seq: u64) -> Result<BTreeMap<String, Value>, BackendError> {
        // A real robot has no ground truth.
        if !self.settings.truth || !self.twin {
            return Ok(BTreeMap::new());
        }
        let asked = self
            .ask_twin(
                &self.keys.twin_truth(),
                Some(&protocol::encode(&TruthRequest { seq })),
            )
            .map_err(|e| BackendError::LinkDown(format!("cannot ask for ground truth: {e}")))?;
        let Some(reply) = asked.reply else {
            // The twin is gone with its camera and arm, and the frame just taken from the cache may be its last.
            return Err(BackendError::LinkDown(format!(
                "the twin gives no ground truth ({}): it is gone or did not answer within {} s ({} queries)",
                self.keys.twin_truth(),
                self.twin_timeout().as_secs(),
                asked.tries
            )));
        };
        let sample = reply
            .result()
            .map_err(|e| BackendError::Timeout(format!("ground truth: {e}")))?;
        let truth: Truth = protocol::decode(&sample_bytes(sample), "truth")
            .map_err(|e| BackendError::Other(e.to_string()))?;
        Ok(truth.truth.unwrap_or_default())
    }

    fn finish(&mut self, settled_ns: u64) {
        self.motion = None;
        self.settled_ns = self.settled_ns.max(settled_ns);
    }
}

/// An execute reply, or why there is none.
fn parse_reply(reply: &Reply, id: u64) -> Result<ExecuteStatus, BackendError> {
    match reply.result() {
        Ok(sample) => {
            let r: ExecuteReply = protocol::decode(&sample_bytes(sample), "execute reply")
                .map_err(|e| BackendError::Other(e.to_string()))?;
            if r.id != id {
                return Err(BackendError::Other(format!(
                    "the arm replied for manipulation #{} to request #{id}",
                    r.id
                )));
            }
            Ok(r.status)
        }
        Err(e) => {
            let text = e
                .payload()
                .try_to_string()
                .map(|s| s.into_owned())
                .unwrap_or_default();
            if text == "Timeout" {
                Err(BackendError::Timeout(format!(
                    "manipulation #{id} ran past the action timeout"
                )))
            } else {
                Err(BackendError::Other(format!(
                    "the arm answered an error: {text}"
                )))
            }
        }
    }
}

impl Backend for ZenohBackend {
    fn name(&self) -> &str {
        "zenoh"
    }

    fn observe(&mut self) -> Result<Observation, BackendError> {
        let captured = self.capture()?;
        let deadline = Instant::now() + self.settings.frame_timeout;
        let mut st = self.shared.lock();
        let set = loop {
            // Before the cache: a frame that arrived just before the camera died is not an observation
            // the run may go on from.
            if self.saw_camera && !st.camera_alive {
                return Err(BackendError::LinkDown(format!(
                    "the camera node is gone (its liveliness token {} was dropped)",
                    self.keys.camera_alive()
                )));
            }
            if let Some(set) = &st.latest {
                if set.stamp_ns >= self.settled_ns
                    && set.received.elapsed() <= self.settings.stale
                    && captured.is_none_or(|from| set.seq >= from)
                {
                    break set.clone();
                }
            }
            let now = Instant::now();
            if now >= deadline {
                let ms = self.settings.frame_timeout.as_millis();
                return Err(BackendError::Timeout(match &st.latest {
                    None => format!("no complete frame set within {ms} ms"),
                    Some(l) if captured.is_some_and(|from| l.seq < from) => format!(
                        "the twin's capture (frame set seq {}) did not arrive within {ms} ms (newest seq {})",
                        captured.unwrap_or_default(),
                        l.seq
                    ),
                    Some(l) if l.stamp_ns < self.settled_ns => format!(
                        "no frame captured after the last manipulation settled within {ms} ms (newest frame seq {} is stamped {} ns, the arm settled at {} ns)",
                        l.seq, l.stamp_ns, self.settled_ns
                    ),
                    Some(l) => format!(
                        "camera stale: the newest frame set (seq {}) arrived {} ms ago, limit {} ms",
                        l.seq,
                        l.received.elapsed().as_millis(),
                        self.settings.stale.as_millis()
                    ),
                }));
            }
            st = self
                .shared
                .changed
                .wait_timeout(st, (deadline - now).min(Duration::from_millis(100)))
                .unwrap_or_else(|p| p.into_inner())
                .0;
        };
        drop(st);
        let ground_truth = self.truth_of(set.seq)?;
        Ok(Observation {
            rgb: (*set.rgb).clone(),
            depth: (*set.depth).clone(),
            camera: set.info.camera,
            workspace: set.info.workspace,
            stamp_s: set.stamp_ns as f64 * 1e-9,
            ground_truth,
        })
    }

    fn start(&mut self, m: &Manipulation) -> Result<(), BackendError> {
        if self.motion.is_some() {
            return Err(BackendError::Rejected(
                "a manipulation is already running".into(),
            ));
        }
        let id = self.next_id;
        self.next_id += 1;
        let request = ExecuteRequest {
            id,
            grasp: self.world_point(&m.grasp)?,
            release: self.world_point(&m.release)?,
            lift_m: m.lift_m,
            speed_mps: m.speed_mps,
        };
        let key = self.keys.execute();
        let replies = self
            .session
            .get(&key)
            .payload(protocol::encode(&request))
            .consolidation(ConsolidationMode::None)
            .timeout(self.settings.action_timeout)
            .wait()
            .map_err(|e| BackendError::LinkDown(format!("cannot send the request: {e}")))?;
        let first = match replies.recv_timeout(self.settings.accept_timeout) {
            Err(_) => {
                // An arm seen earlier in this session whose token is gone died: a dead link (the run
                // stops), not an arm that was never connected. The token's drop can arrive just after
                // the empty answer, so a seen arm gets the accept timeout for it.
                let seen = self.shared.lock().arm_seen;
                let waited = Instant::now();
                while seen && self.arm_alive() && waited.elapsed() < self.settings.accept_timeout {
                    std::thread::sleep(Duration::from_millis(5));
                }
                if seen && !self.arm_alive() {
                    return Err(BackendError::LinkDown(format!(
                        "no arm answers manipulation #{id} on {key} (zero replies); the arm node's liveliness token is gone"
                    )));
                }
                return Err(BackendError::Unavailable(format!(
                    "no arm answers on {key} (zero replies): no arm node is connected, or this peer may not command it"
                )));
            }
            Ok(None) => {
                let _ = self.send_estop("the arm did not accept in time");
                return Err(BackendError::Timeout(format!(
                    "the arm did not accept manipulation #{id} within {} ms; e-stop sent",
                    self.settings.accept_timeout.as_millis()
                )));
            }
            Ok(Some(reply)) => parse_reply(&reply, id)?,
        };
        match first {
            ExecuteStatus::Rejected(reason) => Err(BackendError::Rejected(reason)),
            status => {
                self.motion = Some(InFlight {
                    id,
                    replies,
                    last_word: Instant::now(),
                    progress: 0.0,
                });
                if status.is_final() {
                    // Handled by the next poll, as every other final status.
                    self.pending_final(status);
                }
                Ok(())
            }
        }
    }

    fn poll(&mut self) -> Result<Motion, BackendError> {
        if let Some(result) = self.take_pending() {
            return Ok(result);
        }
        let Some(m) = &mut self.motion else {
            return Ok(Motion::Idle);
        };
        let id = m.id;
        loop {
            match m.replies.try_recv() {
                Ok(Some(reply)) => {
                    m.last_word = Instant::now();
                    let status = match parse_reply(&reply, id) {
                        Ok(s) => s,
                        Err(e) => {
                            self.motion = None;
                            let _ = self.send_estop("the arm's reply was unusable");
                            return Err(e);
                        }
                    };
                    match status {
                        ExecuteStatus::Accepted => {}
                        ExecuteStatus::Progress(p) => m.progress = p,
                        status => return Ok(self.conclude(status)),
                    }
                }
                Ok(None) => break,
                Err(_) => {
                    self.motion = None;
                    let _ = self.send_estop("the arm's link is down");
                    let gone = if self.arm_alive() {
                        ""
                    } else {
                        "; the arm node's liveliness token is gone"
                    };
                    return Err(BackendError::LinkDown(format!(
                        "the arm's replies to manipulation #{id} ended without a result{gone}"
                    )));
                }
            }
        }
        let silent = m.last_word.elapsed();
        if silent > self.settings.progress_timeout {
            let progress = m.progress;
            self.motion = None;
            let _ = self.send_estop("the arm went silent");
            if !self.arm_alive() {
                return Err(BackendError::LinkDown(format!(
                    "the arm node is gone during manipulation #{id} (liveliness token dropped)"
                )));
            }
            return Err(BackendError::Timeout(format!(
                "no word from the arm for {} ms during manipulation #{id} (last progress {:.0} %, limit {} ms); e-stop sent",
                silent.as_millis(),
                progress * 100.0,
                self.settings.progress_timeout.as_millis()
            )));
        }
        Ok(Motion::Moving {
            progress: m.progress,
        })
    }

    fn stop(&mut self) -> Result<(), BackendError> {
        let sent = self.send_estop("stop requested");
        let Some(m) = self.motion.take() else {
            return sent;
        };
        let deadline = Instant::now() + self.settings.stop_timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match m.replies.recv_timeout(left) {
                Ok(Some(reply)) => match parse_reply(&reply, m.id) {
                    Ok(ExecuteStatus::Stopped { settled_ns })
                    | Ok(ExecuteStatus::Done { settled_ns })
                    | Ok(ExecuteStatus::Failed { settled_ns, .. }) => {
                        self.finish(settled_ns);
                        return Ok(());
                    }
                    Ok(_) => {}
                    Err(e) => return Err(e),
                },
                Ok(None) => {
                    return Err(BackendError::Timeout(format!(
                        "e-stop sent; the arm did not confirm within {} ms",
                        self.settings.stop_timeout.as_millis()
                    )))
                }
                Err(_) => {
                    return Err(BackendError::LinkDown(
                        "e-stop sent; the arm's link is down, so its stop is unconfirmed".into(),
                    ))
                }
            }
        }
    }

    fn episode_report(&mut self) -> BTreeMap<String, Value> {
        if !self.twin {
            return BTreeMap::new();
        }
        let Ok(twin_query::Asked {
            reply: Some(reply), ..
        }) = self.ask_twin(&self.keys.twin_report(), None)
        else {
            return BTreeMap::new();
        };
        reply
            .result()
            .ok()
            .and_then(|s| protocol::decode::<Report>(&sample_bytes(s), "report").ok())
            .map(|r| r.figures)
            .unwrap_or_default()
    }
}

impl ZenohBackend {
    /// Whether the peer is a twin (decided once, when the first frame set came; see [`Keys::twin_alive`]).
    pub fn is_twin(&self) -> bool {
        self.twin
    }

    /// A final status that came as the first reply; `poll` reports it next.
    fn pending_final(&mut self, status: ExecuteStatus) {
        self.pending = Some(status);
    }

    fn take_pending(&mut self) -> Option<Motion> {
        let status = self.pending.take()?;
        Some(self.conclude(status))
    }

    /// The motion's end, from a final status.
    fn conclude(&mut self, status: ExecuteStatus) -> Motion {
        match status {
            ExecuteStatus::Done { settled_ns } => {
                self.finish(settled_ns);
                Motion::Done
            }
            ExecuteStatus::Failed { reason, settled_ns } => {
                self.finish(settled_ns);
                Motion::Failed(reason)
            }
            ExecuteStatus::Stopped { settled_ns } => {
                self.finish(settled_ns);
                Motion::Failed("stopped by an e-stop".into())
            }
            ExecuteStatus::Rejected(reason) => {
                self.motion = None;
                Motion::Failed(reason)
            }
            ExecuteStatus::Accepted | ExecuteStatus::Progress(_) => {
                Motion::Moving { progress: 0.0 }
            }
        }
    }

    /// The arm's last published state.
    pub fn arm_state(&self) -> Option<ArmMode> {
        self.shared
            .lock()
            .arm_state
            .as_ref()
            .map(|s| s.mode.clone())
    }
}

impl Drop for ZenohBackend {
    fn drop(&mut self) {
        if self.motion.is_some() {
            let _ = self.send_estop("backend dropped while the arm moved");
        }
    }
}

/// Registers the `zenoh` backend.
pub fn register(r: &mut tuck_api::Registrar) -> Result<(), tuck_api::RegisterError> {
    r.backend(
        "zenoh",
        "the robot (RGB-D camera, arm) over zenoh, or tuck-twin (--connect ENDPOINT --robot ID; see hw_backend/PROTOCOL.md)",
        ZenohBackend::new,
    )
}
