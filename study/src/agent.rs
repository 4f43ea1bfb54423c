//! A host's agent (`aibmi agent --lab LAB.toml --host NAME`): one long-lived process per host. It joins
//! the lab's Zenoh network with its host's endpoints, announces itself, serves the files of its work
//! folder, and runs what a coordinator sends it (a block's share of actors) under its supervisor.

use std::path::{Path, PathBuf};
use std::time::Duration;

use aibmi_proto::PROTOCOL_VERSION;
use aibmi_runtime::transfer::{fetch_file_to, serve_files, sha256_hex};
use aibmi_runtime::{
    AgentHello, LabKeys, RestartPolicy, ZenohConfig, announce_agent, open_session, publish_raw,
    refuse_second_agent, run_nodes, subscribe_raw,
};

use crate::error::{Result, StudyError};
use crate::job::{FileRef, Job, JobReport};
use crate::lab::LabFile;
use crate::manifest::{ActorConfig, Manifest};

/// How long a file transfer may take.
pub(crate) const FETCH_TIMEOUT: Duration = Duration::from_secs(60);

/// Runs `host`'s agent of `lab` until the process is stopped, with `work` as its folder (created).
pub async fn run_agent(lab: &LabFile, host: &str, work: &Path) -> Result<()> {
    let Some(entry) = lab.hosts.get(host) else {
        return Err(StudyError::Options(format!(
            "host {host:?} is not in the lab {} (hosts: {:?})",
            lab.lab,
            lab.hosts.keys().collect::<Vec<_>>()
        )));
    };
    std::fs::create_dir_all(work).map_err(|e| aibmi_proto::FileError::new(work, &e))?;
    let work = std::path::absolute(work).map_err(|e| aibmi_proto::FileError::new(work, &e))?;
    let keys = LabKeys::new(&lab.lab)?;
    let hello = AgentHello {
        host: host.to_owned(),
        protocol: PROTOCOL_VERSION,
        build: format!("aibmi {}", env!("CARGO_PKG_VERSION")),
        pid: std::process::id(),
    };
    // before binding the host's endpoints (an agent already there holds them): a peer that only
    // connects, to the host's own endpoints and its peers', asks whether the host has an agent
    let probe = open_session(&ZenohConfig {
        listen: Vec::new(),
        connect: entry
            .zenoh
            .listen
            .iter()
            .chain(&entry.zenoh.connect)
            .cloned()
            .collect(),
    })
    .await?;
    let refused = refuse_second_agent(&probe, &keys, &hello, Duration::from_secs(1)).await;
    let _ = probe.close().await;
    refused?;
    let session = open_session(&entry.zenoh).await?;
    // taking jobs and serving files before announcing: a coordinator that hears the hello may send at once
    let _files = serve_files(&session, &keys.files(host), work.clone()).await?;
    let (_jobs_sub, jobs) = subscribe_raw(&session, &keys.job(host)).await?;
    let _presence = announce_agent(&session, &keys, hello, Duration::from_millis(500)).await?;
    tracing::info!(lab = %lab.lab, host, work = %work.display(), "agent ready");
    while let Ok((_, bytes)) = jobs.recv_async().await {
        let job: Job = match serde_json::from_slice(&bytes) {
            Ok(j) => j,
            Err(e) => {
                tracing::warn!(host, "a job that is not one was refused: {e}");
                continue;
            }
        };
        let id = job.id;
        tracing::info!(host, job = id, "job started");
        let report = match run_job(&session, &keys, host, &work, job).await {
            Ok(outputs) => JobReport {
                id,
                host: host.to_owned(),
                error: None,
                outputs,
            },
            Err(e) => JobReport {
                id,
                host: host.to_owned(),
                error: Some(e.to_string()),
                outputs: Vec::new(),
            },
        };
        tracing::info!(host, job = id, error = ?report.error, "job ended");
        let text = serde_json::to_vec(&report)
            .map_err(|e| StudyError::Format(format!("a job report as JSON: {e}")))?;
        publish_raw(&session, &keys.report(host), text).await?;
    }
    Ok(())
}

/// Fetches the job's inputs, runs this host's actors of its manifest, and lists what they wrote.
async fn run_job(
    session: &aibmi_runtime::Session,
    keys: &LabKeys,
    host: &str,
    work: &Path,
    job: Job,
) -> Result<Vec<FileRef>> {
    for input in &job.inputs {
        let dest = work.join(&input.path);
        let present = std::fs::read(&dest).is_ok_and(|b| sha256_hex(&b) == input.sha256);
        if !present {
            fetch_file_to(
                session,
                &keys.files(&input.host),
                &input.path,
                &input.sha256,
                FETCH_TIMEOUT,
                &dest,
            )
            .await
            .map_err(|e| StudyError::Block(format!("fetching an input: {e}")))?;
        }
    }
    let mut manifest = Manifest::parse(&job.manifest)?;
    manifest.place_outputs(work);
    manifest.place_inputs(work);
    let names = manifest.actors_of(Some(host))?;
    let keys_of = aibmi_proto::SessionKeys::new(&manifest.file.session)?;
    let report = run_nodes(
        session,
        &keys_of,
        manifest.file.clock,
        manifest.specs(&names),
        RestartPolicy::default(),
    )
    .await?;
    if let Some(actor) = report.gave_up {
        return Err(StudyError::Block(format!(
            "actor {actor} on {host} failed too often"
        )));
    }
    outputs_of(&manifest, &names, host, work)
}

/// The files the actors `names` wrote, with their hashes.
fn outputs_of(
    manifest: &Manifest,
    names: &[String],
    host: &str,
    work: &Path,
) -> Result<Vec<FileRef>> {
    let mut paths: Vec<PathBuf> = Vec::new();
    for name in names {
        match &manifest.actors[name] {
            ActorConfig::Recorder(r) => paths.push(r.path.clone()),
            ActorConfig::Referee(r) => {
                paths.extend(r.trials_path.iter().map(|p| aibmi_runtime::newest_part(p)))
            }
            ActorConfig::Clda(c) => {
                if let Some(dir) = &c.save_dir {
                    paths.extend(files_under(dir));
                }
            }
            _ => {}
        }
    }
    paths
        .into_iter()
        .filter(|p| p.is_file())
        .map(|p| {
            let bytes = std::fs::read(&p).map_err(|e| aibmi_proto::FileError::new(&p, &e))?;
            let rel = p.strip_prefix(work).unwrap_or(&p).display().to_string();
            Ok(FileRef {
                host: host.to_owned(),
                path: rel,
                sha256: sha256_hex(&bytes),
            })
        })
        .collect()
}

/// Every file under `dir`, recursively, in name order.
pub fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}
