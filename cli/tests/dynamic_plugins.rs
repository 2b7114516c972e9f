//! The example plugin as a real cdylib loaded with libloading: it registers and runs; a mismatched header,
//! a non-plugin library and a duplicate name are refused with the reason; a panic inside it leaves the host
//! alive.

mod common;

use std::path::{Path, PathBuf};
use tuck_api::plugin::{API_VERSION, PLUGIN_MAGIC, RUSTC_VERSION};
use tuck_runtime::plugin_loader::load_plugin;
use tuck_runtime::PluginError;

/// `target/<profile>/deps/libtuck_example.so`, built because tuck-example is a dev-dependency.
fn example_plugin() -> PathBuf {
    let deps = std::env::current_exe()
        .unwrap()
        .parent()
        .unwrap()
        .to_path_buf();
    let path = deps.join(format!(
        "{}tuck_example{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    ));
    assert!(path.exists(), "{} was not built", path.display());
    path
}

/// A copy of the example plugin in a folder of its own (so a patched copy is a different file).
fn copy_of_plugin(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("plugins")
        .join(name);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("libtuck_example.so");
    std::fs::copy(example_plugin(), &path).unwrap();
    path
}

/// Rewrites bytes of the plugin's header in a copy of the file: `offset` is counted from the magic.
fn patch_header(name: &str, offset: usize, bytes: &[u8]) -> PathBuf {
    let path = copy_of_plugin(name);
    let mut data = std::fs::read(&path).unwrap();
    let mut needle = PLUGIN_MAGIC.to_vec();
    needle.extend_from_slice(&API_VERSION.to_ne_bytes());
    let at = data
        .windows(needle.len())
        .position(|w| w == needle)
        .expect("header in the library");
    data[at + offset..at + offset + bytes.len()].copy_from_slice(bytes);
    std::fs::write(&path, data).unwrap();
    path
}

#[test]
fn the_example_plugin_registers_its_nodes() {
    let mut reg = tuck_cli::builtins::registry();
    load_plugin(&mut reg, &example_plugin()).unwrap();
    let node = &reg.nodes["ExampleCountdown"];
    assert!(node.origin.ends_with("libtuck_example.so"));
    assert_eq!(node.manifest.outputs[0].name, "left");
    assert!(reg.nodes.contains_key("ExampleFaulty"));
    load_plugin(&mut reg, &example_plugin()).expect("loading the same file again is a no-op");
}

#[test]
fn a_tree_loads_its_plugins_relative_to_itself_and_runs_them() {
    let plugin = copy_of_plugin("relative");
    let tree = plugin.parent().unwrap().join("countdown.ron");
    std::fs::write(&tree, r#"(
        main: "t",
        plugins: ["libtuck_example.so"],
        trees: { "t": Sequence([ExampleCountdown(from: 2, left: "{left}"), Compare(a: "{left}", op: "==", b: 0)]) },
    )"#).unwrap();
    let mut reg = tuck_cli::builtins::registry();
    let spec = tuck_runtime::tree::load(&tree, &mut reg).unwrap();
    let mut exec = tuck_runtime::Executor::new(&spec, &reg, Default::default()).unwrap();
    let mut outcomes = Vec::new();
    for _ in 0..5 {
        outcomes.push(exec.tick());
    }
    use tuck_runtime::Outcome::*;
    assert_eq!(outcomes, vec![Running, Running, Success, Success, Success]);
}

#[test]
fn a_panic_inside_the_plugin_is_a_failure_and_the_host_lives_on() {
    let mut reg = tuck_cli::builtins::registry();
    load_plugin(&mut reg, &example_plugin()).unwrap();
    let text = r#"(main: "t", trees: { "t": Fallback([ExampleFaulty(mode: "panic"), ExampleFaulty(mode: "error"), SetValue(value: true, output: "{alive}")]) })"#;
    let path = common::tree_file("plugin_panic", text);
    let spec = tuck_runtime::tree::load(&path, &mut reg).unwrap();
    let mut exec = tuck_runtime::Executor::new(&spec, &reg, Default::default()).unwrap();
    assert_eq!(exec.tick(), tuck_runtime::Outcome::Success);
    let faults = exec.faults();
    assert!(
        faults[0]
            .message
            .contains("panicked: ExampleFaulty panicked on purpose"),
        "{faults:?}"
    );
    assert!(
        faults[1].message.contains("failed on purpose"),
        "{faults:?}"
    );
    assert_eq!(
        exec.blackboard().by_name("alive"),
        Some(&tuck_api::Value::Bool(true))
    );
}

#[test]
fn a_mismatched_api_version_is_refused_naming_the_field() {
    let path = patch_header("api_mismatch", 8, &(API_VERSION + 1).to_ne_bytes());
    let err = load_plugin(&mut tuck_cli::builtins::registry(), &path).unwrap_err();
    assert!(matches!(err, PluginError::Incompatible { .. }), "{err}");
    assert!(
        err.to_string().contains(&format!(
            "api_version mismatch: plugin has {}, host has {API_VERSION}",
            API_VERSION + 1
        )),
        "{err}"
    );
}

#[test]
fn a_plugin_from_another_compiler_is_refused_naming_both_versions() {
    // The rustc field starts right after magic (8 bytes) and api_version (4 bytes).
    let fake = b"rustc 1.0.0 (a0a0a0a0a 2015-05-15)";
    let mut field = fake.to_vec();
    field.resize(RUSTC_VERSION.len().max(fake.len()) + 1, 0);
    let path = patch_header("rustc_mismatch", 12, &field);
    let err = load_plugin(&mut tuck_cli::builtins::registry(), &path)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("rustc_version mismatch")
            && err.contains("rustc 1.0.0")
            && err.contains(RUSTC_VERSION),
        "{err}"
    );
}

#[test]
fn a_library_that_is_not_a_plugin_is_refused() {
    let sysroot =
        std::process::Command::new(std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into()))
            .args(["--print", "sysroot"])
            .output()
            .unwrap();
    let sysroot = PathBuf::from(String::from_utf8(sysroot.stdout).unwrap().trim());
    let libstd = std::fs::read_dir(
        sysroot
            .join("lib/rustlib")
            .join(env!("TUCK_TEST_TARGET"))
            .join("lib"),
    )
    .unwrap()
    .map(|e| e.unwrap().path())
    .find(|p| {
        p.file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with("libstd-")
            && p.extension().is_some_and(|e| e == "so")
    })
    .expect("the toolchain ships libstd as a shared library");
    let err = load_plugin(&mut tuck_cli::builtins::registry(), &libstd).unwrap_err();
    assert!(matches!(err, PluginError::NotAPlugin { .. }), "{err}");
    assert!(
        err.to_string().contains("exports no TUCK_PLUGIN_HEADER"),
        "{err}"
    );

    let text = common::tree_file("not_a_library", "(main: \"t\", trees: {})");
    let err = load_plugin(&mut tuck_cli::builtins::registry(), &text).unwrap_err();
    assert!(err.to_string().contains("not a shared library"), "{err}");

    let err = load_plugin(
        &mut tuck_cli::builtins::registry(),
        Path::new("/nonexistent/libx.so"),
    )
    .unwrap_err();
    assert!(matches!(err, PluginError::Open { .. }), "{err}");
}

#[test]
fn a_node_name_registered_twice_is_refused_naming_the_owner() {
    let first = example_plugin();
    let second = copy_of_plugin("duplicate");
    let mut reg = tuck_cli::builtins::registry();
    load_plugin(&mut reg, &first).unwrap();
    let err = load_plugin(&mut reg, &second).unwrap_err();
    let PluginError::Duplicate { name, owner, .. } = &err else {
        panic!("{err}")
    };
    assert!(name.starts_with("Example"));
    assert_eq!(Path::new(owner), first.canonicalize().unwrap());
    assert!(
        err.to_string().contains("is already registered by"),
        "{err}"
    );
}

/// A third party's planner, loaded from the example .so, plans through the same `PlanSpreading` node as
/// the built-in ones (with the committed EM*D model) and its plan is executed in the simulator.
#[test]
fn a_planner_from_a_plugin_plans_through_plan_spreading() {
    if !tuck_onnx::runtime_or_skip("a_planner_from_a_plugin_plans_through_plan_spreading").unwrap()
    {
        return;
    }
    let mut registry = tuck_cli::builtins::registry();
    load_plugin(&mut registry, &example_plugin()).unwrap();
    assert!(registry.planners.contains_key("example.lattice"));
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("plugin_planner");
    std::fs::create_dir_all(&dir).unwrap();
    let tree = dir.join("plan.ron");
    std::fs::write(
        &tree,
        r#"(main: "plan", trees: { "plan": Sequence([
            Observe(rgb: "{rgb}", depth: "{depth}", camera: "{camera}", workspace: "{ws}", truth: "{truth}"),
            DetectPose(model: "pose.sim", rgb: "{rgb}", truth: "{truth}", keypoints: "{kp}"),
            RecognizeState(rgb: "{rgb}", depth: "{depth}", keypoints: "{kp}", infant_mask: "{infant}", quilt_mask: "{quilt}", interferences: "{i}"),
            QuiltGrid(depth: "{depth}", quilt_mask: "{quilt}", camera: "{camera}", workspace: "{ws}", grid: "{grid}"),
            PlanSpreading(planner: "example.lattice", grid: "{grid}", keypoints: "{kp}", depth: "{depth}", camera: "{camera}",
                          workspace: "{ws}", infant_mask: "{infant}", quilt_mask: "{quilt}", plan: "{plan}"),
            Execute(plan: "{plan}", keypoints: "{kp}", depth: "{depth}", camera: "{camera}", workspace: "{ws}", quilt_mask: "{quilt}"),
        ]) })"#,
    )
    .unwrap();
    let mut c = tuck_runtime::run::RunConfig::new(&tree);
    c.backend = Some("sim".into());
    c.scenario = Some("none".into());
    c.seed = 0;
    c.tick_period = std::time::Duration::ZERO;
    c.log_dir = Some(dir.join("run"));
    c.backend_settings
        .insert("interferences".into(), "resolved".into());
    let report =
        tuck_runtime::run::run_episode(&c, registry, &std::sync::atomic::AtomicBool::new(false));
    let j = report.to_json();
    assert_eq!(j["status"], "success", "{j}");
    assert_eq!(j["actions"], 1, "{j}");
    assert_eq!(j["face_covered"], false, "{j}");
}

/// A third party's pose model, loaded from the example .so, is picked by name by DetectPose in a tree; the
/// name is unknown (with the list of known ones) without the plugin.
#[test]
fn a_pose_model_from_a_plugin_is_used_by_a_tree_by_name() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("plugin_pose_model");
    std::fs::create_dir_all(&dir).unwrap();
    let tree = dir.join("pose.ron");
    std::fs::write(
        &tree,
        r#"(main: "pose", trees: { "pose": Sequence([
            Observe(rgb: "{rgb}"),
            DetectPose(model: "example.skin", rgb: "{rgb}", keypoints: "{kp}"),
        ]) })"#,
    )
    .unwrap();
    let e = tuck_runtime::tree::load(&tree, &mut tuck_cli::builtins::registry())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("unknown pose model `example.skin`") && e.contains("pose.blazepose"),
        "{e}"
    );

    // Its settings reach its factory through `model_options`, checked when the tree is built.
    let with_options = |name: &str, options: &str| {
        let path = dir.join(format!("{name}.ron"));
        std::fs::write(
            &path,
            format!(
                r#"(main: "pose", trees: {{ "pose": Sequence([
                    Observe(rgb: "{{rgb}}"),
                    DetectPose(model: "example.skin", model_options: {options}, rgb: "{{rgb}}", keypoints: "{{kp}}"),
                ]) }})"#
            ),
        )
        .unwrap();
        let mut registry = tuck_cli::builtins::registry();
        load_plugin(&mut registry, &example_plugin()).unwrap();
        let mut c = tuck_runtime::run::RunConfig::new(&path);
        c.backend = Some("sim".into());
        c.scenario = Some("none".into());
        c.tick_period = std::time::Duration::ZERO;
        c.log_dir = Some(dir.join(format!("run_{name}")));
        let _ = std::fs::remove_dir_all(dir.join(format!("run_{name}")));
        tuck_runtime::run::run_episode(&c, registry, &std::sync::atomic::AtomicBool::new(false))
            .to_json()
    };
    let j = with_options("bogus", r#"{"min_pixel": 10}"#);
    assert_eq!(j["status"], "error", "{j}");
    assert!(
        j["error"]
            .as_str()
            .unwrap()
            .contains("example.skin: unknown option `min_pixel`; it takes min_pixels"),
        "{j}"
    );
    // More skin than the image has pixels: nobody in view, DetectPose fails (not an error).
    let j = with_options("strict", r#"{"min_pixels": 100000000}"#);
    assert_eq!(j["status"], "failure", "{j}");

    let mut registry = tuck_cli::builtins::registry();
    load_plugin(&mut registry, &example_plugin()).unwrap();
    let entry = &registry.pose_models["example.skin"];
    assert!(entry.origin.ends_with("libtuck_example.so"));
    assert!(!entry.reads_ground_truth);
    let mut c = tuck_runtime::run::RunConfig::new(&tree);
    c.backend = Some("sim".into());
    c.scenario = Some("none".into());
    c.seed = 0;
    c.tick_period = std::time::Duration::ZERO;
    c.log_dir = Some(dir.join("run"));
    let _ = std::fs::remove_dir_all(dir.join("run"));
    let report =
        tuck_runtime::run::run_episode(&c, registry, &std::sync::atomic::AtomicBool::new(false));
    let j = report.to_json();
    assert_eq!(j["status"], "success", "{j}");
    assert_eq!(j["ground_truth_nodes"], serde_json::json!([]), "{j}");
    // The plugin's nose, written by DetectPose: the one scored keypoint, inside the image.
    let written: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("run").join("00002_kp.json")).unwrap(),
    )
    .unwrap();
    let points = written["Keypoints"]["points"].as_array().unwrap();
    assert_eq!(points.len(), 133);
    let scored: Vec<&serde_json::Value> = points.iter().filter(|p| p["score"] != 0.0).collect();
    assert_eq!(scored.len(), 1, "{written}");
    assert_eq!(scored[0], &points[0], "the nose");
    let (x, y) = (
        points[0]["x"].as_f64().unwrap(),
        points[0]["y"].as_f64().unwrap(),
    );
    // The frame's size from its PNG header (IHDR: width, height as big-endian u32 at bytes 16 and 20).
    let png = std::fs::read(dir.join("run").join("00001_rgb.png")).unwrap();
    let be = |at: usize| f64::from(u32::from_be_bytes(png[at..at + 4].try_into().unwrap()));
    let (w, h) = (be(16), be(20));
    assert!(
        (0.0..w).contains(&x) && (0.0..h).contains(&y),
        "{x}, {y} in {w}×{h}"
    );
}
