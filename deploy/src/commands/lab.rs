//! `aibmi agent` and `aibmi run --lab`: a lab's host agents, and a manifest run through them.

use std::path::Path;

use aibmi_study::lab::LabFile;
use anyhow::Result;

/// Runs this host's agent until the process is stopped.
pub async fn agent(lab: &Path, host: &str, work: &Path) -> Result<()> {
    let lab = LabFile::load(lab)?;
    Ok(aibmi_study::agent::run_agent(&lab, host, work).await?)
}

/// Runs `manifest` on the lab's agents and prints where each host's outputs went.
pub async fn run(lab: &Path, manifest: &Path, out: &Path) -> Result<()> {
    let lab = LabFile::load(lab)?;
    let reports = aibmi_study::coordinator::run_on_lab(&lab, manifest, out).await?;
    for r in &reports {
        println!("{}: done, {} file(s)", r.host, r.outputs.len());
        for f in &r.outputs {
            println!("  {}", out.join(&f.path).display());
        }
    }
    Ok(())
}
