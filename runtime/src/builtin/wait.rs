use tuck_api::{Context, Manifest, Node, NodeError, NodeResult, NodeType, Params, Status};

/// Runs for a fixed time on the executor's clock (a hand-driven clock in tests).
pub struct Wait {
    seconds: f64,
    until: f64,
}

impl Wait {
    pub const SECONDS: &'static str = "seconds";
}

impl NodeType for Wait {
    fn manifest() -> Manifest {
        Manifest::action(
            "Wait",
            "Running for `seconds`, then Success; halting it cancels the wait",
        )
        .param(Self::SECONDS, 1.0, "how long to wait, seconds")
        .range(0.0, 86_400.0)
    }

    fn create(params: &Params) -> Result<Self, NodeError> {
        Ok(Wait {
            seconds: params.get(Self::SECONDS)?,
            until: 0.0,
        })
    }
}

impl Node for Wait {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        self.until = ctx.now_s() + self.seconds;
        self.on_running(ctx)
    }

    fn on_running(&mut self, ctx: &mut dyn Context) -> NodeResult {
        Ok(if ctx.now_s() >= self.until {
            Status::Success
        } else {
            Status::Running
        })
    }
}
