//! The wire protocol between tuck and a robot's zenoh nodes (camera, arm). `PROTOCOL.md` beside this crate is
//! the driver author's description; this module is its one implementation, used by both sides (the backend and
//! `tuck-twin`).
//!
//! Every message is `postcard(u16 version) ++ postcard(body)`: the version is read first, so a peer speaking
//! another version is told so by number instead of failing on a garbled body.

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use tuck_api::{Camera, Value, Workspace};

/// The protocol version this crate speaks. A change to any message's layout bumps it.
pub const VERSION: u16 = 1;

/// The key expressions of one robot, all under `tuck/<robot>/`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Keys {
    pub robot: String,
}

impl Keys {
    /// `robot` must be one non-empty key-expression chunk: no `/`, `*`, `$`, `?`, `#` or whitespace.
    pub fn new(robot: &str) -> Result<Keys, String> {
        let bad = |c: char| "/*$?#".contains(c) || c.is_whitespace();
        if robot.is_empty() || robot.chars().any(bad) {
            return Err(format!(
                "robot id `{robot}` must be one key chunk (no `/`, `*`, `$`, `?`, `#`, spaces)"
            ));
        }
        Ok(Keys {
            robot: robot.to_string(),
        })
    }
    fn key(&self, rest: &str) -> String {
        format!("tuck/{}/{rest}", self.robot)
    }
    /// Published: RGB8 pixels, attachment [`FrameHeader`].
    pub fn rgb(&self) -> String {
        self.key("camera/rgb")
    }
    /// Published: depth in metres as little-endian f32, attachment [`FrameHeader`].
    pub fn depth(&self) -> String {
        self.key("camera/depth")
    }
    /// Published: [`CameraInfo`], one per frame set (same `seq` as its RGB and depth).
    pub fn info(&self) -> String {
        self.key("camera/info")
    }
    /// Queryable: [`ExecuteRequest`] in, a stream of [`ExecuteReply`] out.
    pub fn execute(&self) -> String {
        self.key("arm/execute")
    }
    /// Published: [`ArmState`].
    pub fn arm_state(&self) -> String {
        self.key("arm/state")
    }
    /// Put by anyone allowed to command the arm: [`EStop`]; every arm node stops at once.
    pub fn estop(&self) -> String {
        self.key("estop")
    }
    /// Liveliness token of the camera node.
    pub fn camera_alive(&self) -> String {
        self.key("camera/alive")
    }
    /// Liveliness token of the arm node.
    pub fn arm_alive(&self) -> String {
        self.key("arm/alive")
    }
    /// Twin only, liveliness token: declared before the twin's queryables and camera, so a peer that sees
    /// frames knows whether ground truth and captures will be answered.
    pub fn twin_alive(&self) -> String {
        self.key("twin/alive")
    }
    /// Twin only, queryable: [`TruthRequest`] in, [`Truth`] out (the simulator's ground truth of a frame).
    pub fn twin_truth(&self) -> String {
        self.key("twin/truth")
    }
    /// Twin only, queryable: empty in, [`Report`] out (the simulator's episode figures: score, coverage, …).
    pub fn twin_report(&self) -> String {
        self.key("twin/report")
    }
    /// Twin only, queryable: empty in, [`Capture`] out (a fresh capture of the world, for one observation).
    pub fn twin_capture(&self) -> String {
        self.key("twin/capture")
    }
}

/// How a frame's payload is laid out.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Encoding {
    /// 3 bytes per pixel, R G B, row-major, origin top-left.
    Rgb8,
    /// 4 bytes per pixel, IEEE-754 f32 little-endian, metres along the camera axis; ≤ 0 or non-finite = no reading.
    DepthF32Le,
}

impl Encoding {
    pub fn bytes_per_pixel(self) -> usize {
        match self {
            Encoding::Rgb8 => 3,
            Encoding::DepthF32Le => 4,
        }
    }
}

/// The attachment of every RGB and depth sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct FrameHeader {
    /// Frame-set number: the RGB, depth and info of one capture share it; it grows by one per capture.
    pub seq: u64,
    /// Capture time on the robot's clock, nanoseconds (any epoch, monotonic). Compared only with other robot
    /// stamps (an arm's `settled_ns`), never with the host's clock.
    pub stamp_ns: u64,
    pub width: u32,
    pub height: u32,
    pub encoding: Encoding,
}

impl FrameHeader {
    /// The payload size this header promises.
    pub fn payload_len(&self) -> usize {
        self.width as usize * self.height as usize * self.encoding.bytes_per_pixel()
    }
}

/// Calibration of the camera and of the bed, published with every frame set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraInfo {
    pub seq: u64,
    pub stamp_ns: u64,
    /// Intrinsics (pixels) and the camera-to-world pose (world: metres, mattress top z = 0).
    pub camera: Camera,
    /// The bed workspace the 64×64 grid covers.
    pub workspace: Workspace,
}

/// One manipulation, in world coordinates (metres): grasp, lift to `lift_m`, move at `speed_mps`, lower, release.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExecuteRequest {
    /// Chosen by the caller, echoed in every reply and in [`ArmState`].
    pub id: u64,
    pub grasp: [f64; 3],
    pub release: [f64; 3],
    pub lift_m: f64,
    pub speed_mps: f64,
}

/// What an arm says about a request; the first reply is `Accepted` or `Rejected`, the last one is final.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ExecuteStatus {
    /// The arm took the request and is moving (sent at once, before any motion).
    Accepted,
    /// 0..1, sent at least every `progress period` while moving (the backend's watchdog expects one).
    Progress(f32),
    /// Final: the manipulation finished; camera frames stamped at or after `settled_ns` show its result.
    Done { settled_ns: u64 },
    /// Final: the manipulation ended without doing its job (e.g. nothing to grasp); the arm is at rest.
    Failed { reason: String, settled_ns: u64 },
    /// Final: stopped by an e-stop; the gripper has released and the arm is at rest.
    Stopped { settled_ns: u64 },
    /// Final (and first): the request is invalid or the arm is busy; nothing moved.
    Rejected(String),
}

impl ExecuteStatus {
    pub fn is_final(&self) -> bool {
        !matches!(self, ExecuteStatus::Accepted | ExecuteStatus::Progress(_))
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExecuteReply {
    pub id: u64,
    pub stamp_ns: u64,
    pub status: ExecuteStatus,
}

/// The arm's state, published when it changes and at least twice a second.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArmState {
    pub stamp_ns: u64,
    pub mode: ArmMode,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ArmMode {
    Idle,
    Moving { id: u64, progress: f32 },
}

/// Stop now: every arm node halts its motion, releases the gripper and replies `Stopped` to the running request.
/// Not latching: the next request is served as usual.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EStop {
    pub reason: String,
}

/// Twin only: the ground truth of the frame set `seq`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TruthRequest {
    pub seq: u64,
}

/// Twin only: `None` when the frame set is no longer the one the twin's truth describes (the world moved since).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Truth {
    pub seq: u64,
    pub truth: Option<BTreeMap<String, Value>>,
}

/// Twin only: the answer to a capture request. The twin's simulator draws fresh sensor noise for every frame it
/// renders, as the in-process simulator does for every observation; the frame sets with `seq ≥ from_seq` show
/// this capture, so an observation over the twin sees the frame the same observation in process would.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Capture {
    pub from_seq: u64,
}

/// Twin only: the simulator's episode figures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Report {
    pub figures: BTreeMap<String, Value>,
}

/// A message could not be decoded.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DecodeError {
    #[error("protocol version {got}, this side speaks {VERSION}")]
    Version { got: u16 },
    #[error("malformed {what}: {reason}")]
    Malformed { what: &'static str, reason: String },
}

/// `postcard(VERSION) ++ postcard(message)`.
pub fn encode<T: Serialize>(message: &T) -> Vec<u8> {
    let mut out = postcard::to_stdvec(&VERSION).expect("a u16 always serialises");
    out.extend(postcard::to_stdvec(message).expect("protocol messages always serialise"));
    out
}

/// The inverse of [`encode`]; `what` names the message in errors.
pub fn decode<T: DeserializeOwned>(bytes: &[u8], what: &'static str) -> Result<T, DecodeError> {
    let malformed = |e: postcard::Error| DecodeError::Malformed {
        what,
        reason: e.to_string(),
    };
    let (version, rest): (u16, &[u8]) = postcard::take_from_bytes(bytes).map_err(malformed)?;
    if version != VERSION {
        return Err(DecodeError::Version { got: version });
    }
    let (message, rest) = postcard::take_from_bytes(rest).map_err(malformed)?;
    if !rest.is_empty() {
        return Err(DecodeError::Malformed {
            what,
            reason: format!("{} trailing bytes", rest.len()),
        });
    }
    Ok(message)
}

/// Depth metres as the `DepthF32Le` payload.
pub fn depth_to_bytes(depth: &[f32]) -> Vec<u8> {
    depth.iter().flat_map(|d| d.to_le_bytes()).collect()
}

/// A `DepthF32Le` payload as metres; `None` when its length is not a multiple of 4.
pub fn depth_from_bytes(bytes: &[u8]) -> Option<Vec<f32>> {
    bytes.len().is_multiple_of(4).then(|| {
        bytes
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_round_trip_and_carry_their_version() {
        let header = FrameHeader {
            seq: 7,
            stamp_ns: 123_456_789,
            width: 640,
            height: 480,
            encoding: Encoding::DepthF32Le,
        };
        let bytes = encode(&header);
        assert_eq!(&bytes[..1], &[VERSION as u8], "varint version first");
        assert_eq!(decode::<FrameHeader>(&bytes, "header"), Ok(header));
        assert_eq!(header.payload_len(), 640 * 480 * 4);
        let reply = ExecuteReply {
            id: 3,
            stamp_ns: 9,
            status: ExecuteStatus::Failed {
                reason: "no quilt".into(),
                settled_ns: 8,
            },
        };
        assert_eq!(decode(&encode(&reply), "reply"), Ok(reply));
        let report = Report {
            figures: BTreeMap::from([
                ("score".to_string(), Value::Float(51.4)),
                (
                    "coverage".to_string(),
                    Value::Map(BTreeMap::from([("head".to_string(), Value::Float(0.0))])),
                ),
            ]),
        };
        assert_eq!(decode(&encode(&report), "report"), Ok(report));
        let capture = Capture { from_seq: 12 };
        assert_eq!(decode(&encode(&capture), "capture"), Ok(capture));
    }

    #[test]
    fn another_version_or_garbage_is_refused_by_name() {
        let mut bytes = encode(&EStop { reason: "x".into() });
        bytes[0] = 2;
        assert_eq!(
            decode::<EStop>(&bytes, "e-stop"),
            Err(DecodeError::Version { got: 2 })
        );
        let mut bytes = encode(&EStop { reason: "x".into() });
        bytes.push(0);
        let e = decode::<EStop>(&bytes, "e-stop").unwrap_err();
        assert!(e.to_string().contains("trailing"), "{e}");
        assert!(decode::<ExecuteRequest>(&[1, 0xff], "request").is_err());
    }

    #[test]
    fn depth_bytes_round_trip_and_robot_ids_are_one_chunk() {
        let d = [0.5f32, f32::NAN, 1.25];
        let back = depth_from_bytes(&depth_to_bytes(&d)).unwrap();
        assert_eq!(back[0], 0.5);
        assert!(back[1].is_nan());
        assert_eq!(depth_from_bytes(&[0, 0, 0]), None);
        assert_eq!(Keys::new("bed1").unwrap().rgb(), "tuck/bed1/camera/rgb");
        assert!(Keys::new("a/b").is_err() && Keys::new("*").is_err() && Keys::new("").is_err());
    }
}
