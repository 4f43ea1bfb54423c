//! Raw EEG as the amplifier publishes it.

use crate::{InvalidMessage, Kind, Message};
use serde::{Deserialize, Serialize};

/// What a channel measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ChannelKind {
    /// A scalp EEG electrode.
    Eeg,
    /// An electro-oculogram electrode.
    Eog,
    /// A trigger, counter or other non-physiological channel.
    Trigger,
    /// Anything else (accelerometer, GSR, ...).
    Other,
}

/// One channel of a raw stream.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChannelInfo {
    /// Electrode label as in the 10-10 system (`C3`, `Fpz`) or the source's own label.
    pub label: String,
    /// What the channel measures.
    pub kind: ChannelKind,
    /// Physical unit of the samples (`uV`).
    pub unit: String,
}

/// Describes a raw EEG stream. Published before the first chunk and again every second, so that a late or
/// restarted receiver learns the layout.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StreamInfo {
    /// Where the samples come from (`sim:healthy:seed=1`, `edf:S001R04.edf`, `lsl:ActiChamp`).
    pub source: String,
    /// Sampling rate in Hz.
    pub rate_hz: f64,
    /// The channels, in the order of every chunk's frames.
    pub channels: Vec<ChannelInfo>,
}

impl Message for StreamInfo {
    const KIND: Kind = Kind::StreamInfo;
    fn validate(&self) -> Result<(), InvalidMessage> {
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0) {
            return Err(InvalidMessage(format!(
                "rate {} Hz is not a positive number",
                self.rate_hz
            )));
        }
        if self.channels.is_empty() || self.channels.len() > u16::MAX as usize {
            return Err(InvalidMessage(format!("{} channels", self.channels.len())));
        }
        Ok(())
    }
}

/// A block of raw samples, frame-major: `samples[frame * n_channels + channel]`, in the stream's physical
/// unit. Non-finite values are allowed on the wire (a disconnected electrode is data); the DSP flags them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RawChunk {
    /// Sample index of the first frame (the session clock).
    pub first_sample: u64,
    /// Channels per frame; equals the stream info's channel count.
    pub n_channels: u16,
    /// The samples, `n_frames * n_channels` values.
    pub samples: Vec<f32>,
}

impl RawChunk {
    /// Number of frames (time points) in the chunk.
    pub fn n_frames(&self) -> usize {
        self.samples.len() / (self.n_channels.max(1) as usize)
    }

    /// Sample index one past the last frame.
    pub fn end_sample(&self) -> u64 {
        self.first_sample + self.n_frames() as u64
    }

    /// The frame at `index` (all channels at one time point).
    pub fn frame(&self, index: usize) -> &[f32] {
        let c = self.n_channels as usize;
        &self.samples[index * c..(index + 1) * c]
    }
}

impl Message for RawChunk {
    const KIND: Kind = Kind::RawChunk;
    fn validate(&self) -> Result<(), InvalidMessage> {
        if self.n_channels == 0 {
            return Err("chunk with 0 channels".into());
        }
        if !self.samples.len().is_multiple_of(self.n_channels as usize) {
            return Err(InvalidMessage(format!(
                "{} samples are not a whole number of {}-channel frames",
                self.samples.len(),
                self.n_channels
            )));
        }
        Ok(())
    }
}
