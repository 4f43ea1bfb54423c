//! `aibmi viz inspect FILE.rrd`: what a saved view holds.

use std::path::Path;

use anyhow::Result;

/// Prints the recordings of `file` and the rows of each entity.
pub fn inspect(file: &Path) -> Result<()> {
    let summary = aibmi_viz::rrd::summarize(file)?;
    println!(
        "{}: {} recording(s): {}",
        file.display(),
        summary.recordings.len(),
        summary
            .recordings
            .iter()
            .cloned()
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!("{:<32} {:>10}", "entity", "rows");
    for (entity, rows) in &summary.entities {
        println!("{entity:<32} {rows:>10}");
    }
    Ok(())
}
