//! When the model tests may skip: only where ONNX Runtime was never fetched, and never under CI. Each case
//! runs in a child process of this test binary (the runtime is loaded once per process), with
//! `ORT_DYLIB_PATH` and `CI` set as the case needs.

use std::path::PathBuf;
use std::process::Command;

/// Set in the child: run the case instead of being a parent.
const CHILD: &str = "TUCK_ONNX_SKIP_CHILD";

/// The child: the scenario helper every whole-task test goes through, on a world with nothing to do.
#[test]
fn child_runs_the_recover_helper() {
    if std::env::var_os(CHILD).is_none() {
        return;
    }
    let logs = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("onnx_skip_child_{}", std::process::id()));
    let summary = tuck_scenarios::recover("none", 0, &logs);
    println!("SKIPPED {}", summary.is_none());
}

/// (passed, stdout + stderr) of the child with `ORT_DYLIB_PATH=dylib` and `CI` set or not.
fn child(dylib: &std::path::Path, ci: Option<&str>) -> (bool, String) {
    let mut cmd = Command::new(std::env::current_exe().unwrap());
    cmd.args(["child_runs_the_recover_helper", "--exact", "--nocapture"])
        .env(CHILD, "1")
        .env(tuck_onnx::DYLIB_PATH_ENV, dylib)
        .env_remove("CI");
    if let Some(ci) = ci {
        cmd.env("CI", ci);
    }
    let out = cmd.output().unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.success(), text)
}

#[test]
fn a_missing_runtime_skips_outside_ci_and_fails_under_ci() {
    let missing = PathBuf::from("/nonexistent/libonnxruntime.so");
    let (passed, text) = child(&missing, None);
    assert!(passed && text.contains("SKIPPED true"), "{text}");
    assert!(text.contains("note: skipping recover none"), "{text}");
    for ci in ["false", "0", ""] {
        let (passed, text) = child(&missing, Some(ci));
        assert!(passed && text.contains("SKIPPED true"), "CI={ci:?}: {text}");
    }
    let (passed, text) = child(&missing, Some("true"));
    assert!(!passed, "{text}");
    assert!(
        text.contains("CI is set, so a missing ONNX Runtime fails the test instead of skipping it")
            && text.contains("/nonexistent/libonnxruntime.so"),
        "{text}"
    );
}

#[test]
fn a_runtime_that_is_there_but_broken_fails_the_test() {
    // A file where the library should be that is not a library: present, so never a skip.
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("onnx_skip");
    std::fs::create_dir_all(&dir).unwrap();
    let broken = dir.join("libonnxruntime.so");
    std::fs::write(&broken, "not a shared library\n").unwrap();
    let (passed, text) = child(&broken, None);
    assert!(!passed, "a broken runtime was skipped: {text}");
    assert!(
        text.contains("recover none") && text.contains(broken.to_str().unwrap()),
        "{text}"
    );
}
