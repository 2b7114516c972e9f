//! `tuck sim …`: the simulator's own commands (scenarios, pictures, the physics check).

use clap::{Args, Subcommand};
use std::path::{Path, PathBuf};
use tuck_sim::cloth::ClothParams;
use tuck_sim::npz;
use tuck_sim::pick_place::{self, Experiment};
use tuck_sim::{render, scenario, world::World};

#[derive(Subcommand)]
pub enum SimCommand {
    /// List the built-in scenarios, one per line: name, then what it sets up.
    Scenarios,
    /// Write RGB, colour-mapped depth, instance and elevation-grid PNGs of a scenario's first frame.
    Render {
        #[arg(long)]
        scenario: String,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        #[arg(long)]
        out: PathBuf,
    },
    /// One pick-and-place on a free square quilt on the ground (no body), for checking against other simulators.
    PickPlace(PickPlaceArgs),
    /// The EM*D datasets: random 4-step sequences and final covering, ×8 symmetries, as .npz shards.
    Datagen {
        #[arg(long)]
        out: PathBuf,
        /// Random transitions wanted (after augmentation).
        #[arg(long, default_value_t = 50_000)]
        random: usize,
        /// Final-covering transitions wanted (after augmentation).
        #[arg(long = "final", default_value_t = 2_000)]
        final_covering: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Threads (default: every core).
        #[arg(long)]
        workers: Option<usize>,
        #[arg(long = "episodes-per-shard", default_value_t = 16)]
        episodes_per_shard: usize,
        /// Make only part I of N of the dataset's shards (0 ≤ I < N), for a batch scheduler's array job;
        /// copy the parts' folders into one.
        #[arg(long, value_name = "I/N")]
        part: Option<crate::eval::shard::Shard>,
        /// Cloth particles per side.
        #[arg(long, default_value_t = 32)]
        n: usize,
    },
}

#[derive(Args)]
pub struct PickPlaceArgs {
    #[arg(long, default_value_t = 32)]
    n: usize,
    /// Side of the quilt, metres.
    #[arg(long, default_value_t = 0.7)]
    size: f32,
    /// Total mass, kg.
    #[arg(long, default_value_t = 0.3)]
    mass: f32,
    /// Grasped vertex `I,J`.
    #[arg(long, default_value = "0,0", value_parser = pair::<usize>)]
    grasp: (usize, usize),
    /// Release point `X,Y`, metres.
    #[arg(long, default_value = "0.2,0.2", value_parser = finite_pair)]
    release: (f32, f32),
    /// Altitude of the carry, metres (the arm's limits: tuck_sim::arm).
    #[arg(long, default_value_t = 0.15, value_parser = finite)]
    lift: f32,
    /// Gripper speed, m/s.
    #[arg(long, default_value_t = 0.3, value_parser = finite)]
    speed: f32,
    /// Settling after the release, seconds.
    #[arg(long, default_value_t = 1.5, value_parser = finite)]
    settle: f32,
    #[arg(long = "self-collision", default_value_t = 0)]
    self_collision: u8,
    /// Stretch stiffness, N/m.
    #[arg(long, default_value_t = 2000.0)]
    stretch: f32,
    #[arg(long = "shear-ratio", default_value_t = 1.0 / 3.0)]
    shear_ratio: f32,
    /// Bending rigidity, N·m.
    #[arg(long, default_value_t = 5e-4)]
    bend: f32,
    #[arg(long = "damping-ratio", default_value_t = 0.5)]
    damping_ratio: f32,
    /// Linear air drag, 1/s.
    #[arg(long = "air-drag", default_value_t = 1.0)]
    air_drag: f32,
    #[arg(long, default_value_t = 0.5)]
    friction: f32,
    #[arg(long = "self-friction", default_value_t = 0.6)]
    self_friction: f32,
    #[arg(long, default_value_t = 0.005)]
    thickness: f32,
    /// Write `initial`, `final` ([n·n, 3]) and `seconds` here.
    #[arg(long)]
    out: Option<PathBuf>,
}

fn pair<T: std::str::FromStr>(text: &str) -> Result<(T, T), String> {
    let (a, b) = text
        .split_once(',')
        .ok_or_else(|| format!("expected two numbers like `3,4`, got `{text}`"))?;
    let parse = |s: &str| {
        s.trim()
            .parse::<T>()
            .map_err(|_| format!("`{s}` is not a number"))
    };
    Ok((parse(a)?, parse(b)?))
}

/// A finite number: NaN and ±∞ are refused while parsing, before anything runs.
fn finite(text: &str) -> Result<f32, String> {
    let v: f32 = text
        .trim()
        .parse()
        .map_err(|_| format!("`{text}` is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("`{text}` is not a finite number"))
    }
}

fn finite_pair(text: &str) -> Result<(f32, f32), String> {
    let (a, b) = pair::<f32>(text)?;
    if a.is_finite() && b.is_finite() {
        Ok((a, b))
    } else {
        Err(format!("`{text}` is not a pair of finite numbers"))
    }
}

pub fn run(command: SimCommand) -> Result<(), String> {
    match command {
        SimCommand::Scenarios => {
            let mut out = String::new();
            for name in scenario::names() {
                let s = scenario::load(name)?;
                out.push_str(&format!("{name:<22} {}\n", s.description));
            }
            crate::emit(&out);
            Ok(())
        }
        SimCommand::Render {
            scenario: name,
            seed,
            out,
        } => render_scenario(&name, seed, &out),
        SimCommand::PickPlace(args) => pick_place_command(args),
        SimCommand::Datagen {
            out,
            random,
            final_covering,
            seed,
            workers,
            episodes_per_shard,
            n,
            part,
        } => {
            let workers = workers.unwrap_or_else(|| {
                std::thread::available_parallelism()
                    .map(|n| n.get())
                    .unwrap_or(1)
            });
            let config = tuck_sim::datagen::Config {
                part: part.map(|p| (p.index, p.count)),
                out: out.clone(),
                random,
                final_covering,
                seed,
                episodes_per_shard: episodes_per_shard.max(1),
                workers,
                cloth: ClothParams {
                    n,
                    ..ClothParams::default()
                },
            };
            // Drawn from the start: the run reports 0 of its shards before it makes the first.
            let bar = std::sync::OnceLock::new();
            let summary = tuck_sim::datagen::run_with_progress(&config, &|p| {
                let bar =
                    bar.get_or_init(|| crate::diagnostics::progress(p.total as u64, "shards"));
                bar.set_position(p.done as u64);
                bar.set_message(format!("{} transitions", p.transitions));
            });
            if let Some(bar) = bar.get() {
                crate::diagnostics::finish(bar);
            }
            let summary = summary?;
            let rate = summary.transitions_made as f64 / summary.seconds.max(1e-9);
            crate::emit(&format!(
                "{{\"out\": \"{}\", \"shards_made\": {}, \"shards_kept\": {}, \"transitions_made\": {}, \"seconds\": {:.1}, \"transitions_per_s\": {rate:.1}, \"workers\": {workers}, \"seed\": {seed}}}\n",
                out.display(),
                summary.shards_made,
                summary.shards_kept,
                summary.transitions_made,
                summary.seconds
            ));
            Ok(())
        }
    }
}

fn render_scenario(name: &str, seed: u64, out: &Path) -> Result<(), String> {
    let s = scenario::load(name)?;
    let mut world = World::from_scenario(&s, seed, ClothParams::default())?;
    let frame = world.render();
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let io = |e: std::io::Error| e.to_string();
    render::write_rgb_png(&out.join("rgb.png"), &frame).map_err(io)?;
    render::write_depth_png(&out.join("depth.png"), &frame).map_err(io)?;
    render::write_instance_png(&out.join("instance.png"), &frame).map_err(io)?;
    let grid = world.grid();
    render::write_grid_png(
        &out.join("grid.png"),
        &grid.levels,
        tuck_api::GRID_SIZE,
        tuck_api::GRID_LEVELS - 1,
    )
    .map_err(io)?;
    let cov = world.coverage();
    crate::emit(&format!(
        "{}: score {:.1}, face covered {}, limbs on the quilt {:?}; wrote rgb.png depth.png instance.png grid.png\n",
        out.display(),
        cov.score,
        cov.face_covered,
        world.limbs_on_quilt()
    ));
    Ok(())
}

fn pick_place_command(a: PickPlaceArgs) -> Result<(), String> {
    let cloth = ClothParams {
        n: a.n,
        size_m: a.size,
        mass_kg: a.mass,
        stretch_n_per_m: a.stretch,
        shear_ratio: a.shear_ratio,
        bend_nm: a.bend,
        damping_ratio: a.damping_ratio,
        air_drag: a.air_drag,
        friction: a.friction,
        self_friction: a.self_friction,
        thickness_m: a.thickness,
        self_collision: a.self_collision != 0,
        ..ClothParams::default()
    };
    let e = Experiment {
        cloth,
        grasp: a.grasp,
        release: a.release,
        lift_m: a.lift,
        speed_mps: a.speed,
        settle_s: a.settle,
    };
    let outcome = pick_place::run(&e)?;
    let flat = |v: &[[f32; 3]]| v.iter().flatten().copied().collect::<Vec<f32>>();
    let (initial, fin) = (flat(&outcome.initial), flat(&outcome.final_positions));
    if let Some(path) = &a.out {
        let count = a.n * a.n;
        npz::write(
            path,
            &[
                npz::Array {
                    name: "initial",
                    shape: vec![count, 3],
                    data: npz::Data::F32(&initial),
                },
                npz::Array {
                    name: "final",
                    shape: vec![count, 3],
                    data: npz::Data::F32(&fin),
                },
                npz::Array {
                    name: "seconds",
                    shape: vec![1],
                    data: npz::Data::F64(&[outcome.seconds]),
                },
            ],
        )
        .map_err(|e| format!("{}: {e}", path.display()))?;
    }
    let max_z = outcome
        .final_positions
        .iter()
        .map(|p| p[2])
        .fold(f32::NEG_INFINITY, f32::max);
    crate::emit(&format!(
        "{{\"n\": {}, \"seconds\": {:.4}, \"final_max_z\": {max_z:.4}, \"out\": {}}}\n",
        a.n,
        outcome.seconds,
        a.out
            .as_ref()
            .map(|p| format!("\"{}\"", p.display()))
            .unwrap_or_else(|| "null".into())
    ));
    Ok(())
}
