//! Every node type, backend and forward model the run can use, with who registered it.

use crate::error::PluginError;
use std::collections::BTreeMap;
use std::sync::Arc;
use tuck_api::plugin::{
    BackendFactory, ModelFactory, NodeFactory, PlannerFactory, PoseModelFactory, RegisterFn,
    SegmenterFactory,
};
use tuck_api::{Manifest, Models, NodeError, Params, PoseModel, Refers, Registrar, SegmentModel};

pub struct RegisteredNode {
    pub manifest: Manifest,
    pub factory: NodeFactory,
    pub origin: String,
}

pub struct RegisteredBackend {
    pub doc: String,
    pub factory: BackendFactory,
    pub origin: String,
}

pub struct RegisteredModel {
    pub doc: String,
    pub factory: ModelFactory,
    pub origin: String,
}

pub struct RegisteredPlanner {
    pub doc: String,
    pub factory: PlannerFactory,
    pub origin: String,
}

/// A pose model or segmenter, as registered.
pub struct RegisteredPerception<F> {
    pub doc: String,
    pub factory: F,
    pub origin: String,
    pub reads_ground_truth: bool,
}

/// The merged registrations of the built-in and loaded plugins.
#[derive(Default)]
pub struct Registry {
    pub nodes: BTreeMap<String, RegisteredNode>,
    pub backends: BTreeMap<String, RegisteredBackend>,
    pub models: BTreeMap<String, Arc<RegisteredModel>>,
    pub planners: BTreeMap<String, RegisteredPlanner>,
    pub pose_models: BTreeMap<String, RegisteredPerception<PoseModelFactory>>,
    pub segmenters: BTreeMap<String, RegisteredPerception<SegmenterFactory>>,
    /// Canonical paths of the dynamic plugins loaded so far, so a library named twice loads once.
    pub(crate) loaded: Vec<std::path::PathBuf>,
}

impl Registry {
    /// An empty registry: no nodes at all (tests use it to register exactly what they need).
    pub fn empty() -> Self {
        Self::default()
    }

    /// The registry with the runtime's own nodes (see [`crate::builtin`]).
    pub fn with_core() -> Self {
        Self::with_plugins(&[])
    }

    /// The runtime's own nodes plus `plugins`, each `(origin, register)` called statically — how an
    /// application links its plugins.
    pub fn with_plugins(plugins: &[(&str, RegisterFn)]) -> Self {
        let mut registry = Self::empty();
        let core: (&str, RegisterFn) =
            ("built-in tuck-runtime core", crate::builtin::register_core);
        for (origin, register) in std::iter::once(&core).chain(plugins) {
            let mut registrar = Registrar::new(origin);
            // Linked into the program: a failure here is a bug that every test would show.
            register(&mut registrar).unwrap_or_else(|e| panic!("built-in plugin {origin}: {e}"));
            registry
                .add(registrar)
                .unwrap_or_else(|e| panic!("built-in plugin {origin}: {e}"));
        }
        registry
    }

    /// `Ok` when `word` names a registered entry of `kind` (`backend`, the backend's own model, counts as a
    /// forward model); the error lists what is registered, with "did you mean" for a near miss.
    pub fn check_reference(&self, kind: Refers, word: &str) -> Result<(), String> {
        let known: Vec<&str> = match kind {
            Refers::Planner => self.planners.keys().map(String::as_str).collect(),
            Refers::ForwardModel => std::iter::once("backend")
                .chain(self.models.keys().map(String::as_str))
                .collect(),
            Refers::PoseModel => self.pose_models.keys().map(String::as_str).collect(),
            Refers::Segmenter => self.segmenters.keys().map(String::as_str).collect(),
        };
        if known.contains(&word) {
            return Ok(());
        }
        Err(format!(
            "unknown {} `{word}`{}; available: {}",
            kind.what(),
            closest(word, known.iter().copied()),
            known.join(", ")
        ))
    }

    /// Merges a plugin's registrations; nothing is added when any name is already taken.
    pub fn add(&mut self, registrar: Registrar) -> Result<(), PluginError> {
        let origin = registrar.origin().to_string();
        let taken = |kind: &'static str, name: &str, owner: &str| PluginError::Duplicate {
            origin: origin.clone(),
            kind,
            name: name.to_string(),
            owner: owner.to_string(),
        };
        for e in &registrar.nodes {
            if let Some(existing) = self.nodes.get(&e.manifest.name) {
                return Err(taken("node", &e.manifest.name, &existing.origin));
            }
            if crate::tree::CONTROL_NODES.contains(&e.manifest.name.as_str()) {
                return Err(PluginError::Register {
                    origin: origin.clone(),
                    reason: format!("`{}` is a reserved control-node name", e.manifest.name),
                });
            }
        }
        for e in &registrar.backends {
            if let Some(existing) = self.backends.get(&e.name) {
                return Err(taken("backend", &e.name, &existing.origin));
            }
        }
        for e in &registrar.models {
            if let Some(existing) = self.models.get(&e.name) {
                return Err(taken("forward model", &e.name, &existing.origin));
            }
        }
        for e in &registrar.planners {
            if let Some(existing) = self.planners.get(&e.name) {
                return Err(taken("planner", &e.name, &existing.origin));
            }
        }
        for e in &registrar.pose_models {
            if let Some(existing) = self.pose_models.get(&e.name) {
                return Err(taken("pose model", &e.name, &existing.origin));
            }
        }
        for e in &registrar.segmenters {
            if let Some(existing) = self.segmenters.get(&e.name) {
                return Err(taken("segmenter", &e.name, &existing.origin));
            }
        }
        let Registrar {
            nodes,
            backends,
            models,
            planners,
            pose_models,
            segmenters,
            ..
        } = registrar;
        for e in pose_models {
            self.pose_models.insert(
                e.name,
                RegisteredPerception {
                    doc: e.doc,
                    factory: e.factory,
                    origin: origin.clone(),
                    reads_ground_truth: e.reads_ground_truth,
                },
            );
        }
        for e in segmenters {
            self.segmenters.insert(
                e.name,
                RegisteredPerception {
                    doc: e.doc,
                    factory: e.factory,
                    origin: origin.clone(),
                    reads_ground_truth: e.reads_ground_truth,
                },
            );
        }
        for e in planners {
            self.planners.insert(
                e.name,
                RegisteredPlanner {
                    doc: e.doc,
                    factory: e.factory,
                    origin: origin.clone(),
                },
            );
        }
        for e in nodes {
            let name = e.manifest.name.clone();
            self.nodes.insert(
                name,
                RegisteredNode {
                    manifest: e.manifest,
                    factory: e.factory,
                    origin: origin.clone(),
                },
            );
        }
        for e in backends {
            self.backends.insert(
                e.name,
                RegisteredBackend {
                    doc: e.doc,
                    factory: e.factory,
                    origin: origin.clone(),
                },
            );
        }
        for e in models {
            self.models.insert(
                e.name,
                Arc::new(RegisteredModel {
                    doc: e.doc,
                    factory: e.factory,
                    origin: origin.clone(),
                }),
            );
        }
        Ok(())
    }

    pub fn manifest(&self, name: &str) -> Option<&Manifest> {
        self.nodes.get(name).map(|n| &n.manifest)
    }

    /// Whether a node of type `manifest` with `params` reads the simulator's ground truth: by its own
    /// declaration, or through a pose model or segmenter a parameter names that is registered as reading it.
    pub fn node_reads_ground_truth(&self, manifest: &Manifest, params: &Params) -> bool {
        manifest.declares_ground_truth(params)
            || manifest
                .params
                .iter()
                .any(|p| match (p.refers, params.values.get(&p.name)) {
                    (Some(kind), Some(tuck_api::Value::Text(word))) => {
                        self.reads_ground_truth(kind, word)
                    }
                    _ => false,
                })
    }
}

/// The registered pose model or segmenter called `name` in `map`, or the loader's "unknown …, did you mean"
/// message for it.
fn perception_entry<'a, F>(
    registry: &Registry,
    map: &'a BTreeMap<String, RegisteredPerception<F>>,
    kind: Refers,
    name: &str,
) -> Result<&'a RegisteredPerception<F>, NodeError> {
    map.get(name).ok_or_else(|| {
        NodeError::Data(
            registry
                .check_reference(kind, name)
                .err()
                .unwrap_or_default(),
        )
    })
}

impl Models for Registry {
    fn build_pose_model(
        &self,
        name: &str,
        params: &Params,
    ) -> Result<Box<dyn PoseModel>, NodeError> {
        let entry = perception_entry(self, &self.pose_models, Refers::PoseModel, name)?;
        (entry.factory)(params)
            .map_err(|e| tuck_api::perception::build_error("pose model", name, e))
    }

    fn build_segmenter(
        &self,
        name: &str,
        params: &Params,
    ) -> Result<Box<dyn SegmentModel>, NodeError> {
        let entry = perception_entry(self, &self.segmenters, Refers::Segmenter, name)?;
        (entry.factory)(params).map_err(|e| tuck_api::perception::build_error("segmenter", name, e))
    }

    fn reads_ground_truth(&self, kind: Refers, name: &str) -> bool {
        match kind {
            Refers::PoseModel => self
                .pose_models
                .get(name)
                .is_some_and(|e| e.reads_ground_truth),
            Refers::Segmenter => self
                .segmenters
                .get(name)
                .is_some_and(|e| e.reads_ground_truth),
            Refers::Planner | Refers::ForwardModel => false,
        }
    }
}

/// ` (did you mean `X`?)` for a near miss, by edit distance.
pub(crate) fn closest<'a>(name: &str, candidates: impl Iterator<Item = &'a str>) -> String {
    let name = name.to_lowercase();
    candidates
        .map(|c| (strsim::levenshtein(&name, &c.to_lowercase()), c))
        .filter(|(d, _)| *d <= 2.max(name.len() / 4))
        .min()
        .map(|(_, c)| format!(" (did you mean `{c}`?)"))
        .unwrap_or_default()
}
