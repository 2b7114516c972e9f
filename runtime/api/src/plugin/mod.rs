//! How plugins declare themselves. A dynamic plugin exports a `#[repr(C)]` header the host checks before it
//! makes any Rust-ABI call, then one entry function that fills a [`Registrar`]. Built-in plugins call the same
//! `register` function statically.
//!
//! Panics never cross the boundary: every hook, factory and backend/model call that a registrar hands out
//! runs under `catch_unwind` in code monomorphised inside the plugin (each cdylib has its own std; a panic
//! unwinding into the host would abort it).

use crate::backend::{Backend, BackendOptions, Motion, Observation};
use crate::error::{BackendError, ModelError, NodeError, RegisterError};
use crate::manifest::{Manifest, Params, Refers};
use crate::model::{ForwardModel, GridAction, Latent, LevelMap};
use crate::node::{Context, Node, NodeResult, NodeType};
use crate::perception::{Frame, Models, PoseModel, Prompt, SegmentFailure, SegmentModel};
use crate::planner::{Planner, SpreadingPlan, SpreadingProblem};
use crate::value::{Grid, Keypoints, Manipulation, Mask};
use std::panic::{catch_unwind, AssertUnwindSafe};

mod guarded;
mod header;

pub use guarded::{guard, guarded_register, Guarded};
pub use header::*;

/// Signature of the entry function behind [`REGISTER_SYMBOL`].
pub type RegisterFn = fn(&mut Registrar) -> Result<(), RegisterError>;

/// Builds a node from checked parameters, with the registry's perception models at hand.
pub type NodeFactory =
    Box<dyn Fn(&Params, &dyn Models) -> Result<Box<dyn Node>, NodeError> + Send + Sync>;
/// Builds a pose model from the parameters of the node that names it.
pub type PoseModelFactory =
    Box<dyn Fn(&Params) -> Result<Box<dyn PoseModel>, ModelError> + Send + Sync>;
/// Builds a segmenter from the parameters of the node that names it.
pub type SegmenterFactory =
    Box<dyn Fn(&Params) -> Result<Box<dyn SegmentModel>, ModelError> + Send + Sync>;

/// A registered perception model (pose model or segmenter).
pub struct PerceptionEntry<F> {
    pub name: String,
    pub doc: String,
    pub factory: F,
    /// The model reads the simulator's ground truth (`pose.sim`, `segment.sim`): the node that names it
    /// is then a ground-truth reader, and only such a model is handed the truth.
    pub reads_ground_truth: bool,
}

impl<F> PerceptionEntry<F> {
    /// Declares that the model reads the simulator's ground truth.
    pub fn reads_ground_truth(&mut self) -> &mut Self {
        self.reads_ground_truth = true;
        self
    }
}

pub type PoseModelEntry = PerceptionEntry<PoseModelFactory>;
pub type SegmenterEntry = PerceptionEntry<SegmenterFactory>;
/// Builds a backend from the run's options.
pub type BackendFactory =
    Box<dyn Fn(&BackendOptions) -> Result<Box<dyn Backend>, BackendError> + Send + Sync>;
/// Builds a forward model on first use.
pub type ModelFactory = Box<dyn Fn() -> Result<Box<dyn ForwardModel>, ModelError> + Send + Sync>;
/// Builds a planner on first use.
pub type PlannerFactory = Box<dyn Fn() -> Result<Box<dyn Planner>, ModelError> + Send + Sync>;

pub struct PlannerEntry {
    pub name: String,
    pub doc: String,
    pub factory: PlannerFactory,
}

pub struct NodeEntry {
    pub manifest: Manifest,
    pub factory: NodeFactory,
}

pub struct BackendEntry {
    pub name: String,
    pub doc: String,
    pub factory: BackendFactory,
}

pub struct ModelEntry {
    pub name: String,
    pub doc: String,
    pub factory: ModelFactory,
}

/// What one plugin registers. The host merges registrars into its registry and refuses names already taken.
pub struct Registrar {
    origin: String,
    pub nodes: Vec<NodeEntry>,
    pub backends: Vec<BackendEntry>,
    pub models: Vec<ModelEntry>,
    pub planners: Vec<PlannerEntry>,
    pub pose_models: Vec<PoseModelEntry>,
    pub segmenters: Vec<SegmenterEntry>,
}

impl Registrar {
    /// `origin` says who registers (a path or `built-in <crate>`); error messages quote it.
    pub fn new(origin: &str) -> Self {
        Registrar {
            origin: origin.to_string(),
            nodes: Vec::new(),
            backends: Vec::new(),
            models: Vec::new(),
            planners: Vec::new(),
            pose_models: Vec::new(),
            segmenters: Vec::new(),
        }
    }

    pub fn origin(&self) -> &str {
        &self.origin
    }

    /// Registers a node type. Its hooks run behind the panic guard, compiled here, in the caller's crate.
    pub fn node<T: NodeType>(&mut self) -> Result<(), RegisterError> {
        let manifest = guard(T::manifest).map_err(RegisterError::Panic)?;
        validate_manifest(&manifest)?;
        if self.nodes.iter().any(|e| e.manifest.name == manifest.name) {
            return Err(RegisterError::Duplicate {
                kind: "node",
                name: manifest.name,
            });
        }
        let factory: NodeFactory = Box::new(|params: &Params, models: &dyn Models| {
            let node = guard(|| T::create_with(params, models)).map_err(NodeError::Panic)??;
            Ok(Box::new(Guarded(node)) as Box<dyn Node>)
        });
        self.nodes.push(NodeEntry { manifest, factory });
        Ok(())
    }

    /// Registers a backend (`tuck run --backend NAME`).
    pub fn backend<B, F>(&mut self, name: &str, doc: &str, factory: F) -> Result<(), RegisterError>
    where
        B: Backend + 'static,
        F: Fn(&BackendOptions) -> Result<B, BackendError> + Send + Sync + 'static,
    {
        if self.backends.iter().any(|e| e.name == name) {
            return Err(RegisterError::Duplicate {
                kind: "backend",
                name: name.into(),
            });
        }
        let factory: BackendFactory = Box::new(move |options: &BackendOptions| {
            let backend = guard(|| factory(options)).map_err(BackendError::Panic)??;
            Ok(Box::new(Guarded(backend)) as Box<dyn Backend>)
        });
        self.backends.push(BackendEntry {
            name: name.into(),
            doc: doc.into(),
            factory,
        });
        Ok(())
    }

    /// Registers a forward model that nodes reach by name through [`Context::forward_model`].
    pub fn forward_model<M, F>(
        &mut self,
        name: &str,
        doc: &str,
        factory: F,
    ) -> Result<(), RegisterError>
    where
        M: ForwardModel + 'static,
        F: Fn() -> Result<M, ModelError> + Send + Sync + 'static,
    {
        if self.models.iter().any(|e| e.name == name) {
            return Err(RegisterError::Duplicate {
                kind: "forward model",
                name: name.into(),
            });
        }
        let factory: ModelFactory = Box::new(move || {
            let model = guard(&factory).map_err(ModelError::Panic)??;
            Ok(Box::new(Guarded(model)) as Box<dyn ForwardModel>)
        });
        self.models.push(ModelEntry {
            name: name.into(),
            doc: doc.into(),
            factory,
        });
        Ok(())
    }
}

impl Registrar {
    /// Registers a spreading planner that `PlanSpreading(planner: NAME)` picks.
    pub fn planner<P, F>(&mut self, name: &str, doc: &str, factory: F) -> Result<(), RegisterError>
    where
        P: Planner + 'static,
        F: Fn() -> Result<P, ModelError> + Send + Sync + 'static,
    {
        if self.planners.iter().any(|e| e.name == name) {
            return Err(RegisterError::Duplicate {
                kind: "planner",
                name: name.into(),
            });
        }
        let factory: PlannerFactory = Box::new(move || {
            let planner = guard(&factory).map_err(ModelError::Panic)??;
            Ok(Box::new(Guarded(planner)) as Box<dyn Planner>)
        });
        self.planners.push(PlannerEntry {
            name: name.into(),
            doc: doc.into(),
            factory,
        });
        Ok(())
    }
}

impl Registrar {
    /// Registers a pose model that `DetectPose(model: NAME)` picks. The factory gets DetectPose's
    /// parameters (its model settings are DetectPose parameters) and runs when the tree is built: a
    /// missing weights file is an error then, naming the path. Chain `.reads_ground_truth()` on the
    /// result for a model that reads the simulator's truth.
    pub fn pose_model<M, F>(
        &mut self,
        name: &str,
        doc: &str,
        factory: F,
    ) -> Result<&mut PoseModelEntry, RegisterError>
    where
        M: PoseModel + 'static,
        F: Fn(&Params) -> Result<M, ModelError> + Send + Sync + 'static,
    {
        if self.pose_models.iter().any(|e| e.name == name) {
            return Err(RegisterError::Duplicate {
                kind: "pose model",
                name: name.into(),
            });
        }
        let factory: PoseModelFactory = Box::new(move |params: &Params| {
            let model = guard(|| factory(params)).map_err(ModelError::Panic)??;
            Ok(Box::new(Guarded(model)) as Box<dyn PoseModel>)
        });
        self.pose_models.push(PerceptionEntry {
            name: name.into(),
            doc: doc.into(),
            factory,
            reads_ground_truth: false,
        });
        Ok(self.pose_models.last_mut().expect("just pushed"))
    }

    /// Registers a prompted segmenter that `Segment(segment: NAME)` and `RecognizeState(segment: NAME)`
    /// pick; as [`Registrar::pose_model`], the factory gets the naming node's parameters.
    pub fn segmenter<S, F>(
        &mut self,
        name: &str,
        doc: &str,
        factory: F,
    ) -> Result<&mut SegmenterEntry, RegisterError>
    where
        S: SegmentModel + 'static,
        F: Fn(&Params) -> Result<S, ModelError> + Send + Sync + 'static,
    {
        if self.segmenters.iter().any(|e| e.name == name) {
            return Err(RegisterError::Duplicate {
                kind: "segmenter",
                name: name.into(),
            });
        }
        let factory: SegmenterFactory = Box::new(move |params: &Params| {
            let model = guard(|| factory(params)).map_err(ModelError::Panic)??;
            Ok(Box::new(Guarded(model)) as Box<dyn SegmentModel>)
        });
        self.segmenters.push(PerceptionEntry {
            name: name.into(),
            doc: doc.into(),
            factory,
            reads_ground_truth: false,
        });
        Ok(self.segmenters.last_mut().expect("just pushed"))
    }
}

/// A registrar serves its own perception models, so a plugin's nodes can be built without a runtime.
impl Models for Registrar {
    fn build_pose_model(
        &self,
        name: &str,
        params: &Params,
    ) -> Result<Box<dyn PoseModel>, NodeError> {
        let entry = find(&self.pose_models, "pose model", name)?;
        (entry.factory)(params).map_err(|e| crate::perception::build_error("pose model", name, e))
    }
    fn build_segmenter(
        &self,
        name: &str,
        params: &Params,
    ) -> Result<Box<dyn SegmentModel>, NodeError> {
        let entry = find(&self.segmenters, "segmenter", name)?;
        (entry.factory)(params).map_err(|e| crate::perception::build_error("segmenter", name, e))
    }
    fn reads_ground_truth(&self, kind: Refers, name: &str) -> bool {
        match kind {
            Refers::PoseModel => self
                .pose_models
                .iter()
                .any(|e| e.name == name && e.reads_ground_truth),
            Refers::Segmenter => self
                .segmenters
                .iter()
                .any(|e| e.name == name && e.reads_ground_truth),
            Refers::Planner | Refers::ForwardModel => false,
        }
    }
}

fn find<'a, F>(
    entries: &'a [PerceptionEntry<F>],
    what: &str,
    name: &str,
) -> Result<&'a PerceptionEntry<F>, NodeError> {
    entries.iter().find(|e| e.name == name).ok_or_else(|| {
        let known: Vec<&str> = entries.iter().map(|e| e.name.as_str()).collect();
        NodeError::Data(format!(
            "no {what} `{name}` is registered; known: {}",
            known.join(", ")
        ))
    })
}

fn validate_manifest(m: &Manifest) -> Result<(), RegisterError> {
    let invalid = |reason: String| RegisterError::InvalidManifest {
        name: m.name.clone(),
        reason,
    };
    let first = m.name.chars().next();
    if !first.is_some_and(|c| c.is_ascii_uppercase())
        || !m.name.chars().all(|c| c.is_ascii_alphanumeric())
    {
        return Err(invalid("node names are CamelCase identifiers".into()));
    }
    let mut seen = std::collections::BTreeSet::new();
    for name in m
        .inputs
        .iter()
        .map(|p| &p.name)
        .chain(m.outputs.iter().map(|p| &p.name))
        .chain(m.params.iter().map(|p| &p.name))
    {
        if !seen.insert(name) {
            return Err(invalid(format!("`{name}` is declared twice")));
        }
    }
    for p in &m.params {
        if let Some(default) = &p.default {
            p.check(default)
                .map_err(|e| invalid(format!("default of `{}`: {e}", p.name)))?;
        }
    }
    Ok(())
}

/// Exports a cdylib's header and entry function. Use once, in the plugin crate's `lib.rs`:
///
/// ```
/// use tuck_api::{Context, Manifest, Node, NodeError, NodeResult, NodeType, Params, Status};
/// struct Ping;
/// impl NodeType for Ping {
///     fn manifest() -> Manifest { Manifest::condition("Ping", "always succeeds") }
///     fn create(_: &Params) -> Result<Self, NodeError> { Ok(Ping) }
/// }
/// impl Node for Ping {
///     fn on_start(&mut self, _: &mut dyn Context) -> NodeResult { Ok(Status::Success) }
/// }
/// pub fn register(r: &mut tuck_api::Registrar) -> Result<(), tuck_api::RegisterError> {
///     r.node::<Ping>()
/// }
/// tuck_api::declare_plugin!(register);
///
/// // What the host does after checking the header:
/// assert!(TUCK_PLUGIN_HEADER.check_compatible(&tuck_api::PluginHeader::current()).is_ok());
/// let mut registrar = tuck_api::Registrar::new("doc");
/// tuck_plugin_register(&mut registrar).unwrap();
/// assert_eq!(registrar.nodes[0].manifest.name, "Ping");
/// ```
#[macro_export]
macro_rules! declare_plugin {
    ($register:path) => {
        #[unsafe(no_mangle)]
        pub static TUCK_PLUGIN_HEADER: $crate::PluginHeader = $crate::PluginHeader::current();

        #[unsafe(no_mangle)]
        pub fn tuck_plugin_register(
            registrar: &mut $crate::Registrar,
        ) -> Result<(), $crate::RegisterError> {
            $crate::plugin::guarded_register(registrar, $register)
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_fields_round_trip_and_mismatches_name_the_field() {
        let host = PluginHeader::current();
        assert_eq!(host.rustc(), RUSTC_VERSION);
        assert_eq!(host.crate_version(), CRATE_VERSION);
        assert!(host.check_compatible(&host).is_ok());

        let mut other = host;
        other.api_version += 1;
        assert!(other
            .check_compatible(&host)
            .unwrap_err()
            .starts_with("api_version"));

        let mut other = host;
        other.rustc_version = padded("rustc 0.0.1");
        assert!(other
            .check_compatible(&host)
            .unwrap_err()
            .contains("rustc 0.0.1"));

        let mut other = host;
        other.magic[0] = b'X';
        assert!(other
            .check_compatible(&host)
            .unwrap_err()
            .contains("not a tuck plugin"));
    }

    struct Nobody;
    impl PoseModel for Nobody {
        fn name(&self) -> &str {
            "nobody"
        }
        fn detect(&mut self, _: &Frame) -> Result<Option<Keypoints>, ModelError> {
            Ok(None)
        }
    }

    #[test]
    fn pose_models_register_once_declare_ground_truth_and_build_by_name() {
        let mut r = Registrar::new("test");
        r.pose_model("nobody", "finds no one", |_: &Params| Ok(Nobody))
            .unwrap();
        r.pose_model("oracle", "reads truth", |_: &Params| Ok(Nobody))
            .unwrap()
            .reads_ground_truth();
        let twice = r.pose_model("nobody", "again", |_: &Params| Ok(Nobody));
        assert!(matches!(
            twice,
            Err(RegisterError::Duplicate {
                kind: "pose model",
                ..
            })
        ));
        assert!(!r.reads_ground_truth(Refers::PoseModel, "nobody"));
        assert!(r.reads_ground_truth(Refers::PoseModel, "oracle"));
        assert!(!r.reads_ground_truth(Refers::Segmenter, "oracle"));
        let mut model = Models::build_pose_model(&r, "nobody", &Params::default()).unwrap();
        let rgb = crate::value::RgbImage {
            width: 0,
            height: 0,
            data: Vec::new(),
        };
        let frame = Frame {
            rgb: &rgb,
            depth: None,
            truth: None,
        };
        assert_eq!(model.detect(&frame), Ok(None));
        let Err(e) = Models::build_pose_model(&r, "nobdy", &Params::default()) else {
            panic!("an unknown name builds nothing");
        };
        assert_eq!(
            e.to_string(),
            "no pose model `nobdy` is registered; known: nobody, oracle"
        );
    }

    #[test]
    fn a_panicking_model_factory_is_an_error() {
        let mut r = Registrar::new("test");
        r.pose_model(
            "boom",
            "panics",
            |_: &Params| -> Result<Nobody, ModelError> { panic!("no weights") },
        )
        .unwrap();
        let Err(e) = Models::build_pose_model(&r, "boom", &Params::default()) else {
            panic!("a panic builds nothing");
        };
        assert!(e.to_string().contains("no weights"), "{e}");
    }

    #[test]
    fn guard_turns_panics_into_messages() {
        assert_eq!(guard(|| 7), Ok(7));
        let err = guard(|| -> i32 { panic!("boom {}", 3) }).unwrap_err();
        assert_eq!(err, "boom 3");
    }
}
