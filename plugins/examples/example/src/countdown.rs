use tuck_api::{Context, Manifest, Node, NodeError, NodeResult, NodeType, Params, Status, Ty};

/// Counts down over several ticks, publishing what is left: the smallest node that shows `Running`, outputs
/// and halts.
pub struct ExampleCountdown {
    from: i64,
    left: i64,
}

impl ExampleCountdown {
    pub const FROM: &'static str = "from";
    pub const LEFT: &'static str = "left";
    pub const HALTED: &'static str = "halted";
}

impl NodeType for ExampleCountdown {
    fn manifest() -> Manifest {
        Manifest::action(
            "ExampleCountdown",
            "Running for `from` ticks, writing the ticks left, then Success",
        )
        .param(Self::FROM, 3, "ticks to count down")
        .range(0.0, 1e9)
        .output(Self::LEFT, Ty::Int, "ticks left")
        .output(
            Self::HALTED,
            Ty::Bool,
            "set to true when the countdown is halted",
        )
    }

    fn create(params: &Params) -> Result<Self, NodeError> {
        let from = params.get(Self::FROM)?;
        Ok(ExampleCountdown { from, left: from })
    }
}

impl Node for ExampleCountdown {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        self.left = self.from;
        self.on_running(ctx)
    }

    fn on_running(&mut self, ctx: &mut dyn Context) -> NodeResult {
        ctx.output(Self::LEFT, self.left)?;
        if self.left == 0 {
            return Ok(Status::Success);
        }
        self.left -= 1;
        Ok(Status::Running)
    }

    fn on_halted(&mut self, ctx: &mut dyn Context) -> Result<(), NodeError> {
        ctx.output(Self::HALTED, true)
    }
}
