//! What a leaf sees while it runs: the blackboard through its port bindings, the backend, forward models,
//! the clock and the observers. Nothing here may panic: a panic in host code called from a plugin would
//! unwind into the plugin's guard, which cannot catch a foreign panic.

use super::clock::Clock;
use crate::observer::Observer;
use crate::registry::Registry;
use std::collections::BTreeMap;
use tuck_api::{
    Backend, Context, ForwardModel, Manifest, NodeError, Planner, Refers, SpreadingPlan,
    SpreadingProblem, Value,
};

/// Index of a blackboard entry; entries are interned per (scope, key) while the tree is lowered.
pub type EntryId = usize;

/// A port's source after subtree remapping is resolved.
#[derive(Clone, Debug)]
pub enum Resolved {
    Entry(EntryId),
    Literal(Value),
}

/// Every blackboard entry of every scope, flat: scopes only decide which entry a key names.
#[derive(Default)]
pub struct Blackboard {
    pub names: Vec<String>,
    pub values: Vec<Option<Value>>,
    /// Entries written by a port that carries ground truth (Observe's `truth`).
    pub truth: std::collections::BTreeSet<EntryId>,
}

impl Blackboard {
    pub fn intern(&mut self, name: String) -> EntryId {
        if let Some(i) = self.names.iter().position(|n| *n == name) {
            return i;
        }
        self.names.push(name);
        self.values.push(None);
        self.names.len() - 1
    }

    pub fn get(&self, id: EntryId) -> Option<&Value> {
        self.values.get(id).and_then(Option::as_ref)
    }

    pub fn by_name(&self, name: &str) -> Option<&Value> {
        self.names
            .iter()
            .position(|n| n == name)
            .and_then(|i| self.get(i))
    }
}

/// The run's shared state that every node reaches through its context.
pub struct World<'r> {
    pub blackboard: Blackboard,
    pub backend: Option<Box<dyn Backend>>,
    pub registry: &'r Registry,
    pub models: BTreeMap<String, Box<dyn ForwardModel>>,
    pub planners: BTreeMap<String, Box<dyn Planner>>,
    pub clock: Box<dyn Clock>,
    pub observers: Vec<Box<dyn Observer>>,
}

impl World<'_> {
    pub fn now(&self) -> f64 {
        self.clock.now_s()
    }

    /// Builds the planner or forward model `name` into the run's cache (checks that the backend has its own
    /// model, for `backend`), so what a node is configured with fails before the first tick, not mid-task.
    pub fn prepare(&mut self, kind: Refers, name: &str) -> Result<(), String> {
        match kind {
            Refers::ForwardModel if name == "backend" => match self.backend.as_deref_mut() {
                Some(b) => match b.forward_model() {
                    Some(_) => Ok(()),
                    None => Err(format!(
                        "forward model `backend`: the `{}` backend offers no forward model of its own (only a simulator can)",
                        b.name()
                    )),
                },
                None => Err(
                    "forward model `backend`: the backend's own model needs a backend; run with --backend sim"
                        .into(),
                ),
            },
            Refers::ForwardModel => self
                .build_model(name)
                .map_err(|e| described("forward model", name, e)),
            Refers::Planner => self
                .build_planner(name)
                .map_err(|e| described("planner", name, e)),
            // Built with the node that names them (each from its node's parameters), already.
            Refers::PoseModel | Refers::Segmenter => {
                self.registry.check_reference(kind, name)
            }
        }
    }

    /// The forward model `name` into the run's cache, built on first use.
    fn build_model(&mut self, name: &str) -> Result<(), NodeError> {
        if !self.models.contains_key(name) {
            let Some(entry) = self.registry.models.get(name) else {
                return Err(NodeError::Data(format!(
                    "no forward model `{name}` is registered; known: {}",
                    names(&self.registry.models)
                )));
            };
            let model = (entry.factory)()?;
            self.models.insert(name.to_string(), model);
        }
        Ok(())
    }

    /// The planner `name` into the run's cache, built on first use.
    fn build_planner(&mut self, name: &str) -> Result<(), NodeError> {
        if !self.planners.contains_key(name) {
            let Some(entry) = self.registry.planners.get(name) else {
                return Err(NodeError::Data(format!(
                    "no planner `{name}` is registered; known: {} (load another with --plugin)",
                    names(&self.registry.planners)
                )));
            };
            let planner = (entry.factory)()?;
            self.planners.insert(name.to_string(), planner);
        }
        Ok(())
    }

    pub fn set(&mut self, id: EntryId, value: Value) {
        let t = self.now();
        if let Some(name) = self.blackboard.names.get(id) {
            for o in &mut self.observers {
                o.on_write(t, name, &value);
            }
        }
        if let Some(slot) = self.blackboard.values.get_mut(id) {
            *slot = Some(value);
        }
    }

    pub fn log(&mut self, path: &str, message: &str) {
        let t = self.now();
        for o in &mut self.observers {
            o.on_log(t, path, message);
        }
    }
}

/// The ports of one leaf, resolved to blackboard entries or literals.
pub struct Bindings {
    pub manifest: Manifest,
    pub inputs: BTreeMap<String, Resolved>,
    pub outputs: BTreeMap<String, EntryId>,
    /// The node declared reading ground truth (itself or through a model it names): only then may it read
    /// an entry in [`Blackboard::truth`].
    pub reads_ground_truth: bool,
}

pub struct LeafCtx<'a, 'r> {
    pub world: &'a mut World<'r>,
    pub bindings: &'a Bindings,
    pub path: &'a str,
}

/// The registered names of one kind, for "known: …" in an error.
/// A build error of a model or planner the tree names, with what it is; a missing name says so itself.
fn described(what: &str, name: &str, e: NodeError) -> String {
    match e {
        NodeError::Model(m) => format!("{what} `{name}`: {m}"),
        other => other.to_string(),
    }
}

fn names<V>(entries: &BTreeMap<String, V>) -> String {
    entries
        .keys()
        .map(String::as_str)
        .collect::<Vec<_>>()
        .join(", ")
}

impl Context for LeafCtx<'_, '_> {
    fn read(&self, port: &str) -> Result<Option<&Value>, NodeError> {
        if self.bindings.manifest.find_input(port).is_none() {
            return Err(NodeError::Port(format!(
                "`{port}` is not an input port of {}",
                self.bindings.manifest.name
            )));
        }
        Ok(match self.bindings.inputs.get(port) {
            None => None,
            Some(Resolved::Literal(v)) => Some(v),
            Some(Resolved::Entry(id)) => {
                if !self.bindings.reads_ground_truth && self.world.blackboard.truth.contains(id) {
                    return Err(NodeError::Port(format!(
                        "input `{port}` of {} is connected to `{{{}}}`, the simulator's ground truth, but the node does not declare reading it (a node declares it in its manifest, or names a model registered as reading it, e.g. pose.sim); disconnect `{port}`",
                        self.bindings.manifest.name,
                        self.world.blackboard.names.get(*id).map_or("?", String::as_str)
                    )));
                }
                self.world.blackboard.get(*id)
            }
        })
    }

    fn write(&mut self, port: &str, value: Value) -> Result<(), NodeError> {
        let Some(spec) = self.bindings.manifest.find_output(port) else {
            return Err(NodeError::Port(format!(
                "`{port}` is not an output port of {}",
                self.bindings.manifest.name
            )));
        };
        let written = value.ty();
        let Some(value) = value.coerce(spec.ty) else {
            return Err(NodeError::Port(format!(
                "output `{port}` is {}, the node wrote {written}",
                spec.ty
            )));
        };
        if let Some(&id) = self.bindings.outputs.get(port) {
            self.world.set(id, value);
        }
        Ok(())
    }

    fn backend(&mut self) -> Result<&mut dyn Backend, NodeError> {
        match self.world.backend.as_deref_mut() {
            Some(b) => Ok(b),
            None => Err(NodeError::Data(format!(
                "{} needs a backend; run the tree with --backend NAME",
                self.bindings.manifest.name
            ))),
        }
    }

    fn forward_model(&mut self, name: &str) -> Result<&mut dyn ForwardModel, NodeError> {
        self.world.build_model(name)?;
        match self.world.models.get_mut(name) {
            Some(m) => Ok(m.as_mut()),
            None => Err(NodeError::Logic(format!(
                "forward model `{name}` vanished from the cache"
            ))),
        }
    }

    fn plan_spreading(
        &mut self,
        planner: &str,
        model: &str,
        problem: &SpreadingProblem,
    ) -> Result<SpreadingPlan, NodeError> {
        self.world.build_planner(planner)?;
        // The model is taken out of the cache while the planner runs, so both can be borrowed.
        let mut own: Box<dyn ForwardModel> = if model == "backend" {
            let backend = self.backend()?;
            let name = backend.name().to_string();
            backend.forward_model().ok_or_else(|| {
                NodeError::Data(format!(
                    "the `{name}` backend offers no forward model of its own (only a simulator can)"
                ))
            })?
        } else {
            self.forward_model(model)?;
            self.world.models.remove(model).ok_or_else(|| {
                NodeError::Logic(format!("forward model `{model}` vanished from the cache"))
            })?
        };
        let result = match self.world.planners.get_mut(planner) {
            Some(p) => p.plan(problem, own.as_mut()).map_err(NodeError::from),
            None => Err(NodeError::Logic(format!("planner `{planner}` vanished"))),
        };
        if model != "backend" {
            self.world.models.insert(model.to_string(), own);
        }
        result
    }

    fn now_s(&self) -> f64 {
        self.world.now()
    }

    fn path(&self) -> &str {
        self.path
    }

    fn input_key(&self, port: &str) -> Option<String> {
        match self.bindings.inputs.get(port)? {
            Resolved::Entry(id) => self.world.blackboard.names.get(*id).cloned(),
            Resolved::Literal(_) => None,
        }
    }

    fn log(&mut self, message: &str) {
        self.world.log(self.path, message);
    }
}
