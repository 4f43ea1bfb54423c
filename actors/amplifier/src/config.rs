//! Amplifier configuration: which source, how fast, and whom to wait for.

use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// How fast a replayable source streams.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Speed {
    /// As fast as the consumers take it (the publisher waits for them): simulation and tests.
    Fast,
    /// Paced by the wall clock at the stream's own rate.
    Realtime,
}

/// Where the samples come from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum SourceConfig {
    /// The simulated participant of SPEC section 10.
    Sim {
        /// Profile: `healthy`, `low-snr` or a profile file `FILE.toml` (default healthy).
        #[serde(default = "default_profile")]
        profile: String,
        /// Seed; the same seed gives the same session (default 1).
        #[serde(default = "default_seed")]
        seed: u64,
        /// Study day, 0-based: drift between days (default 0).
        #[serde(default)]
        day: u32,
        /// Mains frequency, Hz (default 60).
        #[serde(default = "default_line")]
        line_hz: f64,
        /// Length of the session, seconds (default 600); a cap when following a task.
        #[serde(default = "default_duration")]
        duration_s: f64,
        /// Watch the task referee's screen (`task/state`) through the profile's reaction delay instead of
        /// following the built-in open-loop cue schedule; the stream ends with the referee's block
        /// (default false).
        #[serde(default)]
        follow_task: bool,
        /// Block of the day: the same participant and day with a fresh noise stream (default 0).
        #[serde(default)]
        block: u32,
    },
    /// Replay of an EDF+/BDF+ file at its own rate.
    Edf {
        /// The file.
        path: PathBuf,
    },
    /// A live amplifier on Lab Streaming Layer.
    Lsl {
        /// Stream name to resolve (`name` property).
        name: String,
        /// Path of liblsl (default: `liblsl.so.2` on the library path, or the one in the pylsl wheel).
        #[serde(default)]
        library: Option<PathBuf>,
        /// How long to look for the stream, seconds (default 10).
        #[serde(default = "default_resolve")]
        resolve_timeout_s: f64,
    },
}

fn default_profile() -> String {
    "healthy".into()
}
fn default_seed() -> u64 {
    1
}
fn default_line() -> f64 {
    60.0
}
fn default_duration() -> f64 {
    600.0
}
fn default_resolve() -> f64 {
    10.0
}

/// Configuration of the amplifier actor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AmplifierConfig {
    /// The source.
    pub source: SourceConfig,
    /// Samples per published chunk, in ms of signal (default: one tick of the session clock). A simulated
    /// participant in lock-step with the task must chunk by the tick; a value that differs is refused.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chunk_ms: Option<f64>,
    /// Streaming speed for replayable sources (default fast).
    #[serde(default = "default_speed")]
    pub speed: Speed,
    /// Actors that must be alive before streaming starts, and that the amplifier waits to finish at the
    /// end (default none).
    #[serde(default)]
    pub wait_for: Vec<String>,
}

fn default_speed() -> Speed {
    Speed::Fast
}
