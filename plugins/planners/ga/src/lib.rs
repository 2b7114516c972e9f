//! The paper's genetic algorithm: a population of plans (genes: grasp x, y and release x, y per step),
//! tournament selection, uniform crossover, Gaussian mutation, elitism; grasps that mutate off the quilt
//! are moved back onto its nearest cell (the pruning).

use rand::{Rng, SeedableRng};
use tuck_api::{ForwardModel, GridAction, ModelError, Planner, SpreadingPlan, SpreadingProblem};
use tuck_planning::search::{gauss, random_plan, repair_grasp};
use tuck_planning::Evaluator;

pub struct Genetic;

fn tournament(rng: &mut impl Rng, losses: &[f32]) -> usize {
    let (a, b) = (
        rng.random_range(0..losses.len()),
        rng.random_range(0..losses.len()),
    );
    if losses[a] <= losses[b] {
        a
    } else {
        b
    }
}

impl Planner for Genetic {
    fn name(&self) -> &str {
        "ga"
    }
    fn plan(
        &mut self,
        problem: &SpreadingProblem,
        model: &mut dyn ForwardModel,
    ) -> Result<SpreadingPlan, ModelError> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(problem.seed);
        let n = problem.option_usize("population", 64).max(2);
        let generations = problem.option_usize("iterations", 10);
        let p_mutation = problem.option_f64("mutation", 0.3) as f32;
        let p_crossover = problem.option_f64("crossover", 0.7);
        let sigma = problem.option_f64("mutation_cells", 4.0) as f32;
        let mut ev = Evaluator::new(problem, model)?;
        let mut population: Vec<Vec<GridAction>> = (0..n)
            .filter_map(|_| random_plan(&mut rng, problem))
            .collect();
        if population.is_empty() {
            return ev.finish();
        }
        let mut losses = ev.losses(&population)?;
        for _ in 1..generations {
            let mut order: Vec<usize> = (0..population.len()).collect();
            order.sort_by(|&a, &b| losses[a].total_cmp(&losses[b]));
            // Two elites survive unchanged.
            let mut next: Vec<Vec<GridAction>> = order
                .iter()
                .take(2)
                .map(|&i| population[i].clone())
                .collect();
            while next.len() < n {
                let (a, b) = (tournament(&mut rng, &losses), tournament(&mut rng, &losses));
                let mut child = population[a].clone();
                if rng.random_bool(p_crossover) {
                    for (s, step) in child.iter_mut().enumerate() {
                        for (j, gene) in step.iter_mut().enumerate() {
                            // Grasp and release coordinates travel in pairs, so a point stays a point.
                            if rng.random_bool(0.5) {
                                *gene = population[b][s][j];
                            }
                            let _ = j;
                        }
                    }
                }
                for step in child.iter_mut() {
                    for gene in step.iter_mut() {
                        if rng.random::<f32>() < p_mutation {
                            *gene += sigma * gauss(&mut rng);
                        }
                    }
                    repair_grasp(problem, step);
                }
                next.push(child);
            }
            population = next;
            losses = ev.losses(&population)?;
        }
        ev.finish()
    }
}

pub fn register(r: &mut tuck_api::Registrar) -> Result<(), tuck_api::RegisterError> {
    r.planner(
        "ga",
        "the paper's genetic algorithm (population, iterations = generations, mutation, crossover)",
        || Ok(Genetic),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use tuck_planning::search::{block_problem, BlockMover};

    #[test]
    fn the_ga_finds_a_known_optimum_in_one_and_two_steps() {
        let mut problem = block_problem([20, 20], [40, 44], 1, 3);
        problem
            .options
            .insert("population".into(), tuck_api::Value::Int(64));
        problem
            .options
            .insert("iterations".into(), tuck_api::Value::Int(25));
        let plan = Genetic
            .plan(&problem, &mut BlockMover { radius: 3 })
            .unwrap();
        let a = plan.actions[0];
        assert!(
            (a[2] - 40.0).abs() <= 1.5 && (a[3] - 44.0).abs() <= 1.5,
            "{a:?}"
        );
        assert!(plan.loss < 0.1, "{}", plan.loss);
        // Two steps: any pair ending with the block at the goal is optimal.
        problem.steps = 2;
        let plan = Genetic
            .plan(&problem, &mut BlockMover { radius: 3 })
            .unwrap();
        assert_eq!(plan.actions.len(), 2);
        assert!(plan.loss < 0.3, "{}", plan.loss);
    }
}
