//! `aibmi dsp`: the online DSP chain, run offline over a file.

use aibmi_dsp::{Chain, DspConfig, Until};
use anyhow::{Context, Result};
use npyz::WriterBuilder;
use std::path::Path;

/// The stage to stop after.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum Stage {
    /// Low-pass, high-pass, notches and band-pass (SPEC 2.1-2.4).
    Filter,
    /// + the spatial Laplacian.
    Laplacian,
    /// + running RMS normalisation.
    Normalize,
    /// + resampling to the window rate (everything).
    Resample,
}

/// Runs the chain over `input` and writes the output as float64 channels x samples.
pub fn run(
    input: &Path,
    out: &Path,
    stage: Stage,
    decoding_channels: bool,
    config: Option<&Path>,
) -> Result<()> {
    let config: DspConfig = match config {
        Some(p) => toml::from_str(
            &std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?,
        )
        .with_context(|| format!("DSP config {}", p.display()))?,
        None => DspConfig::default(),
    };
    let rec = aibmi_amplifier::edf::read_edf(input)?;
    let mut chain = Chain::new(
        &config,
        &rec.info.channels,
        rec.info.rate_hz,
        decoding_channels,
    )?;
    for skipped in &chain.design().skipped {
        eprintln!("warning: {skipped}");
    }
    let until = match stage {
        Stage::Filter => Until::Filter,
        Stage::Laplacian => Until::Laplacian,
        Stage::Normalize => Until::Normalize,
        Stage::Resample => Until::Resample,
    };
    let (output, rate) = chain.run_offline(&rec.data, until);
    let c = chain.labels().len();
    let n = output.len() / c;
    let mut w = npyz::WriteOptions::<f64>::new()
        .default_dtype()
        .shape(&[c as u64, n as u64])
        .writer(std::io::BufWriter::new(
            std::fs::File::create(out).with_context(|| format!("creating {}", out.display()))?,
        ))
        .begin_nd()?;
    for ch in 0..c {
        w.extend((0..n).map(|t| output[t * c + ch]))?;
    }
    w.finish()?;
    eprintln!(
        "wrote {} ({c} channels x {n} samples at {rate} Hz, after stage {stage:?})",
        out.display()
    );
    Ok(())
}
