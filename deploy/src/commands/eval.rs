//! `aibmi eval decoder`: a decoder directory's accuracy on labelled data.

use std::path::Path;

use aibmi_decoder::decoder_dir::DecoderDir;
use aibmi_dsp::DspConfig;
use aibmi_learn::dataset::{WindowSet, WindowSpec, extract, raw::load};
use aibmi_learn::evaluate::evaluate;
use aibmi_learn::train_decoder::{class_names, run_model};
use anyhow::{Context, Result, bail};

use super::label_map;

/// Runs the command.
pub fn decoder(dir: &Path, data: &[String], labels: Option<&Path>, json: bool) -> Result<()> {
    let decoder = DecoderDir::load(dir)?;
    let dsp: DspConfig = decoder
        .manifest
        .dsp
        .clone()
        .try_into()
        .with_context(|| format!("{}: DSP settings", dir.display()))?;
    let window: WindowSpec = decoder
        .manifest
        .training
        .get("window")
        .cloned()
        .map(|v| v.try_into())
        .transpose()?
        .unwrap_or_default();
    let labels = label_map(labels)?;
    let mut set = WindowSet::default();
    for spec in data {
        let raw = load(spec, &labels)?;
        set.append(extract(&raw, &dsp, &window)?)?;
    }
    if set.channels != decoder.manifest.channels {
        bail!(
            "the data gives {} decoding channels, the decoder was trained on {}",
            set.channels.len(),
            decoder.manifest.channels.len()
        );
    }
    if set.is_empty() {
        bail!("no labelled windows in {data:?}");
    }
    let (logits, _) = run_model(&decoder.model_path(), &set)?;
    let e = evaluate(&logits, &set, &class_names());
    if json {
        println!("{}", serde_json::to_string_pretty(&e)?);
    } else {
        println!(
            "window accuracy {:.1} % ({} windows), trial accuracy {:.1} % ({} trials)\n",
            100.0 * e.window_accuracy,
            e.windows,
            100.0 * e.trial_accuracy,
            e.trials
        );
        println!(
            "{}",
            aibmi_learn::metrics::Confusion {
                counts: e.confusion.clone()
            }
            .table(&e.classes)
        );
    }
    Ok(())
}
