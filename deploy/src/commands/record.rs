//! `aibmi record inspect` and `aibmi export edf`.

use anyhow::{Context, Result};
use std::path::Path;

/// Prints what a recording holds.
pub fn inspect(file: &Path, json: bool) -> Result<()> {
    // the recorder's errors name the file
    let ins = aibmi_recorder::inspect(file)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&ins)?);
    } else {
        print!("{ins}");
    }
    Ok(())
}

/// Writes the raw EEG of a recording as EDF+ or BDF+.
pub fn export_edf(recording: &Path, out: &Path, bdf: bool) -> Result<()> {
    let s = aibmi_recorder::export_edf::export_edf(recording, out, bdf)
        .with_context(|| format!("exporting {}", recording.display()))?;
    println!(
        "wrote {} ({}): {} channels, {} s at {} Hz",
        out.display(),
        if bdf { "BDF+" } else { "EDF+" },
        s.channels,
        s.records,
        s.rate_hz
    );
    Ok(())
}
