//! `example.lattice`: a third party's spreading planner, to show one can be added without touching tuck.
//! It tries every grasp on an 8-cell lattice of the allowed cells against every release on the same
//! lattice, one step, and keeps the best prediction that passes `tuck_planning`'s rules (the host checks
//! them again and refuses a plan that breaks them). Good enough to beat doing nothing, no more.

use tuck_api::{
    ForwardModel, GridAction, ModelError, Planner, SpreadingPlan, SpreadingProblem, GRID_SIZE,
};

pub struct Lattice;

const STRIDE: usize = 8;

impl Planner for Lattice {
    fn name(&self) -> &str {
        "example.lattice"
    }

    fn plan(
        &mut self,
        problem: &SpreadingProblem,
        model: &mut dyn ForwardModel,
    ) -> Result<SpreadingPlan, ModelError> {
        if problem.steps != 1 {
            return Err(ModelError::Input("example.lattice plans one step".into()));
        }
        let cells = |ok: &dyn Fn(usize) -> bool| -> Vec<[f32; 2]> {
            (0..GRID_SIZE * GRID_SIZE)
                .filter(|&k| {
                    (k / GRID_SIZE) % STRIDE == STRIDE / 2 && (k % GRID_SIZE) % STRIDE == STRIDE / 2
                })
                .filter(|&k| ok(k))
                .map(|k| [(k % GRID_SIZE) as f32, (k / GRID_SIZE) as f32])
                .collect()
        };
        let grasps = cells(&|k| problem.grasp_allowed[k]);
        let releases = cells(&|k| problem.release_weight[k] > 0.0);
        let plans: Vec<Vec<GridAction>> = grasps
            .iter()
            .flat_map(|g| releases.iter().map(move |r| vec![[g[0], g[1], r[0], r[1]]]))
            .collect();
        let latent = model.encode(&problem.state)?;
        let mut best: Option<SpreadingPlan> = None;
        for chunk in plans.chunks(256) {
            let predicted = model.predict(&latent, chunk)?;
            for (plan, pred) in chunk.iter().zip(predicted) {
                let candidate = SpreadingPlan {
                    actions: plan.clone(),
                    loss: tuck_planning::search::objective(&pred, problem),
                    predicted: pred,
                    evaluations: plans.len(),
                };
                let safe = tuck_planning::search::check_plan(&candidate, problem).is_ok();
                if safe && best.as_ref().is_none_or(|b| candidate.loss < b.loss) {
                    best = Some(candidate);
                }
            }
        }
        best.ok_or_else(|| ModelError::Input("example.lattice found no safe plan".into()))
    }
}
