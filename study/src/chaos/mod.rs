//! `aibmi chaos`: a simulated robot session in real time with faults injected into its actors and onto
//! its topics, its invariants checked as it runs.
//!
//! The faults ([`plan`]): an actor panics, returns an error or stalls in a slow handler, through the
//! runtime's fault injection (the manifest has `fault_injection = true`); garbage bytes or a real
//! message cut short on a topic; a real message replayed with another schema version. One fault at a
//! time, each seen to its end before the next.
//!
//! The invariants ([`checks`], [`ChaosReport::violations`]):
//! - a failed or stalled actor is recovered within [`RECOVERY_LIMIT_MS`]: restarted, publishing again,
//!   and the loop in step (a screen published within the in-step bound of its chunk). The time runs
//!   from the failure (or the stall's end) to the restart when the next screen is in step, else to the
//!   first screen in step ([`checks::LoopLag::back_in_step`]): waiting for the next tick is no
//!   recovery time, a loop left behind is;
//! - every actor that takes a topic refuses the garbage and the wrong version sent on it;
//! - no message is lost: every publisher's sequence runs on without a hole, as heard and in the
//!   recording, and no input is dropped (the runtime hands the message an actor failed on to its
//!   next life once; one that fails it twice is dropped and counted);
//! - the arm stays inside its envelope (workspace polygon, speed limit);
//! - the recording is readable from disk to within [`STALENESS_LIMIT_MS`] of any moment.

pub mod checks;
pub mod plan;
mod run;

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::Serialize;

pub use run::run;

/// A failed or stalled actor must be back, and the loop in step, within this (ms).
pub const RECOVERY_LIMIT_MS: f64 = 100.0;
/// The recording on disk may lag the session by at most this (ms).
pub const STALENESS_LIMIT_MS: f64 = 1000.0;

/// How to run the chaos.
#[derive(Debug, Clone)]
pub struct ChaosOptions {
    /// Minutes of faults (the stream runs a few seconds longer on both sides).
    pub minutes: f64,
    /// Seed of the faults and of the session.
    pub seed: u64,
    /// Participant profile.
    pub profile: String,
    /// The decoder directory the session runs.
    pub decoder: PathBuf,
    /// Where the block's manifest, recording and trials go.
    pub out: PathBuf,
    /// Mean time between two faults (s).
    pub every_s: f64,
    /// A tick is in step when its screen follows its chunk within this (ms).
    pub in_step_ms: f64,
}

/// One kind of fault's figures.
#[derive(Debug, Clone, Default, Serialize)]
pub struct KindRow {
    /// Injected.
    pub injected: u64,
    /// Recovered (actor faults) or refused by every taker (garbage, wrong version) in time.
    pub recovered: u64,
    /// The time each took (ms): to recovery, or to the last taker's refusal.
    pub times_ms: Vec<f64>,
}

impl KindRow {
    /// The longest time (ms).
    pub fn longest_ms(&self) -> Option<f64> {
        self.times_ms.iter().copied().reduce(f64::max)
    }

    /// The median time (ms).
    pub fn median_ms(&self) -> Option<f64> {
        let mut t = self.times_ms.clone();
        t.sort_by(f64::total_cmp);
        (!t.is_empty()).then(|| t[t.len() / 2])
    }
}

/// What a chaos run found.
#[derive(Debug, Clone, Default, Serialize)]
pub struct ChaosReport {
    /// Seed.
    pub seed: u64,
    /// Minutes of faults.
    pub minutes: f64,
    /// Per kind of fault (labels of [`plan::LABELS`]).
    pub rows: BTreeMap<String, KindRow>,
    /// Each fault that was not recovered or refused, in words.
    pub unresolved: Vec<String>,
    /// Each recovery slower than [`RECOVERY_LIMIT_MS`], in words.
    pub slow_recoveries: Vec<String>,
    /// Failures nobody injected, in words.
    pub unexpected_failures: Vec<String>,
    /// An actor its supervisor gave up on.
    pub gave_up: Option<String>,
    /// The longest restart as its supervisor measured it (failure to the new life running, ms).
    pub longest_restart_ms: f64,
    /// Input messages dropped after failing their actor twice (the runtime handles the message an actor
    /// failed on once more in its next life; an injected fault fires once).
    pub failed_twice: u64,
    /// Messages missing from a publisher's sequence as heard live.
    pub lost_in_transport: u64,
    /// Messages missing from a publisher's sequence in the recording.
    pub lost_in_recording: u64,
    /// The recorder's failures.
    pub recorder_failures: u64,
    /// Data messages checked live.
    pub messages_heard: u64,
    /// Messages read back from the recording.
    pub messages_recorded: u64,
    /// Rejections the actors reported for the garbage and wrong versions sent.
    pub rejections: u64,
    /// Arm statuses checked against the envelope.
    pub arm_statuses: u64,
    /// Each status outside the envelope, in words.
    pub envelope_violations: Vec<String>,
    /// Times the recording was read back while it was written.
    pub tail_reads: u64,
    /// The most the readable recording lagged the session at one of those reads (ms).
    pub worst_staleness_ms: f64,
    /// Damage found reading the recording, in words.
    pub damaged: Vec<String>,
    /// Ticks timed, and how many were in step.
    pub ticks: (usize, usize),
    /// The largest lag of a tick (ms).
    pub worst_lag_ms: f64,
    /// The median and 99th percentile of the ticks' lags (ms).
    pub lag_p50_p99_ms: (f64, f64),
}

impl ChaosReport {
    /// Every invariant broken, in words; empty when the run held them all.
    pub fn violations(&self) -> Vec<String> {
        let mut v: Vec<String> = Vec::new();
        v.extend(self.unresolved.iter().cloned());
        v.extend(self.slow_recoveries.iter().cloned());
        v.extend(
            self.unexpected_failures
                .iter()
                .map(|f| format!("a failure nobody injected: {f}")),
        );
        if let Some(a) = &self.gave_up {
            v.push(format!("the supervisor gave up on {a}"));
        }
        if self.lost_in_transport > 0 {
            v.push(format!(
                "{} messages lost in transport",
                self.lost_in_transport
            ));
        }
        if self.lost_in_recording > 0 {
            v.push(format!(
                "{} messages missing from the recording",
                self.lost_in_recording
            ));
        }
        if self.failed_twice > 0 {
            v.push(format!(
                "{} messages dropped after failing their actor twice (an injected fault fires once)",
                self.failed_twice
            ));
        }
        v.extend(
            self.envelope_violations
                .iter()
                .map(|e| format!("the arm left its envelope: {e}")),
        );
        if self.worst_staleness_ms > STALENESS_LIMIT_MS {
            v.push(format!(
                "the recording on disk lagged {:.0} ms behind the session",
                self.worst_staleness_ms
            ));
        }
        v.extend(self.damaged.iter().cloned());
        let injected: u64 = self.rows.values().map(|r| r.injected).sum();
        if injected == 0 {
            v.push("no fault was injected".into());
        }
        v
    }
}
