//! Preprocessed EEG as the DSP actor publishes it.

use crate::{InvalidMessage, Kind, Message};
use serde::{Deserialize, Serialize};

/// Describes the decoder windows: the channels kept and their rate. Published before the first window and
/// whenever it changes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DspInfo {
    /// Labels of the channels of every window, in order.
    pub channels: Vec<String>,
    /// Rate of the window samples in Hz (100 for the CNN).
    pub rate_hz: f64,
    /// Samples per channel in a window (100 = 1 s).
    pub window_samples: u32,
    /// Rate of the raw stream the windows are cut from, Hz.
    pub raw_rate_hz: f64,
    /// Group delay of the causal resampler, ms: a window stamped with raw index `n` holds the signal up to
    /// about `n - delay` (40 ms with the default polyphase filter at 1000 -> 100 Hz).
    pub delay_ms: f64,
}

impl Message for DspInfo {
    const KIND: Kind = Kind::DspInfo;
    fn validate(&self) -> Result<(), InvalidMessage> {
        if !(self.rate_hz > 0.0 && self.raw_rate_hz > 0.0) {
            return Err("non-positive rate".into());
        }
        Ok(())
    }
}

/// One decoder window: the newest second of preprocessed signal, channel-major (`samples[ch * n_samples + t]`),
/// the layout of the CNN input C x T.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EegWindow {
    /// Raw sample index one past the window's last sample (the tick this window belongs to).
    pub end_sample: u64,
    /// Channels in the window.
    pub n_channels: u16,
    /// Samples per channel.
    pub n_samples: u16,
    /// The values, `n_channels * n_samples`.
    pub samples: Vec<f32>,
    /// Indices (into the window's channels) of channels flagged bad anywhere in the window; their values
    /// are not to be trusted.
    pub bad_channels: Vec<u16>,
    /// True when the window reaches into a settling period: the first `settle_ms` of the stream or after a
    /// marked gap (filters restarted), so its values are not to be trusted yet.
    pub after_gap: bool,
}

impl Message for EegWindow {
    const KIND: Kind = Kind::EegWindow;
    fn validate(&self) -> Result<(), InvalidMessage> {
        let expected = self.n_channels as usize * self.n_samples as usize;
        if self.samples.len() != expected {
            return Err(InvalidMessage(format!(
                "{} values for a {}x{} window",
                self.samples.len(),
                self.n_channels,
                self.n_samples
            )));
        }
        if let Some(bad) = self.bad_channels.iter().find(|&&c| c >= self.n_channels) {
            return Err(InvalidMessage(format!("bad channel {bad} out of range")));
        }
        Ok(())
    }
}

/// Channels flagged in one raw chunk (SPEC section 2): non-finite values, flat (railed or disconnected),
/// amplitude over the threshold. Indices are into the raw stream's channels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Artefacts {
    /// First raw sample of the chunk.
    pub first_sample: u64,
    /// Frames in the chunk.
    pub n_frames: u32,
    /// Channels with NaN or infinite values.
    pub non_finite: Vec<u16>,
    /// Channels whose peak-to-peak range was below the flat threshold.
    pub flat: Vec<u16>,
    /// Channels whose absolute amplitude exceeded the threshold.
    pub over_threshold: Vec<u16>,
}

impl Message for Artefacts {
    const KIND: Kind = Kind::Artefacts;
}

/// Why a derived stream has a gap.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum GapReason {
    /// The producing actor was restarted and lost its history.
    Restart,
    /// Input samples were missing (a jump in the sample index).
    MissingInput,
}

/// A discontinuity in a derived stream, published so that no gap is ever silent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StreamGap {
    /// The stream (topic suffix) that has the gap, e.g. `dsp/window`.
    pub stream: String,
    /// First raw sample index that was not processed.
    pub from_sample: u64,
    /// Raw sample index where processing resumed.
    pub to_sample: u64,
    /// Why.
    pub reason: GapReason,
}

impl Message for StreamGap {
    const KIND: Kind = Kind::StreamGap;
    fn validate(&self) -> Result<(), InvalidMessage> {
        if self.to_sample < self.from_sample {
            return Err("gap ends before it starts".into());
        }
        Ok(())
    }
}
