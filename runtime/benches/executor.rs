//! Executor overhead against bare bonsai-bt, in the same run: `cargo bench -p tuck-runtime --bench executor`.
//! Prints one JSON line per measurement (and a ratio to the baseline).

use bonsai_bt::{Action, Behavior, Event, Sequence, Status as BStatus, UpdateArgs, BT};
use std::path::Path;
use std::time::Instant;
use tuck_runtime::observer::{NodeState, Recorder};
use tuck_runtime::tree;
use tuck_runtime::{ExecOptions, Executor, Outcome, Registry};

const LEAVES: usize = 200;
const ROUNDS: u32 = 2_000;

fn ns_per(elapsed: std::time::Duration, n: u64) -> f64 {
    elapsed.as_nanos() as f64 / n as f64
}

/// Bare bonsai: a sequence of LEAVES always-succeeding actions, ticked ROUNDS times.
fn bonsai_baseline() -> f64 {
    let seq: Behavior<usize> = Sequence((0..LEAVES).map(Action).collect());
    let mut bt = BT::new(seq, ());
    let event: Event = UpdateArgs { dt: 0.0 }.into();
    let mut calls = 0u64;
    let start = Instant::now();
    for _ in 0..ROUNDS {
        bt.reset_bt();
        bt.tick(&event, &mut |args, _| {
            calls += std::hint::black_box(*args.action as u64 + 1).min(1);
            (BStatus::Success, 0.0)
        });
    }
    let elapsed = start.elapsed();
    assert_eq!(calls, LEAVES as u64 * ROUNDS as u64);
    ns_per(elapsed, calls)
}

/// The same shape through tuck: `Repeat(ROUNDS, Sequence([Compare × LEAVES]))`, one repetition per tick;
/// every leaf reads two literal inputs through its context.
fn tuck_executor(registry: &Registry) -> (f64, f64) {
    let leaves = vec!["Compare(a: 1, op: \">=\", b: 0)"; LEAVES].join(", ");
    let text = format!("(main: \"t\", trees: {{ \"t\": Repeat({ROUNDS}, Sequence([{leaves}])) }})");
    let started = Instant::now();
    let raw = tree::parse_header(&text, Path::new("bench.ron")).unwrap();
    let spec = tree::validate(&raw, registry).unwrap();
    let mut exec = Executor::new(&spec, registry, ExecOptions::default()).unwrap();
    let load_us = started.elapsed().as_secs_f64() * 1e6;
    let start = Instant::now();
    while exec.tick() == Outcome::Running {}
    assert_eq!(exec.outcome(), &Outcome::Success);
    assert_eq!(exec.ticks(), ROUNDS as u64);
    (
        ns_per(start.elapsed(), LEAVES as u64 * ROUNDS as u64),
        load_us,
    )
}

/// Halt cost: every other tick a Timeout expires and halts its running Wait; the Repeat starts a fresh one on
/// the tick after.
fn halt_cycle(registry: &Registry) -> f64 {
    let text = r#"(main: "t", trees: { "t": Repeat(1000000000, ForceSuccess(Timeout(0.000000001, Wait(seconds: 1000.0)))) })"#;
    let raw = tree::parse_header(text, Path::new("halt.ron")).unwrap();
    let spec = tree::validate(&raw, registry).unwrap();
    let recorder = Recorder::default();
    let options = ExecOptions {
        observers: vec![Box::new(recorder.clone())],
        ..ExecOptions::default()
    };
    let mut exec = Executor::new(&spec, registry, options).unwrap();
    let ticks = 100_000u64;
    let start = Instant::now();
    for _ in 0..ticks {
        exec.tick();
    }
    let elapsed = start.elapsed();
    let halts = recorder
        .transitions()
        .iter()
        .filter(|(_, _, to)| *to == NodeState::Halted)
        .count() as u64;
    assert_eq!(halts, ticks / 2, "every second tick halts the Wait");
    ns_per(elapsed, ticks)
}

fn main() {
    let registry = Registry::with_core();
    // Warm up both paths once.
    bonsai_baseline();
    tuck_executor(&registry);
    let baseline = bonsai_baseline();
    let (tuck, load_us) = tuck_executor(&registry);
    println!(
        "{{\"bench\": \"leaf_tick\", \"leaves\": {LEAVES}, \"rounds\": {ROUNDS}, \"bonsai_ns\": {baseline:.1}, \"tuck_ns\": {tuck:.1}, \"ratio\": {:.2}}}",
        tuck / baseline
    );
    println!("{{\"bench\": \"load_{LEAVES}_leaf_tree\", \"us\": {load_us:.0}}}");
    println!(
        "{{\"bench\": \"halt_and_restart_tick\", \"ns\": {:.0}}}",
        halt_cycle(&registry)
    );
}
