use tuck_api::{Context, Manifest, Node, NodeError, NodeResult, NodeType, Params, Status, Ty};

/// A numeric condition between two inputs (blackboard keys or literals).
pub struct Compare {
    op: Op,
}

#[derive(Clone, Copy)]
enum Op {
    Lt,
    Le,
    Eq,
    Ne,
    Ge,
    Gt,
}

impl Compare {
    pub const A: &'static str = "a";
    pub const B: &'static str = "b";
    pub const OP: &'static str = "op";
}

impl NodeType for Compare {
    fn manifest() -> Manifest {
        Manifest::condition("Compare", "Success when `a op b` holds, Failure otherwise")
            .input(Self::A, Ty::Float, "left operand")
            .input(Self::B, Ty::Float, "right operand")
            .param(Self::OP, ">=", "comparison")
            .choices(&["<", "<=", "==", "!=", ">=", ">"])
    }

    fn create(params: &Params) -> Result<Self, NodeError> {
        let op = match params.get::<String>(Self::OP)?.as_str() {
            "<" => Op::Lt,
            "<=" => Op::Le,
            "==" => Op::Eq,
            "!=" => Op::Ne,
            ">=" => Op::Ge,
            ">" => Op::Gt,
            other => return Err(NodeError::Param(format!("unknown comparison `{other}`"))),
        };
        Ok(Compare { op })
    }
}

impl Node for Compare {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        let a: f64 = ctx.input(Self::A)?;
        let b: f64 = ctx.input(Self::B)?;
        let holds = match self.op {
            Op::Lt => a < b,
            Op::Le => a <= b,
            Op::Eq => a == b,
            Op::Ne => a != b,
            Op::Ge => a >= b,
            Op::Gt => a > b,
        };
        Ok(if holds {
            Status::Success
        } else {
            Status::Failure
        })
    }
}
