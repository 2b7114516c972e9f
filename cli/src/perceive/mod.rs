//! `tuck perceive`: the tree's own `perceive` subtree (observe → pose → infant and quilt masks →
//! interferences) run once per scenario and seed over the simulator, scored against its ground truth — the
//! pose model's keypoints against the true ones, the masks by IoU, the interferences by precision and
//! recall. Over many episodes it prints a table per scenario and a summary line.

mod metrics;
mod picture;
mod subtree;

use clap::Args;
use metrics::{iou, score_pose, PoseScore, PoseSummary};
use serde_json::{json, Value as Json};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use subtree::{Override, Perceive, Run};
use tuck_api::{Keypoints, Observation, Value};
use tuck_runtime::observer::Observer;
use tuck_runtime::Registry;

#[derive(Args)]
pub struct PerceiveArgs {
    /// The tree file whose `perceive` subtree is run.
    #[arg(default_value = "trees/resolve.ron")]
    tree: PathBuf,
    /// The tree of the file to run (trees/resolve.ron's observe → pose → recognition is `perceive`).
    #[arg(long, default_value = subtree::PERCEIVE)]
    subtree: String,
    /// A simulator scenario, or `all`.
    #[arg(long)]
    scenario: String,
    /// The first seed.
    #[arg(long = "first-seed", visible_alias = "seed", default_value_t = 0)]
    first_seed: u64,
    /// How many seeds from the first on (more than one episode prints a table).
    #[arg(long, default_value_t = 1)]
    seeds: u64,
    /// Only `sim` has scenarios and ground truth.
    #[arg(long, default_value = "sim")]
    backend: String,
    /// Replaces RecognizeState's `segment` (segment.classical, segment.sim, segment.sam, …).
    #[arg(long)]
    segment: Option<String>,
    /// segment.sam: the exported image encoder (RecognizeState's `sam_encoder`).
    #[arg(long)]
    sam_encoder: Option<PathBuf>,
    /// segment.sam: the exported prompt decoder (RecognizeState's `sam_decoder`).
    #[arg(long)]
    sam_decoder: Option<PathBuf>,
    /// Replaces DetectPose's `model` (pose.sim, pose.blazepose, pose.dwpose, …).
    #[arg(long)]
    pose: Option<String>,
    /// Replaces DetectPose's `noise_px` (pose.sim: keypoint noise, pixels).
    #[arg(long)]
    noise_px: Option<f64>,
    /// Replaces RecognizeState's `envelopment_threshold` (without depth: the paper's rule).
    #[arg(long)]
    threshold: Option<f64>,
    /// Replaces RecognizeState's `min_lift_m`.
    #[arg(long)]
    min_lift: Option<f64>,
    /// Replaces RecognizeState's `min_support`.
    #[arg(long)]
    min_support: Option<f64>,
    /// Replaces RecognizeState's `edge_contact_m`.
    #[arg(long)]
    edge_contact: Option<f64>,
    /// Replaces RecognizeState's `edge_contact_samples`.
    #[arg(long)]
    edge_contact_samples: Option<i64>,
    /// Replaces RecognizeState's `emerging_min`.
    #[arg(long)]
    emerging_min: Option<f64>,
    /// Replaces RecognizeState's `hand_at_edge_px`.
    #[arg(long)]
    hand_at_edge: Option<f64>,
    /// Replaces RecognizeState's `snap_px`.
    #[arg(long)]
    snap: Option<f64>,
    /// RecognizeState without the depth image (colour only).
    #[arg(long)]
    no_depth: bool,
    /// Write overlay PNGs here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Episodes at once (default: every core).
    #[arg(long)]
    workers: Option<usize>,
    /// Make the last stdout line one JSON object.
    #[arg(long)]
    json: bool,
}

/// The flags that set a parameter of the perceive subtree's nodes.
fn overrides(args: &PerceiveArgs) -> Vec<Override> {
    let text = |s: &Option<String>| s.clone().map(Value::Text);
    let path = |p: &Option<PathBuf>| p.as_ref().map(|p| Value::Text(p.display().to_string()));
    let float = |x: Option<f64>| x.map(Value::Float);
    let given = [
        ("--pose", "DetectPose", "model", text(&args.pose)),
        ("--noise-px", "DetectPose", "noise_px", float(args.noise_px)),
        (
            "--segment",
            "RecognizeState",
            "segment",
            text(&args.segment),
        ),
        (
            "--sam-encoder",
            "RecognizeState",
            "sam_encoder",
            path(&args.sam_encoder),
        ),
        (
            "--sam-decoder",
            "RecognizeState",
            "sam_decoder",
            path(&args.sam_decoder),
        ),
        (
            "--threshold",
            "RecognizeState",
            "envelopment_threshold",
            float(args.threshold),
        ),
        (
            "--min-lift",
            "RecognizeState",
            "min_lift_m",
            float(args.min_lift),
        ),
        (
            "--min-support",
            "RecognizeState",
            "min_support",
            float(args.min_support),
        ),
        (
            "--edge-contact",
            "RecognizeState",
            "edge_contact_m",
            float(args.edge_contact),
        ),
        (
            "--edge-contact-samples",
            "RecognizeState",
            "edge_contact_samples",
            args.edge_contact_samples.map(Value::Int),
        ),
        (
            "--emerging-min",
            "RecognizeState",
            "emerging_min",
            float(args.emerging_min),
        ),
        (
            "--hand-at-edge",
            "RecognizeState",
            "hand_at_edge_px",
            float(args.hand_at_edge),
        ),
        ("--snap", "RecognizeState", "snap_px", float(args.snap)),
    ];
    given
        .into_iter()
        .filter_map(|(flag, node, param, value)| {
            value.map(|value| Override {
                flag,
                node,
                param,
                value,
            })
        })
        .collect()
}

/// One episode's frame, scored.
struct Frame {
    scenario: String,
    seed: u64,
    /// `None`: the pose model found no person.
    pose: Option<PoseScore>,
    /// The subtree got as far as the interferences.
    recognised: bool,
    found: Vec<String>,
    truth: Vec<String>,
    infant_iou: Option<f64>,
    quilt_iou: Option<f64>,
    errors: Vec<String>,
    seconds: f64,
}

/// Interference names as the CLI prints them (`left_arm`), from the Debug names (`LeftArm`).
fn snake(limb: &str) -> String {
    let mut out = String::new();
    for (i, ch) in limb.chars().enumerate() {
        if ch.is_uppercase() && i > 0 {
            out.push('_');
        }
        out.push(ch.to_ascii_lowercase());
    }
    out
}

fn truth_keypoints(obs: &Observation) -> Result<&Keypoints, String> {
    match obs.ground_truth.get("keypoints") {
        Some(Value::Keypoints(k)) => Ok(k),
        _ => Err("the backend's observation has no ground-truth keypoints to score against (only `sim` has them)".into()),
    }
}

fn score(scenario: &str, seed: u64, run: &Run) -> Result<Frame, String> {
    let obs = &run.observation;
    let truth_kp = truth_keypoints(obs)?;
    let pose = match &run.keypoints {
        Some(Value::Keypoints(k)) if k.points.iter().any(|p| p.score > 0.0) => {
            Some(score_pose(k, truth_kp))
        }
        _ => None,
    };
    let truth: Vec<String> = match obs.ground_truth.get("limbs_on_quilt") {
        Some(Value::List(l)) => l
            .iter()
            .filter_map(|v| match v {
                Value::Text(t) => Some(snake(t)),
                _ => None,
            })
            .collect(),
        _ => Vec::new(),
    };
    let (recognised, found) = match &run.interferences {
        Some(Value::Interferences(list)) => (
            true,
            list.iter()
                .map(|i| snake(&format!("{:?}", i.limb)))
                .collect(),
        ),
        // Nothing recognised (no person, no face): the tree sees no interference, so the true ones are missed.
        _ => (false, Vec::new()),
    };
    let mask_iou = |seen: &Option<Value>, key: &str| match (seen, obs.ground_truth.get(key)) {
        (Some(Value::Mask(m)), Some(Value::Mask(t))) => iou(t, m),
        _ => None,
    };
    Ok(Frame {
        scenario: scenario.into(),
        seed,
        pose,
        recognised,
        found,
        truth,
        infant_iou: mask_iou(&run.infant, "mask/infant"),
        quilt_iou: mask_iou(&run.quilt, "mask/quilt"),
        errors: run.errors.clone(),
        seconds: run.seconds,
    })
}

/// The subtree's log lines (and faults) on stderr, each with its episode.
/// The subtree's log lines (info: each limb's check) and faults (warn) as `tracing` events, inside the
/// episode's span; `-v` shows the lines.
struct Console;

impl Observer for Console {
    fn on_log(&mut self, _t: f64, path: &str, message: &str) {
        tracing::info!("{path}: {message}");
    }
    fn on_fault(&mut self, _t: f64, path: &str, message: &str) {
        tracing::warn!("fault in {path}: {message}");
    }
}

fn episode(
    args: &PerceiveArgs,
    perceive: &Perceive,
    registry: &Registry,
    scenario: &str,
    seed: u64,
) -> Result<Frame, String> {
    let _episode = tracing::info_span!("episode", scenario, seed).entered();
    let log: Option<Box<dyn Observer>> = Some(Box::new(Console));
    let run = perceive.run(registry, &args.backend, scenario, seed, log)?;
    if let Some(dir) = &args.out {
        picture::draw(dir, scenario, seed, &run)?;
    }
    score(scenario, seed, &run)
}

fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (n > 0).then(|| s / n as f64)
}

/// (true positives, false alarms, misses) of the interferences.
fn counts<'a>(frames: impl Iterator<Item = &'a Frame>) -> (usize, usize, usize) {
    frames.fold((0, 0, 0), |(t, f, m), o| {
        (
            t + o.found.iter().filter(|l| o.truth.contains(l)).count(),
            f + o.found.iter().filter(|l| !o.truth.contains(l)).count(),
            m + o.truth.iter().filter(|l| !o.found.contains(l)).count(),
        )
    })
}

fn pose_summary<'a>(frames: impl Iterator<Item = &'a Frame>) -> PoseSummary {
    let mut s = PoseSummary::default();
    for f in frames {
        s.add(f.pose.as_ref());
    }
    s
}

/// The summary fields of the JSON line, over `frames`.
fn summary(
    frames: &[Frame],
    perceive: &Perceive,
    args: &PerceiveArgs,
) -> serde_json::Map<String, Json> {
    let (tp, fp, fneg) = counts(frames.iter());
    let ratio = |a: usize, b: usize| if b == 0 { 1.0 } else { a as f64 / b as f64 };
    let mut m = serde_json::Map::new();
    m.insert("tree".into(), json!(args.tree.display().to_string()));
    m.insert("subtree".into(), json!(args.subtree));
    m.insert("pose".into(), json!(perceive.pose));
    m.insert("segment".into(), json!(perceive.segment));
    m.insert("first_seed".into(), json!(args.first_seed));
    m.insert("seeds".into(), json!(args.seeds));
    m.insert("episodes".into(), json!(frames.len()));
    m.insert(
        "recognised".into(),
        json!(frames.iter().filter(|f| f.recognised).count()),
    );
    m.insert(
        "errors".into(),
        json!(frames.iter().filter(|f| !f.errors.is_empty()).count()),
    );
    m.extend(pose_summary(frames.iter()).json());
    m.insert(
        "infant_iou".into(),
        json!(mean(frames.iter().filter_map(|o| o.infant_iou))),
    );
    m.insert(
        "quilt_iou".into(),
        json!(mean(frames.iter().filter_map(|o| o.quilt_iou))),
    );
    m.insert("found".into(), json!(tp));
    m.insert("false_alarms".into(), json!(fp));
    m.insert("missed".into(), json!(fneg));
    m.insert("precision".into(), json!(ratio(tp, tp + fp)));
    m.insert("recall".into(), json!(ratio(tp, tp + fneg)));
    m
}

/// `x` to `digits` places, or `—` when nothing was measured: a scenario where every frame failed shows
/// counts and dashes, never NaN.
fn num(x: Option<f64>, digits: usize) -> String {
    x.filter(|v| v.is_finite())
        .map_or_else(|| "—".into(), |v| format!("{v:.digits$}"))
}

/// The Markdown table, one row per scenario.
fn table(scenarios: &[String], frames: &[Frame]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "| scenario | pose found | visible error px (median / p95) | hidden error px (median / p95) | L/R swaps | infant IoU (mean / min) | quilt IoU (mean / min) | found | false alarms | missed | s per frame |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|---|---|---|");
    for name in scenarios {
        let rows: Vec<&Frame> = frames.iter().filter(|o| &o.scenario == name).collect();
        let pose = pose_summary(rows.iter().copied());
        let [(vm, v95), (hm, h95)] = pose.errors();
        let (t, f, m) = counts(rows.iter().copied());
        let stat = |get: fn(&Frame) -> Option<f64>| {
            let v: Vec<f64> = rows.iter().filter_map(|o| get(o)).collect();
            let min = v.iter().copied().reduce(f64::min);
            format!("{} / {}", num(mean(v.iter().copied()), 3), num(min, 3))
        };
        let _ = writeln!(
            out,
            "| {name} | {}/{} | {} / {} | {} / {} | {} | {} | {} | {t} | {f} | {m} | {} |",
            pose.found,
            pose.frames,
            num(vm, 1),
            num(v95, 1),
            num(hm, 1),
            num(h95, 1),
            pose.swaps,
            stat(|o| o.infant_iou),
            stat(|o| o.quilt_iou),
            num(mean(rows.iter().map(|o| o.seconds)), 2)
        );
    }
    out
}

pub fn run(args: PerceiveArgs) -> Result<(), String> {
    if args.backend != "sim" {
        return Err(format!(
            "--backend {}: perceive runs on `sim` (the only backend with scenarios and ground truth)",
            args.backend
        ));
    }
    if args.seeds == 0 {
        return Err("--seeds 0 runs nothing; give 1 or more".into());
    }
    let end = args.first_seed.checked_add(args.seeds).ok_or_else(|| {
        format!(
            "--first-seed {} + --seeds {} overflows",
            args.first_seed, args.seeds
        )
    })?;
    let scenarios: Vec<String> = if args.scenario == "all" {
        tuck_sim::scenario::names()
            .into_iter()
            .map(String::from)
            .collect()
    } else {
        tuck_sim::scenario::load(&args.scenario).map_err(|e| format!("--scenario: {e}"))?;
        vec![args.scenario.clone()]
    };
    let mut registry = tuck_cli::builtins::registry();
    let perceive = Perceive::load(
        &args.tree,
        &args.subtree,
        &mut registry,
        &overrides(&args),
        args.no_depth,
    )?;
    let jobs: Vec<(String, u64)> = scenarios
        .iter()
        .flat_map(|s| (args.first_seed..end).map(move |k| (s.clone(), k)))
        .collect();
    if jobs.len() == 1 {
        let (name, seed) = &jobs[0];
        let o = episode(&args, &perceive, &registry, name, *seed)?;
        for e in &o.errors {
            tracing::warn!("{name} seed {seed}: {e}");
        }
        let mut line = serde_json::Map::new();
        line.insert("scenario".into(), json!(o.scenario));
        line.insert("seed".into(), json!(o.seed));
        line.insert("interferences".into(), json!(o.found));
        line.insert("truth_interferences".into(), json!(o.truth));
        line.insert("seconds".into(), json!(o.seconds));
        let frames = [o];
        line.extend(summary(&frames, &perceive, &args));
        let o = &frames[0];
        if !args.json {
            eprintln!(
                "{}: interferences {:?} (truth {:?}), infant IoU {}, quilt IoU {}, {}",
                o.scenario,
                o.found,
                o.truth,
                num(o.infant_iou, 3),
                num(o.quilt_iou, 3),
                if o.pose.is_some() {
                    "person found"
                } else {
                    "no person found"
                }
            );
        }
        println!("{}", Json::Object(line));
        return Ok(());
    }
    let workers = args
        .workers
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(2, |n| n.get()))
        .clamp(1, jobs.len());
    let next = AtomicUsize::new(0);
    let results = Mutex::new(Vec::new());
    let bar = crate::diagnostics::progress(jobs.len() as u64, "frames");
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some((name, seed)) = jobs.get(i) else {
                    break;
                };
                let r = episode(&args, &perceive, &registry, name, *seed);
                bar.inc(1);
                if let Ok(mut results) = results.lock() {
                    results.push((i, r));
                }
            });
        }
    });
    crate::diagnostics::finish(&bar);
    let mut results = results
        .into_inner()
        .map_err(|_| "a worker panicked".to_string())?;
    results.sort_by_key(|(i, _)| *i);
    let mut frames = Vec::new();
    for (i, r) in results {
        let (name, seed) = &jobs[i];
        match r {
            Ok(o) => {
                for e in &o.errors {
                    tracing::warn!("{name} seed {seed}: {e}");
                }
                let differ = o.found.iter().any(|l| !o.truth.contains(l))
                    || o.truth.iter().any(|l| !o.found.contains(l));
                if differ {
                    tracing::warn!(
                        "{name} seed {seed}: found {:?}, truth {:?}{}",
                        o.found,
                        o.truth,
                        if o.recognised {
                            ""
                        } else {
                            " (not recognised)"
                        }
                    );
                }
                frames.push(o);
            }
            // An episode that could not run at all voids the measurement: say which and stop.
            Err(e) => return Err(format!("{name} seed {seed}: {e}")),
        }
    }
    print!("{}", table(&scenarios, &frames));
    let line = Json::Object(summary(&frames, &perceive, &args));
    if args.json {
        println!("{line}");
    } else {
        eprintln!("{line}");
    }
    Ok(())
}
