//! Evaluating candidate plans (the paper's eq. 5 under the pruning and the face rule) and drawing random
//! ones — the two things every search method needs.

use rand::Rng;
use tuck_api::{
    ForwardModel, GridAction, Latent, LevelMap, ModelError, SpreadingPlan, SpreadingProblem,
    GRID_SIZE,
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

/// A small analytic forward model for tests and examples: a pick-and-place moves the level at the grasp
/// cell's neighbourhood to the release cell's (a block of `radius` cells). Its optimum for a goal made by
/// one known action is that action.
pub struct BlockMover {
    pub radius: i64,
}

impl ForwardModel for BlockMover {
    fn name(&self) -> &str {
        "block-mover"
    }
    fn encode(&mut self, state: &tuck_api::Grid) -> Result<Latent, ModelError> {
        Ok(Latent(state.levels.iter().map(|&l| f32::from(l)).collect()))
    }
    fn manipulate(
        &mut self,
        latents: &[Latent],
        actions: &[GridAction],
    ) -> Result<Vec<Latent>, ModelError> {
        Ok(latents
            .iter()
            .zip(actions)
            .map(|(l, a)| {
                let mut out = l.0.clone();
                let (gc, gr, rc, rr) = (
                    a[0].round() as i64,
                    a[1].round() as i64,
                    a[2].round() as i64,
                    a[3].round() as i64,
                );
                let n = GRID_SIZE as i64;
                let mut moved = Vec::new();
                for dr in -self.radius..=self.radius {
                    for dc in -self.radius..=self.radius {
                        let (r, c) = (gr + dr, gc + dc);
                        if (0..n).contains(&r) && (0..n).contains(&c) {
                            let k = (r * n + c) as usize;
                            moved.push((dr, dc, l.0[k]));
                            out[k] = 0.0;
                        }
                    }
                }
                for (dr, dc, v) in moved {
                    let (r, c) = (rr + dr, rc + dc);
                    if (0..n).contains(&r) && (0..n).contains(&c) {
                        let k = (r * n + c) as usize;
                        out[k] = out[k].max(v);
                    }
                }
                Latent(out)
            })
            .collect())
    }
    fn decode(&mut self, latents: &[Latent]) -> Result<Vec<LevelMap>, ModelError> {
        Ok(latents.iter().map(|l| l.0.clone()).collect())
    }
}

/// A smooth analytic model: the prediction is a bump (height 10, width ~10 cells) centred on the last
/// release point, whatever the grasp. For a goal bump at a known point the optimum is a release there.
pub struct ReleaseBump;

/// The bump [`ReleaseBump`] predicts for a release at (x, y).
pub fn bump(x: f32, y: f32) -> LevelMap {
    (0..GRID_SIZE * GRID_SIZE)
        .map(|k| {
            let (r, c) = ((k / GRID_SIZE) as f32, (k % GRID_SIZE) as f32);
            10.0 * (-((c - x).powi(2) + (r - y).powi(2)) / 200.0).exp()
        })
        .collect()
}

impl ForwardModel for ReleaseBump {
    fn name(&self) -> &str {
        "release-bump"
    }
    fn encode(&mut self, _: &tuck_api::Grid) -> Result<Latent, ModelError> {
        Ok(Latent(vec![0.0, 0.0]))
    }
    fn manipulate(
        &mut self,
        _: &[Latent],
        actions: &[GridAction],
    ) -> Result<Vec<Latent>, ModelError> {
        Ok(actions.iter().map(|a| Latent(vec![a[2], a[3]])).collect())
    }
    fn decode(&mut self, latents: &[Latent]) -> Result<Vec<LevelMap>, ModelError> {
        Ok(latents.iter().map(|l| bump(l.0[0], l.0[1])).collect())
    }
}

/// A problem for [`BlockMover`] with a known optimum: the quilt is a block at (`from`), the goal the same
/// block moved to (`to`); no face nearby. Planner crates test against it.
pub fn block_problem(
    from: [usize; 2],
    to: [usize; 2],
    steps: usize,
    seed: u64,
) -> SpreadingProblem {
    let mut state = tuck_api::Grid::empty();
    let mut desired = vec![0.0; GRID_SIZE * GRID_SIZE];
    for dr in -3i64..=3 {
        for dc in -3i64..=3 {
            let (r, c) = (from[1] as i64 + dr, from[0] as i64 + dc);
            state.levels[(r * GRID_SIZE as i64 + c) as usize] = 2;
            let (r, c) = (to[1] as i64 + dr, to[0] as i64 + dc);
            desired[(r * GRID_SIZE as i64 + c) as usize] = 2.0;
        }
    }
    let grasp_allowed = crate::pruning::grasp_allowed(&state, &[]);
    SpreadingProblem {
        grasp_allowed,
        release_weight: vec![1.0; GRID_SIZE * GRID_SIZE],
        state,
        desired,
        steps,
        face_cells: Vec::new(),
        face_max_level: 0.5,
        quilt_points: Vec::new(),
        face_points: Vec::new(),
        grasp_keep_out: 0.0,
        release_keep_out: 0.0,
        drag_keep_out: 0.0,
        cover: Vec::new(),
        seed,
        options: Default::default(),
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
