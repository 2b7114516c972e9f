use tuck_api::{
    Context, Manifest, Manipulation, Motion, Node, NodeError, NodeResult, NodeType, Params, Plan,
    Status, Ty,
};

/// Executes a manipulation, or a plan step by step, on the backend: Running while the arm moves.
/// Halting it stops the arm.
pub struct Execute {
    first_only: bool,
    steps: Vec<Manipulation>,
    next: usize,
}

impl Execute {
    pub const MANIPULATION: &'static str = "manipulation";
    pub const PLAN: &'static str = "plan";
    pub const FIRST_ONLY: &'static str = "first_only";
}

impl NodeType for Execute {
    fn manifest() -> Manifest {
        Manifest::action(
            "Execute",
            "runs a manipulation or a plan on the backend; Failure when a step fails",
        )
        .optional_input(
            Self::MANIPULATION,
            Ty::Manipulation,
            "one manipulation (connect this or `plan`)",
        )
        .optional_input(
            Self::PLAN,
            Ty::Plan,
            "a sequence of manipulations (connect this or `manipulation`)",
        )
        .param(
            Self::FIRST_ONLY,
            false,
            "execute only the plan's first step (then re-plan)",
        )
    }

    fn create(params: &Params) -> Result<Self, NodeError> {
        Ok(Execute {
            first_only: params.get(Self::FIRST_ONLY)?,
            steps: Vec::new(),
            next: 0,
        })
    }
}

impl Execute {
    fn start_next(&mut self, ctx: &mut dyn Context) -> NodeResult {
        let Some(step) = self.steps.get(self.next).cloned() else {
            return Ok(Status::Success);
        };
        ctx.log(&format!("step {} of {}", self.next + 1, self.steps.len()));
        ctx.backend()?.start(&step)?;
        self.next += 1;
        Ok(Status::Running)
    }
}

impl Node for Execute {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        let single: Option<Manipulation> = ctx.optional_input(Self::MANIPULATION)?;
        let plan: Option<Plan> = ctx.optional_input(Self::PLAN)?;
        self.steps = match (single, plan) {
            (Some(m), None) => vec![m],
            (None, Some(p)) => p.steps,
            (Some(_), Some(_)) => {
                return Err(NodeError::Port(
                    "connect `manipulation` or `plan`, not both".into(),
                ))
            }
            (None, None) => {
                return Err(NodeError::Port(
                    "nothing to execute: `manipulation` and `plan` have no value".into(),
                ))
            }
        };
        if self.first_only {
            self.steps.truncate(1);
        }
        self.next = 0;
        self.start_next(ctx)
    }

    fn on_running(&mut self, ctx: &mut dyn Context) -> NodeResult {
        match ctx.backend()?.poll()? {
            Motion::Moving { .. } => Ok(Status::Running),
            Motion::Done | Motion::Idle => self.start_next(ctx),
            Motion::Failed(reason) => {
                ctx.log(&format!("step {} failed: {reason}", self.next));
                Ok(Status::Failure)
            }
        }
    }

    fn on_halted(&mut self, ctx: &mut dyn Context) -> Result<(), NodeError> {
        ctx.backend()?.stop()?;
        Ok(())
    }
}
