//! Random shooting: `population` random plans under the pruning, the best one kept. The baseline every
//! other planner must beat.

use rand::SeedableRng;
use tuck_api::{ForwardModel, ModelError, Planner, SpreadingPlan, SpreadingProblem};
use tuck_planning::search::random_plan;
use tuck_planning::Evaluator;

pub struct RandomShooting;

impl Planner for RandomShooting {
    fn name(&self) -> &str {
        "random"
    }
    fn plan(
        &mut self,
        problem: &SpreadingProblem,
        model: &mut dyn ForwardModel,
    ) -> Result<SpreadingPlan, ModelError> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(problem.seed);
        let n = problem.option_usize("population", 64) * problem.option_usize("iterations", 1);
        let mut ev = Evaluator::new(problem, model)?;
        let plans: Vec<_> = (0..n)
            .filter_map(|_| random_plan(&mut rng, problem))
            .collect();
        for chunk in plans.chunks(256) {
            ev.losses(chunk)?;
        }
        ev.finish()
    }
}

pub fn register(r: &mut tuck_api::Registrar) -> Result<(), tuck_api::RegisterError> {
    r.planner(
        "random",
        "random shooting under the pruning (population × iterations samples)",
        || Ok(RandomShooting),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use tuck_planning::search::{block_problem, BlockMover};

    #[test]
    fn enough_random_shots_land_near_a_known_optimum() {
        let mut problem = block_problem([20, 20], [40, 44], 1, 5);
        problem
            .options
            .insert("population".into(), tuck_api::Value::Int(2000));
        let plan = RandomShooting
            .plan(&problem, &mut BlockMover { radius: 3 })
            .unwrap();
        let a = plan.actions[0];
        assert!(
            (a[2] - 40.0).abs() <= 3.0 && (a[3] - 44.0).abs() <= 3.0,
            "{a:?}"
        );
        assert!(plan.loss < 1.0, "{}", plan.loss);
    }
}
