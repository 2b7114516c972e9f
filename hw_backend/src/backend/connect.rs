//! Connecting: the session, the subscribers that fill the shared state, the first frame set, and the
//! questions a twin answers.

use super::*;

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
    pub(super) fn wait_for_camera(&mut self) -> Result<(), BackendError> {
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
    pub(super) fn ask_for_twin_token(&self) -> Result<bool, BackendError> {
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
    pub(super) fn twin_timeout(&self) -> Duration {
        self.settings.frame_timeout.max(Duration::from_secs(10))
    }

    pub(super) fn send_estop(&self, reason: &str) -> Result<(), BackendError> {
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

    pub(super) fn arm_alive(&self) -> bool {
        self.shared.lock().arm_alive
    }

    /// Asks one of the twin's queryables, again while it is there (see `twin_query`).
    pub(super) fn ask_twin(
        &self,
        key: &str,
        payload: Option<&[u8]>,
    ) -> Result<twin_query::Asked, zenoh::Error> {
        twin_query::ask(&self.session, key, payload, self.twin_timeout(), &|| {
            self.shared.lock().twin_alive
        })
    }

    /// World coordinates of a target; grid targets use the workspace of the latest camera info.
    pub(super) fn world_point(&self, t: &Target) -> Result<[f64; 3], BackendError> {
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
    pub(super) fn capture(&mut self) -> Result<Option<u64>, BackendError> {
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

    pub(super) fn truth_of(&mut self, seq: u64) -> Result<BTreeMap<String, Value>, BackendError> {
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

    pub(super) fn finish(&mut self, settled_ns: u64) {
        self.motion = None;
        self.settled_ns = self.settled_ns.max(settled_ns);
    }
}
