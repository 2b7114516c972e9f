//! The cross-entropy method (as VisuoSpatial Foresight plans): sample `population` plans from a Gaussian
//! per coordinate (first round: the pruned random sampler), keep the best `elites`, refit, repeat for
//! `iterations`.

use rand::SeedableRng;
use tuck_api::{ForwardModel, GridAction, ModelError, Planner, SpreadingPlan, SpreadingProblem};
use tuck_planning::search::{gauss, random_plan, repair_grasp};
use tuck_planning::Evaluator;

pub struct Cem {
    name: &'static str,
    default_population: usize,
    default_iterations: usize,
}

impl Cem {
    /// CEM registered as `name`, with its own defaults for `population` and `iterations`.
    pub fn new(name: &'static str, default_population: usize, default_iterations: usize) -> Cem {
        Cem {
            name,
            default_population,
            default_iterations,
        }
    }
}

impl Planner for Cem {
    fn name(&self) -> &str {
        self.name
    }
    fn plan(
        &mut self,
        problem: &SpreadingProblem,
        model: &mut dyn ForwardModel,
    ) -> Result<SpreadingPlan, ModelError> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(problem.seed);
        let n = problem.option_usize("population", self.default_population);
        let iterations = problem.option_usize("iterations", self.default_iterations);
        let elites = problem.option_usize("elites", (n / 8).max(2)).min(n);
        let dims = problem.steps * 4;
        let mut ev = Evaluator::new(problem, model)?;
        let mut samples: Vec<Vec<GridAction>> = (0..n)
            .filter_map(|_| random_plan(&mut rng, problem))
            .collect();
        for _ in 0..iterations {
            let losses = ev.losses(&samples)?;
            let mut order: Vec<usize> = (0..samples.len())
                .filter(|&i| losses[i].is_finite())
                .collect();
            order.sort_by(|&a, &b| losses[a].total_cmp(&losses[b]));
            order.truncate(elites);
            if order.is_empty() {
                samples = (0..n)
                    .filter_map(|_| random_plan(&mut rng, problem))
                    .collect();
                continue;
            }
            let flat = |i: usize, d: usize| samples[i][d / 4][d % 4];
            let mean: Vec<f32> = (0..dims)
                .map(|d| order.iter().map(|&i| flat(i, d)).sum::<f32>() / order.len() as f32)
                .collect();
            let std: Vec<f32> = (0..dims)
                .map(|d| {
                    let v = order
                        .iter()
                        .map(|&i| (flat(i, d) - mean[d]).powi(2))
                        .sum::<f32>()
                        / order.len() as f32;
                    v.sqrt().max(0.5)
                })
                .collect();
            samples = (0..n)
                .map(|_| {
                    (0..problem.steps)
                        .map(|s| {
                            let mut a = [0.0f32; 4];
                            for (j, v) in a.iter_mut().enumerate() {
                                let d = s * 4 + j;
                                *v = mean[d] + std[d] * gauss(&mut rng);
                            }
                            // A grasp drawn off the quilt is moved onto the nearest quilt cell.
                            repair_grasp(problem, &mut a);
                            a
                        })
                        .collect()
                })
                .collect();
        }
        ev.losses(&samples)?;
        ev.finish()
    }
}

pub fn register(r: &mut tuck_api::Registrar) -> Result<(), tuck_api::RegisterError> {
    r.planner(
        "cem",
        "cross-entropy method (population, iterations, elites)",
        || {
            Ok(Cem {
                name: "cem",
                default_population: 64,
                default_iterations: 5,
            })
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use tuck_planning::search::{block_problem, bump, ReleaseBump};

    #[test]
    fn cem_finds_a_known_optimum() {
        let mut problem = block_problem([20, 20], [40, 44], 1, 2);
        problem.desired = bump(40.0, 44.0);
        let mut cem = Cem {
            name: "cem",
            default_population: 128,
            default_iterations: 6,
        };
        let plan = cem.plan(&problem, &mut ReleaseBump).unwrap();
        let a = plan.actions[0];
        assert!(
            (a[2] - 40.0).abs() <= 1.0 && (a[3] - 44.0).abs() <= 1.0,
            "{a:?}"
        );
        assert!(plan.loss < 0.05, "{}", plan.loss);
    }
}
