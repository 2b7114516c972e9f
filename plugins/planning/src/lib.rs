//! tuck-planning: the parts of the paper's spreading planner (section III.C) that do not depend on the
//! search method, so every planner plugin — GA, PSO, CEM, gradient, random, a third party's — optimises
//! the same objective under the same pruning and the same safety rule.
//!
//! - [`cover`] — the body parts to cover, from the keypoints, and the score a predicted grid gives them:
//!   the objective (eq. 5 against [`desired`] breaks ties, or is the objective alone with `objective: "mse"`).
//! - [`desired`] — the goal grid — the quilt flat over the body from below the neck to past the feet.
//! - [`pruning`] — grasps only inside the quilt's contour (the contour test below) and away from the face; releases drawn
//!   mostly in the least-covered quadrant (Fig. 6).
//! - [`rules`] — what every plan keeps: the pruning, the face keep-outs, the drag rule (`Execute`'s own).
//! - [`search`] — evaluating candidate plans through a forward model (eq. 5 under the rules), sampling.
//! - [`fixtures`] — analytic models and problems with known optima, for planners' tests.
//! - [`plan_spreading`] — `PlanSpreading` (perception outputs → problem → the named planner → a plan for
//!   `Execute`); [`quilt_grid`] — `QuiltGrid` (depth + quilt mask → the level grid).
//!
//! Grasps must satisfy F(g) ≤ 0, the paper's contour test: a cell the quilt occupies.

pub mod cover;
pub mod desired;
pub mod fixtures;
pub mod plan_spreading;
pub mod pruning;
pub mod quilt_grid;
pub mod rules;
pub mod search;

pub use plan_spreading::PlanSpreading;
pub use quilt_grid::QuiltGrid;
pub use search::{Evaluator, Scored};

/// The planner guide's example is compiled as a doctest, so it cannot rot.
#[cfg(doctest)]
#[doc = include_str!("../../../docs/guides/planner-plugin.md")]
pub struct PlannerGuideDoctests;

/// Registers `PlanSpreading` and `QuiltGrid`.
pub fn register(r: &mut tuck_api::Registrar) -> Result<(), tuck_api::RegisterError> {
    r.node::<PlanSpreading>()?;
    r.node::<QuiltGrid>()
}
