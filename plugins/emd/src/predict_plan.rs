//! The `PredictPlan` node: what the quilt will look like after a plan, by the forward model.

use tuck_api::{
    Context, GridAction, Manifest, Manipulation, Node, NodeError, NodeResult, NodeType, Params,
    Plan, Status, Target, Ty, Workspace,
};

use crate::model::to_grid;

/// Predicts the grid after a plan (or one manipulation) from the current grid, with a registered forward
/// model, and writes it to the blackboard.
pub struct PredictPlan {
    model: String,
}

impl PredictPlan {
    pub const GRID: &'static str = "grid";
    pub const PLAN: &'static str = "plan";
    pub const MANIPULATION: &'static str = "manipulation";
    pub const WORKSPACE: &'static str = "workspace";
    pub const PREDICTED: &'static str = "predicted";
    pub const MODEL: &'static str = "model";
}

impl NodeType for PredictPlan {
    fn manifest() -> Manifest {
        Manifest::action(
            "PredictPlan",
            "predicts the level grid after a plan with an EM*D forward model (encode once, chain the \
             manipulation module step by step, decode once); levels rounded to 0..31",
        )
        .input(Self::GRID, Ty::Grid, "the quilt's grid now")
        .optional_input(
            Self::PLAN,
            Ty::Plan,
            "the manipulations, first first (connect this or `manipulation`)",
        )
        .optional_input(
            Self::MANIPULATION,
            Ty::Manipulation,
            "one manipulation (connect this or `plan`)",
        )
        .optional_input(
            Self::WORKSPACE,
            Ty::Workspace,
            "maps world-frame targets to grid cells (needed only when a target is in the world frame)",
        )
        .output(Self::PREDICTED, Ty::Grid, "the predicted grid after the last step")
        .param(Self::MODEL, "emd.depth", "registered forward model to use")
        .refers(tuck_api::Refers::ForwardModel)
    }

    fn create(params: &Params) -> Result<Self, NodeError> {
        Ok(PredictPlan {
            model: params.get(Self::MODEL)?,
        })
    }
}

/// A target in grid cells (x = column, y = row).
fn cell(t: &Target, workspace: Option<&Workspace>, what: &str) -> Result<[f32; 2], NodeError> {
    match *t {
        Target::Grid { x, y } => Ok([x as f32, y as f32]),
        Target::World { x, y, .. } => {
            let w = workspace.ok_or_else(|| {
                NodeError::Port(format!(
                    "the {what} point is in the world frame; connect `workspace` to map it to grid cells"
                ))
            })?;
            let (c, r) = w.world_to_grid(x, y);
            Ok([c as f32, r as f32])
        }
    }
}

/// The paper's action o = (g_x, g_y, r_x, r_y) of a manipulation.
pub fn grid_action(
    m: &Manipulation,
    workspace: Option<&Workspace>,
) -> Result<GridAction, NodeError> {
    let g = cell(&m.grasp, workspace, "grasp")?;
    let r = cell(&m.release, workspace, "release")?;
    Ok([g[0], g[1], r[0], r[1]])
}

impl Node for PredictPlan {
    fn uses(&self) -> Vec<(tuck_api::Refers, String)> {
        vec![(tuck_api::Refers::ForwardModel, self.model.clone())]
    }

    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        let grid: tuck_api::Grid = ctx.input(Self::GRID)?;
        let plan: Option<Plan> = ctx.optional_input(Self::PLAN)?;
        let single: Option<Manipulation> = ctx.optional_input(Self::MANIPULATION)?;
        let workspace: Option<Workspace> = ctx.optional_input(Self::WORKSPACE)?;
        let steps = match (plan, single) {
            (Some(p), None) => p.steps,
            (None, Some(m)) => vec![m],
            (Some(_), Some(_)) => {
                return Err(NodeError::Port(
                    "connect `plan` or `manipulation`, not both".into(),
                ))
            }
            (None, None) => {
                return Err(NodeError::Port(
                    "nothing to predict: `plan` and `manipulation` have no value".into(),
                ))
            }
        };
        let actions = steps
            .iter()
            .map(|m| grid_action(m, workspace.as_ref()))
            .collect::<Result<Vec<_>, _>>()?;
        let model = ctx.forward_model(&self.model)?;
        let latent = model.encode(&grid)?;
        let mut out = model.predict(&latent, &[actions])?;
        let levels = out
            .pop()
            .ok_or_else(|| NodeError::Logic("the model returned no prediction".into()))?;
        ctx.log(&format!(
            "predicted {} step(s) with {}",
            steps.len(),
            self.model
        ));
        ctx.output(Self::PREDICTED, to_grid(&levels))?;
        Ok(Status::Success)
    }
}
