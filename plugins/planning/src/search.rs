//! Evaluating candidate plans (the paper's eq. 5 under the pruning and the face rule) and drawing random
//! ones — the two things every search method needs.

use rand::Rng;
use tuck_api::{
    ForwardModel, GridAction, Latent, LevelMap, ModelError, SpreadingPlan, SpreadingProblem,
    GRID_SIZE,
};

pub use crate::fixtures::{block_problem, bump, BlockMover, ReleaseBump};
pub use crate::rules::{
    cell_of, check_plan, clamp_action, covers_face, drag_keeps_face_clear, grasps_allowed,
    keep_out_cells,
};

/// Highest grid coordinate.
pub const MAX_CELL: f32 = (GRID_SIZE - 1) as f32;

/// The paper's objective: mean squared level difference between a prediction and the goal.
pub fn mse(predicted: &[f32], desired: &[f32]) -> f32 {
    let n = predicted.len().min(desired.len()).max(1);
    predicted
        .iter()
        .zip(desired)
        .map(|(p, d)| (p - d) * (p - d))
        .sum::<f32>()
        / n as f32
}

/// Weight of the squared difference to the desired grid when the objective is the cover score: enough
/// to break ties between plans that cover the body equally (prefer the quilt flat and in place), too
/// little to outweigh a part covered.
pub const TIE_BREAK_MSE: f32 = 0.5;

/// What every planner minimises: with body parts to cover, the score they would miss (100 − the
/// predicted score) plus a tie-breaking share of eq. 5; without, eq. 5 alone.
pub fn objective(predicted: &[f32], problem: &SpreadingProblem) -> f32 {
    let mse = mse(predicted, &problem.desired);
    if problem.cover.is_empty() {
        mse
    } else {
        100.0 - crate::cover::predicted_score(predicted, &problem.cover) + TIE_BREAK_MSE * mse
    }
}

/// A plan and its objective (`f32::INFINITY` when pruned or unsafe).
#[derive(Clone, Debug)]
pub struct Scored {
    pub plan: Vec<GridAction>,
    pub loss: f32,
    pub predicted: Option<LevelMap>,
}

/// Evaluates batches of plans from one encoded state, keeping the best safe one seen.
pub struct Evaluator<'a> {
    problem: &'a SpreadingProblem,
    model: &'a mut dyn ForwardModel,
    latent: Latent,
    pub evaluations: usize,
    pub best: Option<Scored>,
}

impl<'a> Evaluator<'a> {
    /// Encodes the problem's state once.
    pub fn new(
        problem: &'a SpreadingProblem,
        model: &'a mut dyn ForwardModel,
    ) -> Result<Self, ModelError> {
        if problem.steps == 0 {
            return Err(ModelError::Input("a plan needs at least one step".into()));
        }
        if problem.desired.len() != GRID_SIZE * GRID_SIZE
            || problem.grasp_allowed.len() != GRID_SIZE * GRID_SIZE
            || problem.release_weight.len() != GRID_SIZE * GRID_SIZE
        {
            return Err(ModelError::Input(format!(
                "desired grid, grasp mask and release weights must have {} cells",
                GRID_SIZE * GRID_SIZE
            )));
        }
        let latent = model.encode(&problem.state)?;
        Ok(Evaluator {
            problem,
            model,
            latent,
            evaluations: 0,
            best: None,
        })
    }

    pub fn problem(&self) -> &SpreadingProblem {
        self.problem
    }

    /// The objective of each plan (clamped to the grid first); pruned or face-covering plans score
    /// `f32::INFINITY` and never become the best.
    pub fn losses(&mut self, plans: &[Vec<GridAction>]) -> Result<Vec<f32>, ModelError> {
        let plans: Vec<Vec<GridAction>> = plans
            .iter()
            .map(|p| p.iter().map(|&a| clamp_action(a)).collect())
            .collect();
        let valid: Vec<usize> = (0..plans.len())
            .filter(|&i| {
                plans[i].len() == self.problem.steps
                    && grasps_allowed(&plans[i], self.problem)
                    && drag_keeps_face_clear(&plans[i], self.problem)
            })
            .collect();
        let mut losses = vec![f32::INFINITY; plans.len()];
        if valid.is_empty() {
            return Ok(losses);
        }
        let batch: Vec<Vec<GridAction>> = valid.iter().map(|&i| plans[i].clone()).collect();
        let predicted = self.model.predict(&self.latent, &batch)?;
        self.evaluations += batch.len();
        for (j, &i) in valid.iter().enumerate() {
            let pred = &predicted[j];
            if covers_face(pred, self.problem) {
                continue;
            }
            let loss = objective(pred, self.problem);
            if !loss.is_finite() {
                continue;
            }
            losses[i] = loss;
            if self.best.as_ref().is_none_or(|b| loss < b.loss) {
                self.best = Some(Scored {
                    plan: plans[i].clone(),
                    loss,
                    predicted: Some(pred.clone()),
                });
            }
        }
        Ok(losses)
    }

    /// The best safe plan seen, or an error when every candidate was pruned or unsafe.
    pub fn finish(self) -> Result<SpreadingPlan, ModelError> {
        match self.best {
            Some(Scored {
                plan,
                loss,
                predicted: Some(predicted),
            }) => Ok(SpreadingPlan {
                actions: plan,
                predicted,
                loss,
                evaluations: self.evaluations,
            }),
            _ => Err(ModelError::Input(format!(
                "no safe plan among {} candidates (every one was pruned or covered the face)",
                self.evaluations
            ))),
        }
    }
}

/// A cell drawn with probability proportional to `weight` (continuous coordinates: its centre plus up to
/// half a cell of jitter); `None` when every weight is 0.
pub fn sample_weighted(rng: &mut impl Rng, weight: impl Fn(usize) -> f32) -> Option<[f32; 2]> {
    let total: f32 = (0..GRID_SIZE * GRID_SIZE).map(&weight).sum();
    if total <= 0.0 || !total.is_finite() {
        return None;
    }
    let mut t = rng.random_range(0.0..total);
    for k in 0..GRID_SIZE * GRID_SIZE {
        t -= weight(k);
        if t <= 0.0 {
            let (r, c) = ((k / GRID_SIZE) as f32, (k % GRID_SIZE) as f32);
            return Some([
                (c + rng.random_range(-0.49..0.49)).clamp(0.0, MAX_CELL),
                (r + rng.random_range(-0.49..0.49)).clamp(0.0, MAX_CELL),
            ]);
        }
    }
    None
}

/// A random action under the pruning: the grasp on the quilt, the release by the release weights.
pub fn random_action(rng: &mut impl Rng, problem: &SpreadingProblem) -> Option<GridAction> {
    let g = sample_weighted(rng, |k| f32::from(u8::from(problem.grasp_allowed[k])))?;
    let r = sample_weighted(rng, |k| problem.release_weight[k])?;
    Some([g[0], g[1], r[0], r[1]])
}

/// A random plan of the problem's length.
pub fn random_plan(rng: &mut impl Rng, problem: &SpreadingProblem) -> Option<Vec<GridAction>> {
    (0..problem.steps)
        .map(|_| random_action(rng, problem))
        .collect()
}

/// The nearest allowed grasp cell to (x, y), for repairing a candidate a search moved off the quilt.
pub fn nearest_allowed_grasp(problem: &SpreadingProblem, x: f32, y: f32) -> Option<[f32; 2]> {
    (0..GRID_SIZE * GRID_SIZE)
        .filter(|&k| problem.grasp_allowed[k])
        .map(|k| ((k % GRID_SIZE) as f32, (k / GRID_SIZE) as f32))
        .min_by(|a, b| {
            let da = (a.0 - x).powi(2) + (a.1 - y).powi(2);
            let db = (b.0 - x).powi(2) + (b.1 - y).powi(2);
            da.total_cmp(&db)
        })
        .map(|(c, r)| [c, r])
}

/// A standard normal draw (Box–Muller), for the planners' mutations and samples.
pub fn gauss(rng: &mut impl Rng) -> f32 {
    let (u1, u2): (f32, f32) = (rng.random_range(1e-7..1.0), rng.random_range(0.0..1.0));
    (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
}

/// Moves a grasp that a search step put off the quilt (or near the face) onto the nearest allowed cell.
pub fn repair_grasp(problem: &SpreadingProblem, step: &mut GridAction) {
    if !problem.grasp_allowed[cell_of(step[0], step[1])] {
        if let Some(g) = nearest_allowed_grasp(problem, step[0], step[1]) {
            step[0] = g[0];
            step[1] = g[1];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn the_known_action_is_optimal_pruned_plans_are_infinite_and_the_face_rule_rejects() {
        let mut problem = block_problem([20, 20], [40, 44], 1, 1);
        let mut model = BlockMover { radius: 3 };
        let mut ev = Evaluator::new(&problem, &mut model).unwrap();
        let l = ev
            .losses(&[
                vec![[20.0, 20.0, 40.0, 44.0]],
                vec![[21.0, 20.0, 30.0, 30.0]],
                vec![[5.0, 5.0, 40.0, 44.0]],
            ])
            .unwrap();
        assert_eq!(l[0], 0.0);
        assert!(l[1] > 0.0 && l[1].is_finite());
        assert_eq!(l[2], f32::INFINITY, "a grasp off the quilt is pruned");
        let best = ev.finish().unwrap();
        assert_eq!(best.actions, vec![[20.0, 20.0, 40.0, 44.0]]);
        // The face sits where the block would land: that plan is now unsafe.
        problem.face_cells = crate::pruning::cells_near(&[[40.0, 44.0]], 1.0);
        let mut ev = Evaluator::new(&problem, &mut model).unwrap();
        let l = ev.losses(&[vec![[20.0, 20.0, 40.0, 44.0]]]).unwrap();
        assert_eq!(l[0], f32::INFINITY);
        assert!(ev.finish().is_err());
    }

    #[test]
    fn with_parts_to_cover_the_plan_that_covers_them_wins_over_the_one_that_matches_the_goal() {
        // The goal grid wants the block at (40, 44); a body part lies at (30, 30). Covering the part scores
        // 100 (a miss of 0 plus half the squared difference); landing on the goal covers nothing.
        let mut problem = block_problem([20, 20], [40, 44], 1, 1);
        problem.cover = vec![tuck_api::CoverPart {
            name: "torso".into(),
            weight: 1.0,
            cells: crate::pruning::cells_near(&[[30.0, 30.0]], 2.0),
            levels: vec![2.0; crate::pruning::cells_near(&[[30.0, 30.0]], 2.0).len()],
        }];
        let mut model = BlockMover { radius: 3 };
        let mut ev = Evaluator::new(&problem, &mut model).unwrap();
        let l = ev
            .losses(&[
                vec![[20.0, 20.0, 40.0, 44.0]],
                vec![[20.0, 20.0, 30.0, 30.0]],
            ])
            .unwrap();
        assert!(l[0] >= 100.0, "the goal covers no part: {l:?}");
        assert!(l[1] < 10.0, "{l:?}");
        assert_eq!(ev.finish().unwrap().actions, vec![[20.0, 20.0, 30.0, 30.0]]);
        // Without parts the same two plans rank the other way (eq. 5 alone).
        problem.cover.clear();
        let mut ev = Evaluator::new(&problem, &mut model).unwrap();
        ev.losses(&[
            vec![[20.0, 20.0, 40.0, 44.0]],
            vec![[20.0, 20.0, 30.0, 30.0]],
        ])
        .unwrap();
        assert_eq!(ev.finish().unwrap().actions, vec![[20.0, 20.0, 40.0, 44.0]]);
    }

    /// Property: over random quilts, faces and plans, nothing the evaluator scores finite breaks the
    /// pruning or either face rule.
    #[test]
    fn random_states_never_yield_a_finite_score_for_a_pruned_or_unsafe_plan() {
        use rand::Rng;
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        for _ in 0..40 {
            let from = [rng.random_range(5..58), rng.random_range(5..58)];
            let to = [rng.random_range(5..58), rng.random_range(5..58)];
            let mut problem = block_problem(from, to, rng.random_range(1..=3), rng.random());
            let face = [rng.random_range(0.0..63.0), rng.random_range(0.0..63.0)];
            problem.face_cells = crate::pruning::cells_near(&[face], 4.0);
            problem.face_points = vec![[face[0] as f32, face[1] as f32]];
            (problem.grasp_keep_out, problem.release_keep_out) = (4.0, 5.0);
            problem.drag_keep_out = 4.0;
            problem.grasp_allowed =
                crate::pruning::grasp_allowed(&problem.state, &problem.face_cells);
            let mut model = BlockMover { radius: 3 };
            let mut ev = Evaluator::new(&problem, &mut model).unwrap();
            let plans: Vec<Vec<GridAction>> = (0..64)
                .map(|_| {
                    (0..problem.steps)
                        .map(|_| std::array::from_fn(|_| rng.random_range(-5.0..70.0)))
                        .collect()
                })
                .collect();
            let losses = ev.losses(&plans).unwrap();
            for (plan, loss) in plans.iter().zip(&losses) {
                if loss.is_finite() {
                    let clamped: Vec<GridAction> = plan.iter().map(|&a| clamp_action(a)).collect();
                    assert!(grasps_allowed(&clamped, &problem));
                    assert!(drag_keeps_face_clear(&clamped, &problem));
                }
            }
            if let Some(best) = ev.best.clone() {
                assert!(!covers_face(best.predicted.as_ref().unwrap(), &problem));
            }
        }
    }

    #[test]
    fn random_actions_respect_the_pruning() {
        let mut problem = block_problem([20, 20], [40, 44], 2, 1);
        problem.release_weight = vec![0.0; GRID_SIZE * GRID_SIZE];
        problem.release_weight[50 * GRID_SIZE + 50] = 1.0;
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        for _ in 0..200 {
            let plan = random_plan(&mut rng, &problem).unwrap();
            assert!(grasps_allowed(&plan, &problem), "{plan:?}");
            assert!(plan
                .iter()
                .all(|a| cell_of(a[2], a[3]) == 50 * GRID_SIZE + 50));
        }
    }
}
