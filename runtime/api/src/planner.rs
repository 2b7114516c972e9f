//! Spreading planners (the paper's section III.C): given the quilt's grid, the desired grid and a forward
//! model, find the pick-and-place actions whose predicted result is closest to the desired grid. Planners are
//! plugins; the `PlanSpreading` node picks one by name.

use crate::error::ModelError;
use crate::model::{ForwardModel, GridAction, LevelMap};
use crate::value::{Grid, Value};
use std::collections::BTreeMap;

/// What a planner is asked to solve. Everything a planner needs to respect the pruning and the safety rule
/// is here, so a third-party planner cannot forget it: evaluate candidates through [`SpreadingProblem`]'s
/// rules (the `tuck-planning` crate implements them) and only propose grasps where `grasp_allowed`.
#[derive(Clone, Debug, PartialEq)]
pub struct SpreadingProblem {
    /// The quilt now.
    pub state: Grid,
    /// The goal: `GRID_SIZE²` levels, row-major.
    pub desired: LevelMap,
    /// Actions per plan (1..=3 in the paper; chained through the model).
    pub steps: usize,
    /// Cells (row-major) where a grasp may be proposed: inside the quilt's contour (F(g) ≤ 0) and away from
    /// the face.
    pub grasp_allowed: Vec<bool>,
    /// Sampling weight of each cell as a release point (zero where a release is forbidden); higher in the
    /// least-covered quadrant of the desired region.
    pub release_weight: Vec<f32>,
    /// Cells of the face region: a plan whose predicted quilt rises above `face_max_level` on any of them
    /// covers the face and is rejected.
    pub face_cells: Vec<usize>,
    pub face_max_level: f32,
    /// Where the whole quilt lies, grid coordinates (x = column, y = row), including any part off the
    /// grid; empty: the state's occupied cells stand for it. The model-free face rule drags these.
    pub quilt_points: Vec<[f32; 2]>,
    /// The face keypoints the safety envelope keeps clear, grid coordinates, and `Execute`'s rules in
    /// cells: no grasp nearer them than `grasp_keep_out`, no release nearer than `release_keep_out`, and
    /// the quilt dragged by the plan (each part moved by any share of each pull so far) no nearer than
    /// `drag_keep_out`. A plan that keeps them is a plan the envelope executes, every step of it.
    pub face_points: Vec<[f32; 2]>,
    pub grasp_keep_out: f32,
    pub release_keep_out: f32,
    pub drag_keep_out: f32,
    /// The body parts the quilt should cover, seen from above (from the keypoints): when not empty the
    /// objective is the score they would give — each part's covered share of its cells, full marks from
    /// 90% — with the squared difference to `desired` only breaking ties; empty: `desired` alone (the
    /// paper's eq. 5).
    pub cover: Vec<CoverPart>,
    /// Seed for the planner's random numbers (reproducible plans).
    pub seed: u64,
    /// Planner-specific settings from the tree (`population`, `iterations`, …).
    pub options: BTreeMap<String, Value>,
}

/// One body part the quilt should cover: its grid cells (row-major) and its share of the score.
#[derive(Clone, Debug, PartialEq)]
pub struct CoverPart {
    pub name: String,
    /// Share of the score, the parts' weights summing to 1.
    pub weight: f32,
    pub cells: Vec<usize>,
    /// The level the quilt has on each cell once it covers it (the body's surface plus the cloth), in
    /// the order of `cells`: a prediction counts the cell covered in proportion, up to 1 — a blurred
    /// prediction a few levels high over an arm does not count as covering it.
    pub levels: Vec<f32>,
}

impl SpreadingProblem {
    /// A numeric option, or `default` when the tree did not set it.
    pub fn option_f64(&self, name: &str, default: f64) -> f64 {
        match self.options.get(name) {
            Some(Value::Float(x)) => *x,
            Some(Value::Int(i)) => *i as f64,
            _ => default,
        }
    }

    /// A count option, at least 1.
    pub fn option_usize(&self, name: &str, default: usize) -> usize {
        (self.option_f64(name, default as f64).round().max(1.0)) as usize
    }
}

/// A planner's answer.
#[derive(Clone, Debug, PartialEq)]
pub struct SpreadingPlan {
    /// `steps` actions in grid cells, first executed first.
    pub actions: Vec<GridAction>,
    /// The forward model's prediction after the last action.
    pub predicted: LevelMap,
    /// Objective of the plan (lower is better).
    pub loss: f32,
    /// Forward-model predictions spent.
    pub evaluations: usize,
}

/// A spreading planner.
pub trait Planner: Send {
    fn name(&self) -> &str;
    /// The best plan found for `problem` with `model`. A planner that finds no safe plan says so with
    /// `ModelError::Input`.
    fn plan(
        &mut self,
        problem: &SpreadingProblem,
        model: &mut dyn ForwardModel,
    ) -> Result<SpreadingPlan, ModelError>;
}
