//! What a tree is configured with — planner and forward-model names, model files, the ONNX Runtime library, a
//! plugin library — is checked before the first tick: a broken installation is an error (exit 2) that names
//! the thing, the path and the fix, and the robot never moves. A Failure is left for what the world did.

use serde_json::Value as Json;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("configuration")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `tuck ARGS` with `env` set, from the repository root.
fn tuck(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_tuck"));
    c.current_dir(root()).args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().unwrap()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// `tuck run trees/recover.ron` on the simulator, its last JSON line and the events of its log.
fn recover(name: &str, env: &[(&str, &str)]) -> (Output, Json, String) {
    let log = scratch(name).join("log");
    let out = tuck(
        &[
            "run",
            "trees/recover.ron",
            "--backend",
            "sim",
            "--scenario",
            "right_foot",
            "--seed",
            "1",
            "--json",
            "--tick-ms",
            "0",
            "--log",
            log.to_str().unwrap(),
        ],
        env,
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let last = stdout.lines().last().unwrap_or_else(|| {
        panic!("no stdout; stderr: {}", stderr(&out));
    });
    let json: Json = serde_json::from_str(last).unwrap();
    let events = std::fs::read_to_string(log.join("events.jsonl")).unwrap_or_default();
    (out, json, events)
}

/// Nothing was ticked, so nothing moved: no node ever started.
fn assert_no_node_ran(events: &str) {
    assert!(
        !events.contains("\"transition\""),
        "a node ran before the configuration error: {events}"
    );
}

#[test]
fn a_missing_onnx_runtime_is_an_error_before_the_robot_moves() {
    let (out, json, events) = recover("no_ort", &[("ORT_DYLIB_PATH", "/nope")]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert_eq!(json["status"], "error");
    let error = json["error"].as_str().unwrap();
    // The first node built that needs ONNX Runtime: the pose model of the included perceive subtree.
    for needle in [
        "DetectPose",
        "pose.blazepose",
        "/nope",
        "scripts/fetch_onnxruntime.py",
    ] {
        assert!(error.contains(needle), "{needle:?} not in {error}");
    }
    assert!(error.starts_with("trees/resolve.ron:"), "{error}");
    assert_no_node_ran(&events);
}

#[test]
fn a_truncated_onnx_runtime_is_an_error_not_a_crash() {
    let Ok(library) = tuck_onnx::library_path() else {
        eprintln!("skipped: no ONNX Runtime to truncate (scripts/fetch_onnxruntime.py)");
        return;
    };
    let bytes = std::fs::read(&library).unwrap();
    let cut = scratch("truncated_ort").join("libonnxruntime.so");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let (out, json, events) = recover(
        "truncated_ort_run",
        &[("ORT_DYLIB_PATH", cut.to_str().unwrap())],
    );
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let error = json["error"].as_str().unwrap();
    assert!(
        error.contains(cut.to_str().unwrap()) && error.contains("truncated"),
        "{error}"
    );
    assert_no_node_ran(&events);
}

#[test]
fn model_files_of_random_bytes_are_an_error_naming_the_file() {
    let models = scratch("random_models");
    for kind in ["depth", "voxel"] {
        let dir = models.join(kind);
        std::fs::create_dir_all(&dir).unwrap();
        for file in [
            "encoder.onnx",
            "manipulate.onnx",
            "decoder.onnx",
            "decoder_logp.onnx",
        ] {
            let junk: Vec<u8> = (0..4096u32)
                .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
                .collect();
            std::fs::write(dir.join(file), junk).unwrap();
        }
    }
    let (out, json, events) = recover(
        "random_models_run",
        &[("TUCK_EMD_MODELS", models.to_str().unwrap())],
    );
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let error = json["error"].as_str().unwrap();
    assert!(error.contains("cannot build PlanSpreading"), "{error}");
    if tuck_onnx::library_path().is_ok() {
        assert!(
            error.contains(models.join("depth").to_str().unwrap()),
            "the error names the broken file: {error}"
        );
    }
    assert_no_node_ran(&events);
}

#[test]
fn an_unknown_planner_or_model_is_refused_when_the_tree_loads() {
    let dir = scratch("names");
    let text = std::fs::read_to_string(root().join("trees/recover.ron"))
        .unwrap()
        .replace(
            r#"include: ["resolve.ron"]"#,
            &format!(
                "include: [{:?}]",
                root().join("trees/resolve.ron").display()
            ),
        );
    for (from, to, needle) in [
        (
            r#"planner: "ga""#,
            r#"planner: "nosuch""#,
            "unknown planner `nosuch`; available: cem, ga,",
        ),
        (
            r#"model: "emd.cautious""#,
            r#"model: "emd.cautoius""#,
            "did you mean `emd.cautious`?",
        ),
        (
            r#"grid: "{grid}", keypoints"#,
            r#"grid: "{gird}", keypoints"#,
            "`{gird}` is read here but no node, initial blackboard value or remap writes it",
        ),
    ] {
        assert!(text.contains(from), "recover.ron has no {from}");
        let path = dir.join("edited.ron");
        std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
        let out = tuck(&["validate", path.to_str().unwrap()], &[]);
        assert_eq!(out.status.code(), Some(2), "{to}: {}", stderr(&out));
        let e = stderr(&out);
        assert!(
            e.contains(needle) && e.contains(&format!("{}:", path.display())),
            "{e}"
        );
    }
}

#[test]
fn a_truncated_plugin_is_refused_with_its_name() {
    let deps = std::env::current_exe()
        .unwrap()
        .parent()
        .unwrap()
        .to_path_buf();
    let bytes = std::fs::read(deps.join("libtuck_example.so")).unwrap();
    let cut = scratch("truncated_plugin").join("t.so");
    std::fs::write(&cut, &bytes[..bytes.len().min(300_000) / 2]).unwrap();
    let out = tuck(&["nodes", "--plugin", cut.to_str().unwrap()], &[]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let e = stderr(&out);
    assert!(
        e.contains(cut.to_str().unwrap()) && e.contains("truncated"),
        "{e}"
    );
}
