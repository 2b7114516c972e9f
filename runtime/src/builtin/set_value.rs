use tuck_api::{
    Context, Manifest, Node, NodeError, NodeResult, NodeType, Params, Status, Ty, Value,
};

/// Writes a literal to the blackboard.
pub struct SetValue {
    value: Value,
}

impl SetValue {
    pub const VALUE: &'static str = "value";
    pub const OUTPUT: &'static str = "output";
}

impl NodeType for SetValue {
    fn manifest() -> Manifest {
        Manifest::action(
            "SetValue",
            "writes the literal `value` to `output`, then Success",
        )
        .required_param(Self::VALUE, Ty::Any, "the literal to write")
        .output(Self::OUTPUT, Ty::Any, "where to write it")
    }

    fn create(params: &Params) -> Result<Self, NodeError> {
        Ok(SetValue {
            value: params.get(Self::VALUE)?,
        })
    }
}

impl Node for SetValue {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        ctx.output(Self::OUTPUT, self.value.clone())?;
        Ok(Status::Success)
    }
}
