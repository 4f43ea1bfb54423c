//! What a recording holds: topics, counts, time span, and whether the raw stream and the windows are
//! complete and in order.

use crate::{RecorderError, read_recording, recording_parts};
use aibmi_proto::{ActorEvent, AnyMessage, StreamGap};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// Messages on one key.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct TopicSummary {
    /// The key.
    pub key: String,
    /// Message kind.
    pub kind: String,
    /// How many messages.
    pub messages: u64,
    /// Smallest and largest sample index in the headers.
    pub sample_range: [u64; 2],
    /// For a topic with one message every tick: the ticks missing, as `[previous, next]` sample
    /// indices around each hole.
    pub holes: Vec<[u64; 2]>,
}

/// A stretch of receive time in which topics that carry a message every tick (or every chunk) went
/// silent, all at once or overlapping: the loop paused (a lab host lost mid-block, for one).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Silence {
    /// Seconds from the recording's first message to the last message before the silence.
    pub from_s: f64,
    /// Seconds from the recording's first message to the first message after it.
    pub to_s: f64,
    /// The largest sample index heard before it.
    pub at_sample: u64,
    /// The keys that fell silent.
    pub keys: Vec<String>,
}

/// The raw EEG stream in a recording.
#[derive(Debug, Clone, Serialize, PartialEq, Default)]
pub struct RawSummary {
    /// Channels per frame.
    pub channels: usize,
    /// Rate, Hz (from the stream info).
    pub rate_hz: f64,
    /// Frames recorded (samples per channel).
    pub samples_per_channel: u64,
    /// First and one-past-last sample index.
    pub span: [u64; 2],
    /// Places where a chunk did not start where the previous one ended: `[expected, got]`.
    pub discontinuities: Vec<[u64; 2]>,
}

/// The decoder windows in a recording.
#[derive(Debug, Clone, Serialize, PartialEq, Default)]
pub struct WindowSummary {
    /// Windows recorded.
    pub count: u64,
    /// The usual distance between window ends, raw samples.
    pub stride: u64,
    /// True if window ends only ever increase.
    pub in_order: bool,
    /// Jumps of more than one stride that no recorded gap mark explains: `[previous end, next end]`.
    pub unmarked_gaps: Vec<[u64; 2]>,
    /// Jumps explained by a gap mark.
    pub marked_gaps: u64,
}

/// The closed loop's ticks in a recording (the decoder's outputs): where the loop paused.
#[derive(Debug, Clone, Serialize, PartialEq, Default)]
pub struct TickSummary {
    /// Decoder outputs recorded.
    pub count: u64,
    /// The usual distance between ticks, raw samples.
    pub stride: u64,
    /// Jumps of more than one stride: `[previous tick, next tick]` (a lab host lost mid-block, for one).
    pub gaps: Vec<[u64; 2]>,
}

/// Everything `aibmi record inspect` reports.
#[derive(Debug, Clone, Serialize, PartialEq, Default)]
pub struct Inspection {
    /// Per key.
    pub topics: Vec<TopicSummary>,
    /// Total messages.
    pub messages: u64,
    /// Receive-time span, seconds.
    pub wall_span_s: f64,
    /// Receive time of the first message, seconds since 1970 (UTC).
    pub first_unix_s: f64,
    /// Where the topics that carry a message every tick went silent for [`SILENCE_S`] or more.
    pub silences: Vec<Silence>,
    /// The raw stream.
    pub raw: RawSummary,
    /// The windows.
    pub windows: WindowSummary,
    /// The decoder's ticks.
    pub ticks: TickSummary,
    /// Lab hosts whose share of the block was started again mid-block (`control/resume`), in order.
    pub resumed: Vec<String>,
    /// Gap marks published by the DSP.
    pub gaps: Vec<StreamGap>,
    /// Actor lifecycle events (starts, failures, restarts).
    pub actor_events: Vec<ActorEvent>,
    /// Latest rejection totals per actor: `(actor, key, reason, count)`.
    pub rejections: Vec<(String, String, String, u64)>,
    /// The files read: the recording and the parts a restarted recorder wrote beside it.
    pub files: Vec<String>,
    /// Set when a file ends in an unfinished record (its recorder did not finish it): `file: what`.
    pub damaged_tail: Option<String>,
}

/// Receive time without a message on a topic that carries one every tick (or chunk) that counts as a
/// silence: far beyond a tick (50 ms) or a lock-step hiccup, well within a lost host's lease and return.
pub const SILENCE_S: f64 = 1.0;

/// True for the kinds that carry one message every tick (or every raw chunk or window).
fn every_tick(m: &AnyMessage) -> bool {
    matches!(
        m,
        AnyMessage::RawChunk(_)
            | AnyMessage::EegWindow(_)
            | AnyMessage::DecoderOutput(_)
            | AnyMessage::TaskState(_)
            | AnyMessage::ArmCommand(_)
            | AnyMessage::ArmStatus(_)
            | AnyMessage::SimWorld(_)
            | AnyMessage::Detections(_)
    )
}

/// Reads the whole recording and summarises it.
pub fn inspect(path: &Path) -> Result<Inspection, RecorderError> {
    let mut ins = Inspection::default();
    let mut topics: BTreeMap<String, TopicSummary> = BTreeMap::new();
    let (mut first_log, mut last_log) = (u64::MAX, 0u64);
    let mut raw_next: Option<u64> = None;
    let mut window_ends: Vec<u64> = Vec::new();
    let mut ticks: Vec<u64> = Vec::new();
    // per key with a message every tick: (receive time, sample index)
    let mut regular: BTreeMap<String, Vec<(u64, u64)>> = BTreeMap::new();
    let mut rejections: BTreeMap<String, Vec<(String, String, u64)>> = BTreeMap::new();
    ins.files = recording_parts(path)
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    let tails = read_recording(path, |m| {
        ins.messages += 1;
        first_log = first_log.min(m.log_time_ns);
        last_log = last_log.max(m.log_time_ns);
        let s = m.message.header.sample_index;
        let t = topics.entry(m.key.clone()).or_insert_with(|| TopicSummary {
            key: m.key.clone(),
            kind: format!("{:?}", m.message.header.kind),
            messages: 0,
            sample_range: [s, s],
            holes: Vec::new(),
        });
        if every_tick(&m.message.body) {
            regular
                .entry(m.key.clone())
                .or_default()
                .push((m.log_time_ns, s));
        }
        t.messages += 1;
        t.sample_range = [t.sample_range[0].min(s), t.sample_range[1].max(s)];
        match &m.message.body {
            AnyMessage::StreamInfo(info) => {
                ins.raw.channels = info.channels.len();
                ins.raw.rate_hz = info.rate_hz;
            }
            AnyMessage::RawChunk(c) => {
                if let Some(expected) = raw_next {
                    if expected != c.first_sample {
                        ins.raw.discontinuities.push([expected, c.first_sample]);
                    }
                } else {
                    ins.raw.span[0] = c.first_sample;
                }
                ins.raw.samples_per_channel += c.n_frames() as u64;
                raw_next = Some(c.end_sample());
                ins.raw.span[1] = c.end_sample();
            }
            AnyMessage::EegWindow(w) => window_ends.push(w.end_sample),
            AnyMessage::DecoderOutput(o) => ticks.push(o.end_sample),
            AnyMessage::Resume(r) => ins.resumed.push(r.host.clone()),
            AnyMessage::StreamGap(g) => ins.gaps.push(g.clone()),
            AnyMessage::ActorEvent(e) => ins.actor_events.push(e.clone()),
            AnyMessage::RejectionReport(r) => {
                rejections.insert(r.actor.clone(), r.counts.clone());
            }
            _ => {}
        }
    })?;
    ins.damaged_tail = (!tails.is_empty()).then(|| tails.join("; "));
    ins.topics = topics.into_values().collect();
    ins.wall_span_s = if ins.messages > 0 {
        (last_log - first_log) as f64 / 1e9
    } else {
        0.0
    };
    ins.rejections = rejections
        .into_iter()
        .flat_map(|(actor, counts)| {
            counts
                .into_iter()
                .map(move |(k, r, n)| (actor.clone(), k, r, n))
        })
        .collect();
    ins.windows = summarise_windows(&window_ends, &ins.gaps);
    ins.ticks = summarise_ticks(&ticks);
    for t in &mut ins.topics {
        let Some(heard) = regular.get(&t.key) else {
            continue;
        };
        // raw chunks and windows have their own checks (discontinuities, marked gaps)
        if matches!(t.kind.as_str(), "RawChunk" | "EegWindow") {
            continue;
        }
        let mut samples: Vec<u64> = heard.iter().map(|(_, s)| *s).collect();
        samples.sort_unstable();
        samples.dedup();
        t.holes = summarise_ticks(&samples).gaps;
    }
    if ins.messages > 0 {
        ins.first_unix_s = first_log as f64 / 1e9;
        ins.silences = silences(&mut regular, first_log);
    }
    Ok(ins)
}

/// The silences of [`SILENCE_S`] or more on each key of `heard` (receive times and sample indices,
/// sorted here), overlapping ones merged into one, in time order; times from `first_ns`.
fn silences(heard: &mut BTreeMap<String, Vec<(u64, u64)>>, first_ns: u64) -> Vec<Silence> {
    let at_s = |ns: u64| ns.saturating_sub(first_ns) as f64 / 1e9;
    let mut each: Vec<Silence> = Vec::new();
    for (key, times) in heard.iter_mut() {
        times.sort_unstable();
        for p in times.windows(2) {
            if at_s(p[1].0) - at_s(p[0].0) >= SILENCE_S {
                each.push(Silence {
                    from_s: at_s(p[0].0),
                    to_s: at_s(p[1].0),
                    at_sample: p[0].1,
                    keys: vec![key.clone()],
                });
            }
        }
    }
    each.sort_by(|a, b| a.from_s.total_cmp(&b.from_s));
    let mut merged: Vec<Silence> = Vec::new();
    for s in each {
        match merged.last_mut() {
            Some(m) if s.from_s <= m.to_s => {
                m.from_s = m.from_s.min(s.from_s);
                m.to_s = m.to_s.max(s.to_s);
                m.at_sample = m.at_sample.max(s.at_sample);
                m.keys.extend(s.keys);
                m.keys.sort();
                m.keys.dedup();
            }
            _ => merged.push(s),
        }
    }
    merged
}

/// The most common step between consecutive increasing values (0 when there is none).
fn usual_stride(values: &[u64]) -> u64 {
    let mut diffs: BTreeMap<u64, u64> = BTreeMap::new();
    for p in values.windows(2).filter(|p| p[1] > p[0]) {
        *diffs.entry(p[1] - p[0]).or_insert(0) += 1;
    }
    diffs
        .iter()
        .max_by_key(|(_, n)| **n)
        .map(|(d, _)| *d)
        .unwrap_or(0)
}

fn summarise_ticks(ticks: &[u64]) -> TickSummary {
    let stride = usual_stride(ticks);
    TickSummary {
        count: ticks.len() as u64,
        stride,
        gaps: ticks
            .windows(2)
            .filter(|p| p[1] > p[0] + stride)
            .map(|p| [p[0], p[1]])
            .collect(),
    }
}

fn summarise_windows(ends: &[u64], gaps: &[StreamGap]) -> WindowSummary {
    let mut w = WindowSummary {
        count: ends.len() as u64,
        in_order: ends.windows(2).all(|p| p[1] > p[0]),
        stride: usual_stride(ends),
        ..WindowSummary::default()
    };
    for p in ends.windows(2) {
        if p[1] > p[0] + w.stride {
            if gaps
                .iter()
                .any(|g| g.to_sample >= p[0] && g.to_sample < p[1])
            {
                w.marked_gaps += 1;
            } else {
                w.unmarked_gaps.push([p[0], p[1]]);
            }
        }
    }
    w
}

/// ` A..B` for each `[A, B]` of `spans`.
fn spans(spans: &[[u64; 2]]) -> String {
    spans.iter().map(|[a, b]| format!(" {a}..{b}")).collect()
}

impl std::fmt::Display for Inspection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{:<40} {:<16} {:>10} {:>24}",
            "key", "kind", "messages", "sample range"
        )?;
        for t in &self.topics {
            writeln!(
                f,
                "{:<40} {:<16} {:>10} {:>11}..{:<11}",
                t.key, t.kind, t.messages, t.sample_range[0], t.sample_range[1]
            )?;
        }
        writeln!(
            f,
            "{} messages over {:.3} s of wall time",
            self.messages, self.wall_span_s
        )?;
        if self.files.len() > 1 {
            writeln!(
                f,
                "the recorder was restarted: read {}",
                self.files.join(", ")
            )?;
        }
        let r = &self.raw;
        writeln!(
            f,
            "raw EEG: {} channels at {} Hz, {} samples per channel ({:.1} s), samples {}..{}, {}",
            r.channels,
            r.rate_hz,
            r.samples_per_channel,
            if r.rate_hz > 0.0 {
                r.samples_per_channel as f64 / r.rate_hz
            } else {
                0.0
            },
            r.span[0],
            r.span[1],
            if r.discontinuities.is_empty() {
                "contiguous".to_string()
            } else {
                format!("{} discontinuities", r.discontinuities.len())
            }
        )?;
        let w = &self.windows;
        writeln!(
            f,
            "windows: {} every {} samples, {}, {} marked gaps, {} unmarked gaps",
            w.count,
            w.stride,
            if w.in_order {
                "in order"
            } else {
                "OUT OF ORDER"
            },
            w.marked_gaps,
            w.unmarked_gaps.len()
        )?;
        let t = &self.ticks;
        if t.count > 0 {
            writeln!(
                f,
                "decoder ticks: {} every {} samples, {} pauses{}",
                t.count,
                t.stride,
                t.gaps.len(),
                spans(&t.gaps)
            )?;
        }
        for t in self.topics.iter().filter(|t| !t.holes.is_empty()) {
            writeln!(
                f,
                "{}: {} ticks missing{}",
                t.key,
                t.holes.len(),
                spans(&t.holes)
            )?;
        }
        for s in &self.silences {
            writeln!(
                f,
                "silent for {:.1} s from {:.1} s (after sample {}): {}",
                s.to_s - s.from_s,
                s.from_s,
                s.at_sample,
                s.keys.join(", ")
            )?;
        }
        for host in &self.resumed {
            writeln!(
                f,
                "lab host {host} came back mid-block: its share started again"
            )?;
        }
        for g in &self.gaps {
            writeln!(
                f,
                "gap in {}: samples {}..{} ({:?})",
                g.stream, g.from_sample, g.to_sample, g.reason
            )?;
        }
        for e in &self.actor_events {
            writeln!(f, "actor {} (epoch {}): {:?}", e.actor, e.epoch, e.event)?;
        }
        for (a, k, r, n) in &self.rejections {
            writeln!(f, "rejected by {a}: {n} x {r} on {k}")?;
        }
        if let Some(t) = &self.damaged_tail {
            writeln!(f, "unfinished file: {t} (everything before it was read)")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn topics_silent_together_are_one_silence_and_a_steady_topic_none() {
        let s = 1_000_000_000u64;
        let ticks = |from: u64, to: u64| (from..to).map(move |k| (k * s / 20, k * 50));
        // 50 ms ticks; robot-pc's status stops at 2 s and comes back at 5 s, the commands at 2.05 s
        let status: Vec<_> = ticks(0, 40).chain(ticks(100, 120)).collect();
        let commands: Vec<_> = ticks(0, 41).chain(ticks(100, 120)).collect();
        let mut heard = BTreeMap::from([
            ("arm/status".to_string(), status),
            ("arm/command".to_string(), commands),
            ("eeg/raw".to_string(), ticks(0, 120).collect()),
        ]);
        let got = silences(&mut heard, 0);
        assert_eq!(got.len(), 1, "{got:?}");
        assert_eq!(got[0].keys, ["arm/command", "arm/status"]);
        assert!((got[0].from_s - 1.95).abs() < 1e-9 && (got[0].to_s - 5.0).abs() < 1e-9);
        assert_eq!(got[0].at_sample, 2000);
    }

    #[test]
    fn a_pause_of_the_loop_is_one_tick_gap_and_a_steady_loop_has_none() {
        let steady: Vec<u64> = (20..40).map(|t| t * 50).collect();
        assert_eq!(summarise_ticks(&steady).gaps, Vec::<[u64; 2]>::new());
        let mut paused = steady.clone();
        paused.extend((70..80).map(|t| t * 50));
        let s = summarise_ticks(&paused);
        assert_eq!((s.count, s.stride), (30, 50));
        assert_eq!(s.gaps, vec![[1950, 3500]]);
    }
}
