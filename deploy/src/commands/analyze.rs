//! `aibmi analyze decodability --session DIR`: the paper's eye-artefact check on a session's day-1
//! center-out data. An 8-way classifier of the radial target from the CNN's hidden state, held out by
//! trial, for the session's decoder (trained on decorrelated data) and for an EEGNet trained on the day's
//! center-out blocks with CLDA (labels: the direction of the target; the eyes follow the target).

use std::path::{Path, PathBuf};

use aibmi_decoder::decoder_dir::DecoderDir;
use aibmi_decoder::eegnet::EegNetRunner;
use aibmi_learn::decodability::{TARGETS, TargetTick, target_accuracy, target_ticks};
use aibmi_learn::train_decoder::{TrainOptions, train_decoder};
use anyhow::{Context, Result, bail};
use serde::Serialize;

/// Folds of the held-out split (by trial).
const FOLDS: usize = 5;

#[derive(Debug, Serialize)]
struct Decodability {
    chance: f64,
    test_blocks: Vec<String>,
    test_trials: usize,
    test_ticks: usize,
    decorrelated_decoder_accuracy: f64,
    center_out_decoder_accuracy: f64,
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

/// Runs the analysis on `session` (an `aibmi session --out` directory).
pub fn decodability(session: &Path, max_epochs: usize, json: bool) -> Result<()> {
    let day1 = session.join("day1");
    let train = recordings(&day1, |n| n.contains("center_out"))?;
    let test = recordings(&day1, |n| n.contains("evaluation"))?;
    if train.is_empty() || test.is_empty() {
        bail!(
            "{} holds no day-1 center-out blocks with CLDA and evaluation blocks (run aibmi session first)",
            day1.display()
        );
    }
    let mut ticks = Vec::new();
    for (i, p) in test.iter().enumerate() {
        ticks.extend(target_ticks(p, i)?);
    }
    if ticks.is_empty() {
        bail!("no radial ticks in {:?}", names(&test));
    }
    let (decorrelated, trials) = target_accuracy(&hidden_of(&ticks), &ticks, FOLDS);
    // an EEGNet trained on center-out data, labelled by the target's direction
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
    let windows: Vec<f32> = ticks
        .iter()
        .flat_map(|k| k.window.iter().copied())
        .collect();
    let hidden_b: Vec<Vec<f64>> = runner
        .run_all(&windows)?
        .iter()
        .map(|o| o.hidden.iter().map(|v| f64::from(*v)).collect())
        .collect();
    let (center_out, _) = target_accuracy(&hidden_b, &ticks, FOLDS);
    let report = Decodability {
        chance: 1.0 / TARGETS as f64,
        test_blocks: names(&test),
        test_trials: trials,
        test_ticks: ticks.len(),
        decorrelated_decoder_accuracy: decorrelated,
        center_out_decoder_accuracy: center_out,
        center_out_training_blocks: names(&train),
        center_out_decoder_val_accuracy: summary.folds[summary.chosen_fold - 1].val_accuracy,
    };
    let path = session.join("analysis").join("decodability.json");
    std::fs::write(&path, serde_json::to_string_pretty(&report)? + "\n")
        .with_context(|| format!("writing {}", path.display()))?;
    if json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "target location (8 radial targets) from the CNN hidden state, {FOLDS}-fold by trial over {} ticks of {} trials ({}):",
            report.test_ticks,
            report.test_trials,
            report.test_blocks.join(", ")
        );
        println!(
            "  decoder trained on decorrelated data:                 {:5.1} %",
            100.0 * decorrelated
        );
        println!(
            "  decoder trained on center-out data (eye artefacts):   {:5.1} %",
            100.0 * center_out
        );
        println!(
            "  chance                                               {:5.1} %",
            100.0 / TARGETS as f64
        );
        println!("written to {}", path.display());
    }
    Ok(())
}
