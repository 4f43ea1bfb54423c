//! `aibmi train eegnet`: k-fold EEGNet training into a decoder directory, with held-out evaluation and
//! the CSP + LDA baseline side by side.

use std::path::PathBuf;

use aibmi_decoder::KfConfig;
use aibmi_dsp::DspConfig;
use aibmi_learn::eegnet::EegNetConfig;
use aibmi_learn::eegnet::train::TrainConfig;
use aibmi_learn::evaluate::Evaluation;
use aibmi_learn::train_decoder::{TrainOptions, TrainSummary, train_decoder};
use anyhow::Result;
use serde::{Deserialize, Serialize};

use super::{label_map, read_toml};

/// Arguments of `aibmi train eegnet`.
#[derive(clap::Args, Debug)]
pub struct EegnetArgs {
    /// Training data: EDF files (labels from annotations), .mcap recordings (labels from the trigger
    /// channel) or sim:PROFILE[:SEED[:MINUTES]].
    #[arg(long, num_args = 1.., required = true)]
    pub data: Vec<String>,
    /// The decoder directory to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Held-out data evaluated after training (EEGNet and the CSP + LDA baseline).
    #[arg(long, num_args = 1..)]
    pub holdout: Vec<String>,
    /// Label map (TOML) for EDF annotations; the built-in EEGMMIDB map otherwise.
    #[arg(long)]
    pub labels: Option<PathBuf>,
    /// Training config (TOML with [net], [train], [window], [kf], [dsp] tables); SPEC defaults otherwise.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Seed (overrides the config's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Upper bound on epochs (overrides the config's).
    #[arg(long)]
    pub max_epochs: Option<usize>,
    /// Skip the CSP + LDA baseline.
    #[arg(long)]
    pub no_baseline: bool,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

/// The training config file.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainFile {
    /// Network shape.
    pub net: EegNetConfig,
    /// Optimiser and schedule.
    pub train: TrainConfig,
    /// Trial windows.
    pub window: aibmi_learn::dataset::WindowSpec,
    /// Seed Kalman filter.
    pub kf: KfConfig,
    /// Preprocessing.
    pub dsp: DspConfig,
}

fn line(name: &str, e: &Evaluation) -> String {
    format!(
        "{name:<10} {:>8.1} % {:>8.1} %   ({} windows, {} trials)",
        100.0 * e.window_accuracy,
        100.0 * e.trial_accuracy,
        e.windows,
        e.trials
    )
}

/// Prints each fold's result and confusion, and the chosen fold.
pub fn print_folds(s: &TrainSummary) {
    for f in &s.folds {
        println!(
            "fold {}: best epoch {} of {}, validation accuracy {:.1} % ({} windows)\n{}",
            f.fold,
            f.best_epoch,
            f.epochs.len(),
            100.0 * f.val_accuracy,
            f.n_val,
            aibmi_learn::metrics::Confusion {
                counts: f.confusion.clone()
            }
            .table(&s.classes)
        );
    }
    let chosen = &s.folds[s.chosen_fold - 1];
    println!(
        "chosen fold {} (validation accuracy {:.1} %); {} folds in {:.1} s",
        s.chosen_fold,
        100.0 * chosen.val_accuracy,
        s.folds.len(),
        s.training_seconds
    );
}

/// Prints the held-out comparison.
pub fn print_comparison(s: &TrainSummary) {
    if let Some(h) = &s.holdout {
        println!(
            "\nheld-out accuracy (chance 25 %)\n{:<10} {:>10} {:>10}",
            "model", "window", "trial"
        );
        println!("{}", line("EEGNet", h));
        if let Some(b) = &s.baseline_holdout {
            println!("{}", line("CSP+LDA", b));
        }
    }
}

/// Runs the command.
pub fn eegnet(args: &EegnetArgs) -> Result<()> {
    let mut file: TrainFile = read_toml(args.config.as_deref())?;
    if let Some(seed) = args.seed {
        file.train.seed = seed;
    }
    if let Some(m) = args.max_epochs {
        file.train.max_epochs = m;
    }
    let opts = TrainOptions {
        data: args.data.clone(),
        holdout: args.holdout.clone(),
        labels: label_map(args.labels.as_deref())?,
        dsp: file.dsp,
        window: file.window,
        net: file.net,
        train: file.train,
        kf: file.kf,
        out: args.out.clone(),
        baseline: !args.no_baseline,
        progress: !args.json,
    };
    let summary = train_decoder(&opts)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        print_folds(&summary);
        print_comparison(&summary);
        println!("\nwrote {}", args.out.display());
    }
    Ok(())
}
