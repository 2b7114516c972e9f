//! The rules every plan keeps, whatever the search: grasps under the pruning and away from the face,
//! releases away from it, the model-free drag rule (`Execute`'s own, in cells), a prediction that leaves the
//! face clear. Planners check candidates with them before a model is asked; `PlanSpreading` checks the
//! answer again.

use crate::search::MAX_CELL;
use tuck_api::{GridAction, SpreadingPlan, SpreadingProblem, GRID_SIZE};

/// Whether a predicted grid puts quilt on the face.
pub fn covers_face(predicted: &[f32], problem: &SpreadingProblem) -> bool {
    problem.face_cells.iter().any(|&k| {
        predicted
            .get(k)
            .is_some_and(|&l| l > problem.face_max_level)
    })
}

/// Cell index of a continuous grid point, clamped to the grid.
pub fn cell_of(x: f32, y: f32) -> usize {
    let c = x.round().clamp(0.0, MAX_CELL) as usize;
    let r = y.round().clamp(0.0, MAX_CELL) as usize;
    r * GRID_SIZE + c
}

/// Every coordinate clamped to 0..=63 (the paper's bounds); NaN becomes 0.
pub fn clamp_action(a: GridAction) -> GridAction {
    a.map(|v| {
        if v.is_nan() {
            0.0
        } else {
            v.clamp(0.0, MAX_CELL)
        }
    })
}

/// A keep-out in metres as grid cells, a hair wider (0.01 cell) against rounding between the two, so a
/// plan at the planner's limit is inside the envelope's.
pub fn keep_out_cells(metres: f64, workspace: &tuck_api::Workspace) -> f32 {
    (metres / workspace.cell()) as f32 + 0.01
}

fn face_distance(problem: &SpreadingProblem, x: f32, y: f32) -> f32 {
    problem
        .face_points
        .iter()
        .map(|f| (f[0] - x).hypot(f[1] - y))
        .fold(f32::INFINITY, f32::min)
}

/// Whether every grasp and release of a plan is allowed: grasps under the pruning and `grasp_keep_out`
/// from the face, releases where they may be sampled and `release_keep_out` from it. Later steps' grasps
/// are checked against the current quilt's contour too (the model's intermediate states are not decoded),
/// which only errs on the safe side.
pub fn grasps_allowed(plan: &[GridAction], problem: &SpreadingProblem) -> bool {
    plan.iter().all(|a| {
        a.iter().all(|v| v.is_finite())
            && problem
                .grasp_allowed
                .get(cell_of(a[0], a[1]))
                .copied()
                .unwrap_or(false)
            && problem
                .release_weight
                .get(cell_of(a[2], a[3]))
                .is_some_and(|&w| w > 0.0)
            && face_distance(problem, a[0], a[1]) >= problem.grasp_keep_out
            && face_distance(problem, a[2], a[3]) >= problem.release_keep_out
    })
}

/// The geometric face rule, independent of any model and the same as `Execute`'s (one function,
/// `tuck_scene::safety::Sweep`, in grid cells): the quilt as it lies, each part moved by any share of
/// each pull so far, stays `drag_keep_out` from the face points all the way. A dragged quilt's parts move
/// by at most about the grasp's displacement, so a plan that passes cannot pull cloth over the face
/// however wrong the model's prediction is. (Measured before a rule like it: GA and PSO plans whose
/// prediction kept the face clear covered it in 3 of 20 executions.)
pub fn drag_keeps_face_clear(plan: &[GridAction], problem: &SpreadingProblem) -> bool {
    if problem.face_points.is_empty() {
        return true;
    }
    let wide = |p: &[f32; 2]| [f64::from(p[0]), f64::from(p[1])];
    let quilt: Vec<[f64; 2]> = if problem.quilt_points.is_empty() {
        (0..GRID_SIZE * GRID_SIZE)
            .filter(|&k| problem.state.levels[k] > 0)
            .map(|k| [(k % GRID_SIZE) as f64, (k / GRID_SIZE) as f64])
            .collect()
    } else {
        problem.quilt_points.iter().map(wide).collect()
    };
    let face: Vec<[f64; 2]> = problem.face_points.iter().map(wide).collect();
    let pulls: Vec<[f64; 2]> = plan
        .iter()
        .map(|a| [f64::from(a[2] - a[0]), f64::from(a[3] - a[1])])
        .collect();
    tuck_scene::sweep::Sweep::new(&pulls).clears(&quilt, &face, f64::from(problem.drag_keep_out))
}

/// Whether a planner's answer keeps every rule: the problem's length, grasps under the pruning, releases
/// allowed, the drag rule, and a prediction of the right size that keeps the face clear.
pub fn check_plan(plan: &SpreadingPlan, problem: &SpreadingProblem) -> Result<(), String> {
    if plan.actions.len() != problem.steps {
        return Err(format!(
            "{} actions for a {}-step problem",
            plan.actions.len(),
            problem.steps
        ));
    }
    if plan.actions.iter().any(|a| {
        a.iter()
            .any(|v| !v.is_finite() || *v < 0.0 || *v > MAX_CELL)
    }) {
        return Err("an action leaves the grid".into());
    }
    if !grasps_allowed(&plan.actions, problem) {
        return Err(
            "a grasp off the quilt or near the face, or a release near the face or forbidden"
                .into(),
        );
    }
    if !drag_keeps_face_clear(&plan.actions, problem) {
        return Err("it would drag the quilt onto the face".into());
    }
    if plan.predicted.len() != GRID_SIZE * GRID_SIZE {
        return Err(format!("a prediction of {} cells", plan.predicted.len()));
    }
    if covers_face(&plan.predicted, problem) {
        return Err("its predicted quilt covers the face".into());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::search::{block_problem, BlockMover, Evaluator};
    use rand::SeedableRng;

    #[test]
    fn a_pull_that_would_drag_the_quilt_onto_the_face_is_refused_whatever_the_model_says() {
        // The quilt is a block at (20, 40) (rows 37..43); the face at (20, 20), kept 3 cells clear. A pull
        // of 15 rows toward the head brings the block's top row to 22: refused.
        let mut problem = block_problem([20, 40], [20, 30], 1, 1);
        problem.face_points = vec![[20.0, 20.0]];
        problem.drag_keep_out = 3.0;
        let clear =
            |plan: &[GridAction], problem: &SpreadingProblem| drag_keeps_face_clear(plan, problem);
        assert!(!clear(&[[20.0, 40.0, 20.0, 25.0]], &problem));
        assert!(clear(&[[20.0, 40.0, 20.0, 32.0]], &problem));
        // A pull that carries the block clear past the face (rows 37..43 → 2..8) sweeps over it.
        assert!(!clear(&[[20.0, 40.0, 20.0, 5.0]], &problem));
        // The evaluator applies it: the unsafe pull scores infinite, the safe one does not.
        let mut model = BlockMover { radius: 3 };
        let mut ev = Evaluator::new(&problem, &mut model).unwrap();
        let l = ev
            .losses(&[
                vec![[20.0, 40.0, 20.0, 25.0]],
                vec![[20.0, 40.0, 20.0, 32.0]],
            ])
            .unwrap();
        assert_eq!(l[0], f32::INFINITY);
        assert!(l[1].is_finite());
        // Two steps that each look harmless add up.
        problem.steps = 2;
        assert!(!clear(
            &[[20.0, 40.0, 20.0, 33.0], [20.0, 33.0, 20.0, 25.0]],
            &problem
        ));
        // Away and back: the sum is 5 rows up, but a row the first pull left in place is pulled 15 up.
        assert!(clear(&[[20.0, 40.0, 20.0, 35.0]], &problem));
        assert!(!clear(
            &[[20.0, 40.0, 20.0, 50.0], [20.0, 50.0, 20.0, 35.0]],
            &problem
        ));
    }
    /// Property: the planner's rules are `Execute`'s, in cells. Over random faces, quilts and plans of one
    /// to three steps on a bed, every plan the planner's checks pass, the envelope (metres, its own
    /// keep-outs no wider) executes to the last step — and the drag rule refuses some plans each step of
    /// which, judged alone from the quilt as it lay, would pass.
    #[test]
    fn every_plan_the_planner_passes_the_envelope_executes_at_every_step() {
        use rand::Rng;
        use tuck_api::{Manipulation, Target, Workspace};
        use tuck_scene::safety::{self, FaceRegion, QuiltFootprint, SafetyEnvelope};
        let ws = Workspace {
            center_x: 0.0,
            center_y: 0.0,
            size: 0.9,
        };
        let envelope = SafetyEnvelope {
            workspace: ws,
            margin_m: 0.0,
            min_lift_m: 0.02,
            max_lift_m: 0.4,
            grasp_keep_out_m: 0.05,
            release_keep_out_m: 0.08,
        };
        let to_grid = |p: [f64; 2]| {
            let (c, r) = ws.world_to_grid(p[0], p[1]);
            [c as f32, r as f32]
        };
        let mut rng = rand::rngs::StdRng::seed_from_u64(17);
        let (mut passed, mut only_sum_or_alone) = (0, 0);
        for _ in 0..2000 {
            let face = FaceRegion {
                points: vec![[rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3)]],
            };
            let quilt = QuiltFootprint {
                points: (0..30)
                    .map(|_| [rng.random_range(-0.4..0.4), rng.random_range(-0.4..0.4)])
                    .collect(),
            };
            let steps = rng.random_range(1..=3);
            let mut problem = block_problem([20, 20], [40, 44], steps, 1);
            problem.grasp_allowed = vec![true; GRID_SIZE * GRID_SIZE];
            problem.face_points = face.points.iter().map(|&p| to_grid(p)).collect();
            problem.quilt_points = quilt.points.iter().map(|&p| to_grid(p)).collect();
            problem.grasp_keep_out = keep_out_cells(0.06, &ws);
            problem.release_keep_out = keep_out_cells(0.08, &ws);
            problem.drag_keep_out = keep_out_cells(0.06, &ws);
            let plan: Vec<GridAction> = (0..steps)
                .map(|_| std::array::from_fn(|_| rng.random_range(0.0..MAX_CELL)))
                .collect();
            let manipulations: Vec<Manipulation> = plan
                .iter()
                .map(|a| Manipulation {
                    grasp: Target::Grid {
                        x: f64::from(a[0]),
                        y: f64::from(a[1]),
                    },
                    release: Target::Grid {
                        x: f64::from(a[2]),
                        y: f64::from(a[3]),
                    },
                    lift_m: 0.1,
                    speed_mps: 0.3,
                })
                .collect();
            if grasps_allowed(&plan, &problem) && drag_keeps_face_clear(&plan, &problem) {
                passed += 1;
                for m in &manipulations {
                    safety::check(&envelope, m, Some(&face)).unwrap();
                }
                safety::check_plan_drag(&envelope, &manipulations, &quilt, &face, 0.03).unwrap();
            } else if grasps_allowed(&plan, &problem) && steps > 1 {
                // The rules the two used to apply: each pull alone, and the pulls' sum.
                let alone = manipulations.iter().all(|m| {
                    safety::check_drag(&envelope, m, &quilt, &face, 0.06 + 0.0002).is_ok()
                });
                let (dx, dy) = plan
                    .iter()
                    .fold((0.0, 0.0), |s, a| (s.0 + a[2] - a[0], s.1 + a[3] - a[1]));
                let sum = [[0.0, 0.0, dx, dy]];
                let mut one = problem.clone();
                one.steps = 1;
                if alone || drag_keeps_face_clear(&sum, &one) {
                    only_sum_or_alone += 1;
                }
            }
        }
        assert!(passed > 100, "{passed} plans passed");
        assert!(only_sum_or_alone > 5, "{only_sum_or_alone}");
    }
}
