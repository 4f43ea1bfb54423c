//! A host's agent (`aibmi agent --lab LAB.toml --host NAME`): one long-lived process per host. It joins
//! the lab's Zenoh network with its host's endpoints, announces itself, serves the files of its work
//! folder, and runs what a coordinator sends it (a block's share of actors) under its supervisor.

use std::path::{Path, PathBuf};
use std::time::Duration;

use aibmi_proto::PROTOCOL_VERSION;
use aibmi_runtime::transfer::{fetch_file_to, serve_files, sha256_hex};
use aibmi_runtime::{
    AbortOnDrop, AgentHello, LabKeys, RestartPolicy, ZenohConfig, announce_agent, open_session,
    publish_raw, refuse_second_agent, run_nodes_until, subscribe_raw, token_alive, watch_token,
};

use aibmi_learn::train_decoder::train_decoder;
use aibmi_runtime::refusals::{self, Refusal};

use crate::error::{Result, StudyError};
use crate::job::{FileRef, Job, JobReport, TrainedSummary, TrainingJob, Work, training_options};
use crate::lab::LabFile;
use crate::manifest::{ActorConfig, Manifest};

/// How long a file transfer may take.
pub(crate) const FETCH_TIMEOUT: Duration = Duration::from_secs(60);

/// Runs `host`'s agent of `lab` until the process is stopped, with `work` as its folder (created).
pub async fn run_agent(lab: &LabFile, host: &str, work: &Path) -> Result<()> {
    lab.check_host(host)?;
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
    let zenoh = lab.zenoh_of(host).unwrap_or_default();
    tracing::info!(
        host,
        zenoh = aibmi_runtime::ZENOH_FEATURES,
        tls = zenoh.tls.is_some(),
        "agent starting"
    );
    if let Some(tls) = &zenoh.tls {
        crate::certs::check_host_files(tls, host)?;
    }
    let probe = open_session(&ZenohConfig {
        listen: Vec::new(),
        connect: zenoh.listen.iter().chain(&zenoh.connect).cloned().collect(),
        lease_ms: zenoh.lease_ms,
        tls: zenoh.tls.clone(),
        access_control: zenoh.access_control.clone(),
    })
    .await?;
    let refused = refuse_second_agent(&probe, &keys, &hello, Duration::from_secs(1)).await;
    let _ = probe.close().await;
    refused?;
    let mut shutdown = shutdown_signal();
    while serve(lab, host, &work, &hello, &mut shutdown).await? == Served::Rejoin {
        tracing::warn!(
            host,
            "the coordinator asked: leaving the lab's network to join it again"
        );
    }
    tracing::info!(host, "agent stopped");
    Ok(())
}

/// How [`serve`] ended.
#[derive(Debug, PartialEq)]
enum Served {
    /// The agent is stopping.
    Stopped,
    /// The coordinator asked the agent to join again with a new session.
    Rejoin,
}

/// Joins the lab's network with a new Zenoh session and runs the coordinators' jobs, one at a time,
/// until the agent stops or is asked to rejoin.
async fn serve(
    lab: &LabFile,
    host: &str,
    work: &Path,
    hello: &AgentHello,
    shutdown: &mut tokio::sync::watch::Receiver<bool>,
) -> Result<Served> {
    let keys = LabKeys::new(&lab.lab)?;
    let session = open_session(&lab.zenoh_of(host).unwrap_or_default()).await?;
    // taking jobs and serving files before announcing: a coordinator that hears the hello may send at once
    let files = serve_files(&session, &keys.files(host), work.to_path_buf()).await?;
    let (jobs_sub, jobs) = subscribe_raw(&session, &keys.job(host)).await?;
    let presence =
        announce_agent(&session, &keys, hello.clone(), Duration::from_millis(500)).await?;
    tracing::info!(lab = %lab.lab, host, work = %work.display(), "agent ready");
    let _refusals_logged = AbortOnDrop(tokio::spawn(log_refusals(lab.clone(), host.to_owned())));
    let lost_after = Duration::from_secs_f64(lab.lost_host_s);
    let mut served = Served::Stopped;
    // a job of another coordinator that came while one ran: taken once that one has stopped
    let deferred = Deferred::default();
    loop {
        let waiting = deferred
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .take();
        let bytes = match waiting {
            Some(bytes) => bytes,
            None => tokio::select! {
                m = jobs.recv_async() => match m {
                    Ok((_, bytes)) => bytes,
                    Err(_) => break,
                },
                _ = shutdown.wait_for(|s| *s) => break,
            },
        };
        let job: Job = match serde_json::from_slice(&bytes) {
            Ok(j) => j,
            Err(e) => {
                tracing::warn!(host, "a job that is not one was refused: {e}");
                continue;
            }
        };
        match job.work {
            Work::Stop { job: other } => {
                tracing::info!(host, job = other, "a stop for a job not running here");
                continue;
            }
            Work::Rejoin => {
                served = Served::Rejoin;
                break;
            }
            _ => {}
        }
        let (id, run) = (job.id, job.run.clone());
        tracing::info!(host, job = id, run = %run, "job started");
        let token = keys.coordinator(&run);
        let (_watch, coordinator) = watch_token(&session, &token).await?;
        let watch = CoordinatorWatch {
            session: session.clone(),
            token,
            changes: coordinator,
        };
        let running = Running {
            id,
            run: run.clone(),
            deferred: deferred.clone(),
        };
        let stop = stop_signal(jobs.clone(), watch, shutdown.clone(), running, lost_after);
        let refused_before = refusals::observed();
        let mut report = run_job(&session, &keys, host, work, job, stop)
            .await
            .unwrap_or_else(|e| JobReport {
                id,
                host: host.to_owned(),
                error: Some(e.to_string()),
                root: String::new(),
                outputs: Vec::new(),
                trained: None,
                refusals: Vec::new(),
            });
        report.refusals = named(refusals::since(&refused_before, &refusals::observed()), lab);
        tracing::info!(host, job = id, error = ?report.error, "job ended");
        let text = serde_json::to_vec(&report)
            .map_err(|e| StudyError::Format(format!("a job report as JSON: {e}")))?;
        publish_raw(&session, &keys.report(host), text).await?;
        if *shutdown.borrow() {
            break;
        }
    }
    drop((presence, jobs_sub, files));
    if let Err(e) = session.close().await {
        tracing::warn!(host, "closing the session: {e}");
    }
    Ok(served)
}

/// `refusals` with each peer named by its lab host, where its certificate gave one.
fn named(refusals: Vec<Refusal>, lab: &LabFile) -> Vec<Refusal> {
    let hosts: Vec<String> = lab.hosts.keys().cloned().collect();
    refusals
        .into_iter()
        .map(|r| match r.host_among(&hosts) {
            Some(h) => Refusal {
                peer: h.to_owned(),
                ..r
            },
            None => r,
        })
        .collect()
}

/// Logs, once a second, what TLS and access control refused since the last look: one warning per
/// peer and kind of refusal, with how many times and the total so far.
async fn log_refusals(lab: LabFile, host: String) {
    let mut seen = refusals::observed();
    loop {
        tokio::time::sleep(Duration::from_secs(1)).await;
        let now = refusals::observed();
        for new in named(refusals::since(&seen, &now), &lab) {
            tracing::warn!(
                host,
                peer = %new.peer,
                times = new.count,
                "refused: {}",
                new.what
            );
        }
        seen = now;
    }
}

/// Turns true when the process is asked to stop (SIGTERM from the service manager, or Ctrl-C): a job
/// then stops its actors where they are, so that its files are closed, before the agent exits.
fn shutdown_signal() -> tokio::sync::watch::Receiver<bool> {
    let (tx, rx) = tokio::sync::watch::channel(false);
    tokio::spawn(async move {
        let term = async {
            match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
                Ok(mut s) => {
                    s.recv().await;
                }
                Err(e) => {
                    tracing::warn!("SIGTERM cannot be caught: {e}");
                    std::future::pending::<()>().await;
                }
            }
        };
        tokio::select! {
            () = term => tracing::warn!("SIGTERM: stopping"),
            _ = tokio::signal::ctrl_c() => tracing::warn!("Ctrl-C: stopping"),
        }
        let _ = tx.send(true);
    });
    rx
}

/// How an agent follows its job's coordinator: a watch of its liveliness token, and the session to ask
/// for the token again before giving up on it.
struct CoordinatorWatch {
    session: aibmi_runtime::Session,
    token: String,
    changes: flume::Receiver<bool>,
}

/// The latest job of another coordinator that arrived while a job ran (its bytes).
type Deferred = std::sync::Arc<std::sync::Mutex<Option<Vec<u8>>>>;

/// The job an agent runs: its id, its coordinator's run, and where a job of another run waits.
struct Running {
    id: u64,
    run: String,
    deferred: Deferred,
}

/// Completes when the running job must stop, with why: the coordinator asked, its coordinator has
/// been gone for `lost_after` (its process ended or its link is down), or the agent is stopping.
/// An agent runs one job at a time: another job of the same coordinator meanwhile is refused; one of
/// another coordinator (the next session, after this one's coordinator died) waits, and is taken once
/// this job has stopped. Before a gone coordinator stops the job, its token is asked for once more:
/// after a link flap a watch may miss its return.
async fn stop_signal(
    jobs: flume::Receiver<(String, Vec<u8>)>,
    watch: CoordinatorWatch,
    mut shutdown: tokio::sync::watch::Receiver<bool>,
    running: Running,
    lost_after: Duration,
) -> String {
    let id = running.id;
    // gone until its token is seen: a coordinator that died before the job arrived stops it too
    let mut gone = Some(std::time::Instant::now());
    let mut watching = true;
    let mut tick = tokio::time::interval(Duration::from_millis(250));
    loop {
        tokio::select! {
            _ = shutdown.wait_for(|s| *s) => return "its agent was stopped (SIGTERM)".into(),
            m = jobs.recv_async() => {
                let Ok((_, bytes)) = m else { continue };
                match serde_json::from_slice::<Job>(&bytes) {
                    Ok(Job { work: Work::Stop { job }, .. }) if job == id => {
                        return "stopped by the coordinator".into();
                    }
                    Ok(job) if job.run != running.run && !matches!(job.work, Work::Stop { .. }) => {
                        tracing::warn!(job = id, next = job.id, run = %job.run, "a job of another coordinator waits until this one stops");
                        *running
                            .deferred
                            .lock()
                            .unwrap_or_else(std::sync::PoisonError::into_inner) = Some(bytes);
                    }
                    Ok(_) => tracing::warn!(job = id, "another job while this one runs was refused"),
                    Err(e) => tracing::warn!("a job that is not one was refused: {e}"),
                }
            }
            alive = watch.changes.recv_async(), if watching => match alive {
                Ok(true) => gone = None,
                Ok(false) => {
                    tracing::warn!(job = id, "the coordinator left the network");
                    gone = Some(std::time::Instant::now());
                }
                Err(_) => watching = false,
            },
            _ = tick.tick() => {
                if gone.is_some_and(|at| at.elapsed() >= lost_after) {
                    if token_alive(&watch.session, &watch.token, Duration::from_secs(1)).await.unwrap_or(false) {
                        tracing::warn!(job = id, "the coordinator answers after all: its return was not heard");
                        gone = None;
                        continue;
                    }
                    tracing::error!(job = id, "the coordinator has been gone for {} s: stopping the job", lost_after.as_secs_f64());
                    return format!("its coordinator was gone for {} s", lost_after.as_secs_f64());
                }
            }
        }
    }
}

/// The run's folder under the work folder (`runs/<run>`), or `None` for a run name that is not one plain
/// path component.
fn run_root(run: &str) -> Option<PathBuf> {
    let mut parts = Path::new(run).components();
    match (parts.next(), parts.next()) {
        (Some(std::path::Component::Normal(_)), None) => Some(Path::new("runs").join(run)),
        _ => None,
    }
}

/// Fetches the job's inputs, does its work, and lists what it wrote.
async fn run_job(
    session: &aibmi_runtime::Session,
    keys: &LabKeys,
    host: &str,
    work: &Path,
    job: Job,
    stop: impl std::future::Future<Output = String>,
) -> Result<JobReport> {
    let Some(root) = run_root(&job.run) else {
        return Err(StudyError::Options(format!(
            "run {:?}: not a folder name",
            job.run
        )));
    };
    let dir = work.join(&root);
    for input in &job.inputs {
        let dest = dir.join(&input.path);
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
    let (written, trained, stopped) = match job.work {
        Work::Block { manifest, life } => {
            let (written, stopped) = run_share(session, host, &dir, &manifest, life, stop).await?;
            (written, None, stopped)
        }
        Work::Train(t) => {
            let (written, summary) = train(&dir, t).await?;
            (written, Some(summary), None)
        }
        Work::Check { manifest } => {
            check_share(host, &dir, &manifest)?;
            (Vec::new(), None, None)
        }
        Work::Stop { .. } | Work::Rejoin => (Vec::new(), None, None),
    };
    let outputs = written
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
        .collect::<Result<Vec<_>>>()?;
    Ok(JobReport {
        id: job.id,
        host: host.to_owned(),
        error: stopped,
        root: root.display().to_string(),
        outputs,
        trained,
        refusals: Vec::new(),
    })
}

/// Fails, naming each actor and what this host lacks for it, when the host cannot run its actors of
/// `manifest`.
fn check_share(host: &str, dir: &Path, manifest: &str) -> Result<()> {
    let mut manifest = Manifest::parse(manifest)?;
    manifest.place_inputs(dir);
    let lacks: Vec<String> = manifest
        .actors_of(Some(host))?
        .iter()
        .filter_map(|name| {
            manifest.actors[name]
                .check_host()
                .err()
                .map(|why| format!("{name}: {why}"))
        })
        .collect();
    if lacks.is_empty() {
        Ok(())
    } else {
        Err(StudyError::Block(format!(
            "cannot run its share of the block: {}",
            lacks.join("; ")
        )))
    }
}

/// Runs this host's actors of `manifest` in `dir`, in their `life` (0 at the block's start, more when
/// the host came back mid-block: they start from what they saved), until they finish or until `stop`
/// says why they must stop where they are; returns the files they wrote, and the why.
async fn run_share(
    session: &aibmi_runtime::Session,
    host: &str,
    dir: &Path,
    manifest: &str,
    life: u32,
    stop: impl std::future::Future<Output = String>,
) -> Result<(Vec<PathBuf>, Option<String>)> {
    let mut manifest = Manifest::parse(manifest)?;
    crate::resume::keep_arm_state(&mut manifest);
    manifest.place_outputs(dir);
    manifest.place_inputs(dir);
    if life > 0 {
        crate::resume::start_from_saved(&mut manifest);
    }
    let names = manifest.actors_of(Some(host))?;
    let mut specs = manifest.specs(&names);
    for spec in &mut specs {
        spec.first_epoch = life;
    }
    let keys_of = aibmi_proto::SessionKeys::new(&manifest.file.session)?;
    let why = std::sync::Mutex::new(None);
    let report = run_nodes_until(
        session,
        &keys_of,
        manifest.file.clock,
        specs,
        RestartPolicy::default(),
        async {
            let reason = stop.await;
            *why.lock().unwrap_or_else(|p| p.into_inner()) = Some(reason);
        },
    )
    .await?;
    if let Some(actor) = report.gave_up {
        return Err(StudyError::Block(format!(
            "actor {actor} on {host} failed too often"
        )));
    }
    let mut paths: Vec<PathBuf> = Vec::new();
    for name in &names {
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
            ActorConfig::Viz(v) => {
                if let aibmi_viz::RerunTarget::Save { path } = &v.target {
                    paths.push(path.clone());
                }
            }
            _ => {}
        }
    }
    let why = why.into_inner().unwrap_or_else(|p| p.into_inner());
    Ok((paths, why.filter(|_| report.stopped)))
}

/// Trains EEGNet + KF as the session does between blocks; returns the decoder's files and the figures.
async fn train(dir: &Path, t: TrainingJob) -> Result<(Vec<PathBuf>, TrainedSummary)> {
    let dsp: aibmi_dsp::DspConfig = toml::from_str(&t.dsp)
        .map_err(|e| StudyError::Format(format!("the training's DSP: {e}")))?;
    let out = dir.join(&t.out);
    let data = t
        .data
        .iter()
        .map(|d| dir.join(d).display().to_string())
        .collect();
    let opts = training_options(data, out.clone(), dsp, t.max_epochs);
    let summary = tokio::task::spawn_blocking(move || train_decoder(&opts))
        .await
        .map_err(|e| StudyError::Block(format!("the training stopped: {e}")))??;
    Ok((files_under(&out), TrainedSummary::of(&summary)))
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_is_one_folder_under_runs_and_nothing_that_leaves_the_work_folder() {
        assert_eq!(run_root("123-456"), Some(PathBuf::from("runs/123-456")));
        for bad in ["", "..", "../x", "a/b", "/etc"] {
            assert_eq!(run_root(bad), None, "{bad:?}");
        }
    }
}
