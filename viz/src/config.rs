//! Configuration of the viz actor.

use serde::{Deserialize, Serialize};

use crate::RerunTarget;

/// What the viz actor shows and where it sends it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VizConfig {
    /// Where the log goes.
    pub target: RerunTarget,
    /// rerun recording id (default: the session name); one recording per block in `aibmi session`.
    #[serde(default)]
    pub recording: Option<String>,
    /// Raw EEG channels shown, by label (default C3, Cz, C4 and AF3: two motor sites, the midline and
    /// a frontal site where eye movements show).
    #[serde(default = "default_channels")]
    pub eeg_channels: Vec<String>,
    /// Every how many raw samples one is shown (default 10: 100 Hz from 1000 Hz).
    #[serde(default = "default_decimate")]
    pub eeg_decimate: usize,
    /// Ticks of cursor trail (default 40: 2 s at 20 Hz).
    #[serde(default = "default_trail")]
    pub trail_ticks: usize,
    /// Velocity arrows show where the cursor would be after this long, s (default 0.5).
    #[serde(default = "default_arrow_s")]
    pub arrow_s: f64,
    /// Topic suffixes whose end of stream ends the view once all have come (default `eeg/end` and
    /// `dsp/end`; the others are waited for 3 s after the first).
    #[serde(default = "default_end_topics")]
    pub end_topics: Vec<String>,
}

fn default_end_topics() -> Vec<String> {
    vec!["eeg/end".into(), "dsp/end".into()]
}

fn default_channels() -> Vec<String> {
    ["C3", "Cz", "C4", "AF3"].map(String::from).to_vec()
}
fn default_decimate() -> usize {
    10
}
fn default_trail() -> usize {
    40
}
fn default_arrow_s() -> f64 {
    0.5
}

impl VizConfig {
    /// Defaults for a target.
    pub fn new(target: RerunTarget) -> VizConfig {
        VizConfig {
            target,
            recording: None,
            eeg_channels: default_channels(),
            eeg_decimate: default_decimate(),
            trail_ticks: default_trail(),
            arrow_s: default_arrow_s(),
            end_topics: default_end_topics(),
        }
    }
}
