//! `aibmi train eegnet`: labelled data -> windows -> k-fold EEGNet training -> a decoder directory (ONNX
//! model, seed Kalman filter, manifest), evaluated on held-out files next to the CSP + LDA baseline.

use std::path::{Path, PathBuf};

use aibmi_decoder::config::{KfConfig, ProcessNoise};
use aibmi_decoder::decoder_dir::{DECODER_FORMAT, DecoderDir, DecoderManifest, MODEL_FILE};
use aibmi_decoder::eegnet::EegNetRunner;
use aibmi_decoder::params::KfParams;
use aibmi_decoder::state::{Action, CONSTANT, STATE_DIM};
use aibmi_decoder::stats::SufficientStats;
use aibmi_dsp::DspConfig;
use aibmi_proto::FileError;
use aibmi_proto::files::write;
use nalgebra::DVector;
use serde::Serialize;

use crate::baseline::{CspLda, baseline_windows};
use crate::dataset::{LabelMap, LabelledRaw, WindowSet, WindowSpec, extract, raw::load};
use crate::eegnet::EegNetConfig;
use crate::eegnet::train::{EpochLog, TrainConfig, TrainReport, train_folds};
use crate::error::{LearnError, Within};
use crate::evaluate::{Evaluation, evaluate};

/// The same model in the textbook layer order (for other tools; the decoder serves `model.onnx`).
pub const STANDARD_MODEL_FILE: &str = "model_standard.onnx";

/// Everything `aibmi train eegnet` takes.
#[derive(Debug, Clone)]
pub struct TrainOptions {
    /// Training data (EDF files, recordings, `sim:...`).
    pub data: Vec<String>,
    /// Held-out data, evaluated after training.
    pub holdout: Vec<String>,
    /// Annotation -> class rules for EDF files.
    pub labels: LabelMap,
    /// Preprocessing (the session's DSP).
    pub dsp: DspConfig,
    /// Which windows of each trial.
    pub window: WindowSpec,
    /// Network shape (channels and samples are replaced by the data's).
    pub net: EegNetConfig,
    /// Training constants.
    pub train: TrainConfig,
    /// Kalman filter constants for the seed.
    pub kf: KfConfig,
    /// Output decoder directory.
    pub out: PathBuf,
    /// Run the CSP + LDA baseline on the same split.
    pub baseline: bool,
    /// Draw progress bars.
    pub progress: bool,
}

impl TrainOptions {
    /// SPEC's defaults for everything but the data and the output: no held-out data, no baseline, at most
    /// `max_epochs` epochs per fold.
    pub fn defaults(
        data: Vec<String>,
        out: PathBuf,
        max_epochs: usize,
        progress: bool,
    ) -> TrainOptions {
        TrainOptions {
            data,
            holdout: Vec::new(),
            labels: LabelMap::default(),
            dsp: DspConfig::default(),
            window: WindowSpec::default(),
            net: EegNetConfig::default(),
            train: TrainConfig {
                max_epochs,
                ..TrainConfig::default()
            },
            kf: KfConfig::default(),
            out,
            baseline: false,
            progress,
        }
    }
}

/// One fold's summary for `training.json`.
#[derive(Debug, Clone, Serialize)]
pub struct FoldSummary {
    /// Fold (1-based).
    pub fold: usize,
    /// Training windows.
    pub n_train: usize,
    /// Validation windows.
    pub n_val: usize,
    /// The kept epoch.
    pub best_epoch: usize,
    /// Validation accuracy there.
    pub val_accuracy: f64,
    /// Validation loss there.
    pub val_loss: f64,
    /// Training MSE there.
    pub train_mse: f64,
    /// Validation confusion (rows true).
    pub confusion: Vec<Vec<usize>>,
    /// Epoch log.
    pub epochs: Vec<EpochLog>,
}

/// What training produced (also written as `training.json`).
#[derive(Debug, Clone, Serialize)]
pub struct TrainSummary {
    /// Class names in output order.
    pub classes: Vec<String>,
    /// Channels used.
    pub channels: Vec<String>,
    /// Training windows and trials.
    pub windows: usize,
    /// Trials.
    pub trials: usize,
    /// Per fold.
    pub folds: Vec<FoldSummary>,
    /// The chosen fold (1-based).
    pub chosen_fold: usize,
    /// Wall time of the k-fold training (s).
    pub training_seconds: f64,
    /// EEGNet on the held-out data.
    pub holdout: Option<Evaluation>,
    /// CSP + LDA on the held-out data.
    pub baseline_holdout: Option<Evaluation>,
}

/// Class names of the CNN's outputs.
pub fn class_names() -> Vec<String> {
    Action::ALL
        .iter()
        .map(|a| {
            serde_json::to_value(a)
                .ok()
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or_default()
        })
        .collect()
}

fn load_all(specs: &[String], labels: &LabelMap) -> Result<Vec<LabelledRaw>, LearnError> {
    specs.iter().map(|s| load(s, labels)).collect()
}

fn windows_of(
    raws: &[LabelledRaw],
    dsp: &DspConfig,
    spec: &WindowSpec,
) -> Result<WindowSet, LearnError> {
    let mut set = WindowSet::default();
    for raw in raws {
        set.append(extract(raw, dsp, spec).within(|| format!("windows of {}", raw.name))?)?;
    }
    Ok(set)
}

/// Runs the served model (tract) over a window set: (logits, hidden), k and h per window.
pub fn run_model(model: &Path, set: &WindowSet) -> Result<(Vec<f32>, Vec<f32>), LearnError> {
    let mut runner = EegNetRunner::load(model, 64, set.channels.len(), set.samples)?;
    let out = runner.run_all(&set.data)?;
    Ok((
        out.iter().flat_map(|o| o.logits.iter().copied()).collect(),
        out.iter().flat_map(|o| o.hidden.iter().copied()).collect(),
    ))
}

/// The seed Kalman filter (SPEC 4): states are the prompted one-hot directions, observations the hidden
/// states; C = S R^+, Q = (T - C S^T) / N, the steady-state gain.
pub fn seed_kf(set: &WindowSet, hidden: &[f32], kf: &KfConfig, w: f64) -> KfParams {
    let h = hidden.len() / set.len().max(1);
    let mut stats = SufficientStats::zeros(h);
    for i in 0..set.len() {
        let mut x = DVector::zeros(STATE_DIM);
        x[CONSTANT] = 1.0;
        x[Action::ALL[set.labels[i]].state_index()] = 1.0;
        let y = DVector::from_iterator(h, hidden[i * h..(i + 1) * h].iter().map(|v| f64::from(*v)));
        stats.add(&x, &y, 1.0);
    }
    KfParams::seed(stats, kf, w)
}

fn to_table<T: Serialize>(v: &T) -> Result<toml::Table, LearnError> {
    toml::Table::try_from(v).map_err(|e| LearnError::Config(format!("a setting as TOML: {e}")))
}

/// Trains, writes the decoder directory and evaluates.
pub fn train_decoder(opts: &TrainOptions) -> Result<TrainSummary, LearnError> {
    let classes = class_names();
    let raws = load_all(&opts.data, &opts.labels)?;
    let set = windows_of(&raws, &opts.dsp, &opts.window)?;
    if set.is_empty() {
        return Err(LearnError::Data(format!(
            "no training windows in {:?}",
            opts.data
        )));
    }
    eprintln!(
        "training data: {} windows of {} channels x {} samples from {} trials in {} source(s) ({} skipped: bad channels or settling)",
        set.len(),
        set.channels.len(),
        set.samples,
        set.n_trials(),
        set.source_names.len(),
        set.skipped
    );
    let net = EegNetConfig {
        channels: set.channels.len(),
        samples: set.samples,
        classes: classes.len(),
        ..opts.net.clone()
    };
    let report: TrainReport = train_folds(&set, &net, &opts.train, opts.progress)?;
    let chosen = &report.folds[report.chosen];
    std::fs::create_dir_all(&opts.out).map_err(|e| FileError::new(&opts.out, &e))?;
    let model_path = opts.out.join(MODEL_FILE);
    write(&model_path, chosen.weights.to_onnx())?;
    write(
        &opts.out.join(STANDARD_MODEL_FILE),
        chosen.weights.to_onnx_standard(),
    )?;
    let (_, hidden) = run_model(&model_path, &set)?;
    let w = match opts.kf.process_noise {
        ProcessNoise::One => 1.0,
        ProcessNoise::TrainingMse => chosen.train_mse,
    };
    let params = seed_kf(&set, &hidden, &opts.kf, w);
    let holdout = if opts.holdout.is_empty() {
        None
    } else {
        let held = load_all(&opts.holdout, &opts.labels)?;
        let hset = windows_of(&held, &opts.dsp, &opts.window)?;
        let (logits, _) = run_model(&model_path, &hset)?;
        let eegnet = evaluate(&logits, &hset, &classes);
        let baseline = if opts.baseline {
            let btrain = baseline_windows(&raws, &opts.dsp, &opts.window)?;
            let bheld = baseline_windows(&held, &opts.dsp, &opts.window)?;
            let model = CspLda::fit(&btrain, classes.len(), 3);
            Some(evaluate(&model.scores(&bheld), &bheld, &classes))
        } else {
            None
        };
        Some((eegnet, baseline))
    };
    let summary = TrainSummary {
        classes: classes.clone(),
        channels: set.channels.clone(),
        windows: set.len(),
        trials: set.n_trials(),
        folds: report
            .folds
            .iter()
            .map(|f| FoldSummary {
                fold: f.fold + 1,
                n_train: f.n_train,
                n_val: f.n_val,
                best_epoch: f.best_epoch,
                val_accuracy: f.val_accuracy,
                val_loss: f.val_loss,
                train_mse: f.train_mse,
                confusion: f.confusion.counts.clone(),
                epochs: f.epochs.clone(),
            })
            .collect(),
        chosen_fold: report.chosen + 1,
        training_seconds: report.seconds,
        holdout: holdout.as_ref().map(|h| h.0.clone()),
        baseline_holdout: holdout.and_then(|h| h.1),
    };
    let mut training = toml::Table::new();
    let paths =
        |v: &[String]| toml::Value::Array(v.iter().cloned().map(toml::Value::String).collect());
    training.insert("data".into(), paths(&opts.data));
    training.insert("holdout".into(), paths(&opts.holdout));
    training.insert("windows".into(), toml::Value::Integer(set.len() as i64));
    training.insert("trials".into(), toml::Value::Integer(set.n_trials() as i64));
    training.insert(
        "chosen_fold".into(),
        toml::Value::Integer(summary.chosen_fold as i64),
    );
    training.insert(
        "val_accuracy".into(),
        toml::Value::Float(chosen.val_accuracy),
    );
    training.insert("train_mse".into(), toml::Value::Float(chosen.train_mse));
    training.insert("net".into(), toml::Value::Table(to_table(&net)?));
    training.insert("train".into(), toml::Value::Table(to_table(&opts.train)?));
    training.insert("window".into(), toml::Value::Table(to_table(&opts.window)?));
    training.insert("burn".into(), toml::Value::String("0.22.1".into()));
    if let Some(h) = &summary.holdout {
        training.insert(
            "holdout_window_accuracy".into(),
            toml::Value::Float(h.window_accuracy),
        );
        training.insert(
            "holdout_trial_accuracy".into(),
            toml::Value::Float(h.trial_accuracy),
        );
    }
    let dir = DecoderDir {
        path: opts.out.clone(),
        manifest: DecoderManifest {
            format: DECODER_FORMAT,
            created_by: format!("aibmi {}", env!("CARGO_PKG_VERSION")),
            channels: set.channels.clone(),
            raw_rate_hz: raws[0].info.rate_hz,
            window_rate_hz: set.rate_hz,
            samples: set.samples,
            classes: Action::ALL.to_vec(),
            hidden: net.hidden(),
            kf: opts.kf.clone(),
            dsp: to_table(&opts.dsp)?,
            training,
            syncs: 0,
        },
        params,
    };
    dir.save_to(&opts.out)?;
    let summary_json = serde_json::to_string_pretty(&summary)
        .map_err(|e| LearnError::Model(format!("the training summary as JSON: {e}")))?;
    write(&opts.out.join("training.json"), summary_json)?;
    for f in &report.folds {
        let csv: String = f
            .confusion
            .counts
            .iter()
            .map(|r| {
                r.iter()
                    .map(|v| v.to_string())
                    .collect::<Vec<_>>()
                    .join(",")
                    + "\n"
            })
            .collect();
        write(
            &opts.out.join(format!("confusion_fold{}.csv", f.fold + 1)),
            format!("{}\n{csv}", classes.join(",")),
        )?;
    }
    Ok(summary)
}
