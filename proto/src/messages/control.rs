//! Control and status messages: end of stream, fault injection, rejection counts, actor lifecycle.

use crate::{Kind, Message};
use serde::{Deserialize, Serialize};

/// The source has published its last sample; downstream actors finish and flush.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EndOfStream {
    /// Sample index one past the last sample published.
    pub end_sample: u64,
    /// Who ended the stream (actor name).
    pub source: String,
}

impl Message for EndOfStream {
    const KIND: Kind = Kind::EndOfStream;
}

/// Asks the named actor to fail when it first handles input at or past `at_sample` (fault-injection
/// tests, `aibmi chaos`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaultInjection {
    /// Actor name as in the manifest.
    pub actor: String,
    /// Sample index at which to fail.
    pub at_sample: u64,
    /// How.
    pub kind: FaultKind,
}

/// How an injected fault fails the actor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum FaultKind {
    /// The handler panics: the supervisor restarts the actor.
    Panic,
    /// The handler returns an error: the supervisor restarts the actor.
    Error,
    /// The handler takes this long (ms) before it goes on: nothing restarts, the loop is late.
    Slow(u32),
}

impl Message for FaultInjection {
    const KIND: Kind = Kind::FaultInjection;
}

/// A lab host that was lost came back and its share of the block was restarted: the messages of the lost
/// time are gone, so the loop goes on past them. The amplifier's simulated participant acts on the last
/// screen for `ahead_samples` more samples (enough for a restarted DSP's first window), and the referee
/// shows its last screen again (the restarted decoder's cursor).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Resume {
    /// The host whose share was restarted.
    pub host: String,
    /// Samples the amplifier may run ahead of the screen it has.
    pub ahead_samples: u64,
}

impl Message for Resume {
    const KIND: Kind = Kind::Resume;
}

/// Counts of input an actor rejected, by reason label ([`crate::DecodeError::label`]), published when they change.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RejectionReport {
    /// The receiving actor.
    pub actor: String,
    /// Per topic key and reason: `(key, reason, count)`, totals since the actor started.
    pub counts: Vec<(String, String, u64)>,
}

impl Message for RejectionReport {
    const KIND: Kind = Kind::RejectionReport;
}

/// What happened to an actor.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum ActorEventKind {
    /// Started for the first time.
    Started,
    /// Failed (panicked or returned an error) with this message.
    Failed(String),
    /// Restarted by its supervisor after `downtime_us` microseconds.
    Restarted {
        /// Time between the failure and the new actor running, microseconds.
        downtime_us: u64,
    },
    /// Failed too often: the supervisor gave up and escalated.
    GaveUp,
    /// Stopped normally.
    Stopped,
}

/// Lifecycle event of an actor, published by its supervisor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActorEvent {
    /// Actor name.
    pub actor: String,
    /// Restart epoch of the actor after this event.
    pub epoch: u32,
    /// What happened.
    pub event: ActorEventKind,
}

impl Message for ActorEvent {
    const KIND: Kind = Kind::ActorEvent;
}
