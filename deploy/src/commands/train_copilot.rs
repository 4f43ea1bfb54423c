//! `aibmi train copilot`: recurrent PPO on the surrogate-user environment (SPEC 8; some environments may
//! run simulated EEG participants with their decoders instead), with a progress bar,
//! a periodic evaluation, the best model kept and exported to ONNX, a CSV of returns and success, and a
//! final check on 100 center-out-and-back trials with the 2 s hold.

use std::path::PathBuf;

use aibmi_learn::copilot::eeg_user::{EegParticipant, LoadedParticipant};
use aibmi_learn::copilot::export::ActorWeights;
use aibmi_learn::copilot::pool::TRAINING_BLOCKS;
use aibmi_learn::copilot::ppo::{
    ParticipantEval, PpoConfig, evaluate, evaluate_participants, train,
};
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

/// The command's options.
#[derive(Debug, Clone, clap::Args)]
pub struct TrainCopilotArgs {
    /// Environment steps.
    #[arg(long, default_value_t = 1_200_000)]
    pub steps: usize,
    /// Output directory: `ppo.onnx`, `training.csv`, `training.json`.
    #[arg(long, default_value = "models/copilot")]
    pub out: PathBuf,
    /// PPO settings (TOML, every key optional; `aibmi_learn::copilot::ppo::PpoConfig`).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// LSTM width H.
    #[arg(long)]
    pub hidden: Option<usize>,
    /// A simulated EEG participant that some training environments run instead of the surrogate:
    /// `PROFILE:SEED:DECODER_DIR`, the decoder trained for that participant (e.g. `healthy:2:OUT/decoders/d1-b03-center_out-day1`
    /// after `aibmi eval copilot --user sim-eeg --profile healthy --seed 2 --out OUT`). Repeat for several.
    #[arg(long = "participant", value_parser = parse_participant)]
    pub participants: Vec<EegParticipant>,
    /// Fraction of the training environments that run a participant.
    #[arg(long)]
    pub participant_fraction: Option<f64>,
}

/// `PROFILE:SEED:DECODER_DIR`.
fn parse_participant(s: &str) -> Result<EegParticipant, String> {
    let mut parts = s.splitn(3, ':');
    let (Some(profile), Some(seed), Some(dir)) = (parts.next(), parts.next(), parts.next()) else {
        return Err(format!("{s:?}: expected PROFILE:SEED:DECODER_DIR"));
    };
    let seed = seed
        .parse()
        .map_err(|e| format!("{s:?}: seed {seed:?}: {e}"))?;
    Ok(EegParticipant {
        profile: profile.to_owned(),
        seed,
        decoder: PathBuf::from(dir),
        share: 1,
    })
}

#[derive(Debug, Serialize)]
struct Summary {
    config: PpoConfig,
    steps: usize,
    wall_s: f64,
    steps_per_s: f64,
    rollout_s: f64,
    update_s: f64,
    eval_s: f64,
    best_step: usize,
    best_eval_success_pct: f64,
    final_trials: usize,
    final_successes: usize,
    final_mean_return: f64,
    /// The same trials with the authors' 10 s trial limit.
    final_10s_successes: usize,
    /// The final check's trials with the participants, if any: trials and successes.
    final_participant_trials: Option<(usize, usize)>,
}

/// Participant environments of the final check (each of [`FINAL_RADIAL`] radial trials), per participant.
const FINAL_PARTICIPANT_ENVS: usize = 4;

/// Trials of the final check: 20 environments of 3 radial trials and the 2 centre trials between them.
const FINAL_ENVS: usize = 20;
const FINAL_RADIAL: usize = 3;
/// The authors' trial limit (s), for the second final check.
const AUTHORS_TIMEOUT_S: f64 = 10.0;

/// Runs the command.
pub fn run(args: &TrainCopilotArgs) -> Result<()> {
    let mut cfg: PpoConfig = super::read_toml(args.config.as_deref())?;
    cfg.total_steps = args.steps;
    if let Some(s) = args.seed {
        cfg.seed = s;
    }
    if let Some(h) = args.hidden {
        cfg.hidden = h;
    }
    cfg.participants.extend(args.participants.iter().cloned());
    if let Some(f) = args.participant_fraction {
        if !(0.0..=1.0).contains(&f) {
            anyhow::bail!("--participant-fraction {f} is not in [0, 1]");
        }
        cfg.participant_fraction = f;
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let bar = ProgressBar::new(cfg.total_steps as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{bar:30}] {pos}/{len} steps {per_sec} eta {eta} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let outcome = train(&cfg, |steps, row| {
        bar.set_position(steps as u64);
        if let Some(r) = row {
            let eeg = r
                .participant_success_pct
                .map_or(String::new(), |p| format!(" (participants {p:.0} %)"));
            let msg = format!(
                "eval {:.0} %{eeg} (return {:.2}), train {:.0} %",
                r.eval_success_pct, r.eval_return, r.train_success_pct
            );
            if bar.is_hidden() {
                // not a terminal (a log file, CI): one line per evaluation instead of the bar
                tracing::info!(step = r.step, steps_per_s = r.steps_per_s as u64, "{msg}");
            }
            bar.set_message(msg);
        }
    })?;
    bar.finish_and_clear();
    let final_eval = evaluate(
        &outcome.best,
        &cfg.env,
        FINAL_ENVS,
        FINAL_RADIAL,
        cfg.seed ^ 0xF1A1,
    );
    let mut authors = cfg.env.clone();
    authors.task.timeout_s = AUTHORS_TIMEOUT_S;
    let final_10s = evaluate(
        &outcome.best,
        &authors,
        FINAL_ENVS,
        FINAL_RADIAL,
        cfg.seed ^ 0xF1A1,
    );
    let final_participants = if cfg.participants.is_empty() {
        None
    } else {
        let loaded = cfg
            .participants
            .iter()
            .map(LoadedParticipant::load)
            .collect::<Result<Vec<_>, _>>()?;
        Some(evaluate_participants(
            &outcome.best,
            &cfg.env,
            &loaded,
            ParticipantEval {
                envs: FINAL_PARTICIPANT_ENVS,
                radial: FINAL_RADIAL,
                seed: cfg.seed ^ 0xF1A1,
                // blocks neither training nor the periodic evaluation ran
                first_block: TRAINING_BLOCKS / 2 + 100,
                threads: cfg.env_threads,
            },
        )?)
    };
    let onnx = args.out.join("ppo.onnx");
    std::fs::write(&onnx, ActorWeights::of(&outcome.best).to_onnx())
        .with_context(|| format!("writing {}", onnx.display()))?;
    let csv_path = args.out.join("training.csv");
    let mut w = csv::Writer::from_path(&csv_path)
        .with_context(|| format!("writing {}", csv_path.display()))?;
    for r in &outcome.log {
        w.serialize(r)?;
    }
    w.flush()?;
    let summary = Summary {
        steps_per_s: outcome.steps as f64 / outcome.wall_s.max(1e-9),
        config: cfg,
        steps: outcome.steps,
        wall_s: outcome.wall_s,
        rollout_s: outcome.rollout_s,
        update_s: outcome.update_s,
        eval_s: outcome.eval_s,
        best_step: outcome.best_step,
        best_eval_success_pct: outcome.best_eval.success_pct(),
        final_trials: final_eval.trials,
        final_successes: final_eval.successes,
        final_mean_return: final_eval.mean_return,
        final_10s_successes: final_10s.successes,
        final_participant_trials: final_participants.map(|e| (e.trials, e.successes)),
    };
    let json = args.out.join("training.json");
    std::fs::write(&json, serde_json::to_string_pretty(&summary)? + "\n")
        .with_context(|| format!("writing {}", json.display()))?;
    println!(
        "{} steps in {:.0} s ({:.0} steps/s; rollouts {:.0} s, updates {:.0} s, evaluations {:.0} s); best evaluation {:.1} % at step {}",
        summary.steps,
        summary.wall_s,
        summary.steps_per_s,
        summary.rollout_s,
        summary.update_s,
        summary.eval_s,
        summary.best_eval_success_pct,
        summary.best_step
    );
    println!(
        "the kept policy on {} surrogate center-out-and-back trials ({} s hold, radius {}, {} s limit): {}/{} acquired, mean return {:.3}",
        final_eval.trials,
        summary.config.env.task.hold_s,
        summary.config.env.task.radius,
        summary.config.env.task.timeout_s,
        final_eval.successes,
        final_eval.trials,
        final_eval.mean_return
    );
    println!(
        "the same trials limited to the authors' {AUTHORS_TIMEOUT_S} s: {}/{} acquired",
        final_10s.successes, final_10s.trials
    );
    if let Some(e) = &final_participants {
        println!(
            "with the {} simulated EEG participants ({} blocks each, same limits): {}/{} acquired, mean return {:.3}",
            summary.config.participants.len(),
            FINAL_PARTICIPANT_ENVS,
            e.successes,
            e.trials,
            e.mean_return
        );
    }
    println!(
        "written: {}, {}, {}",
        onnx.display(),
        csv_path.display(),
        json.display()
    );
    Ok(())
}
