use tuck_api::{Context, Manifest, Node, NodeError, NodeResult, NodeType, Params, Status, Ty};

/// Writes a line to the run log (and the console), optionally with a blackboard value.
pub struct LogMessage {
    message: String,
}

impl LogMessage {
    pub const MESSAGE: &'static str = "message";
    pub const VALUE: &'static str = "value";
}

impl NodeType for LogMessage {
    fn manifest() -> Manifest {
        Manifest::action(
            "LogMessage",
            "writes `message` (and `value`, when connected) to the run log, then Success",
        )
        .required_param(Self::MESSAGE, Ty::Text, "the line to log")
        .optional_input(Self::VALUE, Ty::Any, "a value to append")
    }

    fn create(params: &Params) -> Result<Self, NodeError> {
        Ok(LogMessage {
            message: params.get(Self::MESSAGE)?,
        })
    }
}

impl Node for LogMessage {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        let line = match ctx.read(Self::VALUE)? {
            Some(value) => format!("{} {}", self.message, crate::runlog::brief(value)),
            None => self.message.clone(),
        };
        ctx.log(&line);
        Ok(Status::Success)
    }
}
