//! The coordinator's side of a lab: it connects to every host's agent, sends each one its share of a
//! block (or a training), serves the inputs, watches the agents come and go, and fetches what they wrote.
//! `aibmi run --lab` runs one manifest through it; `aibmi session --lab` a whole study day.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Component, Path, PathBuf};
use std::time::{Duration, Instant};

use aibmi_proto::keys::{CONTROL_RESUME, TASK_STATE};
use aibmi_proto::{Header, Kind, PROTOCOL_VERSION, Resume, SessionKeys};
use aibmi_runtime::transfer::{FileServer, fetch_file_to, serve_files, sha256_hex};
use aibmi_runtime::{
    LabKeys, Session, Subscription, ZenohConfig, agent_alive, announce_coordinator, ask_agent,
    open_session, publish_raw, subscribe_raw, wait_until_alive, wait_until_gone, watch_agents,
};

use crate::agent::{FETCH_TIMEOUT, files_under};
use crate::block_watch::BlockWatch;
use crate::error::{Result, StudyError};
use crate::job::{FileRef, Job, JobReport, TrainedSummary, TrainingJob, Work};
use crate::lab::{LabFile, TRAINING};
use crate::manifest::{Manifest, ManifestFile};
use crate::refused::Refused;
use crate::resume;

/// The name the coordinator serves its inputs under.
const COORDINATOR: &str = "coordinator";

/// How long a share started again on a host that came back may take until its actors are up.
const RESTART_TIMEOUT: Duration = Duration::from_secs(60);

/// How long the coordinator lets a restarted share's subscriptions reach the other hosts before the
/// loop resumes.
const SUBSCRIPTIONS_SETTLE: Duration = Duration::from_millis(500);

/// How long the coordinator waits for the loop to move after `control/resume` before sending it again.
const RESUME_PROGRESS: Duration = Duration::from_secs(3);

/// How many times `control/resume` is sent before the block stops.
const RESUME_ATTEMPTS: u32 = 5;

/// What the job loop handles next.
enum Event {
    /// A host's report.
    Report(JobReport),
    /// An agent came (`true`) or went.
    Agent(String, bool),
    /// Time to look at the hosts that are away.
    Tick,
}

/// How long an agent may take to answer its hello.
const HELLO_TIMEOUT: Duration = Duration::from_secs(10);

/// Where an input of the coordinator's lands under every agent's run folder: its relative path, or an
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

/// What the coordinator knows of a host.
#[derive(Debug, Clone, Copy, PartialEq)]
enum HostState {
    /// Its agent is on the network.
    Up,
    /// Its agent left the network at this time.
    Lost(Instant),
}

/// A coordinator connected to a lab's agents.
pub struct Coordinator {
    lab: LabFile,
    keys: LabKeys,
    session: Session,
    stage: PathBuf,
    _served: FileServer,
    run: String,
    next_id: u64,
    states: BTreeMap<String, HostState>,
    /// Each host's agent process, from its hello: one that comes back with another pid was restarted.
    pids: BTreeMap<String, u32>,
    agents: flume::Receiver<(String, bool)>,
    _watch: Subscription,
    reports: flume::Receiver<JobReport>,
    /// Puts back the reports a stop did not wait for, for the job loop to read.
    report_again: flume::Sender<JobReport>,
    /// Agents' comings and goings a rejoin saw for other hosts, for the job loop to handle.
    held_events: std::collections::VecDeque<(String, bool)>,
    _report_subs: Vec<Subscription>,
    bar: Option<indicatif::ProgressBar>,
    _presence: aibmi_runtime::Token,
    /// What the hosts refused over the jobs so far.
    refused: Refused,
}

impl Coordinator {
    /// Connects to `lab`'s agents of `hosts`, each checked to answer within 10 s and to speak this
    /// build's protocol. Inputs are staged in `stage`.
    pub async fn connect(
        lab: &LabFile,
        hosts: &BTreeSet<String>,
        stage: PathBuf,
    ) -> Result<Coordinator> {
        let keys = LabKeys::new(&lab.lab)?;
        // a peer that connects to every host's listening endpoints, as its host (its certificate and
        // access control)
        let own = lab.zenoh_of(&lab.coordinator).unwrap_or_default();
        let zenoh = ZenohConfig {
            listen: Vec::new(),
            connect: lab
                .hosts
                .values()
                .flat_map(|h| h.zenoh.listen.iter().cloned())
                .collect(),
            lease_ms: Some(lab.lease_ms),
            tls: own.tls,
            access_control: own.access_control,
        };
        if let Some(tls) = &zenoh.tls {
            crate::certs::check_host_files(tls, &lab.coordinator)?;
        }
        let session = open_session(&zenoh).await?;
        std::fs::create_dir_all(&stage).map_err(|e| aibmi_proto::FileError::new(&stage, &e))?;
        let served = serve_files(&session, &keys.files(COORDINATOR), stage.clone()).await?;
        let mut pids = BTreeMap::new();
        for host in hosts {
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
                Some(h) => {
                    pids.insert(host.clone(), h.pid);
                }
            }
        }
        let (watch, agents) = watch_agents(&session, &keys).await?;
        let (tx, reports) = flume::unbounded::<JobReport>();
        let mut report_subs = Vec::new();
        for host in lab.hosts.keys() {
            let (sub, rx) = subscribe_raw(&session, &keys.report(host)).await?;
            let tx = tx.clone();
            tokio::spawn(async move {
                while let Ok((_, bytes)) = rx.recv_async().await {
                    match serde_json::from_slice::<JobReport>(&bytes) {
                        Ok(r) => {
                            let _ = tx.send(r);
                        }
                        Err(e) => tracing::warn!("a job report that is not one was ignored: {e}"),
                    }
                }
            });
            report_subs.push(sub);
        }
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64);
        let run = format!("{}-{now}", std::process::id());
        let presence = announce_coordinator(&session, &keys, &run).await?;
        Ok(Coordinator {
            lab: lab.clone(),
            keys,
            session,
            stage,
            _served: served,
            run,
            next_id: now,
            states: hosts.iter().map(|h| (h.clone(), HostState::Up)).collect(),
            pids,
            agents,
            _watch: watch,
            reports,
            report_again: tx.clone(),
            held_events: Default::default(),
            _report_subs: report_subs,
            bar: None,
            _presence: presence,
            refused: Refused::default(),
        })
    }

    /// Shows the hosts' states on `bar`'s message line from now on.
    pub fn show_on(&mut self, bar: indicatif::ProgressBar) {
        self.bar = Some(bar);
    }

    /// The hosts' states on one line: `amp-pc up · decode-pc lost 2 s · ...`.
    pub fn host_line(&self) -> String {
        self.states
            .iter()
            .map(|(h, s)| match s {
                HostState::Up => format!("{h} up"),
                HostState::Lost(at) => format!("{h} lost {:.0} s", at.elapsed().as_secs_f64()),
            })
            .collect::<Vec<_>>()
            .join(" · ")
    }

    fn show_hosts(&self) {
        if let Some(bar) = &self.bar {
            bar.set_prefix(self.host_line());
        }
    }

    /// Copies `path` (a file, or every file of a folder) into the stage; returns what the agents fetch.
    fn stage_input(&self, path: &Path) -> Result<Vec<FileRef>> {
        let files = if path.is_dir() {
            files_under(path)
        } else {
            vec![path.to_path_buf()]
        };
        if files.is_empty() || !files[0].exists() {
            return Err(StudyError::Options(format!(
                "{}: an input that is not there",
                path.display()
            )));
        }
        files
            .into_iter()
            .map(|f| {
                let bytes = std::fs::read(&f).map_err(|e| aibmi_proto::FileError::new(&f, &e))?;
                let rel = staged(&f);
                let dest = self.stage.join(&rel);
                if let Some(dir) = dest.parent() {
                    std::fs::create_dir_all(dir)
                        .map_err(|e| aibmi_proto::FileError::new(dir, &e))?;
                }
                aibmi_proto::files::write(&dest, &bytes)?;
                Ok(FileRef {
                    host: COORDINATOR.into(),
                    path: rel.display().to_string(),
                    sha256: sha256_hex(&bytes),
                })
            })
            .collect()
    }

    /// Runs the manifest at `path` with each actor on its kind's host and copies what the agents wrote
    /// into `out` (at the paths the manifest gives, relative to `out`).
    pub async fn run_manifest(&mut self, path: &Path, out: &Path) -> Result<Vec<JobReport>> {
        let loaded = Manifest::load(path)?;
        let file: ManifestFile = self.lab.place(loaded.file.clone());
        let mut manifest = Manifest::parse(
            &toml::to_string(&file)
                .map_err(|e| StudyError::Format(format!("the placed manifest: {e}")))?,
        )?;
        let mut inputs = Vec::new();
        for input in manifest.inputs() {
            inputs.extend(self.stage_input(&input)?);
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
        let hosts: BTreeSet<String> = manifest
            .file
            .actors
            .values()
            .filter_map(|e| e.host.clone())
            .collect();
        // every host checks what its share needs (and fetches the inputs) before any actor starts
        self.run_job(
            &hosts,
            Work::Check {
                manifest: text.clone(),
            },
            inputs.clone(),
            out,
        )
        .await?;
        self.run_job(
            &hosts,
            Work::Block {
                manifest: text,
                life: 0,
            },
            inputs,
            out,
        )
        .await
    }

    /// Trains EEGNet + KF on `data` on the lab's training host; the decoder lands in `dir` (inside
    /// `out`, the session's folder).
    pub async fn train(
        &mut self,
        data: &Path,
        dir: &Path,
        out: &Path,
        dsp: &aibmi_dsp::DspConfig,
        max_epochs: usize,
    ) -> Result<TrainedSummary> {
        let inputs = self.stage_input(data)?;
        let rel = dir.strip_prefix(out).map_err(|_| {
            StudyError::Options(format!(
                "{}: a trained decoder goes inside the session's folder {}",
                dir.display(),
                out.display()
            ))
        })?;
        let work = Work::Train(TrainingJob {
            data: vec![staged(data).display().to_string()],
            out: rel.display().to_string(),
            dsp: toml::to_string(dsp)
                .map_err(|e| StudyError::Format(format!("the DSP as TOML: {e}")))?,
            max_epochs,
        });
        let host = self.lab.host_of(TRAINING).to_owned();
        let reports = self
            .run_job(&BTreeSet::from([host]), work, inputs, out)
            .await?;
        reports
            .into_iter()
            .find_map(|r| r.trained)
            .ok_or_else(|| StudyError::Block("the training host sent no figures".into()))
    }

    /// Sends `work` to every host of `hosts`, waits for their reports and fetches what they wrote into
    /// `out`. When a host's agent leaves, the block waits for it. When it comes back (restarted, or its
    /// link up again) within the lab's `lost_host_s`, its share of a block starts again from what it
    /// saved and the loop resumes ([`Coordinator::resume_share`]); when that cannot be, or the host is
    /// not back in time, the others stop their actors where they are (their files closed and fetched)
    /// and the job fails naming the host.
    async fn run_job(
        &mut self,
        hosts: &BTreeSet<String>,
        work: Work,
        inputs: Vec<FileRef>,
        out: &Path,
    ) -> Result<Vec<JobReport>> {
        self.next_id += 1;
        let job = Job {
            id: self.next_id,
            run: self.run.clone(),
            work,
            inputs,
        };
        let bytes = serde_json::to_vec(&job)
            .map_err(|e| StudyError::Format(format!("the job as JSON: {e}")))?;
        self.wait_until_up(hosts).await?;
        // a block with a referee stops when its screens stand still with every host up
        let mut watch = match &job.work {
            Work::Block { manifest, .. } => {
                BlockWatch::start(&self.session, manifest, self.lab.stall_s).await?
            }
            _ => None,
        };
        for host in hosts {
            publish_raw(&self.session, &self.keys.job(host), bytes.clone()).await?;
        }
        // the job each host runs now: a share started again runs under a new id
        let mut ids: BTreeMap<String, u64> = hosts.iter().map(|h| (h.clone(), job.id)).collect();
        let mut lives: BTreeMap<String, u32> = BTreeMap::new();
        let lost_after = Duration::from_secs_f64(self.lab.lost_host_s);
        let mut done: BTreeMap<String, JobReport> = BTreeMap::new();
        let mut tick = tokio::time::interval(Duration::from_millis(250));
        while done.len() < hosts.len() {
            // agents' comings and goings held back while a share was restarted come first
            let event = match self.held_events.pop_front() {
                Some((host, alive)) => Event::Agent(host, alive),
                None => tokio::select! {
                    r = self.reports.recv_async() => match r {
                        Ok(r) => Event::Report(r),
                        Err(_) => break,
                    },
                    e = self.agents.recv_async() => match e {
                        Ok((host, alive)) => Event::Agent(host, alive),
                        Err(_) => continue,
                    },
                    _ = tick.tick() => Event::Tick,
                },
            };
            match event {
                Event::Report(r) => {
                    if ids.get(&r.host) != Some(&r.id) {
                        continue;
                    }
                    if let Some(e) = r.error.clone() {
                        // the others stop too, their files closed and fetched, and this host's
                        let host = r.host.clone();
                        done.insert(host.clone(), r);
                        let error = StudyError::Block(format!("host {host}: {e}"));
                        return Err(self.abandon(&ids, Some(&host), done, out, error).await);
                    }
                    done.insert(r.host.clone(), r);
                }
                Event::Agent(host, alive) => {
                    let was = self.states.get(&host).copied();
                    self.note(host.clone(), alive);
                    self.show_hosts();
                    if let (true, Some(HostState::Lost(at))) = (alive, was)
                        && hosts.contains(&host)
                        && !done.contains_key(&host)
                    {
                        let away_s = at.elapsed().as_secs_f64();
                        if self.blinked(&host, at.elapsed()).await {
                            tracing::warn!(
                                host,
                                away_s,
                                "its agent's token was gone for less than a lease and the same agent answers: a change of route, not a lost host; its share goes on"
                            );
                            continue;
                        }
                        let life = lives.entry(host.clone()).or_insert(0);
                        *life += 1;
                        let life = *life;
                        if let Err(why) = self.resume_share(&job, &host, &mut ids, life).await {
                            let error = StudyError::Block(format!(
                                "host {host} was lost for {away_s:.1} s and came back, but {why}: the block stopped"
                            ));
                            return Err(self.abandon(&ids, None, done, out, error).await);
                        }
                        tracing::warn!(
                            host,
                            away_s,
                            life,
                            "host back: its share started again from its last sync, the block goes on"
                        );
                        if let Some(w) = watch.as_mut() {
                            w.excuse(Instant::now());
                        }
                    }
                }
                Event::Tick => {
                    self.show_hosts();
                    if let Some(w) = watch.as_mut() {
                        let now = Instant::now();
                        w.drain(now);
                        let all_up = hosts
                            .iter()
                            .all(|h| matches!(self.states.get(h), Some(HostState::Up)));
                        if !all_up {
                            w.excuse(now);
                        } else if let Some(why) = w.stalled(now) {
                            let error = StudyError::Block(format!("{why}: the block stopped"));
                            return Err(self.abandon(&ids, None, done, out, error).await);
                        }
                    }
                    let gone = self.states.iter().find_map(|(h, s)| match s {
                        HostState::Lost(at) if at.elapsed() >= lost_after => Some(h.clone()),
                        _ => None,
                    });
                    if let Some(host) = gone {
                        // the watch may have missed its return (after a link flap): ask once more
                        if agent_alive(&self.session, &self.keys, &host, Duration::from_secs(1))
                            .await
                            .unwrap_or(false)
                        {
                            tracing::warn!(
                                host,
                                "its agent answers after all: its return was not heard"
                            );
                            self.held_events.push_back((host, true));
                            continue;
                        }
                        let error = self.host_lost(&host);
                        return Err(self.abandon(&ids, Some(&host), done, out, error).await);
                    }
                }
            }
        }
        let reports: Vec<JobReport> = done.into_values().collect();
        self.refused.add(&reports);
        self.fetch_outputs(&reports, out).await?;
        Ok(reports)
    }

    /// Starts `host`'s share of block `job` again, in its `life`-th life, after the host came back
    /// mid-block, and puts the new job's id in `ids`; or says why the share cannot start again. An
    /// agent whose share's actors are still alive (the same agent behind a link that was down) stops
    /// its share first, since lock-step waits for the messages it lost, and joins the network again
    /// with a new session (after a link flap Zenoh 1.10 misroutes the old one's data,
    /// eclipse-zenoh/zenoh#980); a restarted agent lost its share with its process. The share starts
    /// from what it saved ([`crate::resume::start_from_saved`]); once its actors are up,
    /// `control/resume` lets the loop go on past the lost messages.
    async fn resume_share(
        &mut self,
        job: &Job,
        host: &str,
        ids: &mut BTreeMap<String, u64>,
        life: u32,
    ) -> std::result::Result<(), String> {
        let Work::Block { manifest: text, .. } = &job.work else {
            return Err(
                "only a block's share starts again mid-way, not a check or a training".into(),
            );
        };
        let manifest = Manifest::parse(text).map_err(|e| e.to_string())?;
        let names = manifest.actors_of(Some(host)).map_err(|e| e.to_string())?;
        if let Some(why) = resume::not_resumable(&manifest, &names) {
            return Err(why);
        }
        let keys = SessionKeys::new(&manifest.file.session).map_err(|e| e.to_string())?;
        // its hello says whether it is the same process; when it does not answer, whether the share's
        // actors are still there does
        let same_agent = match self.restarted(host).await {
            Some(restarted) => !restarted,
            None => wait_until_gone(&self.session, &keys, &names, Duration::from_secs(2))
                .await
                .is_err(),
        };
        if same_agent {
            let mut stopped = BTreeMap::new();
            let only = BTreeMap::from([(host.to_owned(), ids[host])]);
            self.stop_job(&only, None, &mut stopped)
                .await
                .map_err(|e| format!("its share was not stopped: {e}"))?;
            if !stopped.contains_key(host) {
                return Err("its share did not stop within 20 s".into());
            }
        }
        wait_until_gone(&self.session, &keys, &names, Duration::from_secs(10))
            .await
            .map_err(|left| format!("its actors {left:?} did not stop"))?;
        if same_agent {
            self.rejoin(host).await?;
        }
        self.next_id += 1;
        let again = Job {
            id: self.next_id,
            run: self.run.clone(),
            work: Work::Block {
                manifest: text.clone(),
                life,
            },
            inputs: job.inputs.clone(),
        };
        let bytes = serde_json::to_vec(&again).map_err(|e| format!("the job as JSON: {e}"))?;
        publish_raw(&self.session, &self.keys.job(host), bytes)
            .await
            .map_err(|e| e.to_string())?;
        // from now on the host runs the new job: a failure below stops that one
        ids.insert(host.to_owned(), again.id);
        wait_until_alive(&self.session, &keys, &names, RESTART_TIMEOUT)
            .await
            .map_err(|missing| {
                format!(
                    "its actors {missing:?} did not start again within {} s",
                    RESTART_TIMEOUT.as_secs()
                )
            })?;
        // the loop has moved once the referee's screens move on (its repeated last screen is one)
        let (_screens_sub, screens) = subscribe_raw(&self.session, &keys.topic(&TASK_STATE))
            .await
            .map_err(|e| e.to_string())?;
        // the restarted actors' subscriptions reach the other hosts on their own links: a moment for
        // them to arrive before the loop goes on
        tokio::time::sleep(SUBSCRIPTIONS_SETTLE).await;
        while screens.try_recv().is_ok() {}
        let resume = Resume {
            host: host.to_owned(),
            ahead_samples: resume::ahead_samples(&manifest, &names),
        };
        let bytes = aibmi_proto::encode(&Header::new(Kind::Resume, 0), &resume)
            .map_err(|e| e.to_string())?;
        // a resume that met a subscription not yet known everywhere is sent again (a participant's
        // release and the referee's repeated screen are safe to repeat)
        let mut seen = BTreeSet::new();
        for attempt in 1..=RESUME_ATTEMPTS {
            publish_raw(&self.session, &keys.topic(&CONTROL_RESUME), bytes.clone())
                .await
                .map_err(|e| e.to_string())?;
            let deadline = tokio::time::Instant::now() + RESUME_PROGRESS;
            while let Ok(Ok((_, screen))) =
                tokio::time::timeout_at(deadline, screens.recv_async()).await
            {
                if let Ok(h) = aibmi_proto::decode_header(&screen) {
                    seen.insert(h.sample_index);
                }
                if seen.len() >= 2 {
                    return Ok(());
                }
            }
            tracing::warn!(
                host,
                attempt,
                "the loop has not moved since control/resume: sending it again"
            );
        }
        Err(format!(
            "the loop did not move again within {} s of its resume",
            (RESUME_PROGRESS * RESUME_ATTEMPTS).as_secs()
        ))
    }

    /// Asks `host`'s idle agent, whose link was down, to join the network again with a new session
    /// ([`Work::Rejoin`]), and waits until it has left and is back.
    async fn rejoin(&mut self, host: &str) -> std::result::Result<(), String> {
        let bytes = serde_json::to_vec(&Job {
            id: 0,
            run: self.run.clone(),
            work: Work::Rejoin,
            inputs: Vec::new(),
        })
        .map_err(|e| format!("a rejoin as JSON: {e}"))?;
        publish_raw(&self.session, &self.keys.job(host), bytes)
            .await
            .map_err(|e| e.to_string())?;
        let deadline = tokio::time::Instant::now() + RESTART_TIMEOUT;
        let mut left = false;
        loop {
            match tokio::time::timeout_at(deadline, self.agents.recv_async()).await {
                Ok(Ok((h, alive))) if h == host => {
                    let back = alive && left;
                    left |= !alive;
                    self.note(h, alive);
                    if back {
                        return Ok(());
                    }
                }
                // another host's coming or going: the job loop's to handle
                Ok(Ok(other)) => self.held_events.push_back(other),
                _ => {
                    return Err(format!(
                        "its agent did not join the network again within {} s",
                        RESTART_TIMEOUT.as_secs()
                    ));
                }
            }
        }
    }

    /// `host` lost for longer than the lab allows.
    fn host_lost(&self, host: &str) -> StudyError {
        StudyError::HostLost {
            host: host.to_owned(),
            endpoints: self.lab.hosts[host].zenoh.listen.clone(),
            after_s: self.lab.lost_host_s,
        }
    }

    /// Gives up a job (`ids`: each host's job id): the hosts still running it (but `gone`) stop their
    /// actors where they are, what can be fetched of everyone's files is, and `error` is returned.
    async fn abandon(
        &mut self,
        ids: &BTreeMap<String, u64>,
        gone: Option<&str>,
        mut done: BTreeMap<String, JobReport>,
        out: &Path,
        error: StudyError,
    ) -> StudyError {
        if let Err(e) = self.stop_job(ids, gone, &mut done).await {
            tracing::warn!("the other hosts were not all told to stop: {e}");
        }
        let reports: Vec<JobReport> = done.into_values().collect();
        self.refused.add(&reports);
        self.salvage_outputs(&reports, out).await;
        error
    }

    /// Takes in the agents' comings and goings since the last job, and waits until every host of `hosts`
    /// is up (a job published to a host that is away would never reach it); fails naming a host that is
    /// not back within the lab's `lost_host_s`.
    async fn wait_until_up(&mut self, hosts: &BTreeSet<String>) -> Result<()> {
        let lost_after = Duration::from_secs_f64(self.lab.lost_host_s);
        loop {
            while let Ok((host, alive)) = self.agents.try_recv() {
                self.note(host, alive);
            }
            let away = hosts.iter().find_map(|h| match self.states.get(h) {
                Some(HostState::Lost(at)) => Some((h.clone(), *at)),
                _ => None,
            });
            let Some((host, at)) = away else {
                return Ok(());
            };
            if at.elapsed() >= lost_after {
                return Err(self.host_lost(&host));
            }
            self.show_hosts();
            if let Ok(Ok((host, alive))) =
                tokio::time::timeout(Duration::from_millis(250), self.agents.recv_async()).await
            {
                self.note(host, alive);
            }
        }
    }

    /// True when `host`'s agent's token, gone for `away`, only blinked: it was back within a lease
    /// (a lost link is noticed only when its lease runs out, a killed agent's return takes longer) and
    /// the agent that answers is the one that took the job. Zenoh withdraws and declares a token again
    /// when its route between peers changes.
    async fn blinked(&self, host: &str, away: Duration) -> bool {
        if away >= Duration::from_millis(self.lab.lease_ms) {
            return false;
        }
        match ask_agent(&self.session, &self.keys, host, Duration::from_secs(2)).await {
            Ok(Some(hello)) => self.pids.get(host) == Some(&hello.pid),
            _ => false,
        }
    }

    /// True when `host`'s agent is another process than the one that took the job (it was restarted, and
    /// its share of the job died with the old one); false when the same agent is back (its link was down);
    /// `None` when it does not answer its hello within 2 s.
    async fn restarted(&mut self, host: &str) -> Option<bool> {
        match ask_agent(&self.session, &self.keys, host, Duration::from_secs(2)).await {
            Ok(Some(hello)) => {
                let same = self.pids.get(host) == Some(&hello.pid);
                self.pids.insert(host.to_owned(), hello.pid);
                Some(!same)
            }
            _ => None,
        }
    }

    /// Notes an agent's coming (`alive`) or going.
    fn note(&mut self, host: String, alive: bool) {
        match (alive, self.states.get(&host)) {
            (false, Some(HostState::Up)) => {
                tracing::warn!(host, "host lost: its agent left the network");
                self.states.insert(host, HostState::Lost(Instant::now()));
            }
            (true, Some(HostState::Lost(at))) => {
                tracing::warn!(host, away_s = at.elapsed().as_secs_f64(), "host back");
                self.states.insert(host, HostState::Up);
            }
            _ => {}
        }
    }

    /// Tells every host of `ids` (each with the job it runs) but `lost` that has not reported to stop its
    /// job, and collects their reports (for at most 20 s).
    async fn stop_job(
        &mut self,
        ids: &BTreeMap<String, u64>,
        lost: Option<&str>,
        done: &mut BTreeMap<String, JobReport>,
    ) -> Result<()> {
        let running: BTreeMap<&String, u64> = ids
            .iter()
            .filter(|(h, _)| Some(h.as_str()) != lost && !done.contains_key(*h))
            .map(|(h, id)| (h, *id))
            .collect();
        for (host, id) in &running {
            let stop = serde_json::to_vec(&Job {
                id: 0,
                run: self.run.clone(),
                work: Work::Stop { job: *id },
                inputs: Vec::new(),
            })
            .map_err(|e| StudyError::Format(format!("a stop as JSON: {e}")))?;
            publish_raw(&self.session, &self.keys.job(host), stop).await?;
        }
        let deadline = tokio::time::Instant::now() + Duration::from_secs(20);
        let mut others = Vec::new();
        while running.keys().any(|h| !done.contains_key(*h)) {
            match tokio::time::timeout_at(deadline, self.reports.recv_async()).await {
                Ok(Ok(r)) if running.get(&r.host) == Some(&r.id) => {
                    tracing::info!(host = %r.host, why = ?r.error, "stopped");
                    done.insert(r.host.clone(), r);
                }
                // another host's report (one that failed while a share was restarted): the job loop's
                Ok(Ok(r)) => others.push(r),
                _ => break,
            }
        }
        for r in others {
            let _ = self.report_again.send(r);
        }
        Ok(())
    }

    /// Fetches every output of `reports` into `out`, each at its path under its run's folder.
    async fn fetch_outputs(&self, reports: &[JobReport], out: &Path) -> Result<()> {
        for r in reports {
            for f in &r.outputs {
                self.fetch_output(r, f, out, FETCH_TIMEOUT).await?;
            }
        }
        Ok(())
    }

    /// After a failed job: fetches what can be fetched of `reports`' outputs into `out`, and says which
    /// files stay on which host (an agent that has stopped serves nothing; a file is asked for 15 s).
    async fn salvage_outputs(&self, reports: &[JobReport], out: &Path) {
        for r in reports {
            if !agent_alive(&self.session, &self.keys, &r.host, Duration::from_secs(1))
                .await
                .unwrap_or(false)
            {
                if !r.outputs.is_empty() {
                    tracing::warn!(host = %r.host, folder = %r.root, "its agent is gone: its files stay in its work folder");
                }
                continue;
            }
            for f in &r.outputs {
                if let Err(e) = self.fetch_output(r, f, out, Duration::from_secs(15)).await {
                    tracing::warn!(host = %r.host, "an output stays on its host: {e}");
                }
            }
        }
    }

    /// Fetches `f`, an output of `r`, to its path under `out`.
    async fn fetch_output(
        &self,
        r: &JobReport,
        f: &FileRef,
        out: &Path,
        timeout: Duration,
    ) -> Result<()> {
        let rel = Path::new(&f.path).strip_prefix(&r.root).map_err(|_| {
            StudyError::Block(format!(
                "host {}: output {} is outside its run's folder {}",
                r.host, f.path, r.root
            ))
        })?;
        fetch_file_to(
            &self.session,
            &self.keys.files(&f.host),
            &f.path,
            &f.sha256,
            timeout,
            &out.join(rel),
        )
        .await
        .map_err(|e| StudyError::Block(format!("fetching an output: {e}")))
    }

    /// Writes what the hosts refused into `out` (`refusals.json`, see [`Refused`]) and closes the
    /// coordinator's Zenoh session.
    pub async fn close(self, out: &Path) -> Result<()> {
        self.refused.write(out)?;
        self.session.close().await.map_err(|e| {
            StudyError::Runtime(aibmi_runtime::RuntimeError::Zenoh(format!(
                "closing the session: {e}"
            )))
        })
    }
}

/// Runs the manifest at `path` on `lab`'s agents and copies what they wrote into `out`
/// (`aibmi run --lab`).
pub async fn run_on_lab(lab: &LabFile, path: &Path, out: &Path) -> Result<Vec<JobReport>> {
    let placed = lab.place(Manifest::load(path)?.file);
    let hosts: BTreeSet<String> = placed
        .actors
        .values()
        .filter_map(|e| e.host.clone())
        .collect();
    let mut c = Coordinator::connect(lab, &hosts, out.join(".lab-inputs")).await?;
    let reports = c.run_manifest(path, out).await?;
    c.close(out).await?;
    Ok(reports)
}
