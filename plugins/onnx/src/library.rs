//! Finding and loading the ONNX Runtime shared library, once per process, and the one environment every
//! session shares.

use super::*;

pub(crate) fn missing_runtime_message(env_path: Option<&Path>, default_path: &Path) -> String {
    match env_path {
        Some(p) => format!(
            "ONNX Runtime library not found: {DYLIB_PATH_ENV} is set to {}, which does not exist \
             (the fetch script puts the library at {}); {FETCH_HINT}",
            p.display(),
            default_path.display()
        ),
        None => format!(
            "ONNX Runtime library not found: {DYLIB_PATH_ENV} is not set and {} does not exist; \
             {FETCH_HINT}",
            default_path.display()
        ),
    }
}

/// Where `scripts/fetch_onnxruntime.py` puts the library: `<repo>/.cache/onnxruntime/...`.
pub fn default_library_path() -> PathBuf {
    // The crate lives at <repo>/plugins/onnx; resolved at compile time because a plugin .so
    // has no other reliable way to find the checkout it was built from.
    let relative = Path::new(".cache")
        .join("onnxruntime")
        .join(format!("libonnxruntime.so.{ORT_VERSION}"));
    let repo = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
    let repo = repo.canonicalize().unwrap_or_else(|_| repo.to_path_buf());
    let built_from = repo.join(&relative);
    if built_from.exists() {
        return built_from;
    }
    // A build cache shared between checkouts can hold a copy compiled in another one: look up from the
    // working directory too (tests and `cargo run` start inside the checkout).
    std::env::current_dir()
        .ok()
        .and_then(|cwd| {
            cwd.ancestors()
                .map(|dir| dir.join(&relative))
                .find(|candidate| candidate.exists())
        })
        .unwrap_or(built_from)
}

/// The library [`environment`] would load, or why there is none. Reads `$ORT_DYLIB_PATH`.
pub fn library_path() -> Result<PathBuf, OnnxError> {
    resolve_library_path(
        std::env::var_os(DYLIB_PATH_ENV).as_deref(),
        &default_library_path(),
    )
}

/// Path resolution without the process environment, so it can be tested directly.
pub(crate) fn resolve_library_path(
    env: Option<&OsStr>,
    default: &Path,
) -> Result<PathBuf, OnnxError> {
    match env.filter(|v| !v.is_empty()) {
        Some(value) => {
            // Absolute against the cwd: ort would otherwise try relative paths against the
            // executable's directory first, which is not what a user typing a path expects.
            let path = std::path::absolute(value).unwrap_or_else(|_| PathBuf::from(value));
            if path.exists() {
                Ok(path)
            } else {
                Err(OnnxError::RuntimeMissing {
                    env_path: Some(path),
                    default_path: default.to_path_buf(),
                })
            }
        }
        None if default.exists() => Ok(default.to_path_buf()),
        None => Err(OnnxError::RuntimeMissing {
            env_path: None,
            default_path: default.to_path_buf(),
        }),
    }
}

pub(crate) static ENVIRONMENT: OnceLock<Environment> = OnceLock::new();
// Serialises first-time initialisation; failures are not cached, so a process can retry after
// the library has been fetched.
pub(crate) static INIT: Mutex<()> = Mutex::new(());

/// The process-wide ONNX Runtime environment, loading the library on first use.
///
/// Never panics: a missing library is [`OnnxError::RuntimeMissing`], one that fails to load or
/// initialise is [`OnnxError::RuntimeUnloadable`].
pub fn environment() -> Result<&'static Environment, OnnxError> {
    if let Some(env) = ENVIRONMENT.get() {
        return Ok(env);
    }
    let _guard = INIT.lock().unwrap_or_else(PoisonError::into_inner);
    if let Some(env) = ENVIRONMENT.get() {
        return Ok(env);
    }
    let path = library_path()?;
    let env = build_environment(&path)?;
    Ok(ENVIRONMENT.get_or_init(|| env))
}

pub(crate) fn build_environment(path: &Path) -> Result<Environment, OnnxError> {
    // A truncated library would crash the process inside dlopen (SIGBUS), not fail it.
    let bytes = std::fs::read(path).map_err(|e| OnnxError::RuntimeUnloadable {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    tuck_api::shared_library::check_elf(&bytes).map_err(|reason| OnnxError::RuntimeUnloadable {
        path: path.to_path_buf(),
        reason,
    })?;
    drop(bytes);
    // ort reports most load failures as errors, but a few paths (e.g. a library whose OrtApi
    // table is missing) `expect`/`assert` inside `ort::api()`; turn those into errors too.
    let attempt = panic::catch_unwind(AssertUnwindSafe(|| -> Result<Environment, String> {
        ort::init_from(path)
            .map_err(|e| e.to_string())?
            .with_name("tuck")
            .with_telemetry(false)
            .build()
            .map_err(|e| e.to_string())
    }));
    let reason = match attempt {
        Ok(Ok(env)) => return Ok(env),
        Ok(Err(reason)) => reason,
        Err(payload) => format!("ONNX Runtime panicked: {}", panic_message(&*payload)),
    };
    Err(OnnxError::RuntimeUnloadable {
        path: path.to_path_buf(),
        reason,
    })
}

pub(crate) fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".to_string()
    }
}
