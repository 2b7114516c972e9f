//! `tuck eval`: many episodes of one or more strategies (tree × planner) over scenarios and seeds, in
//! parallel; writes `results.csv`, `results.md` (scenario × strategy) and PNG plots (score after each
//! action, like the paper's Fig. 9b; strategies compared).

use crate::eval_figures::{job, mean, number, resolution, success, wilson95};
use crate::overlay::{text_size, Canvas, BLACK, BLUE, CYAN, GREEN, MAGENTA, RED, YELLOW};
use clap::Args;
use serde_json::{json, Value as Json};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use tuck_api::RgbImage;
use tuck_runtime::run::{run_episode, RunConfig};
use tuck_runtime::tree::Override;

#[derive(Args)]
pub struct EvalArgs {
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
    /// A simulator setting for every episode, KEY=VALUE (repeatable; e.g. quilt=over_face).
    #[arg(long = "backend-setting", value_name = "KEY=VALUE")]
    backend_settings: Vec<String>,
    #[arg(long)]
    json: bool,
}

/// One strategy: a tree file, possibly with its planner replaced (on the parsed tree; the file is not
/// touched).
#[derive(Clone)]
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

#[derive(Clone)]
struct Episode {
    strategy: String,
    scenario: String,
    seed: u64,
    summary: Json,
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

/// The footnote to †: which strategies read the simulator's ground truth, and through which nodes.
fn ground_truth_note(strategies: &[Strategy]) -> String {
    let marked: Vec<&Strategy> = strategies
        .iter()
        .filter(|s| !s.ground_truth.is_empty())
        .collect();
    if marked.is_empty() {
        return String::new();
    }
    let mut note = String::from(
        "\n† reads the simulator's ground truth, which no robot has (its figures are not a robot's):\n\n",
    );
    for st in marked {
        let _ = writeln!(note, "- {}: {}", st.name, st.ground_truth.join(", "));
    }
    note
}

/// Every planning time the run log holds (one per `PlanSpreading` call), seconds.
fn plan_times(log: &Json) -> Vec<f64> {
    log.as_str()
        .map(|dir| tuck_runtime::runlog::numbers_written(Path::new(dir), "plan_s"))
        .unwrap_or_default()
}

const COLOURS: [[u8; 3]; 6] = [BLUE, RED, GREEN, MAGENTA, CYAN, YELLOW];

fn blank(width: u32, height: u32) -> Canvas {
    Canvas::from_image(&RgbImage {
        width,
        height,
        data: vec![255; (width * height * 3) as usize],
    })
}

/// Text scale of the plots: the 5×7 font doubled, legible at the PNG's own size.
const TEXT: u32 = 2;
const GRID: [u8; 3] = [225, 225, 225];
/// The plot area: left, top, width, height; the space around it holds the labels and the legend.
const LEFT: f64 = 64.0;
const TOP: f64 = 76.0;
const PLOT_W: f64 = 560.0;
const PLOT_H: f64 = 320.0;
const BOTTOM: f64 = 64.0;

/// A drawn plot and where its text and legend went (so tests can look there).
struct Plot {
    canvas: Canvas,
    /// The legend box: x0, y0, x1, y1 (exclusive).
    // Only the tests look at where the legend went.
    #[cfg_attr(not(test), allow(dead_code))]
    legend: [i64; 4],
    /// Every text box drawn, same form.
    labels: Vec<[i64; 4]>,
}

/// Text with its top-left corner at `pos`, remembered in `boxes`.
fn label(c: &mut Canvas, boxes: &mut Vec<[i64; 4]>, pos: [f64; 2], s: &str, scale: u32) {
    let (w, h) = text_size(s, scale);
    let (x, y) = (pos[0].round() as i64, pos[1].round() as i64);
    c.text([x as f64, y as f64], s, BLACK, scale);
    boxes.push([x, y, x + i64::from(w), y + i64::from(h)]);
}

/// Text centred horizontally on `cx`, its top at `top`.
fn label_centred(
    c: &mut Canvas,
    boxes: &mut Vec<[i64; 4]>,
    cx: f64,
    top: f64,
    s: &str,
    scale: u32,
) {
    let w = f64::from(text_size(s, scale).0);
    label(c, boxes, [(cx - w / 2.0).round(), top], s, scale);
}

/// The legend's size for these names: a swatch and the name on each row.
fn legend_size(names: &[&str]) -> (f64, f64) {
    let name_w = names
        .iter()
        .map(|n| text_size(n, TEXT).0)
        .max()
        .unwrap_or(0);
    (
        8.0 + 14.0 + 8.0 + f64::from(name_w) + 8.0,
        8.0 + 22.0 * names.len() as f64,
    )
}

/// A boxed legend with its top-left corner at (x, y): one colour swatch and name per strategy.
fn legend(c: &mut Canvas, x: f64, y: f64, names: &[&str]) -> [i64; 4] {
    let (w, h) = legend_size(names);
    let (x, y) = (x as i64, y as i64);
    let r = [x, y, x + w as i64, y + h as i64];
    c.frame(r[0], r[1], r[2], r[3], BLACK);
    for (k, name) in names.iter().enumerate() {
        let row = y + 8 + 22 * k as i64;
        c.rect(
            x + 8,
            row,
            x + 22,
            row + 14,
            COLOURS[k % COLOURS.len()],
            1.0,
        );
        c.text([(x + 30) as f64, row as f64], name, BLACK, TEXT);
    }
    r
}

/// A white canvas with room for the plot area and, right of it, a legend for `names`; the title on
/// top, the score axis with 0/25/50/75/100 ticks and grid lines, and the legend.
fn axes(title: &str, names: &[&str]) -> Plot {
    let (lw, lh) = legend_size(names);
    let legend_x = LEFT + PLOT_W + 24.0;
    let w = (legend_x + lw + 12.0).ceil();
    let h = (TOP + PLOT_H + BOTTOM).max(TOP + lh + 12.0).ceil();
    let mut c = blank(w as u32, h as u32);
    let mut labels = Vec::new();
    label_centred(&mut c, &mut labels, LEFT + PLOT_W / 2.0, 12.0, title, TEXT);
    // Horizontal, above the axis: the font has no rotated glyphs.
    label(&mut c, &mut labels, [LEFT - 20.0, 34.0], "score", TEXT);
    let bottom = TOP + PLOT_H;
    for k in 0..=4 {
        let y = bottom - PLOT_H * f64::from(k) / 4.0;
        if k > 0 {
            c.line([LEFT + 1.0, y], [LEFT + PLOT_W, y], GRID);
        }
        c.line([LEFT - 6.0, y], [LEFT, y], BLACK);
        let s = (25 * k).to_string();
        let (tw, th) = text_size(&s, TEXT);
        label(
            &mut c,
            &mut labels,
            [LEFT - 10.0 - f64::from(tw), y - f64::from(th / 2)],
            &s,
            TEXT,
        );
    }
    c.line([LEFT, bottom], [LEFT + PLOT_W, bottom], BLACK);
    c.line([LEFT, TOP], [LEFT, bottom], BLACK);
    let legend = legend(&mut c, legend_x, TOP, names);
    Plot {
        canvas: c,
        legend,
        labels,
    }
}

fn y_of(s: f64) -> f64 {
    TOP + PLOT_H - PLOT_H * (s / 100.0).clamp(0.0, 1.0)
}

/// Mean score after each action (the score before any is action 0), one line per strategy.
fn draw_score_over_steps(curves: &[(String, Vec<f64>)]) -> Plot {
    let names: Vec<&str> = curves.iter().map(|(n, _)| n.as_str()).collect();
    let mut p = axes("Mean score after each action", &names);
    let c = &mut p.canvas;
    let steps = curves
        .iter()
        .map(|(_, v)| v.len())
        .max()
        .unwrap_or(1)
        .max(2);
    let x = |i: usize| LEFT + PLOT_W * i as f64 / (steps - 1) as f64;
    let bottom = TOP + PLOT_H;
    // Label every action while the numbers fit side by side, else every 2nd, 5th, 10th, ...
    let widest = f64::from(text_size(&(steps - 1).to_string(), TEXT).0);
    let spacing = PLOT_W / (steps - 1) as f64;
    let stride = [1usize, 2, 5]
        .iter()
        .cycle()
        .scan(1usize, |ten, &k| {
            let s = k * *ten;
            if k == 5 {
                *ten *= 10;
            }
            Some(s)
        })
        .find(|&s| spacing * s as f64 >= widest + 12.0)
        .unwrap_or(steps);
    for i in (0..steps).step_by(stride) {
        c.line([x(i), bottom], [x(i), bottom + 6.0], BLACK);
        label_centred(c, &mut p.labels, x(i), bottom + 10.0, &i.to_string(), TEXT);
    }
    label_centred(
        c,
        &mut p.labels,
        LEFT + PLOT_W / 2.0,
        bottom + 34.0,
        "action",
        TEXT,
    );
    for (k, (_, v)) in curves.iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        for i in 1..v.len() {
            c.line([x(i - 1), y_of(v[i - 1])], [x(i), y_of(v[i])], colour);
        }
        for (i, &s) in v.iter().enumerate() {
            c.dot([x(i), y_of(s)], 3.0, colour);
        }
    }
    p
}

/// `s` at the largest scale up to `TEXT` whose width fits `room`; if even the smallest does not, its
/// end after ".." (strategy names share their tree's prefix and differ in the planner at the end).
fn fitted(s: &str, room: f64) -> (String, u32) {
    for scale in (1..=TEXT).rev() {
        if f64::from(text_size(s, scale).0) <= room {
            return (s.to_string(), scale);
        }
    }
    let chars: Vec<char> = s.chars().collect();
    for n in (0..chars.len()).rev() {
        let cut = format!("..{}", chars[chars.len() - n..].iter().collect::<String>());
        if f64::from(text_size(&cut, 1).0) <= room || n == 0 {
            return (cut, 1);
        }
    }
    (String::new(), 1)
}

/// One bar per strategy: mean final score, its value above it and its name under it.
fn draw_strategies(bars: &[(String, f64)]) -> Plot {
    let names: Vec<&str> = bars.iter().map(|(n, _)| n.as_str()).collect();
    let mut p = axes("Mean final score per strategy", &names);
    let c = &mut p.canvas;
    let bottom = TOP + PLOT_H;
    let n = bars.len().max(1) as f64;
    let slot = PLOT_W / n;
    for (k, (name, v)) in bars.iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        let top = y_of(*v);
        let (x0, x1) = (
            LEFT + slot * (k as f64 + 0.2),
            LEFT + slot * (k as f64 + 0.8),
        );
        if v.is_finite() {
            c.rect(
                x0.round() as i64,
                top.round() as i64,
                x1.round() as i64 + 1,
                bottom as i64,
                colour,
                1.0,
            );
        }
        let centre = LEFT + slot * (k as f64 + 0.5);
        let value = if v.is_finite() {
            format!("{v:.1}")
        } else {
            "n/a".into()
        };
        let (value, scale) = fitted(&value, slot - 4.0);
        let th = f64::from(text_size(&value, scale).1);
        let above = if v.is_finite() { top } else { bottom };
        label_centred(c, &mut p.labels, centre, above - 6.0 - th, &value, scale);
        let (name, scale) = fitted(name, slot - 4.0);
        label_centred(c, &mut p.labels, centre, bottom + 10.0, &name, scale);
    }
    p
}

fn plot_score_over_steps(path: &Path, curves: &[(String, Vec<f64>)]) -> Result<(), String> {
    draw_score_over_steps(curves).canvas.write_png(path)
}

fn plot_strategies(path: &Path, bars: &[(String, f64)]) -> Result<(), String> {
    draw_strategies(bars).canvas.write_png(path)
}

/// Runs the evaluation; the exit code is 0, or 2 when any episode ended in error (the results are written
/// all the same, the errors counted in them). Bad arguments are an `Err` before any episode runs.
pub fn run(args: EvalArgs) -> Result<u8, String> {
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
    let mut jobs = Vec::new();
    for st in &strategies {
        for sc in &scenarios {
            for seed in args.first_seed..args.first_seed + args.seeds {
                jobs.push((st.clone(), sc.clone(), seed));
            }
        }
    }
    let mut settings = std::collections::BTreeMap::new();
    tuck_runtime::run::add_backend_settings(&mut settings, &args.backend_settings)?;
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
                let report = run_episode(&c, tuck_cli::builtins::registry(), &stop);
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
    // results.csv
    let mut csv = String::from(
        "strategy,scenario,seed,status,safe_cover,safe_cover_failed,score,face_covered,face_covered_any_step,actions,resolution_actions,spreading_actions,interferences_initial,interferences_final,wall_s,error\n",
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
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{:?}",
            e.strategy,
            e.scenario,
            e.seed,
            s["status"].as_str().unwrap_or(""),
            s["safe_cover"],
            list(&s["safe_cover_failed"]),
            number(&s["score"]),
            s["face_covered"],
            s["face_covered_any_step"],
            s["actions"],
            s["resolution_actions"],
            s["spreading_actions"],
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
        "Success means **safe cover** (the simulator's judgement: the quilt's top edge between the armpit and shoulder lines, nothing within 5 cm of the nose or mouth, the body below the armpits ≥ 90% covered, no limb on the quilt, the face covered at no observation; README, \"The job\"). The paper's score is beside it. Self-judged agreement: how often the robot's own verdict (the run's success or failure) matches it.\n\n| scenario | strategy | episodes | errors | safe cover | 95% interval | self-judged agreement | mean score | face covered at any step | resolution actions per limb | spreading actions | plan s |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for sc in &scenarios {
        for st in &strategies {
            let rows: Vec<&Episode> = episodes
                .iter()
                .filter(|e| &e.scenario == sc && e.strategy == st.name)
                .collect();
            let n = rows.len();
            let j = job(rows.iter().map(|e| &e.summary));
            let r = resolution(rows.iter().map(|e| &e.summary));
            let (lo, hi) = wilson95(j.safe, n);
            let errors = rows.iter().filter(|e| e.errored()).count();
            let _ = writeln!(
                md,
                "| {sc} | {} | {n} | {errors} | {}/{n} | {:.0}–{:.0}% | {} | {:.1} | {} | {} | {:.2} | {:.3} |",
                st.label(),
                j.safe,
                100.0 * lo,
                100.0 * hi,
                j.agreement()
                    .map_or("—".to_string(), |a| format!("{:.0}%", 100.0 * a)),
                mean(
                    &rows
                        .iter()
                        .map(|e| number(&e.summary["score"]))
                        .collect::<Vec<_>>()
                ),
                j.face_covered_any_step,
                if r.limbs == 0 {
                    "—".to_string()
                } else {
                    format!("{:.2}", r.resolution_per_limb())
                },
                mean(&j.spreading_actions),
                mean(
                    &rows
                        .iter()
                        .flat_map(|e| plan_times(&e.summary["log"]))
                        .collect::<Vec<_>>()
                ),
            );
        }
    }
    // Interference resolution by ground truth (episodes that started with a limb on the quilt).
    md.push_str("\n| scenario | strategy | episodes with interference | freed | freed 95% interval | actions per limb |\n|---|---|---|---|---|---|\n");
    for sc in scenarios.iter().map(Some).chain([None]) {
        for st in &strategies {
            let r = resolution(
                episodes
                    .iter()
                    .filter(|e| e.strategy == st.name && sc.is_none_or(|sc| &e.scenario == sc))
                    .map(|e| &e.summary),
            );
            if r.episodes == 0 {
                continue;
            }
            let (lo, hi) = wilson95(r.freed, r.episodes);
            let _ = writeln!(
                md,
                "| {} | {} | {} | {}/{} | {:.0}–{:.0}% | {:.2} |",
                sc.map_or("**all**", |s| s.as_str()),
                st.label(),
                r.episodes,
                r.freed,
                r.episodes,
                100.0 * lo,
                100.0 * hi,
                r.per_limb()
            );
        }
    }
    let errored: Vec<&Episode> = episodes.iter().filter(|e| e.errored()).collect();
    if !errored.is_empty() {
        let _ = writeln!(
            md,
            "\n**{} of {} episodes ended in error** (their scores are not results):\n\n| strategy | scenario | seed | error |\n|---|---|---|---|",
            errored.len(),
            episodes.len()
        );
        for e in &errored {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} |",
                e.strategy,
                e.scenario,
                e.seed,
                e.summary["error"]
                    .as_str()
                    .unwrap_or("")
                    .replace('|', "\\|")
                    .replace('\n', " ")
            );
        }
    }
    md.push_str(&ground_truth_note(&strategies));
    md.push_str("\nPlots: `score_over_steps.png` (mean score after each action), `strategies.png` (mean final score); legend in the plot.\n");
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
    let successes = episodes.iter().filter(|e| success(&e.summary)).count();
    let r = resolution(episodes.iter().map(|e| &e.summary));
    let j = job(episodes.iter().map(|e| &e.summary));
    let (success_lo, success_hi) = wilson95(successes, n);
    let (freed_lo, freed_hi) = wilson95(r.freed, r.episodes);
    let summary = json!({
        "episodes": n,
        "success_rate": successes as f64 / n.max(1) as f64,
        "success_ci95": [success_lo, success_hi],
        "safe_cover_rate": j.rate(),
        "safe_cover_ci95": [success_lo, success_hi],
        "self_judged_agreement": j.agreement(),
        "face_covered_any_step": j.face_covered_any_step,
        "resolution_actions_per_limb": r.resolution_per_limb(),
        "spreading_actions_mean": mean(&j.spreading_actions),
        "interference_episodes": r.episodes,
        "freed_rate": r.freed as f64 / r.episodes.max(1) as f64,
        "freed_ci95": [freed_lo, freed_hi],
        "actions_per_limb": r.per_limb(),
        "mean_score": mean(&episodes.iter().map(|e| number(&e.summary["score"])).collect::<Vec<_>>()),
        "face_violations": episodes.iter().filter(|e| e.summary["face_covered"] == true).count(),
        "mean_actions": mean(&episodes.iter().map(|e| number(&e.summary["actions"])).collect::<Vec<_>>()),
        "mean_plan_s": mean(&episodes.iter().flat_map(|e| plan_times(&e.summary["log"])).collect::<Vec<_>>()),
        "errors": errored.len(),
        "error_episodes": errored.iter().map(|e| json!({
            "strategy": e.strategy, "scenario": e.scenario, "seed": e.seed, "error": e.summary["error"],
        })).collect::<Vec<_>>(),
        "strategies": strategies.iter().map(|s| s.name.clone()).collect::<Vec<_>>(),
        "out": args.out,
    });
    if !args.json {
        eprint!("{md}");
    }
    println!("{summary}");
    if errored.is_empty() {
        Ok(0)
    } else {
        eprintln!(
            "error: {} of {n} episodes ended in error; results.md lists them (first: {} {} seed {}: {})",
            errored.len(),
            errored[0].strategy,
            errored[0].scenario,
            errored[0].seed,
            errored[0].summary["error"].as_str().unwrap_or("")
        );
        Ok(2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pixel(c: &Canvas, x: i64, y: i64) -> [u8; 3] {
        let i = ((y * i64::from(c.width) + x) * 3) as usize;
        [c.data[i], c.data[i + 1], c.data[i + 2]]
    }

    /// Pixels of `colour` inside `r`.
    fn count(c: &Canvas, r: [i64; 4], colour: [u8; 3]) -> usize {
        (r[1]..r[3])
            .flat_map(|y| (r[0]..r[2]).map(move |x| (x, y)))
            .filter(|&(x, y)| pixel(c, x, y) == colour)
            .count()
    }

    fn overlaps(a: [i64; 4], b: [i64; 4]) -> bool {
        a[0] < b[2] && b[0] < a[2] && a[1] < b[3] && b[1] < a[3]
    }

    /// Every text box and the legend inside the canvas, and no two of them overlapping.
    fn assert_layout(p: &Plot) {
        let all: Vec<[i64; 4]> = p.labels.iter().copied().chain([p.legend]).collect();
        for (i, &a) in all.iter().enumerate() {
            assert!(
                a[0] >= 0
                    && a[1] >= 0
                    && a[2] <= i64::from(p.canvas.width)
                    && a[3] <= i64::from(p.canvas.height),
                "{a:?} outside {}×{}",
                p.canvas.width,
                p.canvas.height
            );
            for &b in &all[i + 1..] {
                assert!(!overlaps(a, b), "{a:?} overlaps {b:?}");
            }
        }
    }

    fn curves() -> Vec<(String, Vec<f64>)> {
        vec![
            ("recover/ga".into(), vec![10.0, 40.0, 80.0, 100.0]),
            ("recover/pso".into(), vec![10.0, 30.0, 55.0, 71.4, 90.0]),
        ]
    }

    #[test]
    fn the_score_plot_has_a_legend_with_each_strategys_swatch_beside_the_axes() {
        let p = draw_score_over_steps(&curves());
        // Right of the plot area, so no curve can be what the test finds there.
        assert!(p.legend[0] as f64 > LEFT + PLOT_W, "{:?}", p.legend);
        for colour in [COLOURS[0], COLOURS[1]] {
            assert!(
                count(&p.canvas, p.legend, colour) >= 14 * 14,
                "swatch {colour:?} missing from the legend {:?}",
                p.legend
            );
        }
        // Only two strategies: the third colour is nowhere in it.
        assert_eq!(count(&p.canvas, p.legend, COLOURS[2]), 0);
        // The names are there: black text pixels right of the swatches.
        let names = [
            p.legend[0] + 30,
            p.legend[1] + 4,
            p.legend[2] - 1,
            p.legend[3] - 1,
        ];
        assert!(count(&p.canvas, names, BLACK) > 100);
        assert_layout(&p);
    }

    #[test]
    fn the_score_plot_labels_title_score_ticks_and_actions() {
        let p = draw_score_over_steps(&curves());
        // Title, "score", five score ticks, actions 0..=4, "action".
        assert_eq!(p.labels.len(), 1 + 1 + 5 + 5 + 1);
        for b in &p.labels {
            assert!(count(&p.canvas, *b, BLACK) > 0, "empty label {b:?}");
        }
        // The "100" tick is level with the top of the axis, "0" with the bottom.
        let tick = |i: usize| p.labels[2 + i];
        assert!(tick(4)[1] < TOP as i64 && tick(4)[3] > TOP as i64);
        assert!(tick(0)[1] < (TOP + PLOT_H) as i64 && tick(0)[3] > (TOP + PLOT_H) as i64);
        assert_layout(&p);
        // Many actions: fewer tick labels, still not overlapping.
        let long = vec![("a".to_string(), (0..120).map(f64::from).collect::<Vec<_>>())];
        let p = draw_score_over_steps(&long);
        assert!(p.labels.len() < 2 + 5 + 40, "{}", p.labels.len());
        assert_layout(&p);
    }

    #[test]
    fn the_strategy_plot_names_each_bar_under_it_and_its_value_above_it() {
        let bars = vec![
            ("recover/ga".to_string(), 71.4),
            ("recover/pso".to_string(), 100.0),
            ("empty".to_string(), f64::NAN),
        ];
        let p = draw_strategies(&bars);
        assert_layout(&p);
        for colour in [COLOURS[0], COLOURS[1], COLOURS[2]] {
            assert!(count(&p.canvas, p.legend, colour) >= 14 * 14);
        }
        let bottom = (TOP + PLOT_H) as i64;
        let slot = PLOT_W / 3.0;
        // After the title, "score" and the five ticks: value then name for each bar.
        for (k, (_, v)) in bars.iter().enumerate() {
            let (value, name) = (p.labels[7 + 2 * k], p.labels[8 + 2 * k]);
            let centre = LEFT + slot * (k as f64 + 0.5);
            for b in [value, name] {
                assert!((b[0] as f64) < centre && (b[2] as f64) > centre, "{b:?}");
                assert!(
                    b[0] as f64 >= LEFT + slot * k as f64,
                    "{b:?} leaves its slot"
                );
            }
            assert!(name[1] > bottom, "name under the axis");
            if v.is_finite() {
                assert!(value[3] < y_of(*v) as i64, "value above its bar");
                // The bar itself, in its colour, right under the value.
                let colour = pixel(&p.canvas, centre as i64, bottom - 2);
                assert_eq!(colour, COLOURS[k]);
            }
        }
        // Long names shrink or are cut so that they stay under their own bars.
        let many: Vec<(String, f64)> = (0..9)
            .map(|k| (format!("a_rather_long_tree_name/planner{k}"), 100.0))
            .collect();
        assert_layout(&draw_strategies(&many));
    }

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

    #[test]
    fn fitted_text_shrinks_then_cuts_to_the_room() {
        assert_eq!(fitted("abc", 100.0), ("abc".into(), TEXT));
        assert_eq!(fitted("abcdef", 40.0), ("abcdef".into(), 1));
        let (cut, scale) = fitted("abcdefghij", 40.0);
        assert_eq!((cut.as_str(), scale), ("..ghij", 1));
        assert!(f64::from(text_size(&cut, 1).0) <= 40.0);
        assert_eq!(fitted("abc", 0.0), ("..".into(), 1));
    }
}
