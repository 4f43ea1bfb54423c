//! `aibmi bench decoder` and `aibmi bench train`: the decoder tick's latency and the k-fold training
//! time, printed against their budgets.

use std::path::Path;
use std::time::Instant;

use aibmi_decoder::KfConfig;
use aibmi_decoder::decoder_dir::DecoderDir;
use aibmi_decoder::eegnet::EegNetRunner;
use aibmi_decoder::kalman::KalmanFilter;
use aibmi_decoder::params::KfParams;
use aibmi_decoder::state::{CONSTANT, STATE_DIM};
use aibmi_decoder::stats::SufficientStats;
use aibmi_learn::eegnet::{EegNet, EegNetConfig, EegNetWeights, Running};
use aibmi_learn::train_decoder::{TrainOptions, train_decoder};
use anyhow::Result;
use nalgebra::DVector;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The `p` quantile of sorted values.
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

/// Times `ticks` decoder ticks (window -> EEGNet -> KF) on this thread.
pub fn decoder(dir: Option<&Path>, ticks: usize) -> Result<()> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (mut runner, params, kf_cfg, c, t) = match dir {
        Some(d) => {
            let d = DecoderDir::load(d)?;
            let m = &d.manifest;
            (
                EegNetRunner::load(&d.model_path(), 1, m.channels.len(), m.samples)?,
                d.params.clone(),
                m.kf.clone(),
                m.channels.len(),
                m.samples,
            )
        }
        None => {
            let cfg = EegNetConfig::default();
            let device = burn::prelude::Device::default();
            let net = EegNet::init(&cfg, &mut rng, &device);
            let bytes = EegNetWeights::from_model(&net, &Running::new(&cfg), &cfg).to_onnx();
            let mut stats = SufficientStats::zeros(cfg.hidden());
            for i in 0..400 {
                let mut x = DVector::zeros(STATE_DIM);
                x[CONSTANT] = 1.0;
                x[2 + i % 4] = 1.0;
                let y = DVector::from_fn(cfg.hidden(), |_, _| rng.gen_range(-1.0..1.0));
                stats.add(&x, &y, 1.0);
            }
            let kf = KfConfig::default();
            (
                EegNetRunner::from_bytes(&bytes, 1, cfg.channels, cfg.samples)?,
                KfParams::seed(stats, &kf, 1.0),
                kf,
                cfg.channels,
                cfg.samples,
            )
        }
    };
    let mut kf = KalmanFilter::new(&params, &kf_cfg)?;
    let windows: Vec<Vec<f32>> = (0..16)
        .map(|_| (0..c * t).map(|_| rng.gen_range(-2.0..2.0)).collect())
        .collect();
    let mut times = Vec::with_capacity(ticks);
    for i in 0..ticks + 200 {
        let w = &windows[i % windows.len()];
        let started = Instant::now();
        let out = runner.run(w)?;
        let y = DVector::from_iterator(
            out[0].hidden.len(),
            out[0].hidden.iter().map(|v| f64::from(*v)),
        );
        kf.set_position([0.0, 0.0]);
        std::hint::black_box(kf.step(&y)?);
        let dt = started.elapsed().as_secs_f64() * 1e3;
        if i >= 200 {
            times.push(dt);
        }
    }
    times.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let p99 = percentile(&times, 0.99);
    println!(
        "decoder tick ({c} x {t} window -> EEGNet (tract) -> KF), {ticks} ticks on one thread:\n  p50 {:.3} ms  p99 {p99:.3} ms  max {:.3} ms\n  budget 0.5 ms at p99: {:.1}x headroom",
        percentile(&times, 0.5),
        times[times.len() - 1],
        0.5 / p99
    );
    Ok(())
}

/// 5-fold training on `minutes` of the simulated open-loop task.
pub fn train(minutes: f64, profile: &str, seed: u64, out: Option<&Path>) -> Result<()> {
    let tmp = tempfile_dir()?;
    let out = out
        .map(Path::to_path_buf)
        .unwrap_or_else(|| tmp.join("decoder"));
    let started = Instant::now();
    let opts = TrainOptions::defaults(
        vec![format!("sim:{profile}:{seed}:{minutes}")],
        out.clone(),
        aibmi_learn::eegnet::train::TrainConfig::default().max_epochs,
        true,
    );
    let s = train_decoder(&opts)?;
    super::train::print_folds(&s);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let total = started.elapsed().as_secs_f64();
    let epochs: usize = s.folds.iter().map(|f| f.epochs.len()).sum();
    println!(
        "\n{minutes} min simulated open loop ({profile}, seed {seed}): {} windows x {} channels, {} trials\n  5-fold training {:.1} s ({epochs} epochs, {:.2} s of one core per epoch), whole command {total:.1} s (simulation and DSP included)\n  budget 180 s: training {:.2}x, whole command {:.2}x (above 1 is within budget)",
        s.windows,
        s.channels.len(),
        s.trials,
        s.training_seconds,
        s.training_seconds / epochs.max(1) as f64 * cores as f64,
        180.0 / s.training_seconds,
        180.0 / total
    );
    println!(
        "  validation accuracy per fold: {}",
        s.folds
            .iter()
            .map(|f| format!("{:.1} %", 100.0 * f.val_accuracy))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = std::fs::remove_dir_all(&tmp);
    Ok(())
}

fn tempfile_dir() -> Result<std::path::PathBuf> {
    let dir = std::env::temp_dir().join(format!("aibmi-bench-train-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    Ok(dir)
}
