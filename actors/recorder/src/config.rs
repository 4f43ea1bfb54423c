//! Recorder configuration.

use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Configuration of the recorder actor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecorderConfig {
    /// The MCAP file to write (a restarted recorder continues in `<stem>.partN.mcap` beside it).
    pub path: PathBuf,
    /// Longest time between two flushes to disk, ms (default 500; at most 1000 by contract).
    #[serde(default = "default_flush")]
    pub flush_ms: u64,
    /// Topic suffixes whose end-of-stream message ends the recording once all have arrived
    /// (default `eeg/end` and `dsp/end`).
    #[serde(default = "default_end_topics")]
    pub end_topics: Vec<String>,
    /// After the first end-of-stream, stop anyway when the others have not come within this long, s
    /// (default 10).
    #[serde(default = "default_grace")]
    pub end_grace_s: f64,
    /// Topic suffixes not written (default none). `dsp/window` is the one worth leaving out: the DSP's
    /// windows are twice the raw EEG in bytes and the same chain recomputes them from it sample for sample.
    #[serde(default)]
    pub skip_topics: Vec<String>,
}

fn default_flush() -> u64 {
    500
}
fn default_end_topics() -> Vec<String> {
    vec!["eeg/end".into(), "dsp/end".into()]
}
fn default_grace() -> f64 {
    10.0
}

impl RecorderConfig {
    /// Defaults for a file.
    pub fn new(path: PathBuf) -> RecorderConfig {
        RecorderConfig {
            path,
            flush_ms: default_flush(),
            end_topics: default_end_topics(),
            end_grace_s: default_grace(),
            skip_topics: Vec::new(),
        }
    }
}
