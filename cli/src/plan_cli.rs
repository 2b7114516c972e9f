//! `tuck plan`: one spreading plan on a scenario whose interferences are already resolved, executed in the
//! simulator — the planners' benchmark (plan time, predicted loss, true score before and after). It runs
//! `trees/plan.ron` with the command's settings set on the parsed tree.

use clap::Args;
use serde_json::json;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use tuck_api::{Backend, BackendOptions, Refers, Value};
use tuck_runtime::plugin_loader::load_plugin;
use tuck_runtime::run::{check_log_dir_unused, run_episode, RunConfig, RunStatus};
use tuck_runtime::runlog::numbers_written;
use tuck_runtime::tree::syntax::{Ast, AstKind, Pos};
use tuck_runtime::tree::Override;

#[derive(Args)]
pub struct PlanArgs {
    /// ga, pso, cem, gradient, random, oracle, or a plugin's.
    #[arg(long, default_value = "ga")]
    planner: String,
    /// Actions per plan (1..=3).
    #[arg(long, default_value_t = 1)]
    steps: u32,
    #[arg(long)]
    scenario: String,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Forward model (the oracle always uses the simulator).
    #[arg(long, default_value = "emd.depth")]
    model: String,
    /// Candidates per round (0: the planner's default).
    #[arg(long, default_value_t = 0)]
    population: u32,
    /// Rounds (0: the planner's default).
    #[arg(long, default_value_t = 0)]
    iterations: u32,
    /// Execute only the first action (greedy re-planning uses this), else the whole plan.
    #[arg(long)]
    first_only: bool,
    /// Load a plugin library first (repeatable): a third party's planner.
    #[arg(long = "plugin", value_name = "PATH")]
    plugins: Vec<PathBuf>,
    /// Run log folder.
    #[arg(long, value_name = "DIR")]
    log: Option<PathBuf>,
    /// The tree to run (the settings above are set on it).
    #[arg(long, default_value = "trees/plan.ron")]
    tree: PathBuf,
    #[arg(long)]
    json: bool,
}

/// The command's settings as overrides on `trees/plan.ron`'s parsed tree.
fn overrides(a: &PlanArgs) -> Vec<Override> {
    let set = |node: &str, param: &str, kind: AstKind| Override {
        node: Some(node.into()),
        param: param.into(),
        value: Ast {
            pos: Pos::default(),
            kind,
        },
    };
    vec![
        set("PlanSpreading", "planner", AstKind::Str(a.planner.clone())),
        set("PlanSpreading", "model", AstKind::Str(a.model.clone())),
        set("PlanSpreading", "steps", AstKind::Int(i64::from(a.steps))),
        set("PlanSpreading", "seed", AstKind::Int(a.seed as i64)),
        set(
            "PlanSpreading",
            "population",
            AstKind::Int(i64::from(a.population)),
        ),
        set(
            "PlanSpreading",
            "iterations",
            AstKind::Int(i64::from(a.iterations)),
        ),
        set("Execute", "first_only", AstKind::Bool(a.first_only)),
    ]
}

pub fn run(args: PlanArgs) -> Result<u8, String> {
    if !(1..=3).contains(&args.steps) {
        return Err(format!("--steps {} must be 1, 2 or 3", args.steps));
    }
    if let Some(dir) = &args.log {
        check_log_dir_unused(dir)?;
    }
    // The planner and the model by name, with the plugins loaded, before the simulator is even made: an
    // unknown name is a mistake in the command, not a plan that failed (PlanSpreading would answer Failure).
    let mut registry = tuck_cli::builtins::registry();
    for plugin in &args.plugins {
        load_plugin(&mut registry, plugin).map_err(|e| e.to_string())?;
    }
    registry.check_reference(Refers::Planner, &args.planner)?;
    registry.check_reference(Refers::ForwardModel, &args.model)?;
    let settings = BTreeMap::from([("interferences".to_string(), "resolved".to_string())]);
    let mut before = tuck_sim::SimBackend::new(&BackendOptions {
        scenario: Some(args.scenario.clone()),
        seed: args.seed,
        settings: settings.clone(),
    })
    .map_err(|e| e.to_string())?;
    let score_before = match before.episode_report().get("score") {
        Some(Value::Float(s)) => *s,
        _ => f64::NAN,
    };
    let mut config = RunConfig::new(&args.tree);
    config.overrides = overrides(&args);
    config.backend = Some("sim".into());
    config.scenario = Some(args.scenario.clone());
    config.seed = args.seed;
    // Already in `registry` (loading them again would register their names twice).
    config.plugins = Vec::new();
    config.log_dir = args.log.clone();
    config.tick_period = std::time::Duration::ZERO;
    config.backend_settings = settings;
    let report = run_episode(&config, registry, &AtomicBool::new(false));
    let summary = report.to_json();
    let log = report.log.clone();
    let last = |key| {
        log.as_deref()
            .and_then(|l| numbers_written(l, key).last().copied())
    };
    let (plan_s, loss) = (last("plan_s"), last("loss"));
    let line = json!({
        "planner": args.planner,
        "steps": args.steps,
        "scenario": args.scenario,
        "seed": args.seed,
        "plan_s": plan_s,
        "predicted_loss": loss,
        "score_before": score_before,
        "score_after": summary["score"],
        "face_covered": summary["face_covered"],
        "actions": summary["actions"],
        "status": summary["status"],
        "error": summary["error"],
        "log": summary["log"],
    });
    if !args.json {
        eprintln!(
            "{} ({} step(s)) on {} seed {}: score {score_before:.1} → {}, plan {:.3} s",
            args.planner,
            args.steps,
            args.scenario,
            args.seed,
            summary["score"],
            plan_s.unwrap_or(f64::NAN)
        );
    }
    println!("{line}");
    Ok(match report.status {
        RunStatus::Success => 0,
        RunStatus::Failure => 1,
        RunStatus::Error => 2,
    })
}
