//! `tuck eval`: results.csv, results.md, plots and the summary line; bad arguments refused before any
//! episode; shards merged to the results of one run.

mod common;

use common::{last_json_line, tuck};
use serde_json::Value as Json;
use std::path::{Path, PathBuf};

#[test]
fn eval_writes_the_csv_the_table_and_the_plots_and_a_json_summary() {
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("eval_none");
    let _ = std::fs::remove_dir_all(&out);
    let tree = concat!(env!("CARGO_MANIFEST_DIR"), "/../trees/resolve.ron");
    let run = tuck(&[
        "eval",
        "--tree",
        tree,
        "--scenarios",
        "none",
        "--seeds",
        "1",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let j = last_json_line(&run);
    assert_eq!(j["episodes"], 1, "{j}");
    assert_eq!(j["face_violations"], 0, "{j}");
    // The resolution alone leaves the kicked-off quilt where it lies: not a safe cover, though the run
    // succeeded, so the robot's verdict disagrees with the simulator's.
    assert_eq!(j["safe_cover_rate"], 0.0, "{j}");
    assert_eq!(j["success_rate"], 0.0, "{j}");
    assert_eq!(j["self_judged_agreement"], 0.0, "{j}");
    assert_eq!(j["face_covered_any_step"], 0, "{j}");
    assert_eq!(j["spreading_actions_mean"], 0.0, "{j}");
    let md = std::fs::read_to_string(out.join("results.md")).unwrap();
    assert!(md.starts_with("Success means **safe cover**"), "{md}");
    for file in [
        "results.csv",
        "results.md",
        "score_over_steps.png",
        "strategies.png",
    ] {
        assert!(out.join(file).exists(), "{file} missing");
    }
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert!(
        csv.lines()
            .nth(1)
            .unwrap()
            .starts_with("resolve,none,0,success,false,"),
        "{csv}"
    );
    assert!(csv.starts_with("strategy,scenario,seed,status,safe_cover,safe_cover_failed,score,"));
}

#[test]
fn eval_passes_backend_settings_to_every_episode_and_names_a_bad_one() {
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("eval_settings");
    let _ = std::fs::remove_dir_all(&out);
    let tree = concat!(env!("CARGO_MANIFEST_DIR"), "/../trees/resolve.ron");
    let oracle = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../trees/ablations/resolve_pose_oracle.ron"
    );
    let eval = |setting: &str| {
        tuck(&[
            "eval",
            "--tree",
            tree,
            "--tree",
            oracle,
            "--scenarios",
            "none",
            "--seeds",
            "1",
            "--out",
            out.to_str().unwrap(),
            "--backend-setting",
            setting,
        ])
    };
    let run = eval("quilt");
    assert!(!run.status.success());
    assert!(
        String::from_utf8_lossy(&run.stderr).contains("is not KEY=VALUE"),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    // Reaches the simulator, which refuses a distance out of its range: the episode's error says why.
    let run = eval("quilt=over_face:0.9");
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap_or_default();
    assert!(
        csv.contains("over_face:METRES"),
        "{csv}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    // The errored episodes are counted as errors, in the JSON, the table and the exit code.
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("error: 2 of 2 episodes ended in error"),
        "{stderr}"
    );
    let j = last_json_line(&run);
    assert_eq!(j["errors"], 2, "{j}");
    assert_eq!(j["error_episodes"][0]["scenario"], "none", "{j}");
    assert!(
        j["error_episodes"][0]["error"]
            .as_str()
            .unwrap()
            .contains("over_face:METRES"),
        "{j}"
    );
    let md = std::fs::read_to_string(out.join("results.md")).unwrap();
    // A strategy whose tree reads ground truth is marked †, with the reading nodes in a footnote; the
    // committed tree reads none.
    assert!(md.contains("| none | resolve | 1 | 1 | 0/1 |"), "{md}");
    assert!(
        md.contains("| none | resolve_pose_oracle † | 1 | 1 | 0/1 |"),
        "{md}"
    );
    let mut registry = tuck_cli::builtins::registry();
    let oracle_tree = tuck_runtime::tree::load(Path::new(oracle), &mut registry).unwrap();
    let truth = tuck_runtime::tree::ground_truth_nodes(&oracle_tree, &registry);
    assert!(!truth.is_empty());
    assert!(
        md.contains(&format!("- resolve_pose_oracle: {}\n", truth.join(", "))),
        "{md}"
    );
    assert!(md.contains("**2 of 2 episodes ended in error**"), "{md}");
}

#[test]
fn eval_refuses_bad_arguments_before_any_episode_runs() {
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("eval_bad_args");
    let tree = concat!(env!("CARGO_MANIFEST_DIR"), "/../trees/resolve.ron");
    let recover = concat!(env!("CARGO_MANIFEST_DIR"), "/../trees/recover.ron");
    for (args, why) in [
        (vec!["--tree", "/nope/missing.ron"], "/nope/missing.ron"),
        (
            vec!["--tree", tree, "--scenarios", "none,no_such_scenario"],
            "unknown scenario `no_such_scenario`",
        ),
        (
            vec!["--tree", recover, "--planner", "nosuch"],
            "unknown planner `nosuch`; available: ",
        ),
        (
            vec!["--tree", tree, "--planner", "ga"],
            "override planner: the tree has no node it applies to",
        ),
        (
            vec!["--tree", tree, "--seeds", "0"],
            "--seeds 0 runs nothing",
        ),
    ] {
        let _ = std::fs::remove_dir_all(&out);
        let mut all = vec!["eval", "--out", out.to_str().unwrap()];
        all.extend(args.iter().copied());
        if !args.contains(&"--scenarios") {
            all.extend(["--scenarios", "none"]);
        }
        let run = tuck(&all);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(why), "{args:?}: {stderr}");
        assert!(!out.exists(), "{args:?}: an episode ran: {stderr}");
    }
    // A planner is set on the parsed tree: nothing is written into trees/.
    let trees = Path::new(recover).parent().unwrap();
    let left: Vec<_> = std::fs::read_dir(trees)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with(".eval-"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn eval_keeps_two_files_with_the_same_name_apart() {
    let root = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("eval_same_name");
    let _ = std::fs::remove_dir_all(&root);
    // The same file name and the same main tree, in two folders: a copy being tried beside the original.
    let mut trees = Vec::new();
    for (folder, tree) in [
        ("a", "Wait(seconds: 0.0)"),
        ("b", "Compare(a: 1, op: \">\", b: 2)"),
    ] {
        let dir = root.join(folder);
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("same.ron");
        std::fs::write(&path, common::single(tree)).unwrap();
        trees.push(path);
    }
    let out = root.join("out");
    let run = tuck(&[
        "eval",
        "--tree",
        trees[0].to_str().unwrap(),
        "--tree",
        trees[1].to_str().unwrap(),
        "--scenarios",
        "none",
        "--seeds",
        "1",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(
        run.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let j = last_json_line(&run);
    let names: Vec<&str> = j["strategies"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        [trees[0].to_str().unwrap(), trees[1].to_str().unwrap()],
        "{j}"
    );
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    for (tree, status) in trees.iter().zip(["success", "failure"]) {
        assert!(
            csv.contains(&format!("{},none,0,{status},", tree.display())),
            "{csv}"
        );
    }
    // One log folder per strategy.
    assert_eq!(std::fs::read_dir(out.join("runs")).unwrap().count(), 2);
}

/// `tuck eval --shard I/N` then `tuck eval merge`: the same results as one run of every episode (wall
/// times aside, which no two runs share).
#[test]
fn sharded_evaluations_merge_to_the_results_of_one() {
    let root = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("eval_shards");
    let _ = std::fs::remove_dir_all(&root);
    let tree = concat!(env!("CARGO_MANIFEST_DIR"), "/../trees/resolve.ron");
    let eval = |out: &Path, shard: Option<&str>| {
        let mut args = vec![
            "eval",
            "--tree",
            tree,
            "--scenarios",
            "none,left_foot",
            "--seeds",
            "2",
            "--out",
            out.to_str().unwrap(),
            "--json",
        ];
        if let Some(s) = shard {
            args.extend(["--shard", s]);
        }
        let run = tuck(&args);
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        last_json_line(&run)
    };
    let whole = eval(&root.join("whole"), None);
    let (a, b) = (root.join("a"), root.join("b"));
    assert_eq!(eval(&a, Some("0/2"))["episodes"], 2);
    assert_eq!(eval(&b, Some("1/2"))["episodes"], 2);
    let merged_dir = root.join("merged");
    let run = tuck(&[
        "eval",
        "merge",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--out",
        merged_dir.to_str().unwrap(),
        "--json",
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let merged = last_json_line(&run);
    let without = |mut j: Json| {
        j.as_object_mut().unwrap().remove("out");
        j
    };
    assert_eq!(without(merged), without(whole));
    // results.csv row for row, but for the wall time.
    let rows = |dir: &Path| -> Vec<String> {
        let text = std::fs::read_to_string(dir.join("results.csv")).unwrap();
        let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
        let wall = header.iter().position(|h| *h == "wall_s").unwrap();
        text.lines()
            .map(|l| {
                let mut cells: Vec<&str> = l.split(',').collect();
                cells.remove(wall);
                cells.join(",")
            })
            .collect()
    };
    assert_eq!(rows(&merged_dir), rows(&root.join("whole")));
    assert_eq!(rows(&merged_dir).len(), 5);
    let md = |dir: &Path| std::fs::read_to_string(dir.join("results.md")).unwrap();
    assert_eq!(md(&merged_dir), md(&root.join("whole")));
    // A shard given twice is refused, naming the episode.
    let twice = tuck(&[
        "eval",
        "merge",
        a.to_str().unwrap(),
        a.to_str().unwrap(),
        "--out",
        root.join("twice").to_str().unwrap(),
    ]);
    assert_eq!(twice.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&twice.stderr).contains("is in two of the folders"));
}
