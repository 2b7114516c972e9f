//! The paper's particle-swarm optimisation: particles are plans, each pulled toward its own best and the
//! swarm's best (inertia 0.7, c1 = c2 = 1.5 by default); grasps flown off the quilt land on its nearest
//! cell (the pruning).

use rand::{Rng, SeedableRng};
use tuck_api::{ForwardModel, GridAction, ModelError, Planner, SpreadingPlan, SpreadingProblem};
use tuck_planning::search::{random_plan, repair_grasp, MAX_CELL};
use tuck_planning::Evaluator;

pub struct Swarm;

impl Planner for Swarm {
    fn name(&self) -> &str {
        "pso"
    }
    fn plan(
        &mut self,
        problem: &SpreadingProblem,
        model: &mut dyn ForwardModel,
    ) -> Result<SpreadingPlan, ModelError> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(problem.seed);
        let n = problem.option_usize("population", 48);
        let iterations = problem.option_usize("iterations", 10);
        let inertia = problem.option_f64("inertia", 0.7) as f32;
        let c1 = problem.option_f64("c1", 1.5) as f32;
        let c2 = problem.option_f64("c2", 1.5) as f32;
        let mut ev = Evaluator::new(problem, model)?;
        let mut x: Vec<Vec<GridAction>> = (0..n)
            .filter_map(|_| random_plan(&mut rng, problem))
            .collect();
        if x.is_empty() {
            return ev.finish();
        }
        let mut v: Vec<Vec<GridAction>> = x.iter().map(|p| vec![[0.0; 4]; p.len()]).collect();
        let mut losses = ev.losses(&x)?;
        let mut own_best = x.clone();
        let mut own_loss = losses.clone();
        for _ in 1..iterations {
            let g = (0..x.len())
                .min_by(|&a, &b| own_loss[a].total_cmp(&own_loss[b]))
                .unwrap_or(0);
            let swarm_best = own_best[g].clone();
            for i in 0..x.len() {
                for s in 0..x[i].len() {
                    for j in 0..4 {
                        let (r1, r2): (f32, f32) = (rng.random(), rng.random());
                        v[i][s][j] = inertia * v[i][s][j]
                            + c1 * r1 * (own_best[i][s][j] - x[i][s][j])
                            + c2 * r2 * (swarm_best[s][j] - x[i][s][j]);
                        v[i][s][j] = v[i][s][j].clamp(-16.0, 16.0);
                        x[i][s][j] = (x[i][s][j] + v[i][s][j]).clamp(0.0, MAX_CELL);
                    }
                    repair_grasp(problem, &mut x[i][s]);
                }
            }
            losses = ev.losses(&x)?;
            for i in 0..x.len() {
                if losses[i] < own_loss[i] {
                    own_loss[i] = losses[i];
                    own_best[i] = x[i].clone();
                }
            }
        }
        ev.finish()
    }
}

pub fn register(r: &mut tuck_api::Registrar) -> Result<(), tuck_api::RegisterError> {
    r.planner(
        "pso",
        "the paper's particle swarm (population, iterations; options inertia, c1, c2)",
        || Ok(Swarm),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use tuck_planning::search::{block_problem, BlockMover};

    #[test]
    fn the_swarm_finds_a_known_optimum() {
        let mut problem = block_problem([20, 20], [40, 44], 1, 4);
        problem
            .options
            .insert("population".into(), tuck_api::Value::Int(64));
        problem
            .options
            .insert("iterations".into(), tuck_api::Value::Int(25));
        let plan = Swarm.plan(&problem, &mut BlockMover { radius: 3 }).unwrap();
        let a = plan.actions[0];
        assert!(
            (a[2] - 40.0).abs() <= 1.5 && (a[3] - 44.0).abs() <= 1.5,
            "{a:?}"
        );
        assert!(plan.loss < 0.1, "{}", plan.loss);
    }
}
