//! `aibmi lsl pull`: resolve an LSL stream and pull frames (checks a lab's amplifier stream).

use aibmi_amplifier::Source;
use aibmi_amplifier::lsl::LslSource;
use anyhow::{Result, bail};
use std::path::Path;
use std::time::{Duration, Instant};

/// Pulls `frames` frames and prints the stream description and what arrived, as JSON.
pub fn pull(name: &str, frames: usize, library: Option<&Path>, timeout_s: f64) -> Result<()> {
    let mut source = LslSource::open(name, library, timeout_s)?;
    let c = source.info().channels.len();
    let mut data = Vec::with_capacity(frames * c);
    let deadline = Instant::now() + Duration::from_secs_f64(timeout_s);
    while data.len() < frames * c {
        if Instant::now() > deadline {
            bail!(
                "only {} of {frames} frames within {timeout_s} s",
                data.len() / c
            );
        }
        match source.read(frames - data.len() / c, &mut data)? {
            aibmi_amplifier::ReadOutcome::Frames(_) => {}
            aibmi_amplifier::ReadOutcome::Pending => std::thread::sleep(Duration::from_millis(2)),
            aibmi_amplifier::ReadOutcome::End => break,
        }
    }
    let info = source.info();
    let first: Vec<f32> = data.iter().take(c).copied().collect();
    let last: Vec<f32> = data
        .iter()
        .skip(data.len().saturating_sub(c))
        .copied()
        .collect();
    let out = serde_json::json!({
        "source": info.source,
        "rate_hz": info.rate_hz,
        "labels": info.channels.iter().map(|ch| ch.label.clone()).collect::<Vec<_>>(),
        "frames": data.len() / c.max(1),
        "first_frame": first,
        "last_frame": last,
    });
    println!("{out}");
    Ok(())
}
