//! `tuck`: list nodes, validate trees, run episodes.

use clap::{Parser, Subcommand};
use serde_json::json;
use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;
use tuck_api::{Manifest, Value};
use tuck_runtime::plugin_loader::load_plugin;
use tuck_runtime::run::{run_episode, RunConfig};
use tuck_runtime::tree::{self, CONTROL_NODES};
use tuck_runtime::Registry;

#[derive(Parser)]
#[command(
    name = "tuck",
    version,
    about = "Behaviour trees that re-cover a sleeping infant with a quilt"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// More diagnostics on stderr (repeatable): -v the nodes' log lines in eval and perceive, node
    /// transitions elsewhere; -vv everything.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    verbose: u8,
    /// Fewer diagnostics on stderr (repeatable): -q warnings only, -qq errors only.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    quiet: u8,
}

#[derive(Subcommand)]
enum Command {
    /// List every registered node with its ports, parameters and docs.
    Nodes {
        /// Load a plugin library first (repeatable).
        #[arg(long = "plugin", value_name = "PATH")]
        plugins: Vec<PathBuf>,
        /// Print one JSON object: {"nodes": [...], "backends": [...], "forward_models": [...], "planners": [...], "control_nodes": [...]}.
        #[arg(long)]
        json: bool,
    },
    /// Check a tree file against the registered nodes: exit 0 when valid, 2 with `file:line:col: error` otherwise.
    Validate {
        tree: PathBuf,
        #[arg(long = "plugin", value_name = "PATH")]
        plugins: Vec<PathBuf>,
    },
    /// Run one episode of a tree.
    Run {
        tree: PathBuf,
        /// Backend to run on (`none`: no world).
        #[arg(long, default_value = "none")]
        backend: String,
        #[arg(long)]
        scenario: Option<String>,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        #[arg(long = "plugin", value_name = "PATH")]
        plugins: Vec<PathBuf>,
        /// Run log folder (default: runs/<UTC timestamp>/).
        #[arg(long, value_name = "DIR")]
        log: Option<PathBuf>,
        /// Record every tick of the root in the run log's events.jsonl (node transitions are always there).
        #[arg(long)]
        log_ticks: bool,
        /// Serve the live monitor page for this run (default address 127.0.0.1:8765; see `tuck monitor`).
        #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "127.0.0.1:8765")]
        monitor: Option<std::net::SocketAddr>,
        /// Pause between ticks while the tree runs, milliseconds.
        #[arg(long, default_value_t = 10)]
        tick_ms: u64,
        /// Stop (as an error) after this many ticks.
        #[arg(long)]
        max_ticks: Option<u64>,
        /// Make the last line of stdout one JSON object with the run's result.
        #[arg(long)]
        json: bool,
        /// zenoh backend: an endpoint to connect to, e.g. tcp/127.0.0.1:7447 (repeatable).
        #[arg(long, value_name = "ENDPOINT")]
        connect: Vec<String>,
        /// zenoh backend: an endpoint to listen on (repeatable; nothing is listened on unless told).
        #[arg(long, value_name = "ENDPOINT")]
        listen: Vec<String>,
        /// zenoh backend: the robot id (key expressions live under tuck/<robot>/).
        #[arg(long)]
        robot: Option<String>,
        /// zenoh backend: a config file with the settings (see hw_backend/PROTOCOL.md).
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
        /// zenoh backend: the user/password file to authenticate with.
        #[arg(long, value_name = "FILE")]
        credentials: Option<PathBuf>,
        /// Any other backend setting, KEY=VALUE (repeatable; e.g. stale_ms=500).
        #[arg(long = "backend-setting", value_name = "KEY=VALUE")]
        backend_settings: Vec<String>,
        /// A node parameter set on the parsed tree, Node.param=value or param=value (every node that has
        /// it), the value as the tree writes it: `--set PlanSpreading.planner='"pso"'` (repeatable).
        #[arg(long = "set", value_name = "NODE.PARAM=VALUE")]
        sets: Vec<String>,
    },
    /// A local web page over a run log: the tree with each node's state, the camera frame with masks,
    /// keypoints and the planned grasp → release, figures over time, faults; it follows a run still in
    /// progress and replays a finished one with a time slider.
    Monitor {
        run_dir: PathBuf,
        /// Address to serve on (port 0: any free one; the URL is printed).
        #[arg(long, default_value = "127.0.0.1:8765")]
        bind: std::net::SocketAddr,
        /// Allow a non-loopback address (the page shows the camera).
        #[arg(long)]
        public: bool,
    },
    /// A run log rendered as annotated frames (masks, keypoints, planned arrows, score).
    Replay {
        run_dir: PathBuf,
        /// Where the frames go (default RUN_DIR/replay).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Many episodes of one or more strategies over scenarios and seeds: results.csv, results.md, plots.
    Eval(eval::EvalArgs),
    /// The EM*D forward model: held-out evaluation and speed.
    Emd {
        #[command(subcommand)]
        command: emd_cli::EmdCommand,
    },
    /// One spreading plan on a scenario with its interferences resolved, executed in the simulator.
    Plan(plan_cli::PlanArgs),
    /// A tree's `perceive` subtree on scenarios and seeds, scored against the ground truth (pose error, masks, interferences).
    Perceive(perceive::PerceiveArgs),
    /// The simulator: scenarios, pictures, the physics check.
    Sim {
        #[command(subcommand)]
        command: sim_cli::SimCommand,
    },
}

mod diagnostics;
mod emd_cli;
mod eval;
mod overlay;
mod perceive;
mod plan_cli;
mod replay_cli;
mod sim_cli;

fn main() -> ExitCode {
    let cli = Cli::parse();
    let many_episodes = matches!(
        cli.command,
        Command::Eval(_) | Command::Perceive(_) | Command::Sim { .. }
    );
    diagnostics::init(cli.verbose, cli.quiet, many_episodes);
    let verbose = cli.verbose > 0;
    let code = match cli.command {
        Command::Nodes { plugins, json } => nodes(&plugins, json),
        Command::Validate { tree, plugins } => validate(&tree, &plugins),
        Command::Run {
            tree,
            backend,
            scenario,
            seed,
            plugins,
            log,
            log_ticks,
            monitor,
            tick_ms,
            max_ticks,
            json,
            connect,
            listen,
            robot,
            config,
            credentials,
            backend_settings,
            sets,
        } => {
            let overrides = match sets
                .iter()
                .map(|s| tree::Override::parse(s))
                .collect::<Result<Vec<_>, _>>()
            {
                Ok(o) => o,
                Err(e) => {
                    eprintln!("error: --set {e}");
                    return ExitCode::from(2);
                }
            };
            let mut settings = std::collections::BTreeMap::new();
            if !connect.is_empty() {
                settings.insert("connect".to_string(), connect.join(","));
            }
            if !listen.is_empty() {
                settings.insert("listen".to_string(), listen.join(","));
            }
            for (key, value) in [
                ("robot", robot),
                ("config", config.map(|p| p.display().to_string())),
                ("credentials", credentials.map(|p| p.display().to_string())),
            ] {
                if let Some(v) = value {
                    settings.insert(key.to_string(), v);
                }
            }
            if let Err(e) =
                tuck_runtime::run::add_backend_settings(&mut settings, &backend_settings)
            {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
            let config = RunConfig {
                backend_settings: settings,
                backend: Some(backend),
                scenario,
                seed,
                plugins,
                log_dir: log,
                tick_period: Duration::from_millis(tick_ms),
                max_ticks,
                verbose,
                log_ticks,
                overrides,
                ..RunConfig::new(tree)
            };
            run(&config, json, monitor)
        }
        Command::Monitor {
            run_dir,
            bind,
            public,
        } => match tuck_cli::monitor::Monitor::bind(&run_dir, bind, public) {
            Ok(m) => {
                println!("monitor: {} (serving {})", m.url(), run_dir.display());
                m.serve();
                0
            }
            Err(e) => {
                eprintln!("error: {e}");
                2
            }
        },
        Command::Replay { run_dir, out } => match replay_cli::run(&run_dir, out) {
            Ok(()) => 0,
            Err(e) => {
                eprintln!("error: {e}");
                2
            }
        },
        Command::Eval(args) => match eval::run(args) {
            Ok(code) => code,
            Err(e) => {
                eprintln!("error: {e}");
                2
            }
        },
        Command::Emd { command } => match emd_cli::run(command) {
            Ok(()) => 0,
            Err(e) => {
                eprintln!("error: {e}");
                2
            }
        },
        Command::Plan(args) => match plan_cli::run(args) {
            Ok(code) => code,
            Err(e) => {
                eprintln!("error: {e}");
                2
            }
        },
        Command::Perceive(args) => match perceive::run(args) {
            Ok(()) => 0,
            Err(e) => {
                eprintln!("error: {e}");
                2
            }
        },
        Command::Sim { command } => match sim_cli::run(command) {
            Ok(()) => 0,
            Err(e) => {
                eprintln!("error: {e}");
                2
            }
        },
    };
    ExitCode::from(code)
}

fn registry_with(plugins: &[PathBuf]) -> Result<Registry, String> {
    let mut registry = tuck_cli::builtins::registry();
    for p in plugins {
        load_plugin(&mut registry, p).map_err(|e| e.to_string())?;
    }
    Ok(registry)
}

/// `tuck nodes`' list of registered pose models or segmenters under `title`, each marked when it reads ground
/// truth; nothing when none is registered.
fn perception_list<F>(
    out: &mut String,
    title: &str,
    entries: &std::collections::BTreeMap<String, tuck_runtime::registry::RegisteredPerception<F>>,
) {
    if entries.is_empty() {
        return;
    }
    let _ = writeln!(out, "{title}");
    for (name, e) in entries {
        let truth = if e.reads_ground_truth {
            " (reads ground truth)"
        } else {
            ""
        };
        let _ = writeln!(out, "  {name:<18} {}{truth}  [{}]", e.doc, e.origin);
    }
}

fn nodes(plugins: &[PathBuf], as_json: bool) -> u8 {
    let registry = match registry_with(plugins) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return 2;
        }
    };
    let mut out = String::new();
    if as_json {
        let nodes: Vec<serde_json::Value> = registry
            .nodes
            .values()
            .map(|n| {
                let mut m = serde_json::to_value(&n.manifest).unwrap_or(json!({}));
                m["origin"] = json!(n.origin);
                m
            })
            .collect();
        let backends: Vec<_> = registry
            .backends
            .iter()
            .map(|(k, b)| json!({ "name": k, "doc": b.doc, "origin": b.origin }))
            .collect();
        let models: Vec<_> = registry
            .models
            .iter()
            .map(|(k, m)| json!({ "name": k, "doc": m.doc, "origin": m.origin }))
            .collect();
        let planners: Vec<_> = registry
            .planners
            .iter()
            .map(|(k, p)| json!({ "name": k, "doc": p.doc, "origin": p.origin }))
            .collect();
        let perception = |entries: Vec<(&String, &str, &str, bool)>| -> Vec<serde_json::Value> {
            entries
                .into_iter()
                .map(|(k, doc, origin, truth)| json!({ "name": k, "doc": doc, "origin": origin, "reads_ground_truth": truth }))
                .collect()
        };
        let pose_models = perception(
            registry
                .pose_models
                .iter()
                .map(|(k, e)| (k, e.doc.as_str(), e.origin.as_str(), e.reads_ground_truth))
                .collect(),
        );
        let segmenters = perception(
            registry
                .segmenters
                .iter()
                .map(|(k, e)| (k, e.doc.as_str(), e.origin.as_str(), e.reads_ground_truth))
                .collect(),
        );
        let _ = writeln!(
            out,
            "{}",
            json!({ "nodes": nodes, "backends": backends, "forward_models": models, "planners": planners, "pose_models": pose_models, "segmenters": segmenters, "control_nodes": CONTROL_NODES })
        );
        emit(&out);
        return 0;
    }
    let _ = writeln!(
        out,
        "Control nodes (built into the tree format): {}\n",
        CONTROL_NODES.join(", ")
    );
    for n in registry.nodes.values() {
        print_manifest(&mut out, &n.manifest, &n.origin);
    }
    if !registry.backends.is_empty() {
        let _ = writeln!(out, "Backends:");
        for (name, b) in &registry.backends {
            let _ = writeln!(out, "  {name:<12} {}  [{}]", b.doc, b.origin);
        }
    }
    if !registry.models.is_empty() {
        let _ = writeln!(out, "Forward models:");
        for (name, m) in &registry.models {
            let _ = writeln!(out, "  {name:<12} {}  [{}]", m.doc, m.origin);
        }
    }
    if !registry.planners.is_empty() {
        let _ = writeln!(out, "Planners:");
        for (name, p) in &registry.planners {
            let _ = writeln!(out, "  {name:<12} {}  [{}]", p.doc, p.origin);
        }
    }
    perception_list(
        &mut out,
        "Pose models (DetectPose's `model`):",
        &registry.pose_models,
    );
    perception_list(&mut out, "Segmenters (`segment`):", &registry.segmenters);
    emit(&out);
    0
}

fn print_manifest(out: &mut String, m: &Manifest, origin: &str) {
    let _ = writeln!(out, "{} ({:?}) — {}  [{}]", m.name, m.kind, m.doc, origin);
    for p in &m.inputs {
        let req = if p.required { "" } else { ", optional" };
        let _ = writeln!(out, "    in  {:<14} {}{req}  {}", p.name, p.ty, p.doc);
    }
    for p in &m.outputs {
        let _ = writeln!(out, "    out {:<14} {}  {}", p.name, p.ty, p.doc);
    }
    for p in &m.params {
        let default = p
            .default
            .as_ref()
            .map(|d| format!(" = {}", literal_text(d)))
            .unwrap_or_else(|| " (required)".into());
        let mut limits = String::new();
        if let Some((lo, hi)) = p.range {
            limits = format!(" [{lo}..={hi}]");
        }
        if !p.choices.is_empty() {
            limits = format!(" [{}]", p.choices.join("|"));
        }
        let _ = writeln!(
            out,
            "    par {:<14} {}{default}{limits}  {}",
            p.name, p.ty, p.doc
        );
    }
    let _ = writeln!(out);
}

/// A value as a tree file would spell it.
fn literal_text(v: &Value) -> String {
    match v {
        Value::Bool(b) => b.to_string(),
        Value::Int(i) => i.to_string(),
        Value::Float(x) => format!("{x:?}"),
        Value::Text(s) => format!("{s:?}"),
        Value::List(items) => format!(
            "[{}]",
            items
                .iter()
                .map(literal_text)
                .collect::<Vec<_>>()
                .join(", ")
        ),
        Value::Map(m) => format!(
            "{{{}}}",
            m.iter()
                .map(|(k, v)| format!("{k:?}: {}", literal_text(v)))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        other => format!("<{}>", other.ty()),
    }
}

fn validate(path: &std::path::Path, plugins: &[PathBuf]) -> u8 {
    let mut registry = match registry_with(plugins) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return 2;
        }
    };
    match tree::load(path, &mut registry) {
        Ok(t) => {
            for w in &t.warnings {
                eprintln!("warning: {w}");
            }
            println!(
                "ok: {} (main \"{}\", {} trees)",
                path.display(),
                t.main,
                t.trees.len()
            );
            // Which results lean on the simulator's oracle: a robot has none of it.
            let truth = tree::ground_truth_nodes(&t, &registry);
            if truth.is_empty() {
                println!("ground truth: read by no node");
            } else {
                println!("ground truth: read by {} node(s):", truth.len());
                for path in truth {
                    println!("  {path}");
                }
            }
            0
        }
        Err(e) => {
            eprintln!("{e}");
            2
        }
    }
}

fn run(config: &RunConfig, as_json: bool, monitor: Option<std::net::SocketAddr>) -> u8 {
    if let Some(dir) = &config.log_dir {
        if let Err(e) = tuck_runtime::run::check_log_dir_unused(dir) {
            eprintln!("error: {e}");
            return 2;
        }
    }
    let mut config = config.clone();
    if let Some(addr) = monitor {
        // The monitor reads the run's log folder, so the folder is named before the run makes it.
        let dir = config
            .log_dir
            .get_or_insert_with(|| tuck_runtime::runlog::RunLog::fresh_dir(&config.log_root))
            .clone();
        match tuck_cli::monitor::Monitor::bind(&dir, addr, false) {
            Ok(m) => {
                eprintln!("monitor: {}", m.url());
                m.spawn();
            }
            Err(e) => {
                eprintln!("error: {e}");
                return 2;
            }
        }
    }
    // SIGTERM (a service manager's stop, `kill`) and SIGHUP (a closed terminal) stop the tree as Ctrl-C
    // does: the default action would end the process with the arm still moving and the log open.
    let stop = Arc::new(AtomicBool::new(false));
    let signal = Arc::new(AtomicUsize::new(0));
    for sig in [SIGINT, SIGTERM, SIGHUP] {
        // Which signal first, then the flag: actions run in the order registered, so whoever sees the flag
        // finds the signal recorded.
        let registered = signal_hook::flag::register_usize(sig, signal.clone(), sig as usize)
            .and_then(|_| signal_hook::flag::register(sig, stop.clone()));
        if let Err(e) = registered {
            eprintln!(
                "warning: {} will not stop the tree cleanly: {e}",
                tuck_runtime::run::signal_name(sig as usize)
            );
        }
    }
    let config = RunConfig {
        stop_signal: Some(signal.clone()),
        ..config
    };
    let report = run_episode(&config, tuck_cli::builtins::registry(), &stop);
    if let Some(e) = &report.error {
        eprintln!("error: {e}");
    }
    if as_json {
        println!("{}", report.to_json());
    } else {
        let log = report
            .log
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_else(|| "(none)".into());
        println!(
            "{} after {} ticks in {:.3} s; log: {log}",
            report.status.as_str(),
            report.ticks,
            report.wall_s
        );
    }
    if report.interrupted {
        // The shell's convention: 128 + the signal's number (130 SIGINT, 143 SIGTERM, 129 SIGHUP).
        match signal.load(Ordering::SeqCst) {
            0 => 130,
            n => (128 + n).min(255) as u8,
        }
    } else {
        report.status.exit_code() as u8
    }
}

/// Writes to stdout; a closed pipe (`tuck nodes | head`) is not an error worth a panic.
pub(crate) fn emit(text: &str) {
    let _ = std::io::stdout().lock().write_all(text.as_bytes());
}
