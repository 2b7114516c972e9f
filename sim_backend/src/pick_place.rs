//! `tuck sim pick-place`: one action on a free square quilt on the ground, no body, with every physical
//! parameter on the command line — the check against other simulators.

use crate::arm::{self, Reach, Request};
use crate::cloth::{Cloth, ClothParams, StepParams};
use crate::manipulate::{Motion, PickPlace};
use std::time::Instant;

#[derive(Clone, Debug)]
pub struct Experiment {
    pub cloth: ClothParams,
    /// Grasped vertex (i, j).
    pub grasp: (usize, usize),
    /// Release point (x, y), metres.
    pub release: (f32, f32),
    pub lift_m: f32,
    pub speed_mps: f32,
    pub settle_s: f32,
}

pub struct Outcome {
    /// [n·n][3], row-major i·n + j, world metres.
    pub initial: Vec<[f32; 3]>,
    pub final_positions: Vec<[f32; 3]>,
    /// Wall time of the simulation alone.
    pub seconds: f64,
}

impl Experiment {
    /// Where the arm may release on the free quilt: the bed's workspace square centred on the quilt (or the
    /// quilt, if larger), plus the arm's margin.
    pub fn reach(&self) -> Reach {
        let half = (crate::world::WORKSPACE.size as f32).max(self.cloth.size_m) / 2.0;
        Reach {
            center: [0.0, 0.0],
            half_side: half + arm::REACH_MARGIN_M,
        }
    }

    /// The arm's check ([`arm::check`]), its message naming the command-line flag.
    pub fn check(&self) -> Result<(), String> {
        let n = self.cloth.n;
        if self.grasp.0 >= n || self.grasp.1 >= n {
            return Err(format!(
                "--grasp {},{} is outside the {n}×{n} grid",
                self.grasp.0, self.grasp.1
            ));
        }
        let request = Request {
            grasp: None,
            release: [self.release.0, self.release.1],
            lift_m: self.lift_m,
            speed_mps: self.speed_mps,
            settle_s: self.settle_s,
        };
        arm::check(&request, &self.reach()).map_err(|e| format!("--{e}"))
    }
}

/// Vertex (i, j) rests at x = −L/2 + j·h, y = −L/2 + i·h, z = 0.005 on the ground z = 0; the grasped vertex
/// goes straight up to the lift height, across to the release point, down to a third of the lift height
/// (every leg at the same speed), is let go, and the cloth settles for exactly `settle_s` seconds. The
/// request must pass the arm's check ([`Experiment::check`]).
pub fn run(e: &Experiment) -> Result<Outcome, String> {
    e.check()?;
    let half = e.cloth.size_m / 2.0;
    let mut cloth = Cloth::flat(e.cloth.clone(), [-half, -half, 0.005])?;
    let initial = cloth.pos.clone();
    let step = StepParams::default();
    let plan = PickPlace {
        particle: cloth.index(e.grasp.0, e.grasp.1),
        release: [e.release.0, e.release.1],
        lift_z: e.lift_m,
        release_z: e.lift_m / 3.0,
        speed: e.speed_mps,
        settle_s: e.settle_s,
        rest_energy: None,
    };
    let started = Instant::now();
    Motion::start(&mut cloth, plan).run(&mut cloth, &step, &[])?;
    Ok(Outcome {
        initial,
        final_positions: cloth.pos,
        seconds: started.elapsed().as_secs_f64(),
    })
}
