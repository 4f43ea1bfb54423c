//! The coordinator's side of a lab: run a manifest with each actor on the host the lab places its kind
//! on, through the hosts' agents (`aibmi run --lab LAB.toml --manifest M`).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Component, Path, PathBuf};
use std::time::Duration;

use aibmi_proto::PROTOCOL_VERSION;
use aibmi_runtime::transfer::{fetch_file_to, serve_files, sha256_hex};
use aibmi_runtime::{
    LabKeys, ZenohConfig, ask_agent, open_session, publish_raw, subscribe_raw, watch_agents,
};

use crate::agent::{FETCH_TIMEOUT, files_under};
use crate::error::{Result, StudyError};
use crate::job::{FileRef, Job, JobReport};
use crate::lab::LabFile;
use crate::manifest::{Manifest, ManifestFile};

/// The name the coordinator serves its inputs under.
const COORDINATOR: &str = "coordinator";

/// How long an agent may take to answer its hello.
const HELLO_TIMEOUT: Duration = Duration::from_secs(10);

/// Where an input of the coordinator's lands in every agent's work folder: its relative path, or an
/// absolute one below `abs/`.
fn staged(path: &Path) -> PathBuf {
    if path.is_relative() {
        return Path::new("inputs").join(path);
    }
    let rest: PathBuf = path
        .components()
        .filter(|c| matches!(c, Component::Normal(_)))
        .collect();
    Path::new("inputs").join("abs").join(rest)
}

/// Runs the manifest at `path` on `lab`'s agents and copies what they wrote into `out`. Fails, naming
/// the host, when an agent does not answer, speaks another protocol, or is lost during the run.
pub async fn run_on_lab(lab: &LabFile, path: &Path, out: &Path) -> Result<Vec<JobReport>> {
    let keys = LabKeys::new(&lab.lab)?;
    let loaded = Manifest::load(path)?;
    let file: ManifestFile = lab.place(loaded.file.clone());
    // the inputs, staged where every agent finds them at the same relative path
    let mut manifest = Manifest::parse(
        &toml::to_string(&file)
            .map_err(|e| StudyError::Format(format!("the placed manifest: {e}")))?,
    )?;
    let stage = out.join(".lab-inputs");
    let mut inputs: Vec<FileRef> = Vec::new();
    for input in manifest.inputs() {
        let files = if input.is_dir() {
            files_under(&input)
        } else {
            vec![input.clone()]
        };
        if files.is_empty() {
            return Err(StudyError::Options(format!(
                "{}: an input of the manifest that is not there",
                input.display()
            )));
        }
        for f in files {
            let bytes = std::fs::read(&f).map_err(|e| aibmi_proto::FileError::new(&f, &e))?;
            let rel = staged(&f);
            let dest = stage.join(&rel);
            if let Some(dir) = dest.parent() {
                std::fs::create_dir_all(dir).map_err(|e| aibmi_proto::FileError::new(dir, &e))?;
            }
            aibmi_proto::files::write(&dest, &bytes)?;
            inputs.push(FileRef {
                host: COORDINATOR.into(),
                path: rel.display().to_string(),
                sha256: sha256_hex(&bytes),
            });
        }
    }
    manifest.map_inputs(staged);
    let mut text_file = manifest.file.clone();
    for (name, config) in &manifest.actors {
        if let Some(entry) = text_file.actors.get_mut(name) {
            entry.config = Some(config.to_toml()?);
        }
    }
    let text = toml::to_string(&text_file)
        .map_err(|e| StudyError::Format(format!("the manifest for the agents: {e}")))?;
    // the coordinator is a peer that connects to every host's listening endpoints
    let zenoh = ZenohConfig {
        listen: Vec::new(),
        connect: lab
            .hosts
            .values()
            .flat_map(|h| h.zenoh.listen.iter().cloned())
            .collect(),
    };
    let session = open_session(&zenoh).await?;
    let _served = serve_files(&session, &keys.files(COORDINATOR), stage.clone()).await?;
    let hosts: BTreeSet<String> = manifest
        .file
        .actors
        .values()
        .filter_map(|e| e.host.clone())
        .collect();
    for host in &hosts {
        match ask_agent(&session, &keys, host, HELLO_TIMEOUT).await? {
            None => {
                return Err(StudyError::Options(format!(
                    "no agent answers for host {host} (endpoints {:?}) within {} s: start `aibmi agent --lab ... --host {host}` there",
                    lab.hosts[host].zenoh,
                    HELLO_TIMEOUT.as_secs()
                )));
            }
            Some(h) if h.protocol != PROTOCOL_VERSION => {
                return Err(StudyError::Options(format!(
                    "host {host}'s agent ({}) speaks protocol {}, this coordinator {PROTOCOL_VERSION}: install the same build on every host",
                    h.build, h.protocol
                )));
            }
            Some(_) => {}
        }
    }
    let (_watch, agents) = watch_agents(&session, &keys).await?;
    let mut reports_subs = Vec::new();
    let (tx, reports) = flume::unbounded::<JobReport>();
    for host in &hosts {
        let (sub, rx) = subscribe_raw(&session, &keys.report(host)).await?;
        let tx = tx.clone();
        tokio::spawn(async move {
            while let Ok((_, bytes)) = rx.recv_async().await {
                if let Ok(r) = serde_json::from_slice::<JobReport>(&bytes) {
                    let _ = tx.send(r);
                }
            }
        });
        reports_subs.push(sub);
    }
    let id = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64);
    let job = Job {
        id,
        manifest: text,
        inputs,
    };
    let job_bytes = serde_json::to_vec(&job)
        .map_err(|e| StudyError::Format(format!("the job as JSON: {e}")))?;
    for host in &hosts {
        publish_raw(&session, &keys.job(host), job_bytes.clone()).await?;
    }
    let mut done: BTreeMap<String, JobReport> = BTreeMap::new();
    while done.len() < hosts.len() {
        tokio::select! {
            r = reports.recv_async() => {
                let Ok(r) = r else { break };
                if r.id != id || !hosts.contains(&r.host) {
                    continue;
                }
                if let Some(e) = &r.error {
                    return Err(StudyError::Block(format!("host {}: {e}", r.host)));
                }
                done.insert(r.host.clone(), r);
            }
            gone = agents.recv_async() => {
                if let Ok((host, false)) = gone
                    && hosts.contains(&host)
                    && !done.contains_key(&host)
                {
                    return Err(StudyError::Block(format!(
                        "host {host} was lost during the run (its agent left the network)"
                    )));
                }
            }
        }
    }
    for r in done.values() {
        for f in &r.outputs {
            fetch_file_to(
                &session,
                &keys.files(&f.host),
                &f.path,
                &f.sha256,
                FETCH_TIMEOUT,
                &out.join(&f.path),
            )
            .await
            .map_err(|e| StudyError::Block(format!("fetching an output: {e}")))?;
        }
    }
    Ok(done.into_values().collect())
}
