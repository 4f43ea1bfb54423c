//! `aibmi chaos [--minutes 10] [--seed S]`: a simulated robot session in real time with random faults
//! injected (panics, errors, slow handlers, garbage, wrong versions); prints the faults by kind, their
//! recoveries and what was lost, and fails when an invariant broke.

use std::path::{Path, PathBuf};

use aibmi_study::chaos::{
    ChaosOptions, ChaosReport, RECOVERY_LIMIT_MS, STALENESS_LIMIT_MS, plan::LABELS,
};
use anyhow::{Result, bail};
use indicatif::{ProgressBar, ProgressStyle};

/// The command's options.
#[derive(clap::Args, Debug)]
pub struct ChaosArgs {
    /// Minutes of faults.
    #[arg(long, default_value_t = 10.0)]
    pub minutes: f64,
    /// Seed of the faults and of the simulated participant.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Mean time between two faults, seconds.
    #[arg(long, default_value_t = 2.0)]
    pub every_s: f64,
    /// A tick is in step when its screen follows its EEG chunk within this, ms (default: one tick, the
    /// loop not a tick behind).
    #[arg(long, default_value_t = 50.0)]
    pub in_step_ms: f64,
    /// Participant profile (a name or a profile file).
    #[arg(long, default_value = "healthy")]
    pub profile: String,
    /// The decoder directory the session runs (default: the repository's test decoder).
    #[arg(long)]
    pub decoder: Option<PathBuf>,
    /// Where the block's manifest, recording and trials go (default: a new folder under the system's
    /// temporary directory).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Runs the chaos and prints its table; an error when an invariant broke.
pub async fn run(args: &ChaosArgs) -> Result<()> {
    if !(args.minutes > 0.0 && args.every_s > 0.0 && args.in_step_ms > 0.0) {
        bail!("--minutes, --every-s and --in-step-ms must be positive");
    }
    let decoder = match &args.decoder {
        Some(d) => d.clone(),
        None => super::repo_file("tests/fixtures/decoder/decoder.toml")?
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default(),
    };
    let out = args.out.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("aibmi-chaos-{}", std::process::id()))
    });
    let opts = ChaosOptions {
        minutes: args.minutes,
        seed: args.seed,
        profile: args.profile.clone(),
        decoder: std::path::absolute(&decoder)?,
        out: out.clone(),
        every_s: args.every_s,
        in_step_ms: args.in_step_ms,
    };
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template("{spinner} chaos {pos}/{len} s [{bar:30}] {elapsed} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let report = aibmi_study::chaos::run(&opts, &bar).await?;
    bar.finish_and_clear();
    print_report(&report, args.in_step_ms);
    println!("recording and manifest in {}", out.display());
    let broken = report.violations();
    if !broken.is_empty() {
        for b in &broken {
            eprintln!("invariant broken: {b}");
        }
        bail!("{} invariants broken", broken.len());
    }
    println!("every invariant held");
    Ok(())
}

fn ms(v: Option<f64>) -> String {
    v.map_or("-".into(), |v| format!("{v:.1}"))
}

/// The report as the table `docs/results.md` keeps.
pub fn print_report(r: &ChaosReport, in_step_ms: f64) {
    println!(
        "chaos: {} min of faults, seed {}, real time; recovered = restarted, publishing again, and the loop in step (a screen within {in_step_ms} ms of its chunk), timed to the restart or to the first screen in step; limit {RECOVERY_LIMIT_MS} ms",
        r.minutes, r.seed
    );
    println!(
        "{:<14} {:>9} {:>22} {:>12} {:>12}",
        "fault", "injected", "recovered / refused", "median ms", "longest ms"
    );
    for label in LABELS {
        let row = r.rows.get(label).cloned().unwrap_or_default();
        println!(
            "{label:<14} {:>9} {:>22} {:>12} {:>12}",
            row.injected,
            row.recovered,
            ms(row.median_ms()),
            ms(row.longest_ms())
        );
    }
    let injected: u64 = r.rows.values().map(|x| x.injected).sum();
    let recovered: u64 = r.rows.values().map(|x| x.recovered).sum();
    println!("{:<14} {injected:>9} {recovered:>22}", "all");
    println!(
        "longest restart by the supervisor: {:.1} ms; ticks in step: {} of {}; tick lag p50 {:.1} ms, p99 {:.1} ms, worst {:.1} ms",
        r.longest_restart_ms,
        r.ticks.1,
        r.ticks.0,
        r.lag_p50_p99_ms.0,
        r.lag_p50_p99_ms.1,
        r.worst_lag_ms
    );
    println!(
        "messages lost: {} in transport (of {} checked), {} from the recording (of {} read back, over {} recorder failures), {} dropped after failing their actor twice",
        r.lost_in_transport,
        r.messages_heard,
        r.lost_in_recording,
        r.messages_recorded,
        r.recorder_failures,
        r.failed_twice
    );
    println!(
        "rejections reported for the garbage and wrong versions: {}; failures nobody injected: {}",
        r.rejections,
        r.unexpected_failures.len()
    );
    println!(
        "arm: {} statuses, {} outside the envelope; recording read back {} times while written, at worst {:.0} ms behind (limit {STALENESS_LIMIT_MS} ms)",
        r.arm_statuses,
        r.envelope_violations.len(),
        r.tail_reads,
        r.worst_staleness_ms
    );
}
