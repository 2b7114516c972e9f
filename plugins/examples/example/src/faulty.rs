use tuck_api::{Context, Manifest, Node, NodeError, NodeResult, NodeType, Params};

/// Misbehaves on purpose, to show that a plugin's panic or error becomes a recorded Failure and never takes
/// the host down.
pub struct ExampleFaulty {
    mode: String,
}

impl NodeType for ExampleFaulty {
    fn manifest() -> Manifest {
        Manifest::action(
            "ExampleFaulty",
            "fails in the chosen way: `panic` panics, `error` returns an error",
        )
        .param("mode", "panic", "how to fail")
        .choices(&["panic", "error"])
    }

    fn create(params: &Params) -> Result<Self, NodeError> {
        Ok(ExampleFaulty {
            mode: params.get("mode")?,
        })
    }
}

impl Node for ExampleFaulty {
    fn on_start(&mut self, _ctx: &mut dyn Context) -> NodeResult {
        if self.mode == "panic" {
            panic!("ExampleFaulty panicked on purpose");
        }
        Err(NodeError::Data("ExampleFaulty failed on purpose".into()))
    }
}
