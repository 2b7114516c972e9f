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

mod connect;
mod frames;
mod settings;

use frames::{header_of, sample_bytes, Shared};
use settings::warn_unauthenticated;
pub use settings::{ZenohSettings, SETTINGS};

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
