//! Small analytic forward models and problems with known optima, for the planners' tests and examples.

use tuck_api::{
    ForwardModel, GridAction, Latent, LevelMap, ModelError, SpreadingProblem, GRID_SIZE,
};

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
