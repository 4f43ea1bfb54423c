//! The chaos run's shell: the block in this process, one subscription to everything it says, the
//! faults published on its topics, the invariants fed as messages arrive.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use aibmi_amplifier::{SourceConfig, Speed};
use aibmi_proto::keys::{
    CONTROL_FAULT, DSP_WINDOW, EEG_END, VISION_FRAME, data_topics, topic_by_suffix,
};
use aibmi_proto::{
    ActorEventKind, AnyMessage, FaultInjection, FaultKind, Header, Kind, SessionKeys, Topic,
};
use aibmi_recorder::LiveTail;
use aibmi_referee::TaskConfig;
use aibmi_referee::robot::RobotTaskConfig;
use aibmi_runtime::{Inputs, open_session, publish_raw, subscribe_raw};
use indicatif::ProgressBar;

use super::checks::{EnvelopeCheck, LoopLag, SeqCheck};
use super::plan::{Fault, FaultPlan, Garbage, LABELS, truncate, with_version};
use super::{ChaosOptions, ChaosReport, RECOVERY_LIMIT_MS};
use crate::block::{BlockSpec, SessionContext, block_actors, recording_of, run_in_process};
use crate::error::{Result, StudyError};
use crate::manifest::{ActorConfig, Manifest, ManifestFile};
use crate::plan::SessionPlan;

/// Seconds of stream before the first fault and after the last: the loop settles, then drains.
const MARGIN_S: f64 = 5.0;
/// How long a fault may take to show its effect and be recovered before it counts as unresolved.
const RESOLVE_WITHIN: Duration = Duration::from_secs(3);
/// How often the recording is read back from disk.
const TAIL_EVERY: Duration = Duration::from_millis(100);
/// How often the watcher takes in what arrived.
const STEP: Duration = Duration::from_millis(5);
/// Robot sequences in the block: more than any run lasts (the stream's end ends the block).
const SEQUENCES: usize = 1000;

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

/// The block: a robot sequence task on the simulated participant, in real time, every actor open to
/// fault injection, its stream as long as the faults and their margins.
fn chaos_manifest(opts: &ChaosOptions) -> Result<(Manifest, aibmi_arm::EnvelopeConfig)> {
    let ctx = SessionContext::of_plan(
        &SessionPlan::default(),
        &opts.profile,
        opts.seed,
        Speed::Realtime,
        &opts.out,
    );
    let spec = BlockSpec {
        name: "chaos".into(),
        day: 1,
        block: 1,
        task: TaskConfig::RobotSequence(RobotTaskConfig {
            sets: SEQUENCES,
            ..RobotTaskConfig::default()
        }),
        adapt: false,
        decoder: Some(opts.decoder.clone()),
        save_decoder: None,
        copilot: None,
    };
    let mut actors = block_actors(&ctx, &spec)?;
    for (_, config) in &mut actors {
        if let ActorConfig::Amplifier(a) = config
            && let SourceConfig::Sim { duration_s, .. } = &mut a.source
        {
            *duration_s = opts.minutes * 60.0 + 2.0 * MARGIN_S;
        }
    }
    let mut file = ManifestFile::of(&format!("chaos-s{}", opts.seed), ctx.clock, &actors)?;
    file.fault_injection = true;
    let path = opts.out.join("chaos.manifest.toml");
    file.write(&path)?;
    let mut manifest = Manifest::load(&path)?;
    manifest.place_outputs(&opts.out);
    Ok((manifest, ctx.arm.envelope.clone()))
}

/// The fault being seen through, and what has been seen of it.
struct Pending {
    fault: Fault,
    /// What it was, in words, for the report.
    what: String,
    injected: Instant,
    injected_ns: u64,
    at_sample: u64,
    failed_ns: Option<u64>,
    restarted_ns: Option<u64>,
    /// The failed actor's epoch after its restart.
    restarted_epoch: Option<u32>,
    /// The key the garbage went to, and the takers yet to refuse it.
    key: Option<String>,
    takers_left: BTreeSet<String>,
    last_refusal_ns: u64,
}

/// How a pending fault ended.
enum Outcome {
    /// Recovered (or refused by every taker) after this long (ms).
    Done(f64),
    /// Still waiting.
    Waiting,
    /// Not resolved in time: why, in words.
    Unresolved(String),
}

/// Everything the watcher keeps.
struct Watch {
    keys: SessionKeys,
    /// Per topic suffix, the actors that take it.
    takers: BTreeMap<&'static str, BTreeSet<String>>,
    kinds: BTreeMap<String, &'static str>,
    /// The actor that publishes each data topic.
    publisher_of: HashMap<&'static str, String>,
    /// When each actor's life (name, epoch) first published data.
    first_of_life: HashMap<(String, u32), u64>,
    recorder_path: std::path::PathBuf,
    heard: SeqCheck,
    recorded: SeqCheck,
    lag: LoopLag,
    envelope: EnvelopeCheck,
    /// The newest message heard per data topic suffix (to cut short or replay with a wrong version).
    newest: HashMap<&'static str, Vec<u8>>,
    /// Rejection totals per (actor, epoch), per (key, reason).
    refusals: HashMap<(String, u32), HashMap<(String, String), u64>>,
    sample: u64,
    stream_started: Option<Instant>,
    stream_ended: bool,
    pending: Option<Pending>,
    report: ChaosReport,
}

impl Watch {
    fn hear(&mut self, key: &str, bytes: Vec<u8>) {
        let Some(suffix) = self.keys.suffix_of(key) else {
            return;
        };
        let Some(topic) = topic_by_suffix(suffix) else {
            return;
        };
        // the watcher's own garbage and wrong versions do not decode: they are the actors' to refuse
        let Ok(m) = aibmi_proto::decode_any(&bytes) else {
            return;
        };
        let h = m.header;
        let data = is_data(&topic);
        if data {
            self.heard.see(key, h.epoch, h.seq);
            if let Some(actor) = self.publisher_of.get(topic.suffix) {
                self.first_of_life
                    .entry((actor.clone(), h.epoch))
                    .or_insert(h.wall_time_ns);
            }
        }
        match &m.body {
            AnyMessage::RawChunk(c) => {
                self.sample = self.sample.max(c.end_sample());
                self.lag.chunk(c.end_sample(), h.wall_time_ns);
                self.stream_started.get_or_insert_with(Instant::now);
            }
            AnyMessage::TaskState(s) => {
                self.lag.screen(s.end_sample, h.wall_time_ns);
            }
            AnyMessage::ArmStatus(s) => self.envelope.see(s),
            AnyMessage::EndOfStream(_) if topic == EEG_END => self.stream_ended = true,
            AnyMessage::ActorEvent(e) => self.actor_event(e, h.wall_time_ns),
            AnyMessage::RejectionReport(r) => self.refusals(r, h.epoch, h.wall_time_ns),
            _ => {}
        }
        if data && topic != VISION_FRAME {
            self.newest.insert(topic.suffix, bytes);
        }
    }

    fn actor_event(&mut self, e: &aibmi_proto::ActorEvent, at_ns: u64) {
        match &e.event {
            ActorEventKind::Failed(why) => {
                let injected = why.contains("fault injected");
                let ours = self.pending.as_mut().filter(
                    |p| matches!(&p.fault, Fault::Actor { actor, .. } if *actor == e.actor),
                );
                match ours {
                    Some(p) if injected => {
                        p.failed_ns.get_or_insert(at_ns);
                    }
                    _ => self
                        .report
                        .unexpected_failures
                        .push(format!("{} failed: {why}", e.actor)),
                }
                if self.kinds.get(&e.actor) == Some(&"recorder") {
                    self.report.recorder_failures += 1;
                }
            }
            ActorEventKind::Restarted { downtime_us } => {
                self.report.longest_restart_ms = self
                    .report
                    .longest_restart_ms
                    .max(*downtime_us as f64 / 1e3);
                if let Some(p) = self.pending.as_mut()
                    && matches!(&p.fault, Fault::Actor { actor, .. } if *actor == e.actor)
                {
                    p.restarted_ns.get_or_insert(at_ns);
                    p.restarted_epoch.get_or_insert(e.epoch);
                }
            }
            ActorEventKind::GaveUp => self.report.gave_up = Some(e.actor.clone()),
            _ => {}
        }
    }

    fn refusals(&mut self, r: &aibmi_proto::RejectionReport, epoch: u32, at_ns: u64) {
        let totals = self.refusals.entry((r.actor.clone(), epoch)).or_default();
        for (key, reason, n) in &r.counts {
            let before = totals
                .insert((key.clone(), reason.clone()), *n)
                .unwrap_or(0);
            let new = n.saturating_sub(before);
            if new == 0 {
                continue;
            }
            if reason == "failed_twice" {
                self.report.failed_twice += new;
                continue;
            }
            self.report.rejections += new;
            if let Some(p) = self.pending.as_mut()
                && p.key.as_deref() == Some(key.as_str())
                && p.takers_left.remove(&r.actor)
            {
                p.last_refusal_ns = p.last_refusal_ns.max(at_ns);
            }
        }
    }

    /// Where the pending fault stands.
    fn outcome(&self, p: &Pending) -> Outcome {
        let late = p.injected.elapsed() > RESOLVE_WITHIN;
        let ms = |a: u64, b: u64| b.saturating_sub(a) as f64 / 1e6;
        match &p.fault {
            Fault::Actor {
                kind: FaultKind::Slow(stall_ms),
                ..
            } => {
                let end = self
                    .lag
                    .chunk_at(p.at_sample)
                    .map(|t| t + u64::from(*stall_ms) * 1_000_000);
                match end.and_then(|end| Some((end, self.lag.back_in_step(end)?))) {
                    Some((end, back)) => Outcome::Done(ms(end, back)),
                    None if late => Outcome::Unresolved(format!(
                        "{}: the loop was not back in step after the stall",
                        p.what
                    )),
                    None => Outcome::Waiting,
                }
            }
            Fault::Actor { actor, .. } => {
                // back: restarted and the loop in step again; recovered once the new life has
                // published too (an actor that publishes), the wait for its next input not counted
                let publishes = self.publisher_of.values().any(|a| a == actor);
                let published = match p.restarted_epoch {
                    Some(epoch) => {
                        !publishes || self.first_of_life.contains_key(&(actor.clone(), epoch))
                    }
                    None => false,
                };
                let back = p
                    .restarted_ns
                    .filter(|_| published)
                    .and_then(|t| self.lag.back_in_step(t));
                match (p.failed_ns, back) {
                    (Some(failed), Some(back)) => Outcome::Done(ms(failed, back)),
                    _ if !late => Outcome::Waiting,
                    (None, _) => Outcome::Unresolved(format!("{}: it never failed", p.what)),
                    _ if p.restarted_ns.is_none() => {
                        Outcome::Unresolved(format!("{}: it was not restarted", p.what))
                    }
                    _ => Outcome::Unresolved(format!(
                        "{}: restarted, and its output or the loop's step did not come back",
                        p.what
                    )),
                }
            }
            Fault::Garbage { .. } | Fault::WrongVersion { .. } => {
                if p.takers_left.is_empty() {
                    Outcome::Done(ms(p.injected_ns, p.last_refusal_ns))
                } else if late {
                    Outcome::Unresolved(format!(
                        "{}: not refused by {}",
                        p.what,
                        p.takers_left.iter().cloned().collect::<Vec<_>>().join(", ")
                    ))
                } else {
                    Outcome::Waiting
                }
            }
        }
    }

    /// Settles the pending fault if it has ended; true when nothing is pending any more.
    fn settle(&mut self) -> bool {
        let Some(p) = self.pending.take() else {
            return true;
        };
        let outcome = self.outcome(&p);
        let row = self.report.rows.entry(p.fault.label().into()).or_default();
        match outcome {
            Outcome::Waiting => {
                self.pending = Some(p);
                return false;
            }
            Outcome::Done(ms) => {
                row.recovered += 1;
                row.times_ms.push(ms);
                let actor_fault = matches!(p.fault, Fault::Actor { .. });
                if actor_fault && ms > RECOVERY_LIMIT_MS {
                    self.report
                        .slow_recoveries
                        .push(format!("{}: recovered after {ms:.1} ms", p.what));
                }
            }
            Outcome::Unresolved(why) => self.report.unresolved.push(why),
        }
        true
    }

    /// Reads what the recorder has put on disk since the last read.
    fn read_tail(&mut self, tail: &mut LiveTail) {
        let recorded = &mut self.recorded;
        let keys = &self.keys;
        let read = tail.poll(|m| {
            if keys
                .suffix_of(&m.key)
                .and_then(topic_by_suffix)
                .is_some_and(|t| is_data(&t))
            {
                let h = m.message.header;
                recorded.see(&m.key, h.epoch, h.seq);
            }
        });
        if let Err(e) = read {
            self.report
                .damaged
                .push(format!("reading the recording as it was written: {e}"));
        }
        self.report.tail_reads += 1;
        if !self.stream_ended
            && let Some(last) = tail.last_log_time_ns()
        {
            let staleness = now_ns().saturating_sub(last) as f64 / 1e6;
            self.report.worst_staleness_ms = self.report.worst_staleness_ms.max(staleness);
        }
    }
}

/// A topic whose every message is checked for holes: the data the actors publish (not the control and
/// status topics, not the best-effort previews).
fn is_data(topic: &Topic) -> bool {
    topic.qos.block && data_topics().any(|t| t == *topic)
}

/// Sends `fault`; returns what to wait for.
async fn inject(
    session: &aibmi_runtime::Session,
    w: &Watch,
    fault: Fault,
    seq: &mut u64,
) -> Result<Option<Pending>> {
    let at_sample = w.sample + 1;
    let (key, bytes, what, takers) = match &fault {
        Fault::Actor { actor, kind } => {
            let header = Header::new(Kind::FaultInjection, at_sample);
            let body = FaultInjection {
                actor: actor.clone(),
                at_sample,
                kind: *kind,
            };
            let mut bytes = aibmi_proto::encode(&header, &body)
                .map_err(|e| StudyError::Block(e.to_string()))?;
            aibmi_proto::stamp(&mut bytes, now_ns(), *seq, 0);
            *seq += 1;
            let what = match kind {
                FaultKind::Slow(ms) => format!("{actor} stalled {ms} ms at sample {at_sample}"),
                k => format!("{actor}: {k:?} at sample {at_sample}"),
            };
            (w.keys.topic(&CONTROL_FAULT), bytes, what, BTreeSet::new())
        }
        Fault::Garbage { topic, bytes } => {
            let bytes = match bytes {
                Garbage::Random(b) => b.clone(),
                Garbage::Truncated(f) => match w.newest.get(topic.suffix) {
                    Some(m) => truncate(m, *f),
                    None => return Ok(None),
                },
            };
            let what = format!("{} garbage bytes on {}", bytes.len(), topic.suffix);
            (w.keys.topic(topic), bytes, what, takers_of(w, topic))
        }
        Fault::WrongVersion { topic, version } => {
            let Some(m) = w.newest.get(topic.suffix) else {
                return Ok(None);
            };
            let what = format!("a {} message of version {version}", topic.suffix);
            (
                w.keys.topic(topic),
                with_version(m, *version),
                what,
                takers_of(w, topic),
            )
        }
    };
    let garbage = !matches!(fault, Fault::Actor { .. });
    let pending = Pending {
        what,
        injected: Instant::now(),
        injected_ns: now_ns(),
        at_sample,
        failed_ns: None,
        restarted_ns: None,
        restarted_epoch: None,
        key: garbage.then(|| key.clone()),
        takers_left: takers,
        last_refusal_ns: 0,
        fault,
    };
    publish_raw(session, &key, bytes).await?;
    Ok(Some(pending))
}

fn takers_of(w: &Watch, topic: &Topic) -> BTreeSet<String> {
    w.takers.get(topic.suffix).cloned().unwrap_or_default()
}

/// Runs the chaos: the block in real time with faults for `opts.minutes`, its invariants checked as
/// it goes; returns what was found ([`ChaosReport::violations`] says whether it held). `bar` shows the
/// minutes.
pub async fn run(opts: &ChaosOptions, bar: &ProgressBar) -> Result<ChaosReport> {
    std::fs::create_dir_all(&opts.out).map_err(|e| aibmi_proto::FileError::new(&opts.out, &e))?;
    let (manifest, envelope) = chaos_manifest(opts)?;
    let keys = SessionKeys::new(&manifest.file.session)?;
    let names: Vec<String> = manifest.actors.keys().cloned().collect();
    let mut takers: BTreeMap<&'static str, BTreeSet<String>> = BTreeMap::new();
    for (name, config) in &manifest.actors {
        let taken: Vec<Topic> = match config.ports().inputs() {
            Inputs::Everything => aibmi_proto::keys::ALL_TOPICS.to_vec(),
            Inputs::Topics(t) => t,
        };
        // every actor hears the control topics
        for t in taken.into_iter().chain([CONTROL_FAULT]) {
            takers.entry(t.suffix).or_default().insert(name.clone());
        }
    }
    // the data topics some actor takes (not the large windows and previews): garbage goes to these
    // and to control/fault, a wrong version only to these (it replays a message heard on them)
    let attacked: Vec<Topic> = data_topics()
        .filter(|t| takers.contains_key(t.suffix) && ![DSP_WINDOW, VISION_FRAME].contains(t))
        .collect();
    let recorder_path = recording_of(&manifest)
        .ok_or_else(|| StudyError::Block("the chaos block has no recorder".into()))?;
    let mut w = Watch {
        keys: keys.clone(),
        kinds: manifest
            .actors
            .iter()
            .map(|(n, c)| (n.clone(), c.kind()))
            .collect(),
        takers,
        publisher_of: manifest
            .actors
            .iter()
            .flat_map(|(n, c)| {
                c.ports()
                    .publishes
                    .into_iter()
                    .map(move |t| (t.suffix, n.clone()))
            })
            .collect(),
        first_of_life: HashMap::new(),
        recorder_path,
        heard: SeqCheck::default(),
        recorded: SeqCheck::default(),
        lag: LoopLag::new(opts.in_step_ms),
        envelope: EnvelopeCheck::new(envelope),
        newest: HashMap::new(),
        refusals: HashMap::new(),
        sample: 0,
        stream_started: None,
        stream_ended: false,
        pending: None,
        report: ChaosReport {
            seed: opts.seed,
            minutes: opts.minutes,
            rows: LABELS
                .iter()
                .map(|l| (l.to_string(), Default::default()))
                .collect(),
            ..ChaosReport::default()
        },
    };
    let session = open_session(&aibmi_runtime::ZenohConfig::default()).await?;
    let (_sub, rx) = subscribe_raw(&session, &keys.all()).await?;
    let block = {
        let session = session.clone();
        tokio::spawn(async move { run_in_process(&session, &manifest, "the chaos block").await })
    };
    let mut faults = FaultPlan::new(
        opts.seed,
        names,
        attacked.iter().copied().chain([CONTROL_FAULT]).collect(),
        attacked,
        opts.every_s,
    );
    let mut tail = LiveTail::new(&w.recorder_path);
    let mut last_tail = Instant::now();
    let mut next_fault_s = MARGIN_S;
    let mut own_seq = 0u64;
    let faults_end_s = MARGIN_S + opts.minutes * 60.0;
    bar.set_length((opts.minutes * 60.0).ceil() as u64);
    while !block.is_finished() {
        while let Ok((key, bytes)) = rx.try_recv() {
            w.hear(&key, bytes);
        }
        if last_tail.elapsed() >= TAIL_EVERY {
            last_tail = Instant::now();
            w.read_tail(&mut tail);
        }
        let settled = w.settle();
        if let Some(started) = w.stream_started {
            let t = started.elapsed().as_secs_f64();
            bar.set_position((t - MARGIN_S).clamp(0.0, opts.minutes * 60.0) as u64);
            if settled && t >= next_fault_s && t < faults_end_s {
                let fault = faults.next(t);
                w.pending = inject(&session, &w, fault, &mut own_seq).await?;
                if let Some(p) = &w.pending {
                    w.report
                        .rows
                        .entry(p.fault.label().into())
                        .or_default()
                        .injected += 1;
                    bar.set_message(p.what.clone());
                }
                next_fault_s = t + faults.gap_s();
            }
        }
        tokio::time::sleep(STEP).await;
    }
    let ran = block
        .await
        .map_err(|e| StudyError::Block(format!("the chaos block: {e}")))?;
    while let Ok((key, bytes)) = rx.try_recv() {
        w.hear(&key, bytes);
    }
    while !w.settle() {
        tokio::time::sleep(STEP).await;
    }
    w.read_tail(&mut tail);
    let _ = session.close().await;
    if let Err(e) = ran {
        w.report
            .unresolved
            .push(format!("the block ended in error: {e}"));
    }
    // the tail reads a part only as far as it goes; whether each ends inside a record is the reader's
    let tails = aibmi_recorder::read_recording(&w.recorder_path, |_| {})
        .map_err(|e| StudyError::Format(e.to_string()))?;
    let mut report = w.report;
    report.damaged.extend(
        tails
            .into_iter()
            .map(|t| format!("an unfinished recording: {t}")),
    );
    report.lost_in_transport = w.heard.lost();
    report.lost_in_recording = w.recorded.lost();
    report.messages_heard = w.heard.messages;
    report.messages_recorded = tail.messages();
    report.arm_statuses = w.envelope.statuses;
    report.envelope_violations = w.envelope.violations;
    report.ticks = w.lag.ticks();
    report.worst_lag_ms = w.lag.worst_ms();
    report.lag_p50_p99_ms = w.lag.spread_ms();
    for h in w.heard.holes.iter().chain(&w.recorded.holes).take(20) {
        tracing::warn!(key = %h.key, epoch = h.epoch, expected = h.expected, got = h.got, "a hole in a sequence");
    }
    Ok(report)
}
