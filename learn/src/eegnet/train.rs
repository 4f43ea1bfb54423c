//! Training EEGNet (SPEC section 3): trial-level k-fold cross-validation; loss 100 x MSE to the one-hot
//! class with balanced class weights; Adam (lr 1e-3, weight decay 1e-4, batch 32); lr x 0.1 when the
//! validation accuracy stalls, early stop when the validation loss stalls; the best epoch of each fold is
//! kept and the fold with the best validation accuracy is chosen.

use burn::optim::{AdamConfig, GradientsParams, decay::WeightDecayConfig};
use burn::prelude::*;
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::config::EegNetConfig;
use super::folds::{FoldSplit, assign_folds};
use super::model::{EegNet, Mode, Running, pack_windows};
use super::moments::{WindowMoments, batch_moments, window_moments};
use super::onnx::EegNetWeights;
use crate::dataset::WindowSet;
use crate::metrics::Confusion;

/// Training constants (SPEC section 3 defaults; the authors' code: `max_epochs` 500, patience 100).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    /// Number of folds.
    pub folds: usize,
    /// How trials are dealt to folds.
    pub split: FoldSplit,
    /// Minibatch size.
    pub batch: usize,
    /// Initial learning rate.
    pub lr: f64,
    /// Adam's L2 weight decay.
    pub weight_decay: f64,
    /// Adam's epsilon.
    pub adam_epsilon: f64,
    /// Loss = `loss_scale` x MSE.
    pub loss_scale: f64,
    /// Weight each window by n / (K n_class).
    pub balanced: bool,
    /// Epochs without a better validation accuracy before the lr is multiplied by `lr_factor`.
    pub lr_patience: usize,
    /// The lr reduction factor.
    pub lr_factor: f64,
    /// Epochs without a better validation loss before stopping.
    pub stop_patience: usize,
    /// Upper bound on epochs.
    pub max_epochs: usize,
    /// Seed of initialisation, shuffling and dropout.
    pub seed: u64,
    /// Folds trained at the same time, one thread each (0: all of them). Training every fold at once
    /// keeps both cores busy to the end instead of leaving the last fold to run alone.
    pub parallel_folds: usize,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            folds: 5,
            split: FoldSplit::Blocked,
            batch: 32,
            lr: 1e-3,
            weight_decay: 1e-4,
            adam_epsilon: 1e-8,
            loss_scale: 100.0,
            balanced: true,
            lr_patience: 10,
            lr_factor: 0.1,
            stop_patience: 10,
            max_epochs: 500,
            seed: 1,
            parallel_folds: 0,
        }
    }
}

/// One epoch's numbers.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EpochLog {
    /// 1-based epoch.
    pub epoch: usize,
    /// Mean training loss.
    pub train_loss: f64,
    /// Validation loss.
    pub val_loss: f64,
    /// Validation accuracy (window level).
    pub val_accuracy: f64,
    /// Learning rate used.
    pub lr: f64,
}

/// The outcome of one fold.
#[derive(Debug, Clone)]
pub struct FoldResult {
    /// Fold index.
    pub fold: usize,
    /// Windows trained on and validated on.
    pub n_train: usize,
    /// Validation windows.
    pub n_val: usize,
    /// Per-epoch log.
    pub epochs: Vec<EpochLog>,
    /// The kept (lowest validation loss) epoch.
    pub best_epoch: usize,
    /// Validation accuracy at the kept epoch.
    pub val_accuracy: f64,
    /// Validation loss at the kept epoch.
    pub val_loss: f64,
    /// Training MSE averaged over outputs during the kept epoch (unscaled, dropout on; the paper's KF w).
    pub train_mse: f64,
    /// Validation confusion at the kept epoch.
    pub confusion: Confusion,
    /// The kept model.
    pub weights: EegNetWeights,
}

/// All folds and the chosen one.
#[derive(Debug, Clone)]
pub struct TrainReport {
    /// Per fold.
    pub folds: Vec<FoldResult>,
    /// Index of the chosen fold.
    pub chosen: usize,
    /// Wall time (s).
    pub seconds: f64,
}

/// Windows `members` packed for the forward pass ([`pack_windows`]) as a tensor on `device`.
pub fn batch_tensor(set: &WindowSet, members: &[usize], device: &Device) -> Tensor<2> {
    let data = pack_windows(
        members.iter().map(|&i| set.window(i)),
        set.channels.len(),
        set.samples,
        0,
    );
    let cols = members.len() * set.samples;
    Tensor::from_data(TensorData::new(data, [set.channels.len(), cols]), device)
}

/// Evaluation-mode outputs (logits, hidden) of `weights`' model for windows `members`.
pub fn predict(
    model: &EegNet,
    running: &Running,
    cfg: &EegNetConfig,
    set: &WindowSet,
    members: &[usize],
) -> (Vec<f32>, Vec<f32>) {
    let device = Device::default();
    let mut logits = Vec::new();
    let mut hidden = Vec::new();
    for chunk in members.chunks(256) {
        let x = batch_tensor(set, chunk, &device);
        let f = model.forward(cfg, x, chunk.len(), Mode::Eval(running));
        logits.extend(f.logits.into_data().try_to_vec::<f32>().expect("floats"));
        hidden.extend(f.hidden.into_data().try_to_vec::<f32>().expect("floats"));
    }
    (logits, hidden)
}

fn argmax(v: &[f32]) -> usize {
    v.iter()
        .enumerate()
        .fold((0, f32::NEG_INFINITY), |(bi, bv), (i, x)| {
            if *x > bv { (i, *x) } else { (bi, bv) }
        })
        .0
}

/// Weighted loss (scale x mean over windows of weight x mean over outputs of squared error), the
/// unweighted MSE, and the confusion, from logits.
fn score(
    logits: &[f32],
    labels: &[usize],
    weights: &[f64],
    k: usize,
    scale: f64,
) -> (f64, f64, Confusion) {
    let mut confusion = Confusion::new(k);
    let (mut loss, mut mse) = (0.0, 0.0);
    for (i, &label) in labels.iter().enumerate() {
        let out = &logits[i * k..(i + 1) * k];
        let e: f64 = (0..k)
            .map(|j| {
                let target = if j == label { 1.0 } else { 0.0 };
                (f64::from(out[j]) - target).powi(2)
            })
            .sum::<f64>()
            / k as f64;
        loss += weights[i] * e;
        mse += e;
        confusion.add(label, argmax(out));
    }
    let n = labels.len().max(1) as f64;
    (scale * loss / n, mse / n, confusion)
}

struct FoldJob<'a> {
    fold: usize,
    train: Vec<usize>,
    val: Vec<usize>,
    set: &'a WindowSet,
    moments: &'a [WindowMoments],
    cfg: &'a EegNetConfig,
    tcfg: &'a TrainConfig,
    bar: ProgressBar,
}

fn class_weights(set: &WindowSet, members: &[usize], k: usize, balanced: bool) -> Vec<f64> {
    if !balanced {
        return vec![1.0; k];
    }
    let mut counts = vec![0usize; k];
    for &i in members {
        counts[set.labels[i]] += 1;
    }
    counts
        .iter()
        .map(|&c| {
            if c == 0 {
                0.0
            } else {
                members.len() as f64 / (k as f64 * c as f64)
            }
        })
        .collect()
}

fn run_fold(job: FoldJob<'_>) -> FoldResult {
    let FoldJob {
        fold,
        train,
        val,
        set,
        moments,
        cfg,
        tcfg,
        bar,
    } = job;
    let k = cfg.classes;
    let device = Device::default().autodiff();
    let mut rng = ChaCha8Rng::seed_from_u64(tcfg.seed.wrapping_mul(1000).wrapping_add(fold as u64));
    let mut model = EegNet::init(cfg, &mut rng, &device);
    let mut running = Running::new(cfg);
    let mut optim = AdamConfig::new()
        .with_epsilon(tcfg.adam_epsilon as f32)
        .with_weight_decay(Some(WeightDecayConfig::new(tcfg.weight_decay as f32)))
        .init();
    let cw = class_weights(set, &train, k, tcfg.balanced);
    let val_labels: Vec<usize> = val.iter().map(|&i| set.labels[i]).collect();
    let val_weights: Vec<f64> = val_labels.iter().map(|&l| cw[l]).collect();
    let (c, t) = (set.channels.len(), set.samples);
    let mut lr = tcfg.lr;
    let mut epochs = Vec::new();
    let (mut best_loss, mut best_acc) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut since_loss, mut since_acc) = (0usize, 0usize);
    let mut best: Option<(usize, f64, f64, f64, Confusion, EegNetWeights)> = None;
    let mut order = train.clone();
    for epoch in 1..=tcfg.max_epochs {
        order.shuffle(&mut rng);
        let mut train_loss = 0.0;
        let mut train_mse = 0.0;
        for batch in order.chunks(tcfg.batch) {
            if batch.len() < 2 {
                continue; // batch statistics need two windows
            }
            let n = batch.len();
            let x = batch_tensor(set, batch, &device);
            let m = batch_moments(moments, batch, c, t);
            let mut target = vec![0f32; n * k];
            let mut w = vec![0f32; n];
            for (b, &i) in batch.iter().enumerate() {
                target[b * k + set.labels[i]] = 1.0;
                w[b] = cw[set.labels[i]] as f32;
            }
            let target = Tensor::<2>::from_data(TensorData::new(target, [n, k]), &device);
            let w = Tensor::<2>::from_data(TensorData::new(w, [n, 1]), &device);
            let out = model.forward(
                cfg,
                x,
                n,
                Mode::Train {
                    moments: &m,
                    rng: &mut rng,
                    running: &mut running,
                },
            );
            let sq = (out.logits - target).powi_scalar(2);
            train_mse += f64::from(
                sq.clone()
                    .detach()
                    .mean()
                    .into_data()
                    .try_to_vec::<f32>()
                    .expect("mse")[0],
            ) * n as f64;
            let loss = (sq * w).mean().mul_scalar(tcfg.loss_scale);
            train_loss += f64::from(loss.clone().into_data().try_to_vec::<f32>().expect("loss")[0])
                * n as f64;
            let grads = GradientsParams::from_grads(loss.backward(), &model);
            model = optim.step(lr, model, grads);
        }
        train_loss /= order.len().max(1) as f64;
        train_mse /= order.len().max(1) as f64;
        let valid = model.valid();
        let (logits, _) = predict(&valid, &running, cfg, set, &val);
        let (val_loss, _, confusion) =
            score(&logits, &val_labels, &val_weights, k, tcfg.loss_scale);
        let val_accuracy = confusion.accuracy();
        epochs.push(EpochLog {
            epoch,
            train_loss,
            val_loss,
            val_accuracy,
            lr,
        });
        bar.set_position(epoch as u64);
        tracing::debug!(
            fold = fold + 1,
            epoch,
            train_loss,
            val_loss,
            val_accuracy,
            lr,
            "epoch"
        );
        bar.set_message(format!(
            "val acc {:.1} %  loss {val_loss:.2}  lr {lr:.0e}",
            100.0 * val_accuracy
        ));
        if val_loss < best_loss {
            best_loss = val_loss;
            since_loss = 0;
            best = Some((
                epoch,
                val_accuracy,
                val_loss,
                train_mse,
                confusion,
                EegNetWeights::from_model(&valid, &running, cfg),
            ));
        } else {
            since_loss += 1;
        }
        if val_accuracy > best_acc {
            best_acc = val_accuracy;
            since_acc = 0;
        } else {
            since_acc += 1;
            if since_acc >= tcfg.lr_patience {
                lr *= tcfg.lr_factor;
                since_acc = 0;
            }
        }
        if since_loss >= tcfg.stop_patience {
            break;
        }
    }
    let (best_epoch, val_accuracy, val_loss, train_mse, confusion, weights) =
        best.expect("at least one epoch");
    tracing::info!(
        fold = fold + 1,
        epochs = epochs.len(),
        best_epoch,
        val_accuracy,
        "fold trained"
    );
    bar.finish_with_message(format!(
        "best epoch {best_epoch}: val acc {:.1} %  loss {val_loss:.2}",
        100.0 * val_accuracy
    ));
    FoldResult {
        fold,
        n_train: train.len(),
        n_val: val.len(),
        epochs,
        best_epoch,
        val_accuracy,
        val_loss,
        train_mse,
        confusion,
        weights,
    }
}

/// Trains every fold of `set`; `show` draws progress bars.
pub fn train_folds(
    set: &WindowSet,
    cfg: &EegNetConfig,
    tcfg: &TrainConfig,
    show: bool,
) -> Result<TrainReport, crate::LearnError> {
    cfg.validate()?;
    if set.is_empty() {
        return Err(crate::LearnError::Data("no training windows".into()));
    }
    let started = std::time::Instant::now();
    let n_trials = set.n_trials();
    let mut trial_class = vec![0usize; n_trials];
    for (i, &t) in set.trials.iter().enumerate() {
        trial_class[t] = set.labels[i];
    }
    let k = tcfg.folds.max(2);
    let fold_of = assign_folds(&trial_class, cfg.classes, k, tcfg.split);
    // lagged moments once per window, on both cores
    let per = set.per_window();
    let n = set.len();
    let moments: Vec<WindowMoments> = {
        let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
        let chunk = n.div_ceil(threads);
        std::thread::scope(|s| {
            let handles: Vec<_> = (0..threads)
                .map(|th| {
                    s.spawn(move || {
                        (th * chunk..((th + 1) * chunk).min(n))
                            .map(|i| {
                                window_moments(
                                    &set.data[i * per..(i + 1) * per],
                                    set.channels.len(),
                                    set.samples,
                                    cfg.kernel_1,
                                )
                            })
                            .collect::<Vec<_>>()
                    })
                })
                .collect();
            handles
                .into_iter()
                .flat_map(|h| h.join().expect("moments thread"))
                .collect()
        })
    };
    let multi = MultiProgress::new();
    if !show {
        multi.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let style = ProgressStyle::with_template(
        "fold {prefix} [{elapsed_precise}] {bar:30} epoch {pos:>3} {msg}",
    )
    .expect("template");
    let jobs: Vec<FoldJob> = (0..k)
        .map(|fold| {
            let (val, train): (Vec<usize>, Vec<usize>) =
                (0..n).partition(|&i| fold_of[set.trials[i]] == fold);
            let bar = multi.add(
                ProgressBar::new(tcfg.max_epochs as u64)
                    .with_style(style.clone())
                    .with_prefix(format!("{}", fold + 1)),
            );
            FoldJob {
                fold,
                train,
                val,
                set,
                moments: &moments,
                cfg,
                tcfg,
                bar,
            }
        })
        .collect();
    for job in &jobs {
        if job.val.is_empty() || job.train.is_empty() {
            return Err(crate::LearnError::Data(format!(
                "fold {} has no validation or no training windows ({n_trials} trials for {k} folds)",
                job.fold + 1
            )));
        }
    }
    // a queue of folds served by `parallel_folds` threads
    let workers = if tcfg.parallel_folds == 0 {
        k
    } else {
        tcfg.parallel_folds.min(k)
    };
    let queue = std::sync::Mutex::new(jobs.into_iter());
    let mut folds: Vec<FoldResult> = std::thread::scope(|s| {
        let workers: Vec<_> = (0..workers)
            .map(|_| {
                s.spawn(|| {
                    let mut done = Vec::new();
                    loop {
                        let job = queue.lock().expect("fold queue").next();
                        match job {
                            Some(job) => done.push(run_fold(job)),
                            None => break done,
                        }
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().expect("fold thread"))
            .collect()
    });
    folds.sort_by_key(|f| f.fold);
    let chosen = (0..folds.len())
        .max_by(|&a, &b| {
            folds[a]
                .val_accuracy
                .partial_cmp(&folds[b].val_accuracy)
                .unwrap()
                .then(folds[b].val_loss.partial_cmp(&folds[a].val_loss).unwrap())
        })
        .expect("folds");
    Ok(TrainReport {
        folds,
        chosen,
        seconds: started.elapsed().as_secs_f64(),
    })
}
