//! `aibmi kf run`: the decoder's Kalman filter and CLDA over recorded arrays.

use std::path::PathBuf;

use aibmi_decoder::config::{CldaConfig, KfConfig};
use aibmi_decoder::decoder_dir::{DecoderDir, MANIFEST_FILE};
use aibmi_decoder::npy::{read_matrix, write_2d};
use aibmi_decoder::offline::{OfflineInputs, OfflineOptions, run_offline};
use aibmi_decoder::params::KfParams;
use anyhow::{Context, Result};

/// Arguments of `aibmi kf run`.
#[derive(clap::Args, Debug)]
pub struct KfRunArgs {
    /// A parameter directory (R, S, T, N, A, W, P, K .npy files) or a decoder directory.
    #[arg(long)]
    pub params: PathBuf,
    /// Observations, ticks x m (.npy).
    #[arg(long)]
    pub obs: PathBuf,
    /// Cursor positions, ticks x 2.
    #[arg(long)]
    pub cursor: PathBuf,
    /// Target positions, ticks x 2.
    #[arg(long)]
    pub target: PathBuf,
    /// 1 on the first tick of each trial, 0 elsewhere (ticks).
    #[arg(long)]
    pub trial_start: PathBuf,
    /// Decoded states, ticks x 7 (.npy, float64).
    #[arg(long)]
    pub out: PathBuf,
    /// Update the statistics on every tick that is not a trial start.
    #[arg(long)]
    pub adapt: bool,
    /// Half-life of the statistics (s); "inf" for none. Default 2000.
    #[arg(long)]
    pub half_life: Option<String>,
    /// Tick length (s); sets lambda. A and W come from the parameter files. Default: the session
    /// clock's tick.
    #[arg(long)]
    pub dt: Option<f64>,
    /// Skip adaptation for this long after each trial start (SPEC 5's session rule is 1 s).
    #[arg(long, default_value_t = 0.0)]
    pub adapt_delay: f64,
    /// Write the final parameters here.
    #[arg(long)]
    pub save_params: Option<PathBuf>,
}

/// Runs the command.
pub fn run(args: &KfRunArgs) -> Result<()> {
    let (params, mut kf) = if args.params.join(MANIFEST_FILE).exists() {
        let d = DecoderDir::load(&args.params)?;
        (d.params, d.manifest.kf)
    } else {
        (KfParams::load(&args.params)?, KfConfig::default())
    };
    kf.dt = args
        .dt
        .unwrap_or_else(|| aibmi_proto::Clock::default().tick_s());
    let half_life_s = match args.half_life.as_deref() {
        None => Some(2000.0),
        Some("inf") | Some("infinite") => None,
        Some(v) => Some(
            v.parse::<f64>()
                .with_context(|| format!("--half-life {v}"))?,
        ),
    };
    let clda = CldaConfig {
        half_life_s,
        adapt_after_s: args.adapt_delay,
        ..CldaConfig::default()
    };
    let read = |p: &PathBuf| read_matrix(p).with_context(|| format!("reading {}", p.display()));
    let start = read(&args.trial_start)?;
    let inputs = OfflineInputs {
        obs: read(&args.obs)?,
        cursor: read(&args.cursor)?,
        target: read(&args.target)?,
        trial_start: start.iter().map(|v| *v != 0.0).collect(),
    };
    let (states, last) = run_offline(
        params,
        &inputs,
        &kf,
        &clda,
        &OfflineOptions { adapt: args.adapt },
    )?;
    write_2d(&args.out, &states)?;
    if let Some(dir) = &args.save_params {
        last.save(dir)?;
    }
    eprintln!(
        "decoded {} ticks{} -> {}",
        states.nrows(),
        if args.adapt { " (adapting)" } else { "" },
        args.out.display()
    );
    Ok(())
}
