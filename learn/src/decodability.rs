//! The paper's eye-artefact check (SPEC 11): can the target's location (8 radial targets) be read from
//! the CNN's hidden state? A shrinkage-LDA classifier of the target from each tick's hidden state,
//! cross-validated by trial. The decorrelated decoder should carry no target information (chance 12.5 %);
//! one trained on center-out data, where the eyes follow the target, should.

use std::path::Path;

use crate::error::{LearnError, Within};
use aibmi_proto::{AnyMessage, DecoderOutput, EegWindow, TaskState};

use crate::baseline::lda::ShrinkageLda;

/// Radial targets.
pub const TARGETS: usize = 8;

/// One tick of a center-out block toward a radial target.
#[derive(Debug, Clone)]
pub struct TargetTick {
    /// Which of the 8 targets (0 = right, counter-clockwise every 45 deg).
    pub target: usize,
    /// Trial key (recording, trial number): folds split by it.
    pub trial: (usize, u32),
    /// The window (channels x samples) the tick decoded.
    pub window: Vec<f32>,
    /// The hidden state the session's decoder computed for it.
    pub hidden: Vec<f32>,
}

fn target_index(t: [f64; 2]) -> Option<usize> {
    if t[0].hypot(t[1]) < 1e-6 {
        return None; // the centre target
    }
    let deg = t[1].atan2(t[0]).to_degrees().rem_euclid(360.0);
    Some(((deg / 45.0).round() as usize) % TARGETS)
}

/// The radial ticks of a closed-loop recording: each decoder output with its window and the target shown
/// while it was decoded (the screen before the tick). The windows are the DSP's: recorded ones if the
/// recording kept `dsp/window`, otherwise recomputed from the raw EEG with the same chain (`dsp`), which
/// gives the same windows sample for sample.
pub fn target_ticks(
    path: &Path,
    recording: usize,
    dsp: &aibmi_dsp::DspConfig,
) -> Result<Vec<TargetTick>, LearnError> {
    let mut windows: std::collections::HashMap<u64, EegWindow> = Default::default();
    let mut outputs: Vec<DecoderOutput> = Vec::new();
    let mut states: Vec<TaskState> = Vec::new();
    let mut info: Option<aibmi_proto::StreamInfo> = None;
    let mut chunks: Vec<aibmi_proto::RawChunk> = Vec::new();
    aibmi_recorder::reader::read_recording(path, |m| match m.message.body {
        AnyMessage::EegWindow(w) => {
            windows.insert(w.end_sample, w);
        }
        AnyMessage::DecoderOutput(o) => outputs.push(o),
        AnyMessage::TaskState(s) => states.push(s),
        AnyMessage::StreamInfo(i) => {
            info.get_or_insert(i);
        }
        AnyMessage::RawChunk(c) => chunks.push(c),
        _ => {}
    })
    .within(|| format!("reading {}", path.display()))?;
    if windows.is_empty() {
        let info =
            info.ok_or_else(|| LearnError::Data(format!("{}: no stream info", path.display())))?;
        let mut chain = aibmi_dsp::Chain::new(dsp, &info.channels, info.rate_hz, true)?;
        chunks.sort_by_key(|c| c.first_sample);
        for c in &chunks {
            for w in chain.push(c.first_sample, &c.samples)?.windows {
                windows.insert(w.end_sample, w);
            }
        }
    }
    states.sort_by_key(|s| s.end_sample);
    let mut ticks = Vec::new();
    for o in outputs {
        // the newest screen before this tick
        let i = states.partition_point(|s| s.end_sample < o.end_sample);
        let Some(screen) = i.checked_sub(1).map(|i| &states[i]) else {
            continue;
        };
        let (Some(target), Some(window)) = (
            screen.target.map(<[f64; 2]>::from).and_then(target_index),
            windows.remove(&o.end_sample),
        ) else {
            continue;
        };
        if screen.done {
            continue;
        }
        ticks.push(TargetTick {
            target,
            trial: (recording, screen.trial),
            window: window.samples,
            hidden: o.hidden,
        });
    }
    Ok(ticks)
}

/// Held-out accuracy of an 8-way shrinkage LDA of the target from `features`, `folds`-fold by trial
/// (trials dealt to folds in order); also the number of trials.
pub fn target_accuracy(features: &[Vec<f64>], ticks: &[TargetTick], folds: usize) -> (f64, usize) {
    let mut trials: Vec<(usize, u32)> = ticks.iter().map(|t| t.trial).collect();
    trials.sort_unstable();
    trials.dedup();
    let fold_of = |key: (usize, u32)| trials.binary_search(&key).unwrap_or(0) % folds;
    let (mut right, mut total) = (0usize, 0usize);
    for f in 0..folds {
        let (train, test): (Vec<usize>, Vec<usize>) =
            (0..ticks.len()).partition(|&i| fold_of(ticks[i].trial) != f);
        if train.is_empty() || test.is_empty() {
            continue;
        }
        let x: Vec<Vec<f64>> = train.iter().map(|&i| features[i].clone()).collect();
        let y: Vec<usize> = train.iter().map(|&i| ticks[i].target).collect();
        let lda = ShrinkageLda::fit(&x, &y, TARGETS);
        for &i in &test {
            let s = lda.scores(&features[i]);
            let best = (0..TARGETS)
                .max_by(|&a, &b| s[a].total_cmp(&s[b]))
                .unwrap_or(0);
            right += usize::from(best == ticks[i].target);
            total += 1;
        }
    }
    (right as f64 / total.max(1) as f64, trials.len())
}

/// Accuracies of [`target_accuracy`] with the targets shuffled across trials (each trial keeps one
/// label for all its ticks, so the within-trial dependence of the ticks is kept): the null distribution
/// against which an accuracy is "above chance". `reps` shuffles, reproducible from `seed`.
pub fn permutation_null(
    features: &[Vec<f64>],
    ticks: &[TargetTick],
    folds: usize,
    reps: usize,
    seed: u64,
) -> Vec<f64> {
    use rand::SeedableRng;
    use rand::seq::SliceRandom;
    let mut trials: Vec<((usize, u32), usize)> =
        ticks.iter().map(|t| (t.trial, t.target)).collect();
    trials.sort_unstable();
    trials.dedup();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..reps)
        .map(|_| {
            let mut labels: Vec<usize> = trials.iter().map(|t| t.1).collect();
            labels.shuffle(&mut rng);
            let shuffled: Vec<TargetTick> = ticks
                .iter()
                .map(|t| {
                    let i = trials.partition_point(|k| k.0 < t.trial);
                    TargetTick {
                        target: labels[i],
                        trial: t.trial,
                        window: Vec::new(),
                        hidden: Vec::new(),
                    }
                })
                .collect();
            target_accuracy(features, &shuffled, folds).0
        })
        .collect()
}

/// Features of the decoder's input where the eyes show: each frontal channel's window (`channels` x
/// `samples`, channel-major) averaged in `bins` equal time bins. A ceiling for what a hidden state could
/// know of the eyes.
pub fn frontal_features(
    window: &[f32],
    labels: &[String],
    samples: usize,
    bins: usize,
) -> Vec<f64> {
    let per_bin = (samples / bins.max(1)).max(1);
    let mut f = Vec::new();
    for (c, label) in labels.iter().enumerate() {
        let frontal = label.starts_with("AF")
            || (label.starts_with('F') && !label.starts_with("FC") && !label.starts_with("FT"));
        if !frontal {
            continue;
        }
        let row = &window[c * samples..(c + 1) * samples];
        f.extend(
            row.chunks(per_bin)
                .map(|b| b.iter().map(|v| f64::from(*v)).sum::<f64>() / b.len() as f64),
        );
    }
    f
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn ticks(informative: bool) -> (Vec<Vec<f64>>, Vec<TargetTick>) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let mut feats = Vec::new();
        let mut ticks = Vec::new();
        for trial in 0..80u32 {
            let target = (trial % 8) as usize;
            for _ in 0..20 {
                let mut f: Vec<f64> = (0..16).map(|_| rng.gen_range(-1.0..1.0)).collect();
                if informative {
                    f[target] += 1.5;
                }
                feats.push(f);
                ticks.push(TargetTick {
                    target,
                    trial: (0, trial),
                    window: Vec::new(),
                    hidden: Vec::new(),
                });
            }
        }
        (feats, ticks)
    }

    #[test]
    fn target_information_is_found_only_where_it_is() {
        let (f, t) = ticks(true);
        let (acc, trials) = target_accuracy(&f, &t, 5);
        assert_eq!(trials, 80);
        assert!(acc > 0.6, "informative features: {acc}");
        let (f, t) = ticks(false);
        let (acc, _) = target_accuracy(&f, &t, 5);
        assert!(acc < 0.2, "noise features: {acc}");
    }

    #[test]
    fn the_permutation_null_sits_at_chance_even_for_informative_features() {
        let (f, t) = ticks(true);
        let null = permutation_null(&f, &t, 5, 20, 1);
        let mean = null.iter().sum::<f64>() / null.len() as f64;
        assert!((mean - 0.125).abs() < 0.04, "null mean {mean}");
        let (acc, _) = target_accuracy(&f, &t, 5);
        assert!(null.iter().all(|n| *n < acc), "{null:?} vs {acc}");
    }

    #[test]
    fn frontal_features_bin_the_frontal_channels_only() {
        let labels: Vec<String> = ["AF3", "FC1", "F7", "C3"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let window: Vec<f32> = (0..40).map(|v| v as f32).collect(); // 4 channels x 10 samples
        let f = frontal_features(&window, &labels, 10, 2);
        assert_eq!(f, vec![2.0, 7.0, 22.0, 27.0]);
    }

    #[test]
    fn targets_are_indexed_by_angle() {
        assert_eq!(target_index([0.7, 0.0]), Some(0));
        assert_eq!(target_index([0.0, 0.7]), Some(2));
        assert_eq!(target_index([-0.49, -0.49]), Some(5));
        assert_eq!(target_index([0.49, -0.49]), Some(7));
        assert_eq!(target_index([0.0, 0.0]), None);
    }
}
