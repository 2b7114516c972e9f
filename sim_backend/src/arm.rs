//! The simulated arm's limits and the one check every manipulation passes before the simulator runs it,
//! whichever door it came in by (`tuck sim pick-place`, the `sim` backend, the twin through the backend).
//! A request the check lets through ends within [`MAX_MOTION_S`] of simulated time (see `manipulate`), so no
//! request can keep the simulator busy for ever.

use tuck_api::Workspace;

/// Highest lift the arm reaches above the mattress, metres.
pub const MAX_LIFT_M: f32 = 0.6;
/// Slowest gripper speed accepted, m/s: the longest path in reach (up, across the reach's diagonal, down)
/// then takes under a minute.
pub const MIN_SPEED_MPS: f32 = 0.05;
/// Fastest gripper speed, m/s.
pub const MAX_SPEED_MPS: f32 = 1.5;
/// Longest settling after the release, seconds.
pub const MAX_SETTLE_S: f32 = 10.0;
/// The gripper reaches this far beyond the bed's workspace square on every side, metres (a quilt hanging
/// over the edge can still be grasped and pulled back).
pub const REACH_MARGIN_M: f32 = 0.1;
/// Hard cap on the simulated time of one manipulation, seconds, whatever its path and speed.
pub const MAX_MOTION_S: f32 = 120.0;

/// Where the gripper may grasp and release: an axis-aligned square on the bed, world metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reach {
    pub center: [f32; 2],
    /// Half the square's side.
    pub half_side: f32,
}

impl Reach {
    /// The bed's workspace square grown by [`REACH_MARGIN_M`].
    pub fn of_workspace(ws: &Workspace) -> Reach {
        Reach {
            center: [ws.center_x as f32, ws.center_y as f32],
            half_side: ws.size as f32 / 2.0 + REACH_MARGIN_M,
        }
    }

    pub fn contains(&self, p: [f32; 2]) -> bool {
        (p[0] - self.center[0]).abs() <= self.half_side
            && (p[1] - self.center[1]).abs() <= self.half_side
    }
}

/// One manipulation as the arm sees it: world points, lift, speed, settling.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Request {
    /// Where the gripper closes (x, y); `None` where the grasped particle is given directly.
    pub grasp: Option<[f32; 2]>,
    pub release: [f32; 2],
    pub lift_m: f32,
    pub speed_mps: f32,
    pub settle_s: f32,
}

/// Which part of a request is wrong; `tuck sim pick-place` names the flag after it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    Grasp,
    Release,
    Lift,
    Speed,
    Settle,
}

impl Field {
    pub fn name(self) -> &'static str {
        match self {
            Field::Grasp => "grasp",
            Field::Release => "release",
            Field::Lift => "lift",
            Field::Speed => "speed",
            Field::Settle => "settle",
        }
    }
}

/// A refused request: the field and why.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{} {reason}", .field.name())]
pub struct Refusal {
    pub field: Field,
    pub reason: String,
}

/// Checks a request against the arm's limits and its reach; the message says what is allowed.
pub fn check(r: &Request, reach: &Reach) -> Result<(), Refusal> {
    let refuse = |field, reason: String| Err(Refusal { field, reason });
    let points = r
        .grasp
        .map(|g| (Field::Grasp, g))
        .into_iter()
        .chain([(Field::Release, r.release)]);
    for (field, p) in points {
        if !p.iter().all(|c| c.is_finite()) {
            return refuse(field, format!("({}, {}) is not a finite point", p[0], p[1]));
        }
        if !reach.contains(p) {
            return refuse(
                field,
                format!(
                    "({:.3}, {:.3}) m is out of the arm's reach: x and y within {:.3} m of ({:.3}, {:.3}) (the bed plus {REACH_MARGIN_M} m)",
                    p[0], p[1], reach.half_side, reach.center[0], reach.center[1]
                ),
            );
        }
    }
    if !(r.lift_m.is_finite() && r.lift_m > 0.0 && r.lift_m <= MAX_LIFT_M) {
        return refuse(
            Field::Lift,
            format!("{} m is outside the arm's (0, {MAX_LIFT_M}] m", r.lift_m),
        );
    }
    if !(r.speed_mps.is_finite() && (MIN_SPEED_MPS..=MAX_SPEED_MPS).contains(&r.speed_mps)) {
        return refuse(
            Field::Speed,
            format!(
                "{} m/s is outside the arm's [{MIN_SPEED_MPS}, {MAX_SPEED_MPS}] m/s",
                r.speed_mps
            ),
        );
    }
    if !(r.settle_s.is_finite() && (0.0..=MAX_SETTLE_S).contains(&r.settle_s)) {
        return refuse(
            Field::Settle,
            format!("{} s is outside [0, {MAX_SETTLE_S}] s", r.settle_s),
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ok() -> Request {
        Request {
            grasp: Some([0.1, -0.2]),
            release: [0.0, 0.0],
            lift_m: 0.15,
            speed_mps: 0.3,
            settle_s: 2.0,
        }
    }

    fn field_refused(r: Request) -> Option<Field> {
        check(&r, &Reach::of_workspace(&crate::world::WORKSPACE))
            .err()
            .map(|e| e.field)
    }

    #[test]
    fn a_usual_request_passes() {
        assert_eq!(field_refused(ok()), None);
        // The corners of the reach are in it.
        let edge = 0.45 + REACH_MARGIN_M;
        assert_eq!(
            field_refused(Request {
                release: [edge, -edge],
                ..ok()
            }),
            None
        );
    }

    #[test]
    fn non_finite_and_far_off_values_are_refused_by_field() {
        let cases = [
            (
                Request {
                    release: [f32::NAN, f32::NAN],
                    ..ok()
                },
                Field::Release,
            ),
            (
                Request {
                    release: [f32::INFINITY, 0.0],
                    ..ok()
                },
                Field::Release,
            ),
            (
                Request {
                    release: [1000.0, 1000.0],
                    ..ok()
                },
                Field::Release,
            ),
            (
                Request {
                    grasp: Some([0.0, 0.56]),
                    ..ok()
                },
                Field::Grasp,
            ),
            (
                Request {
                    lift_m: 1e9,
                    ..ok()
                },
                Field::Lift,
            ),
            (
                Request {
                    lift_m: 0.0,
                    ..ok()
                },
                Field::Lift,
            ),
            (
                Request {
                    speed_mps: 1e-9,
                    ..ok()
                },
                Field::Speed,
            ),
            (
                Request {
                    speed_mps: f32::NAN,
                    ..ok()
                },
                Field::Speed,
            ),
            (
                Request {
                    settle_s: 1e9,
                    ..ok()
                },
                Field::Settle,
            ),
            (
                Request {
                    settle_s: -1.0,
                    ..ok()
                },
                Field::Settle,
            ),
        ];
        for (request, field) in cases {
            assert_eq!(field_refused(request), Some(field), "{request:?}");
        }
    }

    #[test]
    fn the_message_names_the_field_and_the_limit() {
        let e = check(
            &Request {
                speed_mps: 1e-9,
                ..ok()
            },
            &Reach::of_workspace(&crate::world::WORKSPACE),
        )
        .unwrap_err();
        let text = e.to_string();
        assert!(text.starts_with("speed "), "{text}");
        assert!(text.contains("[0.05, 1.5] m/s"), "{text}");
    }
}
