//! Semantics of every control node, halts included, observed through a scripted node's lifecycle log.

mod common;

use common::{registry, single, start};
use tuck_api::Status;
use tuck_runtime::observer::{Event, NodeState};
use tuck_runtime::Outcome;

fn s(v: &[&str]) -> Vec<String> {
    v.iter().map(|x| x.to_string()).collect()
}

#[test]
fn sequence_resumes_a_running_child_and_stops_at_a_failure() {
    let reg = registry();
    let mut run = start(
        &reg,
        "seq",
        &single(
            r#"Sequence([Script(script: "S"), Script(script: "RRS"), Script(script: "F"), Script(script: "S")])"#,
        ),
    );
    assert_eq!(run.until_done(10, 0.0), Outcome::Failure);
    assert_eq!(
        run.calls("Script[0]"),
        s(&["start"]),
        "the first child is not re-run while the second runs"
    );
    assert_eq!(run.calls("Script[1]"), s(&["start", "running", "running"]));
    assert_eq!(run.calls("Script[2]"), s(&["start"]));
    assert!(run.calls("Script[3]").is_empty());
    assert_eq!(run.exec.ticks(), 3);
}

#[test]
fn fallback_tries_children_until_one_succeeds() {
    let reg = registry();
    let mut run = start(
        &reg,
        "fb",
        &single(r#"Fallback([Script(script: "F"), Script(script: "RS"), Script(script: "S")])"#),
    );
    assert_eq!(run.until_done(10, 0.0), Outcome::Success);
    assert_eq!(run.calls("Script[1]"), s(&["start", "running"]));
    assert!(run.calls("Script[2]").is_empty());
}

#[test]
fn reactive_sequence_halts_the_running_child_when_its_condition_fails() {
    let reg = registry();
    let mut run = start(
        &reg,
        "rseq",
        &single(r#"ReactiveSequence([Script(script: "S|S|F"), Script(script: "RRRRR")])"#),
    );
    assert_eq!(run.until_done(10, 0.0), Outcome::Failure);
    assert_eq!(
        run.calls("Script[0]"),
        s(&["start", "start", "start"]),
        "the condition is re-checked every tick"
    );
    assert_eq!(run.calls("Script[1]"), s(&["start", "running", "halted"]));
    // The halt is observed before the parent's failure.
    let transitions = run.recorder.transitions();
    let halted = transitions
        .iter()
        .position(|(p, _, to)| p.ends_with("Script[1]") && *to == NodeState::Halted)
        .unwrap();
    let failed = transitions
        .iter()
        .position(|(p, _, to)| p == "t" && *to == NodeState::Failure)
        .unwrap();
    assert!(halted < failed);
}

#[test]
fn reactive_fallback_halts_the_running_child_when_an_earlier_child_succeeds() {
    let reg = registry();
    let mut run = start(
        &reg,
        "rfb",
        &single(r#"ReactiveFallback([Script(script: "F|F|S"), Script(script: "RRRRR")])"#),
    );
    assert_eq!(run.until_done(10, 0.0), Outcome::Success);
    assert_eq!(run.calls("Script[1]"), s(&["start", "running", "halted"]));
}

#[test]
fn parallel_thresholds_and_halts_innermost_last_sibling_first() {
    let reg = registry();
    let mut run = start(
        &reg,
        "par",
        &single(
            r#"Parallel(success: 1, children: [Script(script: "RRRR"), Script(script: "RRRR"), Script(script: "RS")])"#,
        ),
    );
    assert_eq!(run.until_done(10, 0.0), Outcome::Success);
    let halts: Vec<String> = run
        .lifecycle()
        .into_iter()
        .filter(|l| l.ends_with("halted"))
        .collect();
    assert_eq!(
        halts,
        s(&["t/Script[1]: halted", "t/Script[0]: halted"]),
        "reverse tree order"
    );

    let mut run = start(
        &reg,
        "par2",
        &single(
            r#"Parallel(success: 2, failure: 2, children: [Script(script: "S"), Script(script: "F"), Script(script: "RS")])"#,
        ),
    );
    assert_eq!(run.until_done(10, 0.0), Outcome::Success);
    assert_eq!(run.exec.ticks(), 2);

    // Success becomes unreachable once too many children failed.
    let mut run = start(
        &reg,
        "par3",
        &single(
            r#"Parallel(success: 2, failure: 3, children: [Script(script: "F"), Script(script: "F"), Script(script: "RRRRR")])"#,
        ),
    );
    assert_eq!(run.until_done(10, 0.0), Outcome::Failure);
    assert!(
        run.calls("Script[2]").is_empty(),
        "decided before it: never started"
    );
}

/// BehaviorTree.CPP's rule: the thresholds are checked after each child, so once one is met the children
/// after it are not started (a motion begun only to be halted in the same tick), and negative thresholds
/// count from the end (N + 1 + t).
#[test]
fn a_parallel_starts_nothing_once_its_threshold_is_met() {
    let reg = registry();
    let mut run = start(
        &reg,
        "par_first",
        &single(r#"Parallel(success: 1, children: [Script(script: "S"), Script(script: "RS")])"#),
    );
    assert_eq!(run.until_done(10, 0.0), Outcome::Success);
    assert_eq!(run.exec.ticks(), 1);
    assert!(
        run.calls("Script[1]").is_empty(),
        "never started: {:?}",
        run.calls("Script[1]")
    );
    // Failure at the first failure (the default failure threshold, 1): the third child is not started.
    let mut run = start(
        &reg,
        "par_fail",
        &single(r#"Parallel([Script(script: "RS"), Script(script: "F"), Script(script: "RS")])"#),
    );
    assert_eq!(run.until_done(10, 0.0), Outcome::Failure);
    assert_eq!(run.calls("Script[0]"), s(&["start", "halted"]));
    assert!(
        run.calls("Script[2]").is_empty(),
        "{:?}",
        run.calls("Script[2]")
    );
    // success: -2 is "all but one" of three.
    let mut run = start(
        &reg,
        "par_neg",
        &single(
            r#"Parallel(success: -2, failure: -1, children: [Script(script: "S"), Script(script: "F"), Script(script: "RS")])"#,
        ),
    );
    assert_eq!(run.until_done(10, 0.0), Outcome::Success);
    assert_eq!(run.exec.ticks(), 2);
}

#[test]
fn decorators_invert_and_force() {
    let reg = registry();
    for (tree, want) in [
        (r#"Inverter(Script(script: "S"))"#, Outcome::Failure),
        (r#"Inverter(Script(script: "RF"))"#, Outcome::Success),
        (r#"ForceSuccess(Script(script: "F"))"#, Outcome::Success),
        (r#"ForceFailure(Script(script: "RS"))"#, Outcome::Failure),
    ] {
        let mut run = start(&reg, "deco", &single(tree));
        assert_eq!(run.until_done(10, 0.0), want, "{tree}");
    }
}

#[test]
fn retry_restarts_a_failed_child_up_to_its_attempts() {
    let reg = registry();
    let mut run = start(
        &reg,
        "retry",
        &single(r#"Retry(3, Script(script: "F|RF|S"))"#),
    );
    assert_eq!(run.until_done(10, 0.0), Outcome::Success);
    assert_eq!(
        run.calls("Script"),
        s(&["start", "start", "running", "start"])
    );

    let mut run = start(
        &reg,
        "retry2",
        &single(r#"Retry(attempts: 2, child: Script(script: "F|F|S"))"#),
    );
    assert_eq!(run.until_done(10, 0.0), Outcome::Failure);
    assert_eq!(run.calls("Script"), s(&["start", "start"]));
}

#[test]
fn repeat_runs_its_child_n_times_and_stops_at_a_failure() {
    let reg = registry();
    let mut run = start(&reg, "rep", &single(r#"Repeat(3, Script(script: "S"))"#));
    assert_eq!(run.until_done(10, 0.0), Outcome::Success);
    assert_eq!(run.calls("Script").len(), 3);

    let mut run = start(
        &reg,
        "rep2",
        &single(r#"Repeat(3, Script(script: "S|F|S"))"#),
    );
    assert_eq!(run.until_done(10, 0.0), Outcome::Failure);
    assert_eq!(run.calls("Script").len(), 2);
}

#[test]
fn timeout_halts_a_child_that_runs_too_long() {
    let reg = registry();
    let mut run = start(&reg, "to", &single(r#"Timeout(1.0, Script(script: "R"))"#));
    assert_eq!(run.until_done(20, 0.3), Outcome::Failure);
    // t = 0, 0.3, 0.6, 0.9 ticked; at 1.2 the limit is past and the child is halted instead.
    assert_eq!(
        run.calls("Script"),
        s(&["start", "running", "running", "running", "halted"])
    );

    let mut run = start(
        &reg,
        "to2",
        &single(r#"Timeout(1.0, Script(script: "RRS"))"#),
    );
    assert_eq!(run.until_done(20, 0.3), Outcome::Success);
}

#[test]
fn while_loops_while_its_condition_succeeds_within_its_budget() {
    let reg = registry();
    let mut run = start(
        &reg,
        "wh",
        &single(r#"While(condition: Script(script: "S|S|F"), body: Script(script: "RS"))"#),
    );
    assert_eq!(run.until_done(20, 0.0), Outcome::Success);
    assert_eq!(
        run.calls("Script[1]"),
        s(&["start", "running", "start", "running"])
    );

    let mut run = start(
        &reg,
        "wh2",
        &single(
            r#"While(condition: Script(script: "S"), body: Script(script: "S"), max_iterations: 3)"#,
        ),
    );
    assert_eq!(run.until_done(20, 0.0), Outcome::Failure);
    assert_eq!(run.calls("Script[1]").len(), 3);

    let mut run = start(
        &reg,
        "wh3",
        &single(r#"While(Script(script: "S|F"), Script(script: "F"))"#),
    );
    assert_eq!(
        run.until_done(20, 0.0),
        Outcome::Failure,
        "a failing body fails the loop"
    );
}

#[test]
fn halting_a_control_node_halts_its_running_descendants() {
    let reg = registry();
    // The reactive condition fails on tick 2 while Retry → Sequence → Script runs: everything below is halted,
    // innermost first (the Sequence, run by bonsai, is seen through its markers like any node).
    let mut run = start(
        &reg,
        "deep",
        &single(
            r#"ReactiveSequence([Script(script: "S|F"), Retry(2, Sequence([Script(script: "S"), Script(script: "RRRR")]))])"#,
        ),
    );
    assert_eq!(run.until_done(10, 0.0), Outcome::Failure);
    let halted: Vec<String> = run
        .recorder
        .transitions()
        .into_iter()
        .filter(|(_, _, to)| *to == NodeState::Halted)
        .map(|(p, _, _)| p)
        .collect();
    assert_eq!(
        halted,
        s(&[
            "t/Retry[1]/Sequence/Script[1]",
            "t/Retry[1]/Sequence",
            "t/Retry[1]"
        ])
    );
}

#[test]
fn stopping_the_run_halts_running_nodes_and_stops_the_backend() {
    let reg = registry();
    let mut run = start(
        &reg,
        "stop",
        &single(r#"Parallel([Script(script: "R"), Script(script: "R")])"#),
    );
    assert_eq!(run.exec.tick(), Outcome::Running);
    run.exec.stop("test stop");
    assert_eq!(run.exec.outcome(), &Outcome::Error("test stop".into()));
    assert_eq!(run.calls("Script[0]"), s(&["start", "halted"]));
    assert_eq!(run.calls("Script[1]"), s(&["start", "halted"]));
    assert_eq!(*run.backend.calls.lock().unwrap(), s(&["stop"]));
    assert_eq!(
        run.exec.tick(),
        Outcome::Error("test stop".into()),
        "a stopped run is not ticked again"
    );
}

#[test]
fn a_node_error_is_a_failure_with_a_fault_naming_its_path() {
    let reg = registry();
    let mut run = start(
        &reg,
        "err",
        &single(r#"Fallback([Script(script: "E"), Script(script: "S")])"#),
    );
    assert_eq!(
        run.until_done(10, 0.0),
        Outcome::Success,
        "fail_node: the fallback goes on"
    );
    let faults = run.exec.faults();
    assert_eq!(faults.len(), 1);
    assert_eq!(faults[0].path, "t/Script[0]");
    assert!(faults[0].message.contains("scripted error"));
}

#[test]
fn a_panicking_node_fails_with_its_message() {
    let reg = registry();
    let mut run = start(
        &reg,
        "panic",
        &single(r#"Fallback([Script(script: "RP"), Script(script: "S")])"#),
    );
    assert_eq!(run.until_done(10, 0.0), Outcome::Success);
    assert!(
        run.exec.faults()[0]
            .message
            .contains("panicked: scripted panic"),
        "{:?}",
        run.exec.faults()
    );
}

#[test]
fn abort_tree_policy_stops_everything_at_the_first_error() {
    let reg = registry();
    let text = r#"(
        main: "t",
        on_error: "abort_tree",
        trees: { "t": Parallel([Script(script: "R"), Fallback([Script(script: "E"), Script(script: "S")])]) },
    )"#;
    let mut run = start(&reg, "abort", text);
    let outcome = run.until_done(10, 0.0);
    let Outcome::Error(reason) = outcome else {
        panic!("{outcome:?}")
    };
    assert!(
        reason.contains("t/Fallback[1]/Script[0]") && reason.contains("scripted error"),
        "{reason}"
    );
    assert!(
        run.calls("Fallback[1]/Script[1]").is_empty(),
        "nothing is ticked after the abort"
    );
    assert_eq!(run.calls("t/Script[0]"), s(&["start", "halted"]));
    assert_eq!(*run.backend.calls.lock().unwrap(), s(&["stop"]));
}

#[test]
fn every_tick_is_reported_with_the_root_status() {
    let reg = registry();
    let mut run = start(&reg, "ticks", &single(r#"Script(script: "RRS")"#));
    run.until_done(10, 0.0);
    let ticks: Vec<(u64, Status)> = run
        .recorder
        .events()
        .into_iter()
        .filter_map(|e| match e {
            Event::Tick { tick, status } => Some((tick, status)),
            _ => None,
        })
        .collect();
    assert_eq!(
        ticks,
        vec![
            (1, Status::Running),
            (2, Status::Running),
            (3, Status::Success)
        ]
    );
}

#[test]
fn a_condition_that_returns_running_is_a_fault() {
    let reg = registry();
    let mut run = start(
        &reg,
        "cond",
        &single(r#"Fallback([Check(script: "R"), Script(script: "S")])"#),
    );
    assert_eq!(run.until_done(10, 0.0), Outcome::Success);
    assert!(
        run.exec.faults()[0]
            .message
            .contains("a condition returned Running"),
        "{:?}",
        run.exec.faults()
    );
}

/// `name: "…"` on any node replaces its `Type[index]` path segment, in faults and the log alike; two
/// siblings may not share one.
#[test]
fn a_named_node_is_called_by_its_name() {
    let reg = registry();
    let mut run = start(
        &reg,
        "named",
        &single(
            r#"Sequence(name: "look and act", children: [Script(name: "look", script: "S"), Script(script: "RS")])"#,
        ),
    );
    assert_eq!(run.until_done(10, 0.0), Outcome::Success);
    assert_eq!(run.calls("t/look"), s(&["start"]));
    assert_eq!(run.calls("t/Script[1]"), s(&["start", "running"]));
    let twice = common::tree_file(
        "named_twice",
        &single(r#"Sequence([Script(name: "a", script: "S"), Script(name: "a", script: "S")])"#),
    );
    let e = tuck_runtime::tree::read_header(&twice)
        .and_then(|raw| tuck_runtime::tree::validate(&raw, &reg))
        .unwrap_err();
    assert!(
        e.message
            .contains("two children of Sequence are named \"a\""),
        "{e}"
    );
}

/// IfThenElse ticks its condition until it finishes and then only the branch it chose; WhileDoElse checks
/// its condition every tick and halts the branch it no longer chooses.
#[test]
fn if_then_else_commits_to_a_branch_and_while_do_else_switches() {
    let reg = registry();
    let mut run = start(
        &reg,
        "ite",
        &single(
            r#"IfThenElse([Script(script: "RS"), Script(script: "RRS"), Script(script: "S")])"#,
        ),
    );
    assert_eq!(run.until_done(10, 0.0), Outcome::Success);
    assert_eq!(run.calls("Script[0]"), s(&["start", "running"]));
    assert_eq!(run.calls("Script[1]"), s(&["start", "running", "running"]));
    assert!(run.calls("Script[2]").is_empty());
    // A failed condition takes the else branch; without one, the node fails.
    let mut run = start(
        &reg,
        "ite_else",
        &single(r#"IfThenElse([Script(script: "F"), Script(script: "S"), Script(script: "F")])"#),
    );
    assert_eq!(run.until_done(10, 0.0), Outcome::Failure);
    assert!(run.calls("Script[1]").is_empty());
    assert_eq!(run.calls("Script[2]"), s(&["start"]));
    let mut run = start(
        &reg,
        "ite_none",
        &single(r#"IfThenElse([Script(script: "F"), Script(script: "S")])"#),
    );
    assert_eq!(run.until_done(10, 0.0), Outcome::Failure);
    // The condition succeeds twice, then fails: the do branch (still running) is halted and else runs.
    let mut run = start(
        &reg,
        "wde",
        &single(
            r#"WhileDoElse([Script(script: "S|S|F"), Script(script: "RRRRRR"), Script(script: "S")])"#,
        ),
    );
    assert_eq!(run.until_done(10, 0.0), Outcome::Success);
    assert_eq!(run.calls("Script[1]"), s(&["start", "running", "halted"]));
    assert_eq!(run.calls("Script[2]"), s(&["start"]));
    assert_eq!(run.exec.ticks(), 3);
    // Two or three children only.
    let bad = common::tree_file("ite_one", &single(r#"IfThenElse([Script(script: "S")])"#));
    let e = tuck_runtime::tree::read_header(&bad)
        .and_then(|raw| tuck_runtime::tree::validate(&raw, &reg))
        .unwrap_err();
    assert!(
        e.message
            .contains("IfThenElse takes [condition, then, else]"),
        "{e}"
    );
}

/// SequenceWithMemory resumes at the child that failed: under a Retry the children before it are not run
/// again (a plain Sequence starts over).
#[test]
fn a_sequence_with_memory_resumes_where_it_failed() {
    let reg = registry();
    for (node, first_starts) in [("SequenceWithMemory", 1), ("Sequence", 2)] {
        let text = format!(r#"Retry(3, {node}([Script(script: "S|S"), Script(script: "F|S")]))"#);
        let mut run = start(&reg, "swm", &single(&text));
        assert_eq!(run.until_done(10, 0.0), Outcome::Success, "{node}");
        let starts = run
            .calls("Script[0]")
            .iter()
            .filter(|c| *c == "start")
            .count();
        assert_eq!(starts, first_starts, "{node}");
        assert_eq!(run.calls("Script[1]"), s(&["start", "start"]), "{node}");
    }
}
