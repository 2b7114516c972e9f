//! The twin's arm: one execute request run in the simulator, replying as it goes (accepted, progress, the end),
//! paced to wall time and cut short by the e-stop.

use super::{rerender, Shared};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};
use tuck_api::{Backend, Manipulation, Motion, Target};
use tuck_hw::protocol::{self, ArmMode, ExecuteReply, ExecuteRequest, ExecuteStatus};
use zenoh::query::Query;
use zenoh::Wait;

/// Simulated seconds per `SimBackend::poll` (its slice), for pacing.
const SLICE_S: f64 = 0.25;

pub(crate) fn reply(query: &Query, id: u64, stamp_ns: u64, status: ExecuteStatus) {
    let _ = query
        .reply(
            query.key_expr().clone(),
            protocol::encode(&ExecuteReply {
                id,
                stamp_ns,
                status,
            }),
        )
        .wait();
}

/// Runs one request in the simulator, replying as it goes; returns the final status, for the caller to send.
pub(crate) fn execute(
    shared: &Shared,
    query: &Query,
    req: &ExecuteRequest,
    pace: f64,
    state: &dyn Fn(ArmMode),
) -> ExecuteStatus {
    let world = |p: [f64; 3]| Target::World {
        x: p[0],
        y: p[1],
        z: p[2],
    };
    let m = Manipulation {
        grasp: world(req.grasp),
        release: world(req.release),
        lift_m: req.lift_m,
        speed_mps: req.speed_mps,
    };
    {
        let mut w = shared.lock();
        shared.estop.store(false, Ordering::SeqCst);
        if let Err(e) = w.sim.start(&m) {
            return ExecuteStatus::Rejected(e.to_string());
        }
        w.moving = Some((req.id, 0.0));
    }
    reply(query, req.id, shared.now_ns(), ExecuteStatus::Accepted);
    state(ArmMode::Moving {
        id: req.id,
        progress: 0.0,
    });
    loop {
        let slice_started = Instant::now();
        let stopped = shared.estop.swap(false, Ordering::SeqCst);
        if stopped {
            // The arm halts and lets go at once; the quilt settling and the frame of it (simulated and
            // rendered below) are the world's, not the arm's, and must not delay what its peers see.
            state(ArmMode::Idle);
        }
        let (status, settled_ns) = {
            let mut w = shared.lock();
            let status = if stopped {
                let _ = w.sim.stop();
                None
            } else {
                match w.sim.poll() {
                    Ok(s) => Some(s),
                    Err(e) => Some(Motion::Failed(e.to_string())),
                }
            };
            let moving = matches!(status, Some(Motion::Moving { .. }));
            if let Some(Motion::Moving { progress }) = status {
                w.moving = Some((req.id, progress));
            } else {
                w.moving = None;
            }
            w.dirty = true;
            let settled = (!moving).then(|| shared.now_ns());
            if !moving {
                // The frame of the settled world, rendered here rather than on the camera's clock so that the
                // number of renders (which seeds the simulated sensor noise) does not depend on timing.
                rerender(&mut w);
            }
            (status, settled)
        };
        let now = shared.now_ns();
        match status {
            Some(Motion::Moving { progress }) => {
                reply(query, req.id, now, ExecuteStatus::Progress(progress));
                state(ArmMode::Moving {
                    id: req.id,
                    progress,
                });
            }
            end => {
                let settled_ns = settled_ns.unwrap_or(now);
                state(ArmMode::Idle);
                return match end {
                    None => ExecuteStatus::Stopped { settled_ns },
                    Some(Motion::Failed(reason)) => ExecuteStatus::Failed { reason, settled_ns },
                    _ => ExecuteStatus::Done { settled_ns },
                };
            }
        }
        // Pacing: a slice takes at least `pace × SLICE_S` of wall time; an e-stop cuts the wait short.
        let target = Duration::from_secs_f64(pace * SLICE_S);
        while slice_started.elapsed() < target && !shared.estop.load(Ordering::SeqCst) {
            std::thread::sleep(Duration::from_millis(5).min(target));
        }
    }
}
