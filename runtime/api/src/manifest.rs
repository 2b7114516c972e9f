//! What a node declares about itself before any instance exists, so a tree can be checked before anything
//! is built: name, doc, ports and parameters.

use crate::error::NodeError;
use crate::value::{FromValue, Ty, Value};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Whether a node acts on the world (may run for several ticks) or only checks a condition.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NodeKind {
    Action,
    Condition,
}

/// A blackboard port. Inputs accept a `"{key}"` reference or, when the type has one, a literal; outputs only a key.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PortSpec {
    pub name: String,
    pub ty: Ty,
    pub doc: String,
    /// Inputs only: a required port must be connected in the tree.
    pub required: bool,
    /// Outputs only: the port carries the simulator's ground truth. Only nodes that declare reading ground
    /// truth may read a key it writes (the runtime refuses the others).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub ground_truth: bool,
}

/// A parameter: a literal fixed when the tree is loaded and read once, at construction.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParamSpec {
    pub name: String,
    pub ty: Ty,
    pub doc: String,
    /// `None`: the tree must set it.
    pub default: Option<Value>,
    /// Inclusive numeric range, checked at load time for `Int` and `Float` parameters.
    pub range: Option<(f64, f64)>,
    /// Allowed values of a `Text` parameter; empty means any.
    pub choices: Vec<String>,
    /// A `Text` parameter that names a registry entry (planner, forward model, pose model, segmenter): the
    /// loader checks the name against the registry (with "did you mean"), and what it names is built
    /// before the first tick.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refers: Option<Refers>,
}

/// What registry entry a parameter names.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Refers {
    /// A spreading planner (`Registrar::planner`).
    Planner,
    /// A forward model (`Registrar::forward_model`), or `backend`: the backend's own.
    ForwardModel,
    /// A pose model (`Registrar::pose_model`).
    PoseModel,
    /// A prompted segmenter (`Registrar::segmenter`).
    Segmenter,
}

/// When a node reads the simulator's ground truth (besides through a model it names that reads it).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TruthUse {
    /// Whatever its parameters.
    Always,
    /// When this `Bool` parameter is true (an ablation switch).
    When(String),
}

impl Refers {
    /// The word messages use for the entry.
    pub fn what(self) -> &'static str {
        match self {
            Refers::Planner => "planner",
            Refers::ForwardModel => "forward model",
            Refers::PoseModel => "pose model",
            Refers::Segmenter => "segmenter",
        }
    }
}

/// A node type's self-description; `tuck nodes` prints these and the loader validates trees against them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub name: String,
    pub kind: NodeKind,
    pub doc: String,
    pub inputs: Vec<PortSpec>,
    pub outputs: Vec<PortSpec>,
    pub params: Vec<ParamSpec>,
    /// When the node reads ground truth; a parameter that [`Refers`] to a model registered as reading it
    /// counts too. A node that declares nothing here cannot read a ground-truth key.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ground_truth: Vec<TruthUse>,
}

impl Manifest {
    /// A node that acts (it may return `Running`).
    pub fn action(name: &str, doc: &str) -> Self {
        Self::new(name, NodeKind::Action, doc)
    }

    /// A node that only checks something and answers `Success` or `Failure` at once.
    pub fn condition(name: &str, doc: &str) -> Self {
        Self::new(name, NodeKind::Condition, doc)
    }

    fn new(name: &str, kind: NodeKind, doc: &str) -> Self {
        Manifest {
            name: name.to_string(),
            kind,
            doc: doc.to_string(),
            inputs: Vec::new(),
            outputs: Vec::new(),
            params: Vec::new(),
            ground_truth: Vec::new(),
        }
    }

    /// Declares that the node reads the simulator's ground truth, whatever its parameters.
    pub fn uses_ground_truth(mut self) -> Self {
        self.ground_truth.push(TruthUse::Always);
        self
    }

    /// Declares that the node reads ground truth when the `Bool` parameter `param` is true.
    pub fn uses_ground_truth_when(mut self, param: &str) -> Self {
        self.ground_truth.push(TruthUse::When(param.to_string()));
        self
    }

    /// Whether the node, with these parameters, reads ground truth by its own declaration (the models its
    /// parameters name are the registry's to add).
    pub fn declares_ground_truth(&self, params: &Params) -> bool {
        self.ground_truth.iter().any(|u| match u {
            TruthUse::Always => true,
            TruthUse::When(p) => matches!(params.values.get(p), Some(Value::Bool(true))),
        })
    }

    /// Marks the last added output port as carrying the simulator's ground truth.
    pub fn ground_truth_output(mut self) -> Self {
        if let Some(p) = self.outputs.last_mut() {
            p.ground_truth = true;
        }
        self
    }

    /// A required input port.
    pub fn input(mut self, name: &str, ty: Ty, doc: &str) -> Self {
        self.inputs.push(PortSpec {
            name: name.into(),
            ty,
            doc: doc.into(),
            required: true,
            ground_truth: false,
        });
        self
    }

    /// An input port the tree may leave unconnected.
    pub fn optional_input(mut self, name: &str, ty: Ty, doc: &str) -> Self {
        self.inputs.push(PortSpec {
            name: name.into(),
            ty,
            doc: doc.into(),
            required: false,
            ground_truth: false,
        });
        self
    }

    /// An output port; unconnected outputs are simply not written.
    pub fn output(mut self, name: &str, ty: Ty, doc: &str) -> Self {
        self.outputs.push(PortSpec {
            name: name.into(),
            ty,
            doc: doc.into(),
            required: false,
            ground_truth: false,
        });
        self
    }

    /// A parameter with a default; its type is the default's.
    pub fn param(mut self, name: &str, default: impl Into<Value>, doc: &str) -> Self {
        let default = default.into();
        self.params.push(ParamSpec {
            name: name.into(),
            ty: default.ty(),
            doc: doc.into(),
            default: Some(default),
            range: None,
            choices: Vec::new(),
            refers: None,
        });
        self
    }

    /// A parameter the tree must set.
    pub fn required_param(mut self, name: &str, ty: Ty, doc: &str) -> Self {
        self.params.push(ParamSpec {
            name: name.into(),
            ty,
            doc: doc.into(),
            default: None,
            range: None,
            choices: Vec::new(),
            refers: None,
        });
        self
    }

    /// Restricts the last added numeric parameter to `min..=max`.
    pub fn range(mut self, min: f64, max: f64) -> Self {
        if let Some(p) = self.params.last_mut() {
            p.range = Some((min, max));
        }
        self
    }

    /// Restricts the last added text parameter to a set of words.
    pub fn choices(mut self, words: &[&str]) -> Self {
        if let Some(p) = self.params.last_mut() {
            p.choices = words.iter().map(|w| w.to_string()).collect();
        }
        self
    }

    /// Marks the last added text parameter as the name of a registry entry of that kind.
    pub fn refers(mut self, kind: Refers) -> Self {
        if let Some(p) = self.params.last_mut() {
            p.refers = Some(kind);
        }
        self
    }

    pub fn find_input(&self, name: &str) -> Option<&PortSpec> {
        self.inputs.iter().find(|p| p.name == name)
    }

    pub fn find_output(&self, name: &str) -> Option<&PortSpec> {
        self.outputs.iter().find(|p| p.name == name)
    }

    pub fn find_param(&self, name: &str) -> Option<&ParamSpec> {
        self.params.iter().find(|p| p.name == name)
    }
}

impl ParamSpec {
    /// Checks a literal against the type, range and choices; the message says what is allowed.
    pub fn check(&self, value: &Value) -> Result<(), String> {
        if !self.ty.accepts(value.ty()) {
            return Err(format!("expected {}, found {}", self.ty, value.ty()));
        }
        if let Some((min, max)) = self.range {
            let x = match value {
                Value::Int(i) => *i as f64,
                Value::Float(f) => *f,
                _ => return Ok(()),
            };
            if !(min..=max).contains(&x) {
                return Err(format!("{x} is outside the allowed range {min}..={max}"));
            }
        }
        if let (false, Value::Text(word)) = (self.choices.is_empty(), value) {
            if !self.choices.iter().any(|c| c == word) {
                return Err(format!(
                    "\"{word}\" is not one of {}",
                    self.choices.join(", ")
                ));
            }
        }
        Ok(())
    }
}

/// A node's parameters as the tree set them, with manifest defaults filled in. Read once, at construction.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Params {
    pub values: BTreeMap<String, Value>,
}

impl Params {
    /// A typed read; the error names the parameter and both types.
    pub fn get<T: FromValue>(&self, name: &str) -> Result<T, NodeError> {
        let value = self
            .values
            .get(name)
            .ok_or_else(|| NodeError::Param(format!("parameter `{name}` is not set")))?;
        T::from_value(value.clone()).ok_or_else(|| {
            NodeError::Param(format!(
                "parameter `{name}` must be {}, found {}",
                T::TY,
                value.ty()
            ))
        })
    }
}
