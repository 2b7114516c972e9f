//! BehaviorTree.CPP's control-node semantics, case by case: each test re-expresses one test of its v4 suite
//! (`tests/gtest_*.cpp`, named in the comment) with the core's `Script` and `Check` leaves and the runtime's
//! own test helper. Where tuck differs on purpose, the test asserts tuck's rule and says why; the differences
//! are listed in docs/reference/tree-format.md.

use tuck_runtime::observer::NodeState;
use tuck_runtime::testing::TreeTest;
use tuck_runtime::{Outcome, Registry};

fn tree<'r>(registry: &'r Registry, root: &str) -> TreeTest<'r> {
    tree_with(registry, root, "")
}

fn tree_with<'r>(registry: &'r Registry, root: &str, extra: &str) -> TreeTest<'r> {
    let text = format!("(main: \"t\", {extra} trees: {{ \"t\": {root} }})");
    TreeTest::from_text(registry, &text).unwrap_or_else(|e| panic!("{e}"))
}

fn s(v: &[&str]) -> Vec<String> {
    v.iter().map(|x| x.to_string()).collect()
}

/// gtest_sequence.cpp, SimpleSequenceTest.ConditionTrue: the condition passes, the action runs.
#[test]
fn case_01_sequence_runs_the_action_once_the_condition_passes() {
    let r = Registry::with_core();
    let mut t = tree(
        &r,
        r#"Sequence([Check(name: "c", script: "S"), Script(name: "a", script: "RRS")])"#,
    );
    assert_eq!(t.exec.tick(), Outcome::Running);
    assert_eq!(t.calls("t/a"), s(&["start"]));
    assert_eq!(t.run(10, 0.0), Outcome::Success);
}

/// gtest_sequence.cpp, SimpleSequenceTest.ConditionTurnToFalse: a plain Sequence does not tick the condition
/// again while the action after it runs.
#[test]
fn case_02_a_plain_sequence_does_not_recheck_a_passed_condition() {
    let r = Registry::with_core();
    let mut t = tree(
        &r,
        r#"Sequence([Check(name: "c", script: "S|F"), Script(name: "a", script: "RRS")])"#,
    );
    assert_eq!(t.run(10, 0.0), Outcome::Success);
    assert_eq!(t.calls("t/c"), s(&["start"]));
}

/// gtest_sequence.cpp, ComplexSequenceTest / SequenceTripleActionTest: nested sequences resume where they run.
#[test]
fn case_03_nested_sequences_resume_their_running_child() {
    let r = Registry::with_core();
    let mut t = tree(
        &r,
        r#"Sequence([Sequence(name: "in", children: [Check(name: "c1", script: "S"), Check(name: "c2", script: "S")]), Script(name: "a", script: "RS"), Script(name: "b", script: "S")])"#,
    );
    assert_eq!(t.run(10, 0.0), Outcome::Success);
    assert_eq!(t.exec.ticks(), 2);
    assert_eq!(t.calls("in/c1"), s(&["start"]));
    assert_eq!(t.calls("t/b"), s(&["start"]));
}

/// gtest_reactive_sequence.cpp / gtest_sequence.cpp, ReactiveSequence with a condition turning false: the
/// running action is halted.
#[test]
fn case_04_reactive_sequence_halts_the_action_when_the_condition_fails() {
    let r = Registry::with_core();
    let mut t = tree(
        &r,
        r#"ReactiveSequence([Check(name: "c", script: "S|F"), Script(name: "a", script: "RRRR")])"#,
    );
    assert_eq!(t.run(10, 0.0), Outcome::Failure);
    assert_eq!(t.calls("t/a"), s(&["start", "halted"]));
    assert_eq!(t.calls("t/c"), s(&["start", "start"]));
}

/// gtest_fallback.cpp, SimpleFallbackTest.ConditionTrue: a passing first child ends it; the action never starts.
#[test]
fn case_05_fallback_stops_at_the_first_success() {
    let r = Registry::with_core();
    let mut t = tree(
        &r,
        r#"Fallback([Check(name: "c", script: "S"), Script(name: "a", script: "S")])"#,
    );
    assert_eq!(t.run(10, 0.0), Outcome::Success);
    assert!(t.calls("t/a").is_empty());
}

/// gtest_fallback.cpp, SimpleFallbackTest.ConditionChangeWhileRunning: a plain Fallback does not tick the
/// failed condition again while the action runs.
#[test]
fn case_06_a_plain_fallback_does_not_recheck_a_failed_condition() {
    let r = Registry::with_core();
    let mut t = tree(
        &r,
        r#"Fallback([Check(name: "c", script: "F|S"), Script(name: "a", script: "RRS")])"#,
    );
    assert_eq!(t.run(10, 0.0), Outcome::Success);
    assert_eq!(t.calls("t/c"), s(&["start"]));
    assert_eq!(t.calls("t/a"), s(&["start", "running", "running"]));
}

/// gtest_reactive_fallback.cpp, ReactiveFallbackTest.Condition1ToTrue: the condition turning true halts the
/// running action and succeeds.
#[test]
fn case_07_reactive_fallback_halts_the_action_when_the_condition_passes() {
    let r = Registry::with_core();
    let mut t = tree(
        &r,
        r#"ReactiveFallback([Check(name: "c", script: "F|S"), Script(name: "a", script: "RRRR")])"#,
    );
    assert_eq!(t.run(10, 0.0), Outcome::Success);
    assert_eq!(t.calls("t/a"), s(&["start", "halted"]));
}

/// gtest_sequence.cpp, SequenceWithMemoryTest.ConditionTurnToFalse: the condition is not ticked again.
#[test]
fn case_08_sequence_with_memory_does_not_recheck_a_passed_child() {
    let r = Registry::with_core();
    let mut t = tree(
        &r,
        r#"SequenceWithMemory([Check(name: "c", script: "S|F"), Script(name: "a", script: "RRS")])"#,
    );
    assert_eq!(t.run(10, 0.0), Outcome::Success);
    assert_eq!(t.calls("t/c"), s(&["start"]));
}

/// gtest_sequence.cpp, SequenceWithMemory after a failure (Issue_636): the next start resumes at the failed
/// child, not the first.
#[test]
fn case_09_sequence_with_memory_resumes_at_the_failed_child() {
    let r = Registry::with_core();
    let mut t = tree(
        &r,
        r#"Retry(attempts: 2, child: SequenceWithMemory([Script(name: "a", script: "S"), Script(name: "b", script: "F|S")]))"#,
    );
    assert_eq!(t.run(10, 0.0), Outcome::Success);
    assert_eq!(t.calls("/a"), s(&["start"]));
    assert_eq!(t.calls("/b"), s(&["start", "start"]));
}

/// gtest_parallel.cpp, SimpleParallelTest.ConditionsTrue: finished children are not ticked again; the
/// parallel succeeds when all have.
#[test]
fn case_10_parallel_succeeds_when_all_have_and_ticks_no_finished_child() {
    let r = Registry::with_core();
    let mut t = tree(
        &r,
        r#"Parallel(children: [Check(name: "c", script: "S"), Script(name: "a", script: "RS"), Script(name: "b", script: "RRS")])"#,
    );
    assert_eq!(t.run(10, 0.0), Outcome::Success);
    assert_eq!(t.exec.ticks(), 3);
    assert_eq!(t.calls("t/c"), s(&["start"]));
    assert_eq!(t.calls("t/a"), s(&["start", "running"]));
}

/// gtest_parallel.cpp, SimpleParallelTest.Threshold_3 (scaled): once `success` children succeeded, the
/// others still running are halted.
#[test]
fn case_11_parallel_halts_the_rest_once_its_success_threshold_is_met() {
    let r = Registry::with_core();
    let mut t = tree(
        &r,
        r#"Parallel(success: 2, children: [Script(name: "a", script: "RS"), Script(name: "b", script: "RRRR"), Script(name: "c", script: "RRS")])"#,
    );
    assert_eq!(t.run(10, 0.0), Outcome::Success);
    assert_eq!(t.exec.ticks(), 3);
    assert_eq!(
        t.calls("t/b"),
        s(&["start", "running", "running", "halted"])
    );
}

/// gtest_parallel.cpp, SimpleParallelTest.Threshold_1: thresholds are checked after each child, so once
/// met no later child starts in that tick.
#[test]
fn case_12_parallel_starts_no_child_after_its_threshold_is_met() {
    let r = Registry::with_core();
    let mut t = tree(
        &r,
        r#"Parallel(success: 1, children: [Script(name: "a", script: "S"), Script(name: "b", script: "RRR")])"#,
    );
    assert_eq!(t.run(10, 0.0), Outcome::Success);
    assert!(t.calls("t/b").is_empty());
}

/// gtest_parallel.cpp, SimpleParallelTest.FailingParallel: failure once `failure` children failed (or too
/// few can still succeed); later children do not start.
#[test]
fn case_13_parallel_fails_at_its_failure_threshold() {
    let r = Registry::with_core();
    let mut t = tree(
        &r,
        r#"Parallel(success: 2, failure: 1, children: [Script(name: "a", script: "S"), Script(name: "b", script: "F"), Script(name: "c", script: "RRS")])"#,
    );
    assert_eq!(t.run(10, 0.0), Outcome::Failure);
    assert_eq!(t.exec.ticks(), 1);
    assert!(t.calls("t/c").is_empty());
}

/// gtest_parallel.cpp, negative thresholds (ParallelNode: -1 is "all"): -1 is N, -2 is N-1.
#[test]
fn case_14_negative_parallel_thresholds_count_from_the_end() {
    let r = Registry::with_core();
    let mut all = tree(
        &r,
        r#"Parallel(success: -1, children: [Script(script: "S"), Script(script: "S"), Script(script: "RS")])"#,
    );
    assert_eq!(all.run(10, 0.0), Outcome::Success);
    assert_eq!(all.exec.ticks(), 2);
    let mut all_but_one = tree(
        &r,
        r#"Parallel(success: -2, children: [Script(script: "S"), Script(script: "S"), Script(name: "slow", script: "RRRS")])"#,
    );
    assert_eq!(all_but_one.run(10, 0.0), Outcome::Success);
    assert_eq!(all_but_one.exec.ticks(), 1);
    assert!(all_but_one.calls("slow").is_empty());
}

/// gtest_decorator.cpp, DeadlineTest.DeadlineTriggeredTest: the child is halted at the deadline.
#[test]
fn case_15_timeout_halts_its_child_at_the_deadline() {
    let r = Registry::with_core();
    let mut t = tree(
        &r,
        r#"Timeout(seconds: 0.25, child: Script(name: "a", script: "R"))"#,
    );
    assert_eq!(t.run(20, 0.1), Outcome::Failure);
    assert_eq!(t.calls("/a").last().map(String::as_str), Some("halted"));
    assert_eq!(t.exec.ticks(), 4);
}

/// gtest_decorator.cpp, DeadlineTest.DeadlineNotTriggeredTest: a child done in time passes through.
#[test]
fn case_16_timeout_passes_a_child_done_in_time() {
    let r = Registry::with_core();
    let mut t = tree(
        &r,
        r#"Timeout(seconds: 1.0, child: Script(name: "a", script: "RRS"))"#,
    );
    assert_eq!(t.run(20, 0.1), Outcome::Success);
    assert!(!t.calls("/a").contains(&"halted".to_string()));
}

/// gtest_decorator.cpp, RetryTest.RetryTestA: a child that always fails is tried `attempts` times.
#[test]
fn case_17_retry_tries_a_failing_child_its_attempts() {
    let r = Registry::with_core();
    let mut t = tree(
        &r,
        r#"RetryUntilSuccess(attempts: 3, child: Script(name: "a", script: "F"))"#,
    );
    assert_eq!(t.run(20, 0.0), Outcome::Failure);
    assert_eq!(t.starts("/a"), 3);
}

/// gtest_decorator.cpp, RepeatTest.RepeatTestA: `times` successes. Deliberate difference: BT.CPP may run
/// all repetitions of an instant child in one tick; tuck runs one per tick, so a tick's work is bounded.
#[test]
fn case_18_repeat_runs_its_child_times_one_per_tick() {
    let r = Registry::with_core();
    let mut t = tree(
        &r,
        r#"Repeat(times: 3, child: Script(name: "a", script: "S"))"#,
    );
    assert_eq!(t.run(20, 0.0), Outcome::Success);
    assert_eq!(t.starts("/a"), 3);
    assert_eq!(t.exec.ticks(), 3);
}

/// gtest_decorator.cpp, Inverter / ForceSuccess / ForceFailure.
#[test]
fn case_19_inverter_and_the_forcing_decorators() {
    let r = Registry::with_core();
    let mut t = tree(
        &r,
        r#"Sequence([Inverter(Check(script: "F")), ForceSuccess(Check(script: "F")), Inverter(ForceFailure(Check(script: "S")))])"#,
    );
    assert_eq!(t.run(5, 0.0), Outcome::Success);
    let mut f = tree(&r, r#"ForceFailure(Script(script: "RS"))"#);
    assert_eq!(f.run(5, 0.0), Outcome::Failure);
    assert_eq!(f.exec.ticks(), 2, "a running child is still running");
}

/// gtest_if_then_else.cpp: the condition chooses the branch; without an else a failed condition fails.
#[test]
fn case_20_if_then_else_runs_the_chosen_branch_only() {
    let r = Registry::with_core();
    let mut t = tree(
        &r,
        r#"IfThenElse([Check(script: "F"), Script(name: "then", script: "S"), Script(name: "else", script: "RS")])"#,
    );
    assert_eq!(t.run(5, 0.0), Outcome::Success);
    assert!(t.calls("then").is_empty());
    assert_eq!(t.calls("else"), s(&["start", "running"]));
    let mut no_else = tree(
        &r,
        r#"IfThenElse([Check(script: "F"), Script(script: "S")])"#,
    );
    assert_eq!(no_else.run(5, 0.0), Outcome::Failure);
}

/// gtest_while_do_else.cpp: the condition is ticked every tick; the branch it no longer chooses is halted.
#[test]
fn case_21_while_do_else_switches_branch_when_the_condition_changes() {
    let r = Registry::with_core();
    let mut t = tree(
        &r,
        r#"WhileDoElse([Check(name: "c", script: "S|F"), Script(name: "do", script: "RRRR"), Script(name: "else", script: "S")])"#,
    );
    assert_eq!(t.run(5, 0.0), Outcome::Success);
    assert_eq!(t.calls("do"), s(&["start", "halted"]));
    assert_eq!(t.calls("else"), s(&["start"]));
}

/// gtest_try_catch.cpp, FirstChildFails_CatchExecuted and CatchReturnsSuccess_NodeStillReturnsFAILURE: the
/// try stops at its failure, the catch runs, the node fails whatever the catch returned.
#[test]
fn case_22_try_catch_runs_the_catch_after_a_failure_and_fails() {
    let r = Registry::with_core();
    let mut t = tree(
        &r,
        r#"TryCatch(try: Sequence([Script(name: "f", script: "F"), Script(name: "a", script: "S")]), catch: Script(name: "c", script: "S"))"#,
    );
    assert_eq!(t.run(5, 0.0), Outcome::Failure);
    assert!(t.calls("/a").is_empty());
    assert_eq!(t.calls("/c"), s(&["start"]));
    let mut ok = tree(
        &r,
        r#"TryCatch(try: Script(script: "RS"), catch: Script(name: "c", script: "S"))"#,
    );
    assert_eq!(ok.run(5, 0.0), Outcome::Success);
    assert!(ok.calls("/c").is_empty());
}

/// gtest_try_catch.cpp, AsyncCatchCompletesInsideSequence: a running catch keeps the node running until it
/// ends; then the node fails and the sequence stops.
#[test]
fn case_23_an_asynchronous_catch_runs_to_its_end() {
    let r = Registry::with_core();
    let mut t = tree(
        &r,
        r#"Sequence([TryCatch(try: Check(script: "F"), catch: Script(name: "c", script: "RRRRRS")), Script(name: "after", script: "S")])"#,
    );
    for _ in 0..5 {
        assert_eq!(t.exec.tick(), Outcome::Running);
    }
    assert_eq!(t.exec.tick(), Outcome::Failure);
    assert_eq!(t.calls("/c").len(), 6);
    assert!(t.calls("after").is_empty());
}

/// gtest_try_catch.cpp, CatchOnHalt_Enabled / _Disabled, and CatchOnHalt_NotTriggeredWhenAlreadyInCatch.
/// Deliberate difference: BT.CPP runs the catch on `haltTree()`; tuck runs it when a parent halts the node
/// (here a reactive sequence), never when the whole run is stopped (Ctrl-C, e-stop, a dead link), because
/// a stopping robot must not start a clean-up motion.
#[test]
fn case_24_catch_on_halt_runs_the_catch_when_a_parent_halts_the_try() {
    let r = Registry::with_core();
    let text = |on: bool| {
        format!(
            r#"ReactiveSequence([Check(script: "S|F"), TryCatch(try: Script(name: "try", script: "R"), catch: Script(name: "c", script: "S"), catch_on_halt: {on})])"#
        )
    };
    let mut on = tree(&r, &text(true));
    assert_eq!(on.run(5, 0.0), Outcome::Failure);
    assert_eq!(on.calls("/try"), s(&["start", "halted"]));
    assert_eq!(on.calls("/c"), s(&["start"]));
    let mut off = tree(&r, &text(false));
    assert_eq!(off.run(5, 0.0), Outcome::Failure);
    assert!(off.calls("/c").is_empty());
    // Already in its catch: a halt does not start the catch again.
    let mut in_catch = tree(
        &r,
        r#"ReactiveSequence([Check(script: "S|F"), TryCatch(try: Check(script: "F"), catch: Script(name: "c", script: "R"), catch_on_halt: true)])"#,
    );
    assert_eq!(in_catch.run(5, 0.0), Outcome::Failure);
    assert_eq!(in_catch.calls("/c"), s(&["start", "halted"]));
    // A stop of the run never starts it.
    let mut stopped = tree(
        &r,
        r#"TryCatch(try: Script(name: "try", script: "R"), catch: Script(name: "c", script: "S"), catch_on_halt: true)"#,
    );
    assert_eq!(stopped.exec.tick(), Outcome::Running);
    stopped.exec.stop("test");
    assert_eq!(stopped.calls("/try"), s(&["start", "halted"]));
    assert!(stopped.calls("/c").is_empty());
}

/// gtest_preconditions.cpp / gtest_skipping.cpp: `_skipIf`, `_failureIf`, `_successIf` decide before the node
/// starts, without ticking it. Deliberate difference: tuck has no SKIPPED status; a skipped node reports
/// Success (its log says "skipped").
#[test]
fn case_25_preconditions_decide_before_the_node_starts() {
    let r = Registry::with_core();
    let mut t = tree_with(
        &r,
        r#"Sequence([Script(name: "skipped", script: "F", _skip_if: "{done}"), Script(name: "runs", script: "S", _failure_if: "!{done}"), Script(name: "short", script: "F", _success_if: "{done}")])"#,
        r#"blackboard: { "done": true },"#,
    );
    assert_eq!(t.run(5, 0.0), Outcome::Success);
    assert!(t.calls("skipped").iter().all(|l| l.starts_with("skipped")));
    assert_eq!(t.calls("runs"), s(&["start"]));
    assert!(t.calls("short")[0].starts_with("succeeded"));
    let mut fails = tree_with(
        &r,
        r#"Sequence([Script(name: "a", script: "S", _failure_if: "{done}"), Script(name: "b", script: "S")])"#,
        r#"blackboard: { "done": true },"#,
    );
    assert_eq!(fails.run(5, 0.0), Outcome::Failure);
    assert!(fails.starts("t/a") == 0 && fails.calls("t/b").is_empty());
}

/// gtest_preconditions.cpp, WhileCallsOnHalt: `_while` is checked on every tick while the node runs; when
/// false it halts the node.
#[test]
fn case_26_while_precondition_halts_a_running_node() {
    let r = Registry::with_core();
    let mut t = tree_with(
        &r,
        r#"Parallel(children: [Sequence([Script(script: "RS"), SetValue(value: false, output: "{go}")]), Script(name: "x", script: "R", _while: "{go}")])"#,
        r#"blackboard: { "go": true },"#,
    );
    assert_eq!(t.run(5, 0.0), Outcome::Success);
    let calls = t.calls("/x");
    assert_eq!(&calls[..2], &s(&["start", "halted"])[..]);
    assert!(calls[2].starts_with("halted and skipped"), "{calls:?}");
    assert_eq!(t.states("/x"), vec![NodeState::Running, NodeState::Halted]);
}

/// gtest_subtree.cpp, SubTree port remapping with literal values and autoremap.
#[test]
fn case_27_subtree_remaps_literals_and_autoremaps_keys() {
    let r = Registry::with_core();
    let text = r#"(
        main: "t",
        blackboard: { "n": 7 },
        trees: {
            "t": Sequence([
                SubTree(id: "child", remap: { "n": 7 }),
                SubTree(id: "child", autoremap: true),
            ]),
            "child": Compare(a: "{n}", b: 7, op: "=="),
        },
    )"#;
    let mut t = TreeTest::from_text(&r, text).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(t.run(5, 0.0), Outcome::Success);
}
