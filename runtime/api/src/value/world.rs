//! The world the robot acts in: the camera, the bed workspace and its grid, targets and manipulations.

use super::*;
use serde::{Deserialize, Serialize};

/// The paper's quilt state: `GRID_SIZE × GRID_SIZE` elevation levels 0..GRID_LEVELS, row 0 at the head end.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    pub levels: Vec<u8>,
}

/// A point a manipulation grasps or releases at, in one of the two frames a backend accepts.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Target {
    /// World frame, metres; the mattress top is z = 0.
    World { x: f64, y: f64, z: f64 },
    /// The paper's bed grid, in (fractional) cells: x = column, y = row.
    Grid { x: f64, y: f64 },
}

/// The paper's pick-and-place primitive: grasp, lift, move, lower, release.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manipulation {
    pub grasp: Target,
    pub release: Target,
    /// Altitude of the gripper above the mattress while moving, metres.
    pub lift_m: f64,
    /// Horizontal speed, metres per second.
    pub speed_mps: f64,
}

/// A sequence of manipulations, first one executed first.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    pub steps: Vec<Manipulation>,
}

impl Grid {
    /// An empty grid: no quilt anywhere.
    pub fn empty() -> Self {
        Grid {
            levels: vec![0; GRID_SIZE * GRID_SIZE],
        }
    }

    /// Level at (row, column); `None` outside the grid.
    pub fn get(&self, row: usize, col: usize) -> Option<u8> {
        (row < GRID_SIZE && col < GRID_SIZE).then(|| self.levels[row * GRID_SIZE + col])
    }

    /// Whether the grid has the right number of cells and every level is in range.
    pub fn is_well_formed(&self) -> bool {
        self.levels.len() == GRID_SIZE * GRID_SIZE && self.levels.iter().all(|&l| l < GRID_LEVELS)
    }
}

/// A pinhole camera: intrinsics in pixels and the camera-to-world pose (row-major 4×4, metres).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub world_from_camera: [[f64; 4]; 4],
}

/// The bed workspace the 64×64 grid covers: a square of `size` metres centred on (`center_x`, `center_y`) in the
/// world's x–y plane. Row 0 is the head end (+y), column 0 the −x side; cells are `size / GRID_SIZE` wide.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Workspace {
    pub center_x: f64,
    pub center_y: f64,
    pub size: f64,
}

impl Workspace {
    pub fn cell(&self) -> f64 {
        self.size / GRID_SIZE as f64
    }

    /// World (x, y) of a (fractional) grid position; integer positions are cell centres.
    pub fn grid_to_world(&self, col: f64, row: f64) -> (f64, f64) {
        let c = self.cell();
        (
            self.center_x - self.size / 2.0 + (col + 0.5) * c,
            self.center_y + self.size / 2.0 - (row + 0.5) * c,
        )
    }

    /// The (fractional) grid position of a world (x, y); the inverse of [`Workspace::grid_to_world`].
    pub fn world_to_grid(&self, x: f64, y: f64) -> (f64, f64) {
        let c = self.cell();
        (
            (x - self.center_x + self.size / 2.0) / c - 0.5,
            (self.center_y + self.size / 2.0 - y) / c - 0.5,
        )
    }
}
