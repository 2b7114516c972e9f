//! `tuck plan`: one spreading plan on a scenario whose interferences are already resolved, executed in the
//! simulator — the planners' benchmark (plan time, predicted loss, true score before and after).

use clap::Args;
use serde_json::json;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use tuck_api::{Backend, BackendOptions, Refers, Value};
use tuck_runtime::plugin_loader::load_plugin;
use tuck_runtime::run::{check_log_dir_unused, run_episode, RunConfig, RunStatus};
use tuck_runtime::runlog::numbers_written;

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
    #[arg(long)]
    json: bool,
}

/// The spreading step as a tree: observe, perceive, the grid, the plan, execute.
fn tree(a: &PlanArgs) -> String {
    format!(
        r#"(
    main: "plan",
    trees: {{
        "plan": Sequence([
            Observe(rgb: "{{rgb}}", depth: "{{depth}}", camera: "{{camera}}", workspace: "{{workspace}}", truth: "{{truth}}"),
            DetectPose(model: "pose.sim", rgb: "{{rgb}}", truth: "{{truth}}", keypoints: "{{kp}}"),
            RecognizeState(rgb: "{{rgb}}", depth: "{{depth}}", keypoints: "{{kp}}", infant_mask: "{{infant}}", quilt_mask: "{{quilt}}", interferences: "{{interferences}}"),
            QuiltGrid(depth: "{{depth}}", quilt_mask: "{{quilt}}", camera: "{{camera}}", workspace: "{{workspace}}", grid: "{{grid}}"),
            PlanSpreading(
                planner: {planner:?}, model: {model:?}, steps: {steps}, seed: {seed},
                population: {population}, iterations: {iterations},
                grid: "{{grid}}", keypoints: "{{kp}}", depth: "{{depth}}", camera: "{{camera}}",
                workspace: "{{workspace}}", infant_mask: "{{infant}}", quilt_mask: "{{quilt}}",
                plan: "{{plan}}", loss: "{{loss}}", plan_s: "{{plan_s}}", desired: "{{desired}}", predicted: "{{predicted}}",
            ),
            Execute(plan: "{{plan}}", first_only: {first_only}, keypoints: "{{kp}}", depth: "{{depth}}", camera: "{{camera}}", workspace: "{{workspace}}", quilt_mask: "{{quilt}}"),
        ]),
    }},
)
"#,
        planner = a.planner,
        model = a.model,
        steps = a.steps,
        seed = a.seed,
        population = a.population,
        iterations = a.iterations,
        first_only = a.first_only,
    )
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
    let dir = std::env::temp_dir().join(format!("tuck-plan-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let tree_path = dir.join("plan.ron");
    std::fs::write(&tree_path, tree(&args)).map_err(|e| format!("{}: {e}", tree_path.display()))?;
    let mut config = RunConfig::new(&tree_path);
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
