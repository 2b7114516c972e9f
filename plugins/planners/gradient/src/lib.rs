//! EM*D's gradient (BP) search, here by central finite differences through the model — ONNX Runtime gives
//! no gradients — with restarts: from `restarts` pruned random plans, `iterations` steps of descent along
//! the estimated gradient with a batched line search over a few step sizes. All of one iteration's
//! probes (2 per coordinate per restart, plus the line search) go to the model as one batch.

use rand::SeedableRng;
use tuck_api::{ForwardModel, GridAction, ModelError, Planner, SpreadingPlan, SpreadingProblem};
use tuck_planning::search::{clamp_action, random_plan};
use tuck_planning::Evaluator;

pub struct Gradient;

/// Finite-difference step, cells: the model's output is piecewise smooth at about a cell.
const PROBE: f32 = 1.0;
const STEP_SIZES: [f32; 4] = [0.5, 2.0, 6.0, 16.0];

impl Planner for Gradient {
    fn name(&self) -> &str {
        "gradient"
    }
    fn plan(
        &mut self,
        problem: &SpreadingProblem,
        model: &mut dyn ForwardModel,
    ) -> Result<SpreadingPlan, ModelError> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(problem.seed);
        let restarts = problem.option_usize("restarts", 8);
        let iterations = problem.option_usize("iterations", 10);
        let dims = problem.steps * 4;
        let mut ev = Evaluator::new(problem, model)?;
        let mut current: Vec<Vec<GridAction>> = (0..restarts)
            .filter_map(|_| random_plan(&mut rng, problem))
            .collect();
        let mut loss = ev.losses(&current)?;
        let nudged = |p: &Vec<GridAction>, d: usize, by: f32| -> Vec<GridAction> {
            let mut q = p.clone();
            q[d / 4][d % 4] += by;
            q.iter_mut().for_each(|a| *a = clamp_action(*a));
            q
        };
        for _ in 0..iterations {
            let mut probes = Vec::new();
            for p in &current {
                for d in 0..dims {
                    probes.push(nudged(p, d, PROBE));
                    probes.push(nudged(p, d, -PROBE));
                }
            }
            let f = ev.losses(&probes)?;
            let mut candidates = Vec::new();
            for (i, p) in current.iter().enumerate() {
                let grad: Vec<f32> = (0..dims)
                    .map(|d| {
                        let (a, b) = (f[(i * dims + d) * 2], f[(i * dims + d) * 2 + 1]);
                        // A pruned neighbour gives no slope along that coordinate.
                        if a.is_finite() && b.is_finite() {
                            (a - b) / (2.0 * PROBE)
                        } else {
                            0.0
                        }
                    })
                    .collect();
                let norm = grad.iter().map(|g| g * g).sum::<f32>().sqrt().max(1e-9);
                for &s in &STEP_SIZES {
                    let mut q = p.clone();
                    for d in 0..dims {
                        q[d / 4][d % 4] -= s * grad[d] / norm;
                    }
                    q.iter_mut().for_each(|a| *a = clamp_action(*a));
                    candidates.push(q);
                }
            }
            let g = ev.losses(&candidates)?;
            for i in 0..current.len() {
                for k in 0..STEP_SIZES.len() {
                    let j = i * STEP_SIZES.len() + k;
                    if g[j] < loss[i] {
                        loss[i] = g[j];
                        current[i] = candidates[j].clone();
                    }
                }
            }
        }
        ev.finish()
    }
}

pub fn register(r: &mut tuck_api::Registrar) -> Result<(), tuck_api::RegisterError> {
    r.planner(
        "gradient",
        "EM*D-style descent through the model by central finite differences (options restarts; iterations)",
        || Ok(Gradient),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use tuck_planning::search::{bump, ReleaseBump};

    #[test]
    fn descent_reaches_a_smooth_optimum() {
        let mut problem = tuck_planning::search::block_problem([20, 20], [40, 44], 1, 9);
        problem.desired = bump(40.0, 44.0);
        problem
            .options
            .insert("iterations".into(), tuck_api::Value::Int(20));
        let plan = Gradient.plan(&problem, &mut ReleaseBump).unwrap();
        let a = plan.actions[0];
        assert!(
            (a[2] - 40.0).abs() <= 1.0 && (a[3] - 44.0).abs() <= 1.0,
            "{a:?}"
        );
    }
}
