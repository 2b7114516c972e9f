//! The paper's manipulation primitive on the cloth: grasp one particle, lift it to an altitude, carry it
//! horizontally to the release point, lower it, let go, and let the cloth settle.

use crate::arm::MAX_MOTION_S;
use crate::cloth::{Cloth, StepParams};
use crate::geometry::Shape;
use crate::math::*;

/// One pick-and-place, in world coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct PickPlace {
    pub particle: usize,
    /// Release point (x, y), metres.
    pub release: [f32; 2],
    /// Altitude of the gripper while carrying, metres above the mattress.
    pub lift_z: f32,
    /// Altitude at which the cloth is let go, metres.
    pub release_z: f32,
    /// Gripper speed for every leg of the motion, m/s.
    pub speed: f32,
    /// Longest settling after release, seconds.
    pub settle_s: f32,
    /// Settling ends early once the cloth's kinetic energy is below this (joules); `None`: settle the whole time.
    pub rest_energy: Option<f32>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    Lift,
    Carry,
    Lower,
    Settle,
    Done,
}

/// A pick-and-place under way; advance it with [`Motion::substep`].
pub struct Motion {
    pub plan: PickPlace,
    pub phase: Phase,
    target: V3,
    settled_s: f32,
    path_total: f32,
    path_done: f32,
    /// Simulated seconds since the start, and the most the motion may take (see [`Motion::start`]).
    elapsed_s: f32,
    limit_s: f32,
    cut_short: bool,
}

/// Settling always runs at least this long, so a cloth that is momentarily still at the release is not
/// mistaken for one at rest.
const MIN_SETTLE_S: f32 = 0.15;

impl Motion {
    /// Grasps the particle (it becomes kinematic) and starts lifting.
    pub fn start(cloth: &mut Cloth, plan: PickPlace) -> Motion {
        let start = cloth.pos[plan.particle];
        cloth.hold(plan.particle);
        let up = (plan.lift_z - start[2]).max(0.0);
        let across = norm([plan.release[0] - start[0], plan.release[1] - start[1], 0.0]);
        let down = (plan.lift_z.max(start[2]) - plan.release_z).max(0.0);
        let path_total = up + across + down;
        // Twice the planned time and some, never more than the hard cap: a request that slipped past the
        // arm's check (a NaN goal is never reached, a crawl never ends) still finishes. `min` of a NaN is
        // the cap.
        let limit_s = (2.0 * (path_total / plan.speed + plan.settle_s) + 5.0).min(MAX_MOTION_S);
        Motion {
            target: start,
            phase: Phase::Lift,
            settled_s: 0.0,
            path_total,
            path_done: 0.0,
            elapsed_s: 0.0,
            limit_s,
            cut_short: false,
            plan,
        }
    }

    /// Fraction of the whole motion done (settling counts as the last 10%).
    pub fn progress(&self) -> f32 {
        match self.phase {
            Phase::Done => 1.0,
            Phase::Settle => 0.9 + 0.1 * (self.settled_s / self.plan.settle_s.max(1e-6)).min(1.0),
            _ => {
                0.9 * if self.path_total > 0.0 {
                    self.path_done / self.path_total
                } else {
                    1.0
                }
            }
        }
    }

    /// Whether the motion was ended by its time limit rather than by settling.
    pub fn cut_short(&self) -> bool {
        self.cut_short
    }

    /// The most simulated time this motion may take, seconds.
    pub fn limit_s(&self) -> f32 {
        self.limit_s
    }

    /// Where the gripper is.
    pub fn gripper(&self) -> V3 {
        self.target
    }

    /// Lets go at once (a stop): the cloth falls where it is and settles.
    pub fn release_now(&mut self, cloth: &mut Cloth) {
        if matches!(self.phase, Phase::Lift | Phase::Carry | Phase::Lower) {
            cloth.free(self.plan.particle);
            self.phase = Phase::Settle;
        }
    }

    /// Moves the gripper and the cloth by one substep; `true` once settled.
    pub fn substep(&mut self, cloth: &mut Cloth, step: &StepParams, colliders: &[Shape]) -> bool {
        let dt = step.dt;
        let mut budget = self.plan.speed * dt;
        // Several legs may end within one substep; carry the leftover distance on.
        while budget > 0.0 && matches!(self.phase, Phase::Lift | Phase::Carry | Phase::Lower) {
            let (goal, next) = match self.phase {
                Phase::Lift => (
                    [
                        self.target[0],
                        self.target[1],
                        self.plan.lift_z.max(self.target[2]),
                    ],
                    Phase::Carry,
                ),
                Phase::Carry => (
                    [self.plan.release[0], self.plan.release[1], self.target[2]],
                    Phase::Lower,
                ),
                _ => (
                    [
                        self.target[0],
                        self.target[1],
                        self.plan.release_z.min(self.target[2]),
                    ],
                    Phase::Settle,
                ),
            };
            let to_goal = sub(goal, self.target);
            let dist = norm(to_goal);
            if dist <= budget {
                self.target = goal;
                budget -= dist;
                self.path_done += dist;
                self.phase = next;
                if next == Phase::Settle {
                    cloth.pos[self.plan.particle] = self.target;
                    cloth.free(self.plan.particle);
                }
            } else {
                self.target = add(self.target, scale(to_goal, budget / dist));
                self.path_done += budget;
                budget = 0.0;
            }
        }
        let held = matches!(self.phase, Phase::Lift | Phase::Carry | Phase::Lower)
            .then_some((self.plan.particle, self.target));
        cloth.substep(step, colliders, held);
        if self.phase == Phase::Settle {
            self.settled_s += dt;
            let at_rest = self
                .plan
                .rest_energy
                .is_some_and(|e| self.settled_s >= MIN_SETTLE_S && cloth.kinetic_energy() < e);
            if self.settled_s >= self.plan.settle_s || at_rest {
                self.phase = Phase::Done;
            }
        }
        self.elapsed_s += dt;
        if self.phase != Phase::Done && self.elapsed_s >= self.limit_s {
            // Out of time: let go where the gripper is and stop here.
            cloth.free(self.plan.particle);
            self.phase = Phase::Done;
            self.cut_short = true;
        }
        self.phase == Phase::Done
    }

    /// Runs the motion to the end; an error when its time limit ended it.
    pub fn run(
        mut self,
        cloth: &mut Cloth,
        step: &StepParams,
        colliders: &[Shape],
    ) -> Result<(), String> {
        while !self.substep(cloth, step, colliders) {}
        match self.cut_short {
            true => Err(self.cut_short_message()),
            false => Ok(()),
        }
    }

    /// What a motion ended by its time limit reports.
    pub fn cut_short_message(&self) -> String {
        format!(
            "the manipulation did not finish within {:.1} s of simulated time; the gripper let go where it was",
            self.limit_s
        )
    }
}

/// The particle a gripper closing at (x, y) takes: the top-most within `radius` horizontally (the gripper
/// comes from above), the nearest among those within a layer's thickness of the top. `None`: nothing there.
pub fn grasp_particle(cloth: &Cloth, point: [f32; 2], radius: f32) -> Option<usize> {
    let r2 = radius * radius;
    let near: Vec<(usize, f32)> = cloth
        .pos
        .iter()
        .enumerate()
        .filter_map(|(k, p)| {
            let d2 = (p[0] - point[0]).powi(2) + (p[1] - point[1]).powi(2);
            (d2 <= r2).then_some((k, d2))
        })
        .collect();
    let top = near
        .iter()
        .map(|&(k, _)| cloth.pos[k][2])
        .fold(f32::NEG_INFINITY, f32::max);
    let layer = cloth.params.thickness_m * 0.75;
    near.into_iter()
        .filter(|&(k, _)| cloth.pos[k][2] >= top - layer)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(k, _)| k)
}
