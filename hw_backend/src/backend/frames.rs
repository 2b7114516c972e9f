//! Frames as they arrive: the parts of one capture assembled into a frame set, and the state the
//! subscriber callbacks share with the backend.

use super::*;

/// One capture: RGB, depth and calibration with the same `seq`.
#[derive(Clone, Debug)]
pub(super) struct FrameSet {
    pub(super) seq: u64,
    pub(super) stamp_ns: u64,
    pub(super) rgb: Arc<RgbImage>,
    pub(super) depth: Arc<DepthImage>,
    pub(super) info: CameraInfo,
    pub(super) received: Instant,
}

#[derive(Default)]
pub(super) struct Incoming {
    pub(super) rgb: Option<(FrameHeader, Arc<RgbImage>)>,
    pub(super) depth: Option<(FrameHeader, Arc<DepthImage>)>,
    pub(super) info: Option<CameraInfo>,
    pub(super) latest: Option<FrameSet>,
    pub(super) camera_alive: bool,
    /// A twin's token (see [`Keys::twin_alive`]) is present.
    pub(super) twin_alive: bool,
    pub(super) arm_alive: bool,
    /// The arm's liveliness token was seen at least once this session.
    pub(super) arm_seen: bool,
    pub(super) arm_state: Option<ArmState>,
    /// The last malformed message, for error messages.
    pub(super) garbage: Option<String>,
}

impl Incoming {
    /// Completes a frame set when all three parts of one `seq` are in.
    pub(super) fn assemble(&mut self) -> bool {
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
pub(super) struct Shared {
    pub(super) state: Mutex<Incoming>,
    pub(super) changed: Condvar,
}

impl Shared {
    pub(super) fn lock(&self) -> MutexGuard<'_, Incoming> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
    pub(super) fn update(&self, f: impl FnOnce(&mut Incoming)) {
        f(&mut self.lock());
        self.changed.notify_all();
    }
}

pub(super) fn sample_bytes(sample: &Sample) -> Vec<u8> {
    sample.payload().to_bytes().into_owned()
}

pub(super) fn header_of(sample: &Sample, expect: Encoding) -> Result<FrameHeader, String> {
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
