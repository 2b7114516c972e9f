//! The `tuck` binary as a user drives it: exit codes, the `--json` last line, the run log on disk, Ctrl-C.

mod common;

use common::{events, last_json_line, log_dir, tuck};
use serde_json::Value as Json;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn validate_exits_0_for_a_valid_tree_and_2_with_the_position_otherwise() {
    let good = common::tree_file("cli_good", &common::single("Wait(seconds: 0.0)"));
    let out = tuck(&["validate", good.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0));

    let text = common::single("Sequence([Wait(secs: 1.0)])");
    let col = text.lines().nth(3).unwrap().find("secs").unwrap() + 1;
    let bad = common::tree_file("cli_bad", &text);
    let out = tuck(&["validate", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.starts_with(&format!(
            "{}:4:{col}: unknown port or parameter `secs`",
            bad.display()
        )),
        "{stderr}"
    );
}

#[test]
fn run_json_reports_success_failure_and_error_with_exit_codes() {
    for (name, tree, status, code) in [
        ("ok", "Wait(seconds: 0.0)", "success", 0),
        ("fails", "Compare(a: 1, op: \">\", b: 2)", "failure", 1),
    ] {
        let path = common::tree_file(&format!("cli_run_{name}"), &common::single(tree));
        let dir = log_dir(name);
        let out = tuck(&[
            "run",
            path.to_str().unwrap(),
            "--log",
            dir.to_str().unwrap(),
            "--json",
        ]);
        assert_eq!(
            out.status.code(),
            Some(code),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let report = last_json_line(&out);
        assert_eq!(report["status"], status);
        assert_eq!(report["ticks"], 1);
        assert!(report["wall_s"].as_f64().unwrap() >= 0.0);
        assert_eq!(report["log"], dir.to_str().unwrap());
    }
    let bad = common::tree_file("cli_run_bad", &common::single("Nope"));
    let dir = log_dir("bad_tree");
    let out = tuck(&[
        "run",
        bad.to_str().unwrap(),
        "--log",
        dir.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let report = last_json_line(&out);
    assert_eq!(report["status"], "error");
    assert!(
        report["error"]
            .as_str()
            .unwrap()
            .contains(":4:14: unknown node `Nope`"),
        "{report}"
    );
    assert_closed_with_error(&dir, "unknown node `Nope`");

    let dir = log_dir("bad_backend");
    let good = common::tree_file("cli_run_backend", &common::single("Wait(seconds: 0.0)"));
    let out = tuck(&[
        "run",
        good.to_str().unwrap(),
        "--backend",
        "warp-drive",
        "--log",
        dir.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert_closed_with_error(&dir, "unknown backend `warp-drive`");
}

/// The run log of a run that never started ticking is closed all the same: a start and an end event, and
/// a summary that says error and why.
fn assert_closed_with_error(dir: &Path, why: &str) {
    let ev = events(dir);
    assert_eq!(ev.first().unwrap()["event"], "start", "{ev:?}");
    let end = ev.last().unwrap();
    assert_eq!(end["event"], "end", "{ev:?}");
    assert_eq!(end["status"], "error", "{end}");
    assert!(end["error"].as_str().unwrap().contains(why), "{end}");
    let summary: Json =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "error", "{summary}");
    assert!(
        summary["error"].as_str().unwrap().contains(why),
        "{summary}"
    );
}

#[test]
fn a_node_that_cannot_be_built_leaves_a_closed_log() {
    // A model whose files are not there: the node fails when the tree is built, before the first tick.
    let path = common::tree_file(
        "cli_unbuildable",
        &common::single(
            r#"Sequence([Observe(rgb: "{rgb}"), DetectPose(model: "pose.dwpose", detector: "/nope/yolox_l.onnx", pose: "/nope/dw-ll_ucoco_384.onnx", rgb: "{rgb}", keypoints: "{kp}")])"#,
        ),
    );
    let dir = log_dir("unbuildable");
    let out = tuck(&[
        "run",
        path.to_str().unwrap(),
        "--log",
        dir.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(last_json_line(&out)["status"], "error");
    assert_closed_with_error(&dir, "DetectPose");
}

#[test]
fn a_used_log_folder_is_refused_and_the_first_run_is_left_alone() {
    let path = common::tree_file("cli_reused_log", &common::single("Wait(seconds: 0.0)"));
    let dir = log_dir("reused");
    let run = || {
        tuck(&[
            "run",
            path.to_str().unwrap(),
            "--log",
            dir.to_str().unwrap(),
            "--json",
        ])
    };
    assert_eq!(run().status.code(), Some(0));
    let first = std::fs::read_to_string(dir.join("events.jsonl")).unwrap();
    let out = run();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(&format!("the log folder {} is not empty", dir.display())),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("events.jsonl")).unwrap(),
        first,
        "the first run's log is untouched"
    );
    // An empty folder is as good as a new one.
    let empty = log_dir("reused_empty");
    std::fs::create_dir_all(&empty).unwrap();
    let out = tuck(&[
        "run",
        path.to_str().unwrap(),
        "--log",
        empty.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0));
}

#[test]
fn nodes_json_lists_manifests_with_ports_params_and_origins() {
    let out = tuck(&["nodes", "--json"]);
    assert_eq!(out.status.code(), Some(0));
    let listing = last_json_line(&out);
    let nodes = listing["nodes"].as_array().unwrap();
    let wait = nodes.iter().find(|n| n["name"] == "Wait").unwrap();
    assert_eq!(wait["kind"], "action");
    assert_eq!(wait["params"][0]["name"], "seconds");
    assert_eq!(
        wait["params"][0]["default"],
        serde_json::json!({ "Float": 1.0 })
    );
    assert!(wait["origin"].as_str().unwrap().contains("built-in"));
    assert!(listing["control_nodes"]
        .as_array()
        .unwrap()
        .iter()
        .any(|c| c == "ReactiveSequence"));

    let human = tuck(&["nodes"]);
    let text = String::from_utf8_lossy(&human.stdout);
    assert!(
        text.contains("Compare (Condition)")
            && text.contains("par op")
            && text.contains("[<|<=|==|!=|>=|>]"),
        "{text}"
    );
}

#[test]
fn the_run_log_records_transitions_writes_faults_and_a_summary() {
    let text = r#"(
        main: "t",
        blackboard: { "goal": 3 },
        trees: { "t": Sequence([
            SetValue(value: "hello", output: "{greeting}"),
            Fallback([Compare(a: "{missing}", b: 1), LogMessage(message: "recovered"), SetValue(value: 1, output: "{missing}")]),
        ]) },
    )"#;
    let path = common::tree_file("cli_log", text);
    let dir = log_dir("log");
    let out = tuck(&[
        "run",
        path.to_str().unwrap(),
        "--log",
        dir.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(0));
    let ev = events(&dir);
    assert_eq!(ev[0]["event"], "start");
    assert_eq!(ev.last().unwrap()["event"], "end");
    let writes: Vec<(&str, &str)> = ev
        .iter()
        .filter(|e| e["event"] == "write")
        .map(|e| (e["key"].as_str().unwrap(), e["type"].as_str().unwrap()))
        .collect();
    assert_eq!(writes, vec![("goal", "Int"), ("greeting", "Text")]);
    let greeting = ev.iter().find(|e| e["key"] == "greeting").unwrap();
    assert_eq!(greeting["value"], "hello");
    let fault = ev.iter().find(|e| e["event"] == "fault").unwrap();
    assert_eq!(fault["path"], "t/Fallback[1]/Compare[0]");
    assert!(fault["message"]
        .as_str()
        .unwrap()
        .contains("input `a` (key `{missing}`) has no value yet"));
    let transitions: Vec<String> = ev
        .iter()
        .filter(|e| e["event"] == "transition")
        .map(|e| {
            format!(
                "{} {}→{}",
                e["path"].as_str().unwrap(),
                e["from"].as_str().unwrap(),
                e["to"].as_str().unwrap()
            )
        })
        .collect();
    assert_eq!(
        transitions,
        vec![
            "t idle→running",
            "t/SetValue[0] idle→success",
            "t/Fallback[1] idle→running",
            "t/Fallback[1]/Compare[0] idle→failure",
            "t/Fallback[1]/LogMessage[1] idle→success",
            "t/Fallback[1] running→success",
            "t running→success",
        ],
        "composites log their transitions too"
    );
    assert!(
        ev.windows(2)
            .all(|w| w[0]["t"].as_f64() <= w[1]["t"].as_f64()),
        "times never go back"
    );
    let summary: Json =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "success");
    assert_eq!(summary["faults"], 1);
    assert_eq!(summary["fault_list"][0]["path"], "t/Fallback[1]/Compare[0]");
}

#[test]
fn the_run_log_survives_a_panicking_plugin_node() {
    let deps = std::env::current_exe()
        .unwrap()
        .parent()
        .unwrap()
        .to_path_buf();
    let plugin = deps.join("libtuck_example.so");
    let path = common::tree_file(
        "cli_panic",
        &common::single(
            r#"Sequence([LogMessage(message: "before"), ExampleFaulty(mode: "panic")])"#,
        ),
    );
    let dir = log_dir("panic");
    let out = tuck(&[
        "run",
        path.to_str().unwrap(),
        "--plugin",
        plugin.to_str().unwrap(),
        "--log",
        dir.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(
        out.status.code(),
        Some(1),
        "the panic is a failure, not a crash: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let ev = events(&dir);
    assert!(ev
        .iter()
        .any(|e| e["event"] == "log" && e["message"] == "before"));
    let fault = ev.iter().find(|e| e["event"] == "fault").unwrap();
    assert_eq!(fault["path"], "t/ExampleFaulty[1]");
    assert!(fault["message"]
        .as_str()
        .unwrap()
        .contains("panicked: ExampleFaulty panicked on purpose"));
    assert_eq!(
        ev[0]["plugins"][0],
        plugin.canonicalize().unwrap().to_str().unwrap()
    );
    assert!(dir.join("summary.json").exists());
}

#[test]
fn ctrl_c_halts_the_running_nodes_and_keeps_the_log() {
    let path = common::tree_file(
        "cli_ctrlc",
        &common::single(r#"Sequence([Wait(seconds: 0.0), Wait(seconds: 600.0)])"#),
    );
    let dir = log_dir("ctrlc");
    let child = Command::new(env!("CARGO_BIN_EXE_tuck"))
        .args([
            "run",
            path.to_str().unwrap(),
            "--log",
            dir.to_str().unwrap(),
            "--json",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Ready once the long Wait is running (seen in the log); bounded so a broken build cannot hang the test.
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let running = std::fs::read_to_string(dir.join("events.jsonl"))
            .map(|t| t.contains("\"path\":\"t/Wait[1]\"") && t.contains("\"to\":\"running\""))
            .unwrap_or(false);
        if running {
            break;
        }
        assert!(Instant::now() < deadline, "the run never started");
        std::thread::sleep(Duration::from_millis(20));
    }
    let killed = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130));
    let report = last_json_line(&out);
    assert_eq!(report["status"], "error");
    assert!(report["error"].as_str().unwrap().contains("interrupted"));
    let ev = events(&dir);
    assert!(ev
        .iter()
        .any(|e| e["event"] == "transition" && e["path"] == "t/Wait[1]" && e["to"] == "halted"));
    let summary: Json =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["interrupted"], true);
}

#[test]
fn a_run_on_the_simulator_reports_the_score_face_and_coverage() {
    let trees = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../trees/demo.ron");
    let dir = log_dir("sim");
    let out = tuck(&[
        "run",
        trees.to_str().unwrap(),
        "--backend",
        "sim",
        "--scenario",
        "right_foot_left_arm",
        "--seed",
        "1",
        "--tick-ms",
        "1",
        "--log",
        dir.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report = last_json_line(&out);
    let score = report["score"].as_f64().unwrap();
    assert!(
        score > 0.0 && score < 100.0,
        "the quilt is kicked off part of the body: {score}"
    );
    assert_eq!(report["face_covered"], false);
    assert!(report["coverage"]["torso"].as_f64().unwrap() <= 1.0);
    assert_eq!(report["coverage"].as_object().unwrap().len(), 14);

    let out = tuck(&[
        "run",
        trees.to_str().unwrap(),
        "--backend",
        "sim",
        "--scenario",
        "no_such_scenario",
        "--log",
        log_dir("sim_no_such_scenario").to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(last_json_line(&out)["error"]
        .as_str()
        .unwrap()
        .contains("unknown scenario `no_such_scenario`"));
}

#[test]
fn sim_scenarios_lists_the_papers_cases_and_render_writes_pngs() {
    let out = tuck(&["sim", "scenarios"]);
    let names: Vec<String> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| l.split_whitespace().next().unwrap().to_string())
        .collect();
    for want in [
        "none",
        "left_arm",
        "right_arm",
        "both_arms",
        "left_foot",
        "right_foot",
        "both_feet",
        "right_foot_left_arm",
        "all_limbs",
    ] {
        assert!(names.iter().any(|n| n == want), "{want} in {names:?}");
    }
    let dir = log_dir("render");
    let out = tuck(&[
        "sim",
        "render",
        "--scenario",
        "both_arms",
        "--seed",
        "4",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for file in ["rgb.png", "depth.png", "instance.png", "grid.png"] {
        let decoder = png::Decoder::new(std::io::BufReader::new(
            std::fs::File::open(dir.join(file)).unwrap(),
        ));
        let info = decoder.read_info().unwrap().info().clone();
        assert!(info.width >= 64 && info.height >= 64, "{file}");
    }
}

#[test]
fn perceive_json_reports_the_interferences_and_mask_ious_and_writes_the_overlay() {
    let out_dir = log_dir("perceive_overlay");
    let out = tuck(&[
        "perceive",
        concat!(env!("CARGO_MANIFEST_DIR"), "/../trees/resolve.ron"),
        "--scenario",
        "right_foot",
        "--seed",
        "1",
        "--json",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j = last_json_line(&out);
    assert_eq!(j["interferences"], serde_json::json!(["right_leg"]), "{j}");
    assert_eq!(
        j["truth_interferences"],
        serde_json::json!(["right_leg"]),
        "{j}"
    );
    assert!(j["infant_iou"].as_f64().unwrap() > 0.95, "{j}");
    assert!(j["quilt_iou"].as_f64().unwrap() > 0.95, "{j}");
    let png = out_dir.join("right_foot_seed1_perception.png");
    assert!(std::fs::metadata(&png).unwrap().len() > 10_000, "{png:?}");

    let bad = tuck(&["perceive", "--scenario", "no_such_scenario"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("no_such_scenario"));
}

#[test]
fn run_over_zenoh_with_no_robot_listening_is_an_error_within_seconds() {
    let dir = log_dir("zenoh_nobody");
    let started = Instant::now();
    let out = tuck(&[
        "run",
        concat!(env!("CARGO_MANIFEST_DIR"), "/../trees/resolve.ron"),
        "--backend",
        "zenoh",
        "--connect",
        "tcp/127.0.0.1:1",
        "--robot",
        "nobody",
        "--log",
        dir.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(started.elapsed() < Duration::from_secs(15));
    let j = last_json_line(&out);
    assert_eq!(j["status"], "error");
    let bad = tuck(&["run", "trees/none.ron", "--backend-setting", "novalue"]);
    assert_eq!(bad.status.code(), Some(2));
}

#[test]
fn replay_renders_a_run_log_into_frames() {
    let dir = log_dir("replay_source");
    let tree = concat!(env!("CARGO_MANIFEST_DIR"), "/../trees/resolve.ron");
    let run = tuck(&[
        "run",
        tree,
        "--backend",
        "sim",
        "--scenario",
        "right_arm",
        "--seed",
        "0",
        "--tick-ms",
        "0",
        "--log",
        dir.to_str().unwrap(),
        "--json",
    ]);
    assert!(
        run.status.code().is_some_and(|c| c <= 1),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let out = dir.join("frames");
    let replay = tuck(&[
        "replay",
        dir.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        replay.status.success(),
        "{}",
        String::from_utf8_lossy(&replay.stderr)
    );
    let j = last_json_line(&replay);
    let frames = j["frames"].as_u64().unwrap();
    assert!(
        frames >= 2,
        "an observation before and after resolving: {j}"
    );
    assert!(out.join("frame_000.png").exists());
    // Each frame is captioned with the moment its image was taken: the first before any manipulation.
    let at: Vec<u64> = j["frame_actions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(at.len() as u64, frames, "{j}");
    assert_eq!(at[0], 0, "{j}");
    assert!(at.windows(2).all(|w| w[0] <= w[1]), "{j}");
    assert_eq!(at.last().copied(), j["actions"].as_u64(), "{j}");
    let missing = tuck(&["replay", "/nowhere/run"]);
    assert_eq!(missing.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("/nowhere/run"));
}
