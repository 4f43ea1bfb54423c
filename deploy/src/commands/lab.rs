//! `aibmi agent`, `aibmi run --lab` and `aibmi lab certs`: a lab's host agents, a manifest run through
//! them, and the lab's certificates.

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

/// Makes the lab's CA and host certificates in `out` (or renews one host's) and says what goes where.
pub fn certs(lab: &Path, out: &Path, renew: Option<&str>) -> Result<()> {
    let lab = LabFile::load(lab)?;
    let issued = aibmi_study::certs::issue(&lab, out, renew)?;
    if let Some(ca) = &issued.ca {
        println!(
            "lab CA: {} (its key {}: keep it on this PC only)",
            ca.display(),
            out.join(aibmi_study::certs::CA_KEY).display()
        );
    }
    for (host, cert, key, names) in &issued.hosts {
        println!(
            "{host}: {} and {} (valid for {})",
            cert.display(),
            key.display(),
            names.join(", ")
        );
    }
    println!(
        "copy to each PC, into the folder its lab file's [security] certs names: {} and its own HOST.pem and HOST.key",
        aibmi_study::certs::CA_CERT
    );
    Ok(())
}

/// Prints `host`'s generated access control in the lab.
pub fn acl(lab: &Path, host: &str) -> Result<()> {
    let lab = LabFile::load(lab)?;
    lab.check_host(host)?;
    if lab.security.is_none() {
        anyhow::bail!(
            "the lab {} has no [security]: its links are plain and take no access control",
            lab.lab
        );
    }
    println!(
        "{}",
        serde_json::to_string_pretty(&aibmi_study::acl::access_control(&lab, host))?
    );
    Ok(())
}
