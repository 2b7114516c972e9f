//! Test leaves that ship: `Script` plays a scripted list of statuses and logs its lifecycle, `Check` is the
//! same as a condition, so a tree's logic can be tested without a robot or the simulator.

use tuck_api::{Context, Manifest, Node, NodeError, NodeResult, NodeType, Params, Status, Ty};

/// `Script(script: "RRS|F")`: activations separated by `|`, one letter per tick (R running, S success,
/// F failure, E error, P panic); the last letter of an activation repeats, the last activation too. Logs
/// `start`, `running` and `halted`, and writes `ticks`.
pub struct Script {
    activations: Vec<Vec<char>>,
    activation: usize,
    tick: usize,
}

impl NodeType for Script {
    fn manifest() -> Manifest {
        Manifest::action(
            "Script",
            "testing: plays a script of statuses, one letter a tick, and logs its lifecycle",
        )
        .required_param(
            "script",
            Ty::Text,
            "letters R (running) S (success) F (failure) E (error) P (panic), activations split by |",
        )
            .output("ticks", Ty::Int, "ticks of this activation so far")
    }

    fn create(params: &Params) -> Result<Self, NodeError> {
        let text: String = params.get("script")?;
        // A mistyped script is the tree's mistake, found when the tree is built.
        if let Some(bad) = text.chars().find(|c| !"RSFEP|".contains(*c)) {
            return Err(NodeError::Param(format!(
                "`script` takes the letters R S F E P and |, found `{bad}` in \"{text}\""
            )));
        }
        if text.split('|').any(str::is_empty) {
            return Err(NodeError::Param(format!(
                "`script` has an empty activation in \"{text}\""
            )));
        }
        Ok(Script {
            activations: text.split('|').map(|a| a.chars().collect()).collect(),
            activation: 0,
            tick: 0,
        })
    }
}

impl Script {
    fn play(&mut self, ctx: &mut dyn Context) -> NodeResult {
        let act = &self.activations[self
            .activation
            .saturating_sub(1)
            .min(self.activations.len() - 1)];
        let letter = act.get(self.tick).or(act.last()).copied().unwrap_or('S');
        self.tick += 1;
        ctx.output("ticks", self.tick as i64)?;
        match letter {
            'R' => Ok(Status::Running),
            'S' => Ok(Status::Success),
            'F' => Ok(Status::Failure),
            'E' => Err(NodeError::Data("scripted error".into())),
            'P' => panic!("scripted panic"),
            other => Err(NodeError::Logic(format!("bad script letter {other}"))),
        }
    }
}

impl Node for Script {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        ctx.log("start");
        self.tick = 0;
        self.activation += 1;
        self.play(ctx)
    }

    fn on_running(&mut self, ctx: &mut dyn Context) -> NodeResult {
        ctx.log("running");
        self.play(ctx)
    }

    fn on_halted(&mut self, ctx: &mut dyn Context) -> Result<(), NodeError> {
        ctx.log("halted");
        Ok(())
    }
}

/// `Check(script: "S|F")`: a Script registered as a condition node.
pub struct Check(Script);

impl NodeType for Check {
    fn manifest() -> Manifest {
        let mut m = Manifest::condition("Check", "testing: a Script as a condition node");
        let script = Script::manifest();
        m.params = script.params;
        m.outputs = script.outputs;
        m
    }
    fn create(params: &Params) -> Result<Self, NodeError> {
        Script::create(params).map(Check)
    }
}

impl Node for Check {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        self.0.on_start(ctx)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tuck_api::Value;

    fn script(text: &str) -> Result<Script, NodeError> {
        let mut params = Params::default();
        params
            .values
            .insert("script".into(), Value::Text(text.into()));
        Script::create(&params)
    }

    #[test]
    fn a_mistyped_script_is_refused_when_the_tree_is_built() {
        assert!(script("RRS|F").is_ok());
        let e = script("RX").err().unwrap().to_string();
        assert!(e.contains("found `X`"), "{e}");
        let e = script("S||F").err().unwrap().to_string();
        assert!(e.contains("empty activation"), "{e}");
    }
}
