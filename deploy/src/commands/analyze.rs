//! `aibmi analyze decodability --session DIR`: the paper's eye-artefact check on a session's day 1. An
//! 8-way classifier of the target's location from the CNN's hidden state, held out by trial, for the
//! session's decoder (trained on decorrelated data) and for an EEGNet trained on all the day's center-out
//! blocks (labels: the direction of the target; the eyes follow the target).
//!
//! The test set that answers the question is the day's decorrelated block: there the prompted action is
//! independent of where the box is and only the eyes follow it, so what a hidden state knows of the
//! location came from the eyes. The evaluation blocks, where the imagined action itself points at the
//! target, are a second test set for the session's decoder (the center-out EEGNet trained on them).

use std::path::{Path, PathBuf};

use aibmi_decoder::decoder_dir::DecoderDir;
use aibmi_decoder::eegnet::EegNetRunner;
use aibmi_learn::decodability::{
    TARGETS, TargetTick, frontal_features, permutation_null, target_accuracy, target_ticks,
};
use aibmi_learn::train_decoder::{TrainOptions, train_decoder};
use anyhow::{Context, Result, bail};
use serde::Serialize;

/// Folds of the held-out split (by trial).
const FOLDS: usize = 5;
/// Label shuffles of the permutation test.
const SHUFFLES: usize = 1000;
/// Time bins per frontal channel in the input features.
const INPUT_BINS: usize = 10;

/// An accuracy against its permutation null (targets shuffled across trials).
#[derive(Debug, Serialize)]
struct Significance {
    accuracy: f64,
    null_mean: f64,
    null_p95: f64,
    /// Fraction of shuffles at least as accurate (with the +1 correction).
    p_value: f64,
}

fn significance(features: &[Vec<f64>], ticks: &[TargetTick], seed: u64) -> Significance {
    let accuracy = target_accuracy(features, ticks, FOLDS).0;
    let mut null = permutation_null(features, ticks, FOLDS, SHUFFLES, seed);
    null.sort_by(f64::total_cmp);
    let above = null.iter().filter(|n| **n >= accuracy).count();
    Significance {
        accuracy,
        null_mean: null.iter().sum::<f64>() / null.len().max(1) as f64,
        null_p95: null[(null.len() * 95 / 100).min(null.len().saturating_sub(1))],
        p_value: (above + 1) as f64 / (null.len() + 1) as f64,
    }
}

/// The two decoders' held-out accuracy on one test set.
#[derive(Debug, Serialize)]
struct TestSet {
    data: String,
    blocks: Vec<String>,
    trials: usize,
    ticks: usize,
    decorrelated_decoder_accuracy: f64,
    /// `None` where the test blocks were its training data.
    center_out_decoder_accuracy: Option<f64>,
    /// The decoder's input itself (frontal channels, binned): how much the eyes left to find.
    frontal_input_accuracy: f64,
}

#[derive(Debug, Serialize)]
struct Decodability {
    chance: f64,
    /// On the decorrelated block (eyes only): the paper's question.
    decorrelated_decoder_accuracy: f64,
    center_out_decoder_accuracy: f64,
    /// Both accuracies on the decorrelated block against their permutation nulls.
    decorrelated_decoder_significance: Significance,
    center_out_decoder_significance: Significance,
    tests: Vec<TestSet>,
    center_out_training_blocks: Vec<String>,
    center_out_decoder_val_accuracy: f64,
}

fn recordings(dir: &Path, filter: impl Fn(&str) -> bool) -> Result<Vec<PathBuf>> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension().is_some_and(|e| e == "mcap")
                && p.file_name().is_some_and(|n| filter(&n.to_string_lossy()))
        })
        .collect();
    out.sort();
    Ok(out)
}

fn names(paths: &[PathBuf]) -> Vec<String> {
    paths
        .iter()
        .filter_map(|p| p.file_stem().map(|s| s.to_string_lossy().to_string()))
        .collect()
}

fn hidden_of(ticks: &[TargetTick]) -> Vec<Vec<f64>> {
    ticks
        .iter()
        .map(|t| t.hidden.iter().map(|v| f64::from(*v)).collect())
        .collect()
}

fn ticks_of(paths: &[PathBuf]) -> Result<Vec<TargetTick>> {
    let mut ticks = Vec::new();
    for (i, p) in paths.iter().enumerate() {
        ticks.extend(target_ticks(p, i, &aibmi_dsp::DspConfig::default())?);
    }
    if ticks.is_empty() {
        bail!("no ticks toward a radial target in {:?}", names(paths));
    }
    Ok(ticks)
}

/// Runs the analysis on `session` (an `aibmi session --out` directory).
pub fn decodability(session: &Path, max_epochs: usize, json: bool) -> Result<()> {
    let day1 = session.join("day1");
    let train = recordings(&day1, |n| {
        n.contains("center_out") || n.contains("evaluation")
    })?;
    let test_sets = [
        (
            "decorrelated (action independent of the target)",
            recordings(&day1, |n| n.contains("decorrelated"))?,
        ),
        (
            "center-out evaluation (action toward the target)",
            recordings(&day1, |n| n.contains("evaluation"))?,
        ),
    ];
    if train.is_empty() || test_sets.iter().any(|(_, p)| p.is_empty()) {
        bail!(
            "{} needs day-1 decorrelated, center-out (CLDA) and evaluation blocks (run aibmi session first)",
            day1.display()
        );
    }
    // an EEGNet trained on the day's center-out data, labelled by the target's direction
    let out = session.join("analysis").join("center-out-trained");
    let summary = train_decoder(&TrainOptions::defaults(
        train
            .iter()
            .map(|p| format!("targets:{}", p.display()))
            .collect(),
        out.clone(),
        max_epochs,
        !json,
    ))?;
    let dir = DecoderDir::load(&out)?;
    let (c, t) = (dir.manifest.channels.len(), dir.manifest.samples);
    let mut runner = EegNetRunner::load(&dir.model_path(), 64, c, t)?;
    let mut tests = Vec::new();
    let mut significances = Vec::new();
    for (data, paths) in &test_sets {
        let ticks = ticks_of(paths)?;
        let (decorrelated, trials) = target_accuracy(&hidden_of(&ticks), &ticks, FOLDS);
        let windows: Vec<f32> = ticks
            .iter()
            .flat_map(|k| k.window.iter().copied())
            .collect();
        let hidden_b: Vec<Vec<f64>> = runner
            .run_all(&windows)?
            .iter()
            .map(|o| o.hidden.iter().map(|v| f64::from(*v)).collect())
            .collect();
        let trained_on = paths.iter().any(|p| train.contains(p));
        let center_out = (!trained_on).then(|| target_accuracy(&hidden_b, &ticks, FOLDS).0);
        let frontal: Vec<Vec<f64>> = ticks
            .iter()
            .map(|k| frontal_features(&k.window, &dir.manifest.channels, t, INPUT_BINS))
            .collect();
        let frontal_input = target_accuracy(&frontal, &ticks, FOLDS).0;
        if significances.is_empty() {
            significances.push(significance(&hidden_of(&ticks), &ticks, 1));
            significances.push(significance(&hidden_b, &ticks, 2));
        }
        tests.push(TestSet {
            data: (*data).into(),
            blocks: names(paths),
            trials,
            ticks: ticks.len(),
            decorrelated_decoder_accuracy: decorrelated,
            center_out_decoder_accuracy: center_out,
            frontal_input_accuracy: frontal_input,
        });
    }
    let report = Decodability {
        chance: 1.0 / TARGETS as f64,
        decorrelated_decoder_accuracy: tests[0].decorrelated_decoder_accuracy,
        center_out_decoder_accuracy: tests[0]
            .center_out_decoder_accuracy
            .expect("the decorrelated block is not center-out training data"),
        center_out_decoder_significance: significances.pop().expect("two"),
        decorrelated_decoder_significance: significances.pop().expect("two"),
        tests,
        center_out_training_blocks: names(&train),
        center_out_decoder_val_accuracy: summary.folds[summary.chosen_fold - 1].val_accuracy,
    };
    let path = session.join("analysis").join("decodability.json");
    std::fs::write(&path, serde_json::to_string_pretty(&report)? + "\n")
        .with_context(|| format!("writing {}", path.display()))?;
    if json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    println!(
        "target location (8 targets) from the CNN hidden state, shrinkage LDA {FOLDS}-fold by trial (chance {:.1} %):",
        100.0 / TARGETS as f64
    );
    println!(
        "  {:<50} {:>7} {:>7} {:>13} {:>11} {:>15}",
        "test data", "trials", "ticks", "decorrelated", "center-out", "frontal input"
    );
    for t in &report.tests {
        println!(
            "  {:<50} {:>7} {:>7} {:>12.1}% {:>11} {:>14.1}%",
            t.data,
            t.trials,
            t.ticks,
            100.0 * t.decorrelated_decoder_accuracy,
            t.center_out_decoder_accuracy
                .map_or("(trained)".into(), |a| format!("{:.1}%", 100.0 * a)),
            100.0 * t.frontal_input_accuracy
        );
    }
    for (who, s) in [
        ("decorrelated", &report.decorrelated_decoder_significance),
        ("center-out", &report.center_out_decoder_significance),
    ] {
        println!(
            "  {who:<12} decoder on the decorrelated block: {:.1} % vs {SHUFFLES} trial-label shuffles \
             (mean {:.1} %, 95th percentile {:.1} %): p = {:.3}",
            100.0 * s.accuracy,
            100.0 * s.null_mean,
            100.0 * s.null_p95,
            s.p_value
        );
    }
    println!(
        "  (columns: the session's decoder, trained on decorrelated data; an EEGNet trained on the day's \
         center-out blocks, cardinal targets, validation accuracy {:.1} %)",
        100.0 * report.center_out_decoder_val_accuracy
    );
    println!("written to {}", path.display());
    Ok(())
}
