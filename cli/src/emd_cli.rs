//! `tuck emd eval|bench`: the EM*D forward model measured (held-out errors against the no-change baseline,
//! the paper's Fig. 5a check; predictions per second).

use clap::Subcommand;
use std::path::PathBuf;

#[derive(Subcommand)]
pub enum EmdCommand {
    /// Errors on held-out data: last line `{"mse", "mse_no_change", "ratio", "mean_abs_cm", "iou", …}`.
    Eval {
        /// Folder holding depth/ and voxel/ (default: the committed models).
        #[arg(long)]
        model: Option<PathBuf>,
        /// A `tuck sim datagen` folder; without it a fresh held-out set is simulated.
        #[arg(long)]
        data: Option<PathBuf>,
        /// Seed of the generated set (never the training seed).
        #[arg(long)]
        seed: Option<u64>,
        /// Fig. 5a pairs to simulate (0 skips).
        #[arg(long)]
        pairs: Option<usize>,
        #[arg(long)]
        json: bool,
    },
    /// Predictions per second for a batch from one encoded state: last line `{"states_per_s": …}`.
    Bench {
        #[arg(long)]
        model: Option<PathBuf>,
        /// voxel instead of depth.
        #[arg(long)]
        voxel: bool,
        #[arg(long, default_value_t = 64)]
        batch: usize,
        #[arg(long, default_value_t = 1)]
        steps: usize,
        #[arg(long)]
        json: bool,
    },
}

pub fn run(command: EmdCommand) -> Result<(), String> {
    let (line, json) = match command {
        EmdCommand::Eval {
            model,
            data,
            seed,
            pairs,
            json,
        } => {
            let d = tuck_cli::emd::EvalArgs::default();
            let args = tuck_cli::emd::EvalArgs {
                models: model.unwrap_or(d.models.clone()),
                data,
                seed: seed.unwrap_or(d.seed),
                pairs: pairs.unwrap_or(d.pairs),
                ..d
            };
            (tuck_cli::emd::eval(&args)?, json)
        }
        EmdCommand::Bench {
            model,
            voxel,
            batch,
            steps,
            json,
        } => {
            let d = tuck_cli::emd::BenchArgs::default();
            let args = tuck_cli::emd::BenchArgs {
                models: model.unwrap_or(d.models.clone()),
                kind: if voxel {
                    tuck_emd::Kind::Voxel
                } else {
                    tuck_emd::Kind::Depth
                },
                batch,
                steps,
                ..d
            };
            (tuck_cli::emd::bench(&args)?, json)
        }
    };
    if !json {
        eprintln!(
            "{}",
            serde_json::to_string_pretty(&line).unwrap_or_default()
        );
    }
    println!("{line}");
    Ok(())
}
