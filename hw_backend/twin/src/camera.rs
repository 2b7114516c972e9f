//! The twin's camera: the current render published as a fresh frame set at the set rate, and at once when a
//! capture waits; silent while the arm moves.

use super::{rerender, Shared};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};
use tuck_hw::protocol::{self, Encoding, FrameHeader};
use zenoh::pubsub::Publisher;
use zenoh::Wait;

/// The camera: publishes the current render as a fresh frame set at `period`, and at once when a capture waits.
/// Silent while the arm moves.
pub(crate) fn stream(
    shared: &Shared,
    period: Duration,
    [rgb_pub, depth_pub, info_pub]: [Publisher<'_>; 3],
) {
    let mut next = Instant::now();
    while !shared.quit.load(Ordering::SeqCst) {
        let frame = {
            let mut w = shared.lock();
            w.publish_now = false;
            if w.moving.is_none() && w.dirty {
                rerender(&mut w);
            }
            if w.moving.is_some() {
                None
            } else {
                w.seq += 1;
                let seq = w.seq;
                let stamp_ns = shared.now_ns();
                w.render.as_mut().map(|r| {
                    r.first_seq.get_or_insert(seq);
                    let mut info = r.info.clone();
                    info.seq = seq;
                    info.stamp_ns = stamp_ns;
                    let header = |encoding| FrameHeader {
                        seq,
                        stamp_ns,
                        width: r.width,
                        height: r.height,
                        encoding,
                    };
                    (
                        r.rgb.clone(),
                        header(Encoding::Rgb8),
                        r.depth.clone(),
                        header(Encoding::DepthF32Le),
                        info,
                    )
                })
            }
        };
        if let Some((rgb, rgb_header, depth, depth_header, info)) = frame {
            let _ = info_pub.put(protocol::encode(&info)).wait();
            let _ = depth_pub
                .put(depth)
                .attachment(protocol::encode(&depth_header))
                .wait();
            let _ = rgb_pub
                .put(rgb)
                .attachment(protocol::encode(&rgb_header))
                .wait();
        }
        next += period;
        let mut w = shared.lock();
        loop {
            let now = Instant::now();
            if next <= now {
                next = now;
                break;
            }
            if w.publish_now || shared.quit.load(Ordering::SeqCst) {
                break;
            }
            w = shared
                .wake
                .wait_timeout(w, next - now)
                .unwrap_or_else(|p| p.into_inner())
                .0;
        }
    }
}
