//! ONNX Runtime setup shared by every tuck model plugin.
//!
//! * [`environment`] loads the ONNX Runtime shared library once per process and builds the one
//!   ORT environment all sessions share (ORT allows only one per process).
//! * [`Model::load`] opens a `.onnx` file and checks its inputs and outputs against the
//!   [`Signature`] the plugin was written for, so a wrong or stale model fails at load time with
//!   a message naming the file and the difference, not with a shape error mid-episode.
//! * [`Model::run_f32`] feeds named `f32` arrays, checked against the signature first.
//!
//! The library is found at `$ORT_DYLIB_PATH` if set, else at
//! `<repo>/.cache/onnxruntime/libonnxruntime.so.1.31.1`, where
//! `python3 scripts/fetch_onnxruntime.py` puts it.

use std::borrow::Cow;
use std::ffi::OsStr;
use std::fmt;
use std::panic::{self, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock, PoisonError};

use ndarray::{ArrayD, ArrayViewD};
use ort::environment::Environment;
use ort::session::{Session, SessionInputValue};
use ort::value::{TensorRef, ValueType};

/// Re-exported so plugins use exactly the `ort` and `ndarray` versions this crate links.
pub use ndarray;
pub use ort;
/// Element type of a tensor in a [`Signature`].
pub use ort::value::TensorElementType as ElementType;

mod library;
mod signature;

pub(crate) use library::*;
pub use library::{default_library_path, environment, library_path};
pub(crate) use signature::*;
pub use signature::{Signature, TensorSpec};

/// The ONNX Runtime release the crate is built and tested against.
pub const ORT_VERSION: &str = "1.31.1";
/// Environment variable that overrides where the runtime library is loaded from.
pub const DYLIB_PATH_ENV: &str = "ORT_DYLIB_PATH";
/// What to tell a user who has no runtime library.
pub const FETCH_HINT: &str =
    "run `python3 scripts/fetch_onnxruntime.py` or set ORT_DYLIB_PATH to a libonnxruntime 1.31";

/// Everything that can go wrong setting up ONNX Runtime, loading a model or running it.
#[derive(Debug, thiserror::Error)]
pub enum OnnxError {
    /// No runtime library where we looked.
    #[error("{}", missing_runtime_message(.env_path.as_deref(), .default_path))]
    RuntimeMissing {
        /// `$ORT_DYLIB_PATH`, when it was set (and named a file that does not exist).
        env_path: Option<PathBuf>,
        /// The repository-local path the fetch script writes to.
        default_path: PathBuf,
    },
    /// A file was there but ONNX Runtime could not be loaded or initialised from it.
    #[error("could not load ONNX Runtime from {}: {reason} ({FETCH_HINT})", .path.display())]
    RuntimeUnloadable { path: PathBuf, reason: String },
    /// The model file does not exist.
    #[error("model file {} not found; {hint}", .path.display())]
    ModelMissing { path: PathBuf, hint: String },
    /// The file exists but ONNX Runtime cannot build a session from it.
    #[error("{} is not a valid ONNX model: {reason}", .path.display())]
    ModelInvalid { path: PathBuf, reason: String },
    /// The model loads, but its inputs/outputs differ from what the caller expects.
    #[error(
        "{} does not match the expected signature: {problem}\n  expected: {expected}\n  model has: {actual}",
        .path.display()
    )]
    SignatureMismatch {
        path: PathBuf,
        /// The first offending input or output, and how it differs.
        problem: String,
        /// The full expected signature.
        expected: String,
        /// The model's actual signature.
        actual: String,
    },
    /// Inputs passed to a run do not fit the signature; caught before ORT is called.
    #[error("bad input for {}: {problem} (expected inputs: {expected})", .path.display())]
    BadInput {
        path: PathBuf,
        problem: String,
        expected: String,
    },
    /// ONNX Runtime failed while running, or returned something other than the signature.
    #[error("inference with {} failed: {reason}", .path.display())]
    Inference { path: PathBuf, reason: String },
}

/// A loaded model whose inputs and outputs are known to match a [`Signature`].
#[derive(Debug)]
pub struct Model {
    session: Session,
    path: PathBuf,
    signature: Signature,
}

impl Model {
    /// Loads `path` and checks it against `expected`.
    ///
    /// A missing file is reported before the runtime is touched, so that error (and its hint)
    /// shows even on a machine without ONNX Runtime.
    pub fn load(path: &Path, expected: &Signature) -> Result<Model, OnnxError> {
        if !path.exists() {
            return Err(OnnxError::ModelMissing {
                path: path.to_path_buf(),
                hint: expected.hint.clone(),
            });
        }
        let env = environment()?;
        let invalid = |reason: String| OnnxError::ModelInvalid {
            path: path.to_path_buf(),
            reason,
        };
        let session = Session::builder(env)
            // Behaviour trees run inference once per tick at most; spinning pool threads would
            // burn cores between ticks that the simulator and planners need.
            .and_then(|b| Ok(b.with_intra_op_spinning(false)?))
            .and_then(|b| Ok(b.with_inter_op_spinning(false)?))
            .and_then(|mut b| b.commit_from_file(path))
            .map_err(|e| invalid(e.to_string()))?;

        let inputs: Vec<ModelSpec> = session
            .inputs()
            .iter()
            .map(|o| ModelSpec::from_outlet(o.name(), o.dtype()))
            .collect();
        let outputs: Vec<ModelSpec> = session
            .outputs()
            .iter()
            .map(|o| ModelSpec::from_outlet(o.name(), o.dtype()))
            .collect();
        let problem = compare("input", &expected.inputs, &inputs)
            .or_else(|| compare("output", &expected.outputs, &outputs));
        if let Some(problem) = problem {
            let list = |specs: &[ModelSpec]| {
                specs
                    .iter()
                    .map(|s| s.display.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            return Err(OnnxError::SignatureMismatch {
                path: path.to_path_buf(),
                problem,
                expected: expected.to_string(),
                actual: format!("({}) -> ({})", list(&inputs), list(&outputs)),
            });
        }
        Ok(Model {
            session,
            path: path.to_path_buf(),
            signature: expected.clone(),
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn signature(&self) -> &Signature {
        &self.signature
    }

    /// The underlying session, for inputs or outputs that are not `f32`.
    pub fn session_mut(&mut self) -> &mut Session {
        &mut self.session
    }

    /// Runs the model on `f32` inputs given by name (any order, each exactly once) and returns
    /// every output in signature order. Names, element types and shapes are checked against
    /// the signature before ONNX Runtime is called.
    pub fn run_f32(
        &mut self,
        inputs: &[(&str, ArrayViewD<'_, f32>)],
    ) -> Result<Vec<(String, ArrayD<f32>)>, OnnxError> {
        self.check_inputs(inputs)?;

        // ORT needs contiguous row-major data; this copies only views that are not.
        let contiguous: Vec<_> = inputs
            .iter()
            .map(|(name, view)| (*name, view.as_standard_layout()))
            .collect();
        let mut feed: Vec<(Cow<'_, str>, SessionInputValue<'_>)> =
            Vec::with_capacity(contiguous.len());
        for (name, array) in &contiguous {
            let tensor = TensorRef::from_array_view(array).map_err(|e| self.inference(e))?;
            feed.push((Cow::Borrowed(*name), tensor.into()));
        }

        let path = &self.path;
        let fail = |reason: String| OnnxError::Inference {
            path: path.clone(),
            reason,
        };
        let outputs = self.session.run(feed).map_err(|e| fail(e.to_string()))?;
        let mut result = Vec::with_capacity(self.signature.outputs.len());
        for spec in &self.signature.outputs {
            let value = outputs
                .get(&spec.name)
                .ok_or_else(|| fail(format!("output `{}` was not returned", spec.name)))?;
            let array = value
                .try_extract_array::<f32>()
                .map_err(|e| fail(format!("output `{}`: {e}", spec.name)))?;
            if !spec.shape_matches(array.shape()) {
                return Err(fail(format!(
                    "output `{}` has shape {:?}, expected {}",
                    spec.name,
                    array.shape(),
                    spec.shape_string()
                )));
            }
            result.push((spec.name.clone(), array.to_owned()));
        }
        Ok(result)
    }

    fn check_inputs(&self, inputs: &[(&str, ArrayViewD<'_, f32>)]) -> Result<(), OnnxError> {
        let bad = |problem: String| OnnxError::BadInput {
            path: self.path.clone(),
            problem,
            expected: self.signature.inputs_string(),
        };
        for (i, (name, view)) in inputs.iter().enumerate() {
            let Some(spec) = self.signature.inputs.iter().find(|s| s.name == *name) else {
                return Err(bad(format!("unknown input `{name}`")));
            };
            if inputs[..i].iter().any(|(n, _)| n == name) {
                return Err(bad(format!("input `{name}` given twice")));
            }
            if spec.ty != ElementType::Float32 {
                return Err(bad(format!(
                    "input `{name}` is {}, run_f32 feeds f32 only",
                    spec.ty
                )));
            }
            if !spec.shape_matches(view.shape()) {
                return Err(bad(format!(
                    "input `{name}` has shape {:?}, expected {}",
                    view.shape(),
                    spec.shape_string()
                )));
            }
        }
        if let Some(missing) = self
            .signature
            .inputs
            .iter()
            .find(|s| !inputs.iter().any(|(n, _)| *n == s.name))
        {
            return Err(bad(format!("input `{}` not given", missing.name)));
        }
        Ok(())
    }

    fn inference(&self, e: impl fmt::Display) -> OnnxError {
        OnnxError::Inference {
            path: self.path.clone(),
            reason: e.to_string(),
        }
    }
}

/// For model plugins' tests: `Ok(true)` when ONNX Runtime is usable; `Ok(false)` when the library is simply
/// absent, after printing why the calling test is skipped (so `cargo test` passes on a machine that never
/// fetched it); `Err` when a library is there but fails to load.
///
/// Under CI (the `CI` environment variable set, to anything but empty, `0` or `false`, as CI services set
/// it) nothing is skipped: an absent library panics with the reason, so a CI run cannot pass with the model
/// tests skipped.
pub fn runtime_or_skip(test: &str) -> Result<bool, OnnxError> {
    use std::io::Write;
    match environment() {
        Ok(_) => Ok(true),
        Err(e @ OnnxError::RuntimeMissing { .. }) => {
            let ci =
                std::env::var_os("CI").is_some_and(|v| !v.is_empty() && v != "0" && v != "false");
            if ci {
                panic!("{test}: CI is set, so a missing ONNX Runtime fails the test instead of skipping it: {e}");
            }
            // Straight to stderr, bypassing the test harness's capture, so the note shows in a normal run.
            let _ = writeln!(std::io::stderr(), "note: skipping {test}: {e}");
            Ok(false)
        }
        Err(e) => Err(e),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn env_var_wins_when_it_exists() {
        let here = std::env::current_exe().unwrap();
        let got = resolve_library_path(Some(here.as_os_str()), Path::new("/nope/default")).unwrap();
        assert_eq!(got, here);
    }

    #[test]
    fn env_var_naming_a_missing_file_is_an_error_naming_it() {
        let err = resolve_library_path(
            Some(OsStr::new("/nope/libonnxruntime.so")),
            Path::new("/also/nope/default.so"),
        )
        .unwrap_err();
        let msg = err.to_string();
        assert!(matches!(
            err,
            OnnxError::RuntimeMissing {
                env_path: Some(_),
                ..
            }
        ));
        assert!(
            msg.contains("ORT_DYLIB_PATH is set to /nope/libonnxruntime.so"),
            "{msg}"
        );
        assert!(msg.contains("/also/nope/default.so"), "{msg}");
        assert!(
            msg.contains("python3 scripts/fetch_onnxruntime.py"),
            "{msg}"
        );
    }

    #[test]
    fn relative_env_var_is_taken_against_the_cwd() {
        let err =
            resolve_library_path(Some(OsStr::new("rel/lib.so")), Path::new("/d")).unwrap_err();
        let OnnxError::RuntimeMissing {
            env_path: Some(p), ..
        } = err
        else {
            panic!("{err:?}")
        };
        assert_eq!(p, std::env::current_dir().unwrap().join("rel/lib.so"));
    }

    #[test]
    fn default_is_used_without_env_var_and_empty_counts_as_unset() {
        let here = std::env::current_exe().unwrap();
        assert_eq!(resolve_library_path(None, &here).unwrap(), here);
        assert_eq!(
            resolve_library_path(Some(OsStr::new("")), &here).unwrap(),
            here
        );
    }

    #[test]
    fn nothing_anywhere_names_both_places_and_the_fix() {
        let msg = resolve_library_path(None, Path::new("/nope/default.so"))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("ORT_DYLIB_PATH is not set"), "{msg}");
        assert!(msg.contains("/nope/default.so"), "{msg}");
        assert!(
            msg.contains("run `python3 scripts/fetch_onnxruntime.py` or set ORT_DYLIB_PATH"),
            "{msg}"
        );
    }

    #[test]
    fn default_path_is_under_the_repo_cache() {
        let p = default_library_path();
        assert!(
            p.ends_with(".cache/onnxruntime/libonnxruntime.so.1.31.1"),
            "{}",
            p.display()
        );
        // Canonicalised: the repo root holds the workspace's scripts/ next to plugins/.
        assert!(p
            .parent()
            .unwrap()
            .parent()
            .unwrap()
            .parent()
            .unwrap()
            .join("plugins/onnx")
            .is_dir());
    }

    fn spec(name: &str, ty: ElementType, dims: &[Option<usize>]) -> ModelSpec {
        ModelSpec {
            name: name.into(),
            tensor: Some((ty, dims.to_vec())),
            display: TensorSpec::new(name, ty, dims).to_string(),
        }
    }

    #[test]
    fn dimension_rules() {
        let f = ElementType::Float32;
        let fixed = [TensorSpec::f32("a", &[Some(2), Some(4)])];
        let dynamic = [TensorSpec::f32("a", &[None, Some(4)])];
        // Fixed expectation: same fixed dim or a dynamic one in the model.
        assert_eq!(
            compare("input", &fixed, &[spec("a", f, &[Some(2), Some(4)])]),
            None
        );
        assert_eq!(
            compare("input", &fixed, &[spec("a", f, &[None, Some(4)])]),
            None
        );
        assert!(compare("input", &fixed, &[spec("a", f, &[Some(3), Some(4)])]).is_some());
        // Dynamic expectation needs a dynamic model dim.
        assert_eq!(
            compare("input", &dynamic, &[spec("a", f, &[None, Some(4)])]),
            None
        );
        assert!(compare("input", &dynamic, &[spec("a", f, &[Some(1), Some(4)])]).is_some());
        // Rank and type.
        assert!(compare("input", &fixed, &[spec("a", f, &[Some(2)])]).is_some());
        assert!(compare(
            "input",
            &fixed,
            &[spec("a", ElementType::Int64, &[Some(2), Some(4)])]
        )
        .is_some());
    }

    #[test]
    fn missing_and_extra_names_are_reported() {
        let f = ElementType::Float32;
        let want = [TensorSpec::f32("a", &[Some(1)])];
        let msg = compare("input", &want, &[spec("b", f, &[Some(1)])]).unwrap();
        assert_eq!(msg, "input `a` is missing from the model");
        let msg = compare(
            "output",
            &want,
            &[spec("a", f, &[Some(1)]), spec("c", f, &[None])],
        )
        .unwrap();
        assert_eq!(msg, "model has an unexpected output `c: f32[?]`");
    }

    #[test]
    fn model_can_move_between_threads() {
        // Plugins keep models inside nodes, which the executor may hand to other threads.
        fn assert_send_sync<T: Send + Sync>() {}
        assert_send_sync::<Model>();
        assert_send_sync::<OnnxError>();
    }

    #[test]
    fn signature_display() {
        let sig = Signature::new("hint")
            .input(TensorSpec::f32("a", &[None, Some(4)]))
            .input(TensorSpec::new("k", ElementType::Int64, &[]))
            .output(TensorSpec::f32("b", &[None, Some(2)]));
        assert_eq!(
            sig.to_string(),
            "(a: f32[?, 4], k: i64[]) -> (b: f32[?, 2])"
        );
    }
}
