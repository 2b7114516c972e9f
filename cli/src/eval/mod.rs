//! `tuck eval`: many episodes of one or more strategies (tree × planner) over scenarios and seeds, in
//! parallel, or a shard of them (`--shard I/N`); writes `results.csv`, `results.md` (scenario ×
//! strategy), PNG plots ([`plots`]) and the episodes themselves ([`shard`]), from which `tuck eval merge`
//! writes the same results for shards run apart ([`report`]).

mod figures;
mod plots;
mod report;
pub mod shard;

use clap::{Args, Subcommand};
use serde_json::Value as Json;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use tuck_runtime::run::{run_episode, RunConfig};
use tuck_runtime::tree::Override;

#[derive(Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct EvalArgs {
    #[command(subcommand)]
    pub command: Option<EvalCommand>,
    /// Tree files (repeatable); default trees/recover.ron.
    #[arg(long = "tree")]
    trees: Vec<PathBuf>,
    /// `all` or a comma-separated list of scenarios.
    #[arg(long, default_value = "all")]
    scenarios: String,
    /// Seeds per scenario: FIRST..FIRST+N.
    #[arg(long, default_value_t = 3)]
    seeds: u64,
    /// The first seed (held-out seeds for settings tuned on 0..N).
    #[arg(long, default_value_t = 0)]
    first_seed: u64,
    /// Planners to compare (repeatable): each sets the planner of every node that names one, on the parsed
    /// tree (the file is not touched).
    #[arg(long = "planner")]
    planners: Vec<String>,
    /// A node parameter set on every strategy's parsed tree, Node.param=value or param=value (repeatable;
    /// the value as the tree writes it, e.g. `--set PlanSpreading.stop_at=90.0`).
    #[arg(long = "set", value_name = "NODE.PARAM=VALUE")]
    sets: Vec<String>,
    /// Output folder.
    #[arg(long, default_value = "eval")]
    out: PathBuf,
    /// Episodes at once (default: every core).
    #[arg(long)]
    workers: Option<usize>,
    /// Run only shard I of N (0 ≤ I < N: every N-th episode from the I-th), for a batch scheduler's array
    /// job; `tuck eval merge` combines the shards' folders.
    #[arg(long, value_name = "I/N")]
    shard: Option<shard::Shard>,
    /// A simulator setting for every episode, KEY=VALUE (repeatable; e.g. quilt=over_face).
    #[arg(long = "backend-setting", value_name = "KEY=VALUE")]
    backend_settings: Vec<String>,
    #[arg(long)]
    json: bool,
}

/// One strategy: a tree file, possibly with its planner replaced (on the parsed tree; the file is not
/// touched).
#[derive(Clone, Debug, PartialEq)]
struct Strategy {
    name: String,
    tree: PathBuf,
    overrides: Vec<Override>,
    /// Its episodes' log folders go under `runs/<folder>/`.
    folder: String,
    /// Paths of its tree's nodes that read the simulator's ground truth (found when the tree is checked).
    ground_truth: Vec<String>,
}

impl Strategy {
    /// Its name in results.md: marked † when it read ground truth (a robot has none of it).
    fn label(&self) -> String {
        if self.ground_truth.is_empty() {
            self.name.clone()
        } else {
            format!("{} †", self.name)
        }
    }
}

#[derive(Args)]
pub struct MergeArgs {
    /// The shards' output folders (each holds `episodes.jsonl` and `eval.json`).
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Output folder for the merged results.
    #[arg(long, default_value = "eval")]
    out: PathBuf,
    #[arg(long)]
    json: bool,
}

#[derive(Subcommand)]
pub enum EvalCommand {
    /// Combine the folders of `tuck eval --shard I/N` runs into one results.csv, results.md and plots, the
    /// same as one run of all the episodes would write.
    Merge(MergeArgs),
}

#[derive(Clone, Debug, PartialEq)]
struct Episode {
    strategy: String,
    scenario: String,
    seed: u64,
    summary: Json,
    /// Every planning time its run log holds (one per `PlanSpreading` call), seconds.
    plan_s: Vec<f64>,
}

impl Episode {
    fn errored(&self) -> bool {
        self.summary["status"] == "error"
    }
}

/// One label per tree: its file stem, unless another tree given shares it (a copy of a tree in another
/// folder, whose main tree has the same name too) — then the path as given, and `#2`, `#3`, … after a path
/// given twice. Without this, two files' episodes would merge into one strategy.
fn tree_labels(trees: &[PathBuf]) -> Vec<String> {
    let stem = |t: &PathBuf| {
        t.file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_else(|| "tree".into())
    };
    let stems: Vec<String> = trees.iter().map(stem).collect();
    let mut labels: Vec<String> = trees
        .iter()
        .zip(&stems)
        .map(|(t, s)| {
            if stems.iter().filter(|o| *o == s).count() > 1 {
                t.display().to_string()
            } else {
                s.clone()
            }
        })
        .collect();
    unique(&mut labels);
    labels
}

/// Appends `#2`, `#3`, … to the second and later of equal strings.
fn unique(names: &mut [String]) {
    for i in 1..names.len() {
        let mut n = 2;
        let base = names[i].clone();
        while names[..i].contains(&names[i]) {
            names[i] = format!("{base}#{n}");
            n += 1;
        }
    }
}

/// A strategy's name as a folder name: letters, digits, `_`, `.` and `-`; anything else becomes `-`.
fn folder_name(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "_.-".contains(c) {
                c
            } else {
                '-'
            }
        })
        .collect::<String>()
        .trim_start_matches(['-', '.'])
        .to_string()
}

fn strategies(args: &EvalArgs) -> Result<Vec<Strategy>, String> {
    let trees = if args.trees.is_empty() {
        vec![PathBuf::from("trees/recover.ron")]
    } else {
        args.trees.clone()
    };
    let labels = tree_labels(&trees);
    let sets = args
        .sets
        .iter()
        .map(|s| Override::parse(s).map_err(|e| format!("--set {e}")))
        .collect::<Result<Vec<_>, _>>()?;
    let mut out = Vec::new();
    for (tree, label) in trees.into_iter().zip(labels) {
        if args.planners.is_empty() {
            out.push(Strategy {
                name: label,
                tree,
                overrides: sets.clone(),
                folder: String::new(),
                ground_truth: Vec::new(),
            });
            continue;
        }
        for p in &args.planners {
            out.push(Strategy {
                name: format!("{label}/{p}"),
                tree: tree.clone(),
                overrides: [sets.clone(), vec![Override::planner(p)]].concat(),
                folder: String::new(),
                ground_truth: Vec::new(),
            });
        }
    }
    let mut folders: Vec<String> = out.iter().map(|s| folder_name(&s.name)).collect();
    unique(&mut folders);
    for (s, f) in out.iter_mut().zip(folders) {
        s.folder = f;
    }
    Ok(out)
}

/// Everything that would make an episode meaningless, checked before any runs: the seeds, the scenarios,
/// the planners (against the registry) and every strategy's tree (it must load).
fn check(args: &EvalArgs, scenarios: &[String], strategies: &mut [Strategy]) -> Result<(), String> {
    if args.seeds == 0 {
        return Err("--seeds 0 runs nothing; give 1 or more".into());
    }
    if args.first_seed.checked_add(args.seeds).is_none() {
        return Err(format!(
            "--first-seed {} + --seeds {} overflows",
            args.first_seed, args.seeds
        ));
    }
    for sc in scenarios {
        tuck_sim::scenario::load(sc).map_err(|e| format!("--scenarios: {e}"))?;
    }
    let registry = tuck_cli::builtins::registry();
    for p in &args.planners {
        registry.check_reference(tuck_api::Refers::Planner, p)?;
    }
    for st in strategies {
        let mut registry = tuck_cli::builtins::registry();
        let tree = tuck_runtime::tree::load_with(&st.tree, &mut registry, &st.overrides)
            .map_err(|e| format!("strategy {}: {e}", st.name))?;
        st.ground_truth = tuck_runtime::tree::ground_truth_nodes(&tree, &registry);
    }
    Ok(())
}

/// Every planning time the run log holds (one per `PlanSpreading` call), seconds.
fn plan_times(log: &Json) -> Vec<f64> {
    log.as_str()
        .map(|dir| tuck_runtime::runlog::numbers_written(Path::new(dir), "plan_s"))
        .unwrap_or_default()
}

/// Runs the evaluation; the exit code is 0, or 2 when any episode ended in error (the results are written
/// all the same, the errors counted in them). Bad arguments are an `Err` before any episode runs.
pub fn run(args: EvalArgs) -> Result<u8, String> {
    if let Some(EvalCommand::Merge(m)) = args.command {
        return shard::merge(&m.dirs, &m.out, m.json);
    }
    let mut strategies = strategies(&args)?;
    let scenarios: Vec<String> = if args.scenarios == "all" {
        tuck_sim::scenario::names()
            .into_iter()
            .map(String::from)
            .collect()
    } else {
        args.scenarios
            .split(',')
            .map(|s| s.trim().to_string())
            .collect()
    };
    check(&args, &scenarios, &mut strategies)?;
    // Every episode in one fixed order; a shard takes every N-th, so shards balance the slow scenarios.
    let mut jobs = Vec::new();
    for st in &strategies {
        for sc in &scenarios {
            for seed in args.first_seed..args.first_seed + args.seeds {
                jobs.push((st.clone(), sc.clone(), seed));
            }
        }
    }
    let jobs: Vec<_> = jobs
        .into_iter()
        .enumerate()
        .filter(|(i, _)| args.shard.is_none_or(|s| s.takes(*i)))
        .map(|(_, job)| job)
        .collect();
    let mut settings = std::collections::BTreeMap::new();
    tuck_runtime::run::add_backend_settings(&mut settings, &args.backend_settings)?;
    let workers = args
        .workers
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1);
    let next = AtomicUsize::new(0);
    let results = Mutex::new(Vec::new());
    let stop = AtomicBool::new(false);
    let bar = crate::diagnostics::progress(jobs.len() as u64, "episodes");
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some((st, sc, seed)) = jobs.get(i) else {
                    break;
                };
                let mut c = RunConfig::new(&st.tree);
                c.overrides = st.overrides.clone();
                c.backend = Some("sim".into());
                c.scenario = Some(sc.clone());
                c.seed = *seed;
                c.backend_settings = settings.clone();
                c.tick_period = std::time::Duration::ZERO;
                let log = args
                    .out
                    .join("runs")
                    .join(&st.folder)
                    .join(format!("{}-{seed}", folder_name(sc)));
                // This evaluation's own folder from an earlier one: a run log is never appended to, and
                // the plan times are read back from it.
                let _ = std::fs::remove_dir_all(&log);
                c.log_dir = Some(log);
                // Every line the episode logs says which it is (episodes run side by side).
                let report =
                    tracing::info_span!("episode", strategy = %st.name, scenario = %sc, seed)
                        .in_scope(|| run_episode(&c, tuck_cli::builtins::registry(), &stop));
                let summary = report.to_json();
                results.lock().expect("results").push(Episode {
                    strategy: st.name.clone(),
                    scenario: sc.clone(),
                    seed: *seed,
                    plan_s: plan_times(&summary["log"]),
                    summary,
                });
                bar.inc(1);
            });
        }
    });
    crate::diagnostics::finish(&bar);
    let mut episodes = results.into_inner().expect("results");
    episodes.sort_by(|a, b| {
        (&a.strategy, &a.scenario, a.seed).cmp(&(&b.strategy, &b.scenario, b.seed))
    });
    let episodes_file = shard::save(&args.out, &strategies, &scenarios, &episodes, args.shard)?;
    let code = report::write(&args.out, &scenarios, &strategies, &episodes, args.json)?;
    tracing::info!("episodes: {}", episodes_file.display());
    Ok(code)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trees_are_labelled_by_stem_unless_stems_clash_then_by_path() {
        let labels = tree_labels(&[
            PathBuf::from("trees/recover.ron"),
            PathBuf::from("trees/resolve_high_lift.ron"),
            PathBuf::from("mine/resolve_high_lift.ron"),
            PathBuf::from("mine/resolve_high_lift.ron"),
        ]);
        assert_eq!(
            labels,
            [
                "recover",
                "trees/resolve_high_lift.ron",
                "mine/resolve_high_lift.ron",
                "mine/resolve_high_lift.ron#2"
            ]
        );
        assert_eq!(folder_name("/tmp/a b/x.ron/ga"), "tmp-a-b-x.ron-ga");
    }
}
