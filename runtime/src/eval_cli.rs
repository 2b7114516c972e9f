//! `tuck eval`: many episodes of one or more strategies (tree × planner) over scenarios and seeds, in
//! parallel; writes `results.csv`, `results.md` (scenario × strategy) and PNG plots (score after each
//! action, like the paper's Fig. 9b; strategies compared).

use crate::overlay::{Canvas, BLUE, CYAN, GREEN, MAGENTA, RED, YELLOW};
use clap::Args;
use serde_json::{json, Value as Json};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use tuck_api::RgbImage;
use tuck_runtime::run::{run_episode, RunConfig};
use tuck_runtime::Registry;

#[derive(Args)]
pub struct EvalArgs {
    /// Tree files (repeatable); default trees/recover.ron.
    #[arg(long = "tree")]
    trees: Vec<PathBuf>,
    /// `all` or a comma-separated list of scenarios.
    #[arg(long, default_value = "all")]
    scenarios: String,
    /// Seeds 0..N per scenario.
    #[arg(long, default_value_t = 3)]
    seeds: u64,
    /// Planners to compare (repeatable): each replaces every `planner: "…"` of the tree.
    #[arg(long = "planner")]
    planners: Vec<String>,
    /// Output folder.
    #[arg(long, default_value = "eval")]
    out: PathBuf,
    /// Episodes at once (default: every core).
    #[arg(long)]
    workers: Option<usize>,
    #[arg(long)]
    json: bool,
}

/// One strategy: a tree file, possibly with its planner replaced.
#[derive(Clone)]
struct Strategy {
    name: String,
    tree: PathBuf,
}

#[derive(Clone)]
struct Episode {
    strategy: String,
    scenario: String,
    seed: u64,
    summary: Json,
}

/// The tree text with every `planner: "…"` set to `planner`.
fn with_planner(text: &str, planner: &str) -> String {
    let mut out = String::new();
    let mut rest = text;
    while let Some(i) = rest.find("planner: \"") {
        out.push_str(&rest[..i]);
        let after = &rest[i + "planner: \"".len()..];
        let Some(end) = after.find('"') else {
            out.push_str(&rest[i..]);
            return out;
        };
        let _ = write!(out, "planner: {planner:?}");
        rest = &after[end + 1..];
    }
    out.push_str(rest);
    out
}

fn strategies(args: &EvalArgs) -> Result<Vec<Strategy>, String> {
    let trees = if args.trees.is_empty() {
        vec![PathBuf::from("trees/recover.ron")]
    } else {
        args.trees.clone()
    };
    let mut out = Vec::new();
    for tree in trees {
        let stem = tree
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_else(|| "tree".into());
        if args.planners.is_empty() {
            out.push(Strategy { name: stem, tree });
            continue;
        }
        let text =
            std::fs::read_to_string(&tree).map_err(|e| format!("{}: {e}", tree.display()))?;
        for p in &args.planners {
            // Written next to the original so relative plugin paths keep working.
            let dir = tree.parent().unwrap_or(Path::new("."));
            let path = dir.join(format!(".eval-{stem}-{p}.ron"));
            std::fs::write(&path, with_planner(&text, p))
                .map_err(|e| format!("{}: {e}", path.display()))?;
            out.push(Strategy {
                name: format!("{stem}/{p}"),
                tree: path,
            });
        }
    }
    Ok(out)
}

/// Every planning time the run log holds (one per `PlanSpreading` call), seconds.
fn plan_times(log: &Json) -> Vec<f64> {
    log.as_str()
        .map(|dir| tuck_runtime::runlog::numbers_written(Path::new(dir), "plan_s"))
        .unwrap_or_default()
}

fn number(j: &Json) -> f64 {
    j.as_f64().unwrap_or(f64::NAN)
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        f64::NAN
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

/// Success as the issue defines it: score 100 with the face uncovered.
fn success(s: &Json) -> bool {
    number(&s["score"]) >= 100.0 && s["face_covered"] == false
}

const COLOURS: [[u8; 3]; 6] = [BLUE, RED, GREEN, MAGENTA, CYAN, YELLOW];

fn blank(width: u32, height: u32) -> Canvas {
    Canvas::from_image(&RgbImage {
        width,
        height,
        data: vec![255; (width * height * 3) as usize],
    })
}

/// Mean score after each action (the score before any is action 0), one line per strategy.
fn plot_score_over_steps(path: &Path, curves: &[(String, Vec<f64>)]) -> Result<(), String> {
    let (w, h, m) = (640.0, 400.0, 40.0);
    let mut c = blank(w as u32, h as u32);
    let black = [0, 0, 0];
    c.line([m, h - m], [w - m, h - m], black);
    c.line([m, m], [m, h - m], black);
    for k in 1..=4 {
        let y = h - m - (h - 2.0 * m) * f64::from(k) / 4.0;
        c.line([m - 5.0, y], [m, y], black);
    }
    let steps = curves
        .iter()
        .map(|(_, v)| v.len())
        .max()
        .unwrap_or(1)
        .max(2);
    let x = |i: usize| m + (w - 2.0 * m) * i as f64 / (steps - 1) as f64;
    let y = |s: f64| h - m - (h - 2.0 * m) * (s / 100.0).clamp(0.0, 1.0);
    for (k, (_, v)) in curves.iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        for i in 1..v.len() {
            c.line([x(i - 1), y(v[i - 1])], [x(i), y(v[i])], colour);
        }
        for (i, &s) in v.iter().enumerate() {
            c.dot([x(i), y(s)], 3.0, colour);
        }
    }
    c.write_png(path)
}

/// One bar per strategy: mean final score.
fn plot_strategies(path: &Path, bars: &[(String, f64)]) -> Result<(), String> {
    let (w, h, m) = (640.0, 400.0, 40.0);
    let mut c = blank(w as u32, h as u32);
    c.line([m, h - m], [w - m, h - m], [0, 0, 0]);
    let n = bars.len().max(1) as f64;
    let slot = (w - 2.0 * m) / n;
    for (k, (_, v)) in bars.iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        let top = h - m - (h - 2.0 * m) * (v / 100.0).clamp(0.0, 1.0);
        let (x0, x1) = (
            m + slot * k as f64 + slot * 0.2,
            m + slot * (k as f64 + 0.8),
        );
        let mut x = x0;
        while x <= x1 {
            c.line([x, h - m], [x, top], colour);
            x += 1.0;
        }
    }
    c.write_png(path)
}

pub fn run(args: EvalArgs) -> Result<(), String> {
    let strategies = strategies(&args)?;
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
    let mut jobs = Vec::new();
    for st in &strategies {
        for sc in &scenarios {
            for seed in 0..args.seeds.max(1) {
                jobs.push((st.clone(), sc.clone(), seed));
            }
        }
    }
    let workers = args
        .workers
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1);
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let results = Mutex::new(Vec::new());
    let total = jobs.len();
    let stop = AtomicBool::new(false);
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some((st, sc, seed)) = jobs.get(i) else {
                    break;
                };
                let mut c = RunConfig::new(&st.tree);
                c.backend = Some("sim".into());
                c.scenario = Some(sc.clone());
                c.seed = *seed;
                c.tick_period = std::time::Duration::ZERO;
                c.log_dir = Some(
                    args.out
                        .join("runs")
                        .join(st.name.replace('/', "-"))
                        .join(format!("{sc}-{seed}")),
                );
                let report = run_episode(&c, Registry::with_builtins(), &stop);
                results.lock().expect("results").push(Episode {
                    strategy: st.name.clone(),
                    scenario: sc.clone(),
                    seed: *seed,
                    summary: report.to_json(),
                });
                let k = done.fetch_add(1, Ordering::Relaxed) + 1;
                let filled = k * 30 / total.max(1);
                eprint!(
                    "\r[{}{}] {k}/{total}",
                    "#".repeat(filled),
                    ".".repeat(30 - filled)
                );
            });
        }
    });
    eprintln!();
    let mut episodes = results.into_inner().expect("results");
    episodes.sort_by(|a, b| {
        (&a.strategy, &a.scenario, a.seed).cmp(&(&b.strategy, &b.scenario, b.seed))
    });
    for st in &strategies {
        if !args.planners.is_empty() {
            let _ = std::fs::remove_file(&st.tree);
        }
    }
    // results.csv
    let mut csv = String::from(
        "strategy,scenario,seed,status,score,face_covered,actions,interferences_initial,interferences_final,wall_s,error\n",
    );
    for e in &episodes {
        let s = &e.summary;
        let list = |j: &Json| {
            j.as_array()
                .map(|a| {
                    a.iter()
                        .filter_map(|v| v.as_str())
                        .collect::<Vec<_>>()
                        .join(" ")
                })
                .unwrap_or_default()
        };
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{:?}",
            e.strategy,
            e.scenario,
            e.seed,
            s["status"].as_str().unwrap_or(""),
            number(&s["score"]),
            s["face_covered"],
            s["actions"],
            list(&s["interferences_initial"]),
            list(&s["interferences_final"]),
            number(&s["wall_s"]),
            s["error"].as_str().unwrap_or("")
        );
    }
    std::fs::create_dir_all(&args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
    let write = |name: &str, text: &str| {
        let p = args.out.join(name);
        std::fs::write(&p, text).map_err(|e| format!("{}: {e}", p.display()))
    };
    write("results.csv", &csv)?;
    // results.md: scenario × strategy.
    let mut md = String::from(
        "| scenario | strategy | episodes | success | mean score | mean actions | plan s | face violations |\n|---|---|---|---|---|---|---|---|\n",
    );
    for sc in &scenarios {
        for st in &strategies {
            let rows: Vec<&Episode> = episodes
                .iter()
                .filter(|e| &e.scenario == sc && e.strategy == st.name)
                .collect();
            let n = rows.len();
            let ok = rows.iter().filter(|e| success(&e.summary)).count();
            let _ = writeln!(
                md,
                "| {sc} | {} | {n} | {ok}/{n} | {:.1} | {:.1} | {:.3} | {} |",
                st.name,
                mean(
                    &rows
                        .iter()
                        .map(|e| number(&e.summary["score"]))
                        .collect::<Vec<_>>()
                ),
                mean(
                    &rows
                        .iter()
                        .map(|e| number(&e.summary["actions"]))
                        .collect::<Vec<_>>()
                ),
                mean(
                    &rows
                        .iter()
                        .flat_map(|e| plan_times(&e.summary["log"]))
                        .collect::<Vec<_>>()
                ),
                rows.iter()
                    .filter(|e| e.summary["face_covered"] == true)
                    .count()
            );
        }
    }
    md.push_str("\nPlots: `score_over_steps.png` (mean score after each action), `strategies.png` (mean final score); colours in order: blue, red, green, magenta, cyan, yellow = ");
    md.push_str(
        &strategies
            .iter()
            .map(|s| s.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
    );
    md.push('\n');
    write("results.md", &md)?;
    // Plots.
    let mut curves = Vec::new();
    let mut bars = Vec::new();
    for st in &strategies {
        let rows: Vec<&Episode> = episodes.iter().filter(|e| e.strategy == st.name).collect();
        let histories: Vec<Vec<f64>> = rows
            .iter()
            .map(|e| {
                e.summary["score_history"]
                    .as_array()
                    .map(|a| a.iter().map(number).collect())
                    .unwrap_or_default()
            })
            .collect();
        let len = histories.iter().map(Vec::len).max().unwrap_or(0);
        // An episode that stopped early keeps its last score for the later steps.
        let curve: Vec<f64> = (0..len)
            .map(|i| {
                mean(
                    &histories
                        .iter()
                        .filter(|h| !h.is_empty())
                        .map(|h| h[i.min(h.len() - 1)])
                        .collect::<Vec<_>>(),
                )
            })
            .collect();
        curves.push((st.name.clone(), curve));
        bars.push((
            st.name.clone(),
            mean(
                &rows
                    .iter()
                    .map(|e| number(&e.summary["score"]))
                    .collect::<Vec<_>>(),
            ),
        ));
    }
    plot_score_over_steps(&args.out.join("score_over_steps.png"), &curves)?;
    plot_strategies(&args.out.join("strategies.png"), &bars)?;
    let n = episodes.len();
    let summary = json!({
        "episodes": n,
        "success_rate": episodes.iter().filter(|e| success(&e.summary)).count() as f64 / n.max(1) as f64,
        "mean_score": mean(&episodes.iter().map(|e| number(&e.summary["score"])).collect::<Vec<_>>()),
        "face_violations": episodes.iter().filter(|e| e.summary["face_covered"] == true).count(),
        "mean_actions": mean(&episodes.iter().map(|e| number(&e.summary["actions"])).collect::<Vec<_>>()),
        "mean_plan_s": mean(&episodes.iter().flat_map(|e| plan_times(&e.summary["log"])).collect::<Vec<_>>()),
        "strategies": strategies.iter().map(|s| s.name.clone()).collect::<Vec<_>>(),
        "out": args.out,
    });
    if !args.json {
        eprint!("{md}");
    }
    println!("{summary}");
    Ok(())
}
