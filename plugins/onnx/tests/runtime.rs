//! Finding and loading the ONNX Runtime library.
//!
//! Loading the library is process-global and happens once, so each bad-library case runs in a
//! child process: this test binary re-executed with only `child_reports_environment` selected.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::Command;

const CHILD: &str = "TUCK_ONNX_TEST_CHILD";

/// In a child: try to set up the runtime and print the outcome on one line. Without the
/// variable (a normal test run) it does nothing.
#[test]
fn child_reports_environment() {
    if std::env::var_os(CHILD).is_none() {
        return;
    }
    let kind = match tuck_onnx::environment() {
        Ok(_) => "Ok".to_string(),
        Err(e) => {
            let variant = format!("{e:?}");
            let variant = variant
                .split([' ', '{', '('])
                .next()
                .unwrap_or("")
                .to_string();
            format!("{variant}|{e}")
        }
    };
    println!("RESULT {}", kind.replace('\n', " "));
}

/// (variant, message) from a child process run with `ORT_DYLIB_PATH=dylib`.
fn environment_in_child(dylib: &OsStr) -> (String, String) {
    let out = Command::new(std::env::current_exe().unwrap())
        .args(["child_reports_environment", "--exact", "--nocapture"])
        .env(CHILD, "1")
        .env(tuck_onnx::DYLIB_PATH_ENV, dylib)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    // A panic inside environment() would fail the child test: that is what this guards.
    assert!(out.status.success(), "child failed:\n{stdout}\n{stderr}");
    let line = stdout
        .lines()
        .find_map(|l| l.strip_prefix("RESULT "))
        .unwrap_or_else(|| panic!("no RESULT line:\n{stdout}\n{stderr}"));
    let (variant, msg) = line.split_once('|').unwrap_or((line, ""));
    (variant.to_string(), msg.to_string())
}

fn temp_file(name: &str, contents: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tuck-onnx-rt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, contents).unwrap();
    path
}

#[test]
fn env_var_naming_a_missing_file_is_reported_not_panicked() {
    let (variant, msg) = environment_in_child(OsStr::new("/nonexistent/libonnxruntime.so"));
    assert_eq!(variant, "RuntimeMissing", "{msg}");
    assert!(
        msg.contains("ORT_DYLIB_PATH is set to /nonexistent/libonnxruntime.so"),
        "{msg}"
    );
    assert!(
        msg.contains(&tuck_onnx::default_library_path().display().to_string()),
        "{msg}"
    );
    assert!(
        msg.contains("python3 scripts/fetch_onnxruntime.py"),
        "{msg}"
    );
}

#[test]
fn a_file_that_is_not_a_library_is_unloadable() {
    let path = temp_file("libonnxruntime.so", "not an ELF file\n");
    let (variant, msg) = environment_in_child(path.as_os_str());
    let _ = std::fs::remove_file(&path);
    assert_eq!(variant, "RuntimeUnloadable", "{msg}");
    assert!(
        msg.contains(&format!(
            "could not load ONNX Runtime from {}",
            path.display()
        )),
        "{msg}"
    );
}

#[test]
fn a_shared_library_that_is_not_onnx_runtime_is_unloadable() {
    // Any real ELF library without OrtGetApiBase will do; libm is everywhere glibc is.
    let Some(libm) = [
        "/lib/x86_64-linux-gnu/libm.so.6",
        "/usr/lib64/libm.so.6",
        "/lib64/libm.so.6",
    ]
    .into_iter()
    .map(Path::new)
    .find(|p| p.exists()) else {
        eprintln!("no libm.so.6 found; skipping");
        return;
    };
    let (variant, msg) = environment_in_child(libm.as_os_str());
    assert_eq!(variant, "RuntimeUnloadable", "{msg}");
    assert!(msg.contains("OrtGetApiBase"), "{msg}");
}

#[test]
fn the_fetched_library_loads_via_the_env_var() {
    let lib = tuck_onnx::default_library_path();
    if !lib.exists() {
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr(),
            "note: skipping the_fetched_library_loads_via_the_env_var: {} not fetched",
            lib.display()
        );
        return;
    }
    let (variant, msg) = environment_in_child(lib.as_os_str());
    assert_eq!(variant, "Ok", "{msg}");
}

/// For CI, run explicitly (`cargo test -p tuck-onnx -- --ignored`) after fetching: the other
/// tests skip when the library is absent, this one fails.
#[test]
#[ignore = "needs the ONNX Runtime library: python3 scripts/fetch_onnxruntime.py"]
fn runtime_library_is_present() {
    if let Err(e) = tuck_onnx::environment() {
        panic!("{e}");
    }
}
