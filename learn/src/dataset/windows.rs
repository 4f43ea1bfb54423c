//! Training windows: a labelled stream through the same DSP chain the session runs, cut into windows
//! inside the cued trials (SPEC 3: 1 s windows, ~100 ms stride, the first 1000 ms of each trial dropped).

use aibmi_dsp::{Chain, DspConfig};
use serde::{Deserialize, Serialize};

use super::raw::LabelledRaw;
use crate::error::LearnError;

/// Which windows of a trial are used.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WindowSpec {
    /// Drop windows starting earlier than this into the trial (ms).
    pub drop_ms: f64,
    /// Stride between kept windows (ms; a multiple of the DSP stride).
    pub stride_ms: f64,
}

impl Default for WindowSpec {
    fn default() -> Self {
        WindowSpec {
            drop_ms: 1000.0,
            stride_ms: 100.0,
        }
    }
}

/// Windows with their labels; window i is `data[i * C * T .. (i + 1) * C * T]`, channel-major.
#[derive(Debug, Clone, Default)]
pub struct WindowSet {
    /// Channel labels (C).
    pub channels: Vec<String>,
    /// Samples per channel (T).
    pub samples: usize,
    /// Sample rate of the windows (Hz).
    pub rate_hz: f64,
    /// The values.
    pub data: Vec<f32>,
    /// Class index (the CNN's output order) per window.
    pub labels: Vec<usize>,
    /// Trial id per window (unique across the set).
    pub trials: Vec<usize>,
    /// Source index per window (which file or stream it came from).
    pub sources: Vec<usize>,
    /// Names of the sources.
    pub source_names: Vec<String>,
    /// Windows left out because a channel was flagged bad or the filters were settling.
    pub skipped: usize,
}

impl WindowSet {
    /// Number of windows.
    pub fn len(&self) -> usize {
        self.labels.len()
    }

    /// True when there is no window.
    pub fn is_empty(&self) -> bool {
        self.labels.is_empty()
    }

    /// Values per window (C x T).
    pub fn per_window(&self) -> usize {
        self.channels.len() * self.samples
    }

    /// Window `i`'s values.
    pub fn window(&self, i: usize) -> &[f32] {
        let p = self.per_window();
        &self.data[i * p..(i + 1) * p]
    }

    /// Number of distinct trials.
    pub fn n_trials(&self) -> usize {
        self.trials.iter().max().map_or(0, |m| m + 1)
    }

    /// Appends another set with the same channels and shape (trial ids and sources renumbered).
    pub fn append(&mut self, other: WindowSet) -> Result<(), LearnError> {
        if self.channels.is_empty() {
            *self = other;
            return Ok(());
        }
        if other.channels != self.channels || other.samples != self.samples {
            return Err(LearnError::Data(format!(
                "{:?} has {} channels x {} samples, earlier data {} x {} (channels must match by label)",
                other.source_names,
                other.channels.len(),
                other.samples,
                self.channels.len(),
                self.samples
            )));
        }
        let (t0, s0) = (self.n_trials(), self.source_names.len());
        self.data.extend(other.data);
        self.labels.extend(other.labels);
        self.trials.extend(other.trials.iter().map(|t| t + t0));
        self.sources.extend(other.sources.iter().map(|s| s + s0));
        self.source_names.extend(other.source_names);
        self.skipped += other.skipped;
        Ok(())
    }
}

/// Runs `raw` through the DSP chain (decoding channels) and keeps the windows inside its trials.
pub fn extract(
    raw: &LabelledRaw,
    dsp: &DspConfig,
    spec: &WindowSpec,
) -> Result<WindowSet, LearnError> {
    let rate = raw.info.rate_hz;
    let mut chain = Chain::new(dsp, &raw.info.channels, rate, true)?;
    let n_ch = raw.info.channels.len();
    let window_raw = (dsp.window_ms * rate / 1000.0).round() as u64;
    let drop_raw = (spec.drop_ms * rate / 1000.0).round() as u64;
    let every = (spec.stride_ms / dsp.stride_ms).round().max(1.0) as u64;
    let stride_raw = (dsp.stride_ms * rate / 1000.0).round() as u64;
    let chunk = stride_raw.max(1) as usize;
    let mut set = WindowSet {
        channels: chain.labels().to_vec(),
        rate_hz: dsp.window_rate_hz,
        source_names: vec![raw.name.clone()],
        ..Default::default()
    };
    let mut trial = 0usize;
    let n_frames = raw.frames.len() / n_ch;
    let mut at = 0usize;
    while at < n_frames {
        let take = chunk.min(n_frames - at);
        let out = chain.push(at as u64, &raw.frames[at * n_ch..(at + take) * n_ch])?;
        at += take;
        for w in out.windows {
            let start = w.end_sample.saturating_sub(window_raw);
            while trial < raw.trials.len() && raw.trials[trial].end < w.end_sample {
                trial += 1;
            }
            let Some(t) = raw.trials.get(trial) else {
                continue;
            };
            if start < t.start + drop_raw || w.end_sample > t.end {
                continue;
            }
            if !(w.end_sample / stride_raw.max(1)).is_multiple_of(every) {
                continue;
            }
            if w.after_gap || !w.bad_channels.is_empty() {
                set.skipped += 1;
                continue;
            }
            set.samples = w.n_samples as usize;
            set.data.extend_from_slice(&w.samples);
            set.labels.push(t.class.output_index());
            set.trials.push(trial);
            set.sources.push(0);
        }
    }
    // renumber trials densely
    let mut map = std::collections::BTreeMap::new();
    for t in set.trials.iter_mut() {
        let next = map.len();
        *t = *map.entry(*t).or_insert(next);
    }
    Ok(set)
}
