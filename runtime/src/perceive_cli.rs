//! `tuck perceive`: one observation through the perception pipeline (pose → infant mask → quilt mask →
//! interferences), scored against ground truth when the backend has it; over many scenarios and seeds, the
//! table the perception issue asks for.

use crate::overlay::{Canvas, BLUE, CYAN, GREEN, MAGENTA, RED, WHITE, YELLOW};
use clap::Args;
use serde_json::json;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;
use tuck_api::{Backend, BackendOptions, Keypoints, Mask, Observation, Value};
use tuck_envelopment::{check_report, convex_hull, mask_hull, recognize, RecognizeParams};
use tuck_segment::{Frame, SegmentParams, Segmenter};

#[derive(Args)]
pub struct PerceiveArgs {
    /// A simulator scenario, or `all`.
    #[arg(long)]
    scenario: String,
    /// The first seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// How many seeds from `--seed` on (a sweep prints a table).
    #[arg(long, default_value_t = 1)]
    seeds: u64,
    /// Only `sim` has scenarios and ground truth.
    #[arg(long, default_value = "sim")]
    backend: String,
    /// segment.classical, segment.sim or segment.sam.
    #[arg(long, default_value = "segment.classical")]
    segment: String,
    /// segment.sam: the exported image encoder.
    #[arg(long)]
    sam_encoder: Option<PathBuf>,
    /// segment.sam: the exported prompt decoder.
    #[arg(long)]
    sam_decoder: Option<PathBuf>,
    /// pose.sim (ground truth with noise) or pose.blazepose (the committed MediaPipe weights; it rarely
    /// finds the simulator's faceless mannequin).
    #[arg(long, default_value = "pose.sim")]
    pose: String,
    /// pose.sim: keypoint noise, pixels (standard deviation).
    #[arg(long, default_value_t = 0.0)]
    noise_px: f32,
    /// Envelopment threshold of the interference check without depth (the paper's rule).
    #[arg(long, default_value_t = RecognizeParams::default().envelopment_threshold)]
    threshold: f64,
    /// With depth: how high a limb must stand above the quilt around it, metres.
    #[arg(long, default_value_t = RecognizeParams::default().min_lift_m)]
    min_lift: f64,
    /// Without depth: quilt support a limb needs (0: the hull test alone, as in the paper).
    #[arg(long, default_value_t = RecognizeParams::default().min_support)]
    min_support: f64,
    /// With depth: quilt flat against a limb's outline (at most this high, metres) counts as tucked
    /// under its side (0: off).
    #[arg(long, default_value_t = RecognizeParams::default().edge_contact_m)]
    edge_contact: f64,
    /// Places along the limb that must show such a touch.
    #[arg(long, default_value_t = RecognizeParams::default().edge_contact_samples)]
    edge_contact_samples: usize,
    /// With depth: an arm or leg whose elbow or knee is hidden but whose wrist or ankle is seen with at
    /// least this hull envelopment and quilt support lies on the quilt (0: off).
    #[arg(long, default_value_t = RecognizeParams::default().emerging_min)]
    emerging_min: f64,
    /// With depth: an arm whose wrist or hand lies within this many pixels of the quilt passes the hull
    /// test (0: off).
    #[arg(long, default_value_t = RecognizeParams::default().hand_at_edge_px)]
    hand_at_edge: f64,
    /// Without the depth image (colour only).
    #[arg(long)]
    no_depth: bool,
    /// Print each limb's check (case 1, envelopment, support, lift) to stderr.
    #[arg(long, short)]
    verbose: bool,
    /// Write overlay PNGs here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Make the last stdout line one JSON object.
    #[arg(long)]
    json: bool,
}

/// One episode's result.
struct Outcome {
    scenario: String,
    seed: u64,
    found: Vec<String>,
    truth: Vec<String>,
    infant_iou: Option<f64>,
    quilt_iou: Option<f64>,
    seconds: f64,
}

fn iou(a: &Mask, b: &Mask) -> Option<f64> {
    if a.data.len() != b.data.len() {
        return None;
    }
    let (mut inter, mut union) = (0usize, 0usize);
    for (&x, &y) in a.data.iter().zip(&b.data) {
        inter += usize::from(x != 0 && y != 0);
        union += usize::from(x != 0 || y != 0);
    }
    Some(if union == 0 {
        1.0
    } else {
        inter as f64 / union as f64
    })
}

fn truth_mask<'a>(obs: &'a Observation, key: &str) -> Option<&'a Mask> {
    match obs.ground_truth.get(key) {
        Some(Value::Mask(m)) => Some(m),
        _ => None,
    }
}

fn segmenter(args: &PerceiveArgs) -> Result<Segmenter, String> {
    match args.segment.as_str() {
        tuck_segment::segmenter::SAM => {
            let (Some(encoder), Some(decoder)) = (&args.sam_encoder, &args.sam_decoder) else {
                return Err("segment.sam needs --sam-encoder and --sam-decoder (SAM weights cannot be downloaded here)".into());
            };
            tuck_segment::sam::Sam::load(encoder, decoder)
                .map(|s| Segmenter::Sam(Box::new(s)))
                .map_err(|e| e.to_string())
        }
        tuck_segment::segmenter::CLASSICAL => Ok(Segmenter::Classical(SegmentParams::default())),
        tuck_segment::segmenter::SIM => Ok(Segmenter::Sim),
        other => Err(format!(
            "unknown --segment {other:?}: segment.classical, segment.sim or segment.sam"
        )),
    }
}

fn keypoints(args: &PerceiveArgs, obs: &Observation, seed: u64) -> Result<Keypoints, String> {
    match args.pose.as_str() {
        "pose.sim" => match obs.ground_truth.get("keypoints") {
            Some(Value::Keypoints(k)) => Ok(tuck_pose::sim::perturb(k, args.noise_px, 0.0, seed)),
            _ => Err("pose.sim needs a backend with ground truth (sim)".into()),
        },
        "pose.blazepose" => {
            let mut model =
                tuck_pose::blazepose::BlazePose::load_default().map_err(|e| e.to_string())?;
            model
                .detect(&obs.rgb)
                .map_err(|e| e.to_string())?
                .ok_or_else(|| "pose.blazepose found no person".to_string())
        }
        other => Err(format!(
            "unknown --pose {other:?}: pose.sim or pose.blazepose"
        )),
    }
}

fn episode(args: &PerceiveArgs, scenario: &str, seed: u64) -> Result<Outcome, String> {
    if args.backend != "sim" {
        return Err(format!(
            "--backend {}: perceive runs on `sim` (the only backend with scenarios)",
            args.backend
        ));
    }
    let mut backend = tuck_sim::SimBackend::new(&BackendOptions {
        scenario: Some(scenario.into()),
        seed,
        settings: BTreeMap::new(),
    })
    .map_err(|e| e.to_string())?;
    let obs = backend.observe().map_err(|e| e.to_string())?;
    let start = Instant::now();
    let kp = keypoints(args, &obs, seed)?;
    let mut seg = segmenter(args)?;
    let frame = Frame {
        rgb: &obs.rgb,
        depth: (!args.no_depth).then_some(&obs.depth),
        truth: Some(&obs.ground_truth),
    };
    let params = RecognizeParams {
        envelopment_threshold: args.threshold,
        min_support: args.min_support,
        min_lift_m: args.min_lift,
        edge_contact_m: args.edge_contact,
        edge_contact_samples: args.edge_contact_samples,
        emerging_min: args.emerging_min,
        hand_at_edge_px: args.hand_at_edge,
        ..RecognizeParams::default()
    };
    let r = recognize(&frame, &kp, &mut seg, &params).map_err(|e| e.to_string())?;
    let seconds = start.elapsed().as_secs_f64();
    if args.verbose {
        // The same per-limb cues RecognizeState logs in a run.
        for row in check_report(&r, &kp, params.min_score) {
            eprintln!("  {scenario} {seed} {row}");
        }
    }
    let truth: Vec<String> = match obs.ground_truth.get("limbs_on_quilt") {
        Some(Value::List(l)) => l
            .iter()
            .filter_map(|v| match v {
                Value::Text(t) => Some(t.clone()),
                _ => None,
            })
            .collect(),
        _ => Vec::new(),
    };
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let mut c = Canvas::from_image(&obs.rgb);
        c.tint(&r.infant, BLUE, 0.35);
        c.tint(&r.quilt, GREEN, 0.35);
        for i in &r.interferences {
            if let Some(m) = &i.mask {
                c.tint(m, RED, 0.5);
            }
        }
        c.polygon(&mask_hull(&r.quilt), GREEN);
        for check in &r.checks {
            let colour = if check.interferes { RED } else { WHITE };
            c.polygon(&convex_hull(&check.points), colour);
        }
        for p in &r.p_in {
            c.dot(*p, 3.0, MAGENTA);
        }
        for p in &r.p_out {
            c.dot(*p, 3.0, CYAN);
        }
        for k in kp.points.iter().filter(|k| k.score > 0.0) {
            c.dot([f64::from(k.x), f64::from(k.y)], 2.0, YELLOW);
        }
        for i in &r.interferences {
            c.dot([f64::from(i.lowest[0]), f64::from(i.lowest[1])], 5.0, RED);
        }
        let path = dir.join(format!("{scenario}_seed{seed}_perception.png"));
        c.write_png(&path)?;
    }
    Ok(Outcome {
        scenario: scenario.into(),
        seed,
        found: r
            .interferences
            .iter()
            .map(|i| format!("{:?}", i.limb))
            .collect(),
        truth,
        infant_iou: truth_mask(&obs, "mask/infant").and_then(|m| iou(m, &r.infant)),
        quilt_iou: truth_mask(&obs, "mask/quilt").and_then(|m| iou(m, &r.quilt)),
        seconds,
    })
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

fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (n > 0).then(|| s / n as f64)
}

pub fn run(args: PerceiveArgs) -> Result<(), String> {
    let scenarios: Vec<String> = if args.scenario == "all" {
        tuck_sim::scenario::names()
            .into_iter()
            .map(String::from)
            .collect()
    } else {
        vec![args.scenario.clone()]
    };
    let jobs: Vec<(String, u64)> = scenarios
        .iter()
        .flat_map(|s| (args.seed..args.seed + args.seeds.max(1)).map(move |k| (s.clone(), k)))
        .collect();
    if jobs.len() == 1 {
        let o = episode(&args, &jobs[0].0, jobs[0].1)?;
        let line = json!({
            "scenario": o.scenario, "seed": o.seed,
            "pose": args.pose, "segment": args.segment,
            "interferences": o.found.iter().map(|l| snake(l)).collect::<Vec<_>>(),
            "truth_interferences": o.truth.iter().map(|l| snake(l)).collect::<Vec<_>>(),
            "infant_iou": o.infant_iou, "quilt_iou": o.quilt_iou, "seconds": o.seconds,
        });
        if !args.json {
            eprintln!(
                "{}: interferences {:?} (truth {:?}), infant IoU {:.3}, quilt IoU {:.3}",
                o.scenario,
                o.found,
                o.truth,
                o.infant_iou.unwrap_or(f64::NAN),
                o.quilt_iou.unwrap_or(f64::NAN)
            );
        }
        println!("{line}");
        return Ok(());
    }
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get());
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some((name, seed)) = jobs.get(i) else {
                    break;
                };
                let r = episode(&args, name, *seed);
                eprint!(".");
                results.lock().expect("results").push((i, r));
            });
        }
    });
    eprintln!();
    let mut results = results.into_inner().expect("results");
    results.sort_by_key(|(i, _)| *i);
    let mut outcomes = Vec::new();
    let mut errors = 0;
    for (i, r) in results {
        match r {
            Ok(o) => outcomes.push(o),
            // One frame the pipeline cannot read (no person found) does not void the sweep.
            Err(e) => {
                errors += 1;
                eprintln!("  {} seed {}: {e}", jobs[i].0, jobs[i].1);
            }
        }
    }
    println!(
        "| scenario | infant IoU (mean / min) | quilt IoU (mean / min) | found | false alarms | missed | s per frame |"
    );
    println!("|---|---|---|---|---|---|---|");
    let (mut tp, mut fp, mut fneg) = (0, 0, 0);
    for name in &scenarios {
        let rows: Vec<&Outcome> = outcomes.iter().filter(|o| &o.scenario == name).collect();
        let (mut t, mut f, mut m) = (0, 0, 0);
        for o in &rows {
            t += o.found.iter().filter(|l| o.truth.contains(l)).count();
            f += o.found.iter().filter(|l| !o.truth.contains(l)).count();
            m += o.truth.iter().filter(|l| !o.found.contains(l)).count();
            if o.found.iter().any(|l| !o.truth.contains(l))
                || o.truth.iter().any(|l| !o.found.contains(l))
            {
                eprintln!(
                    "  {} seed {}: found {:?}, truth {:?}",
                    o.scenario, o.seed, o.found, o.truth
                );
            }
        }
        let stat = |get: fn(&Outcome) -> Option<f64>| {
            let v: Vec<f64> = rows.iter().filter_map(|o| get(o)).collect();
            format!(
                "{:.3} / {:.3}",
                mean(v.iter().copied()).unwrap_or(f64::NAN),
                v.iter().copied().fold(f64::INFINITY, f64::min)
            )
        };
        println!(
            "| {name} | {} | {} | {t} | {f} | {m} | {:.2} |",
            stat(|o| o.infant_iou),
            stat(|o| o.quilt_iou),
            mean(rows.iter().map(|o| o.seconds)).unwrap_or(f64::NAN)
        );
        (tp, fp, fneg) = (tp + t, fp + f, fneg + m);
    }
    let ratio = |a: usize, b: usize| if b == 0 { 1.0 } else { a as f64 / b as f64 };
    let summary = json!({
        "episodes": outcomes.len(),
        "errors": errors,
        "pose": args.pose, "segment": args.segment,
        "infant_iou": mean(outcomes.iter().filter_map(|o| o.infant_iou)),
        "quilt_iou": mean(outcomes.iter().filter_map(|o| o.quilt_iou)),
        "found": tp, "false_alarms": fp, "missed": fneg,
        "precision": ratio(tp, tp + fp), "recall": ratio(tp, tp + fneg),
    });
    if args.json {
        println!("{summary}");
    } else {
        eprintln!("{summary}");
    }
    Ok(())
}
