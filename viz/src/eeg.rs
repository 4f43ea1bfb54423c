//! Which raw EEG channels the view shows and how they are thinned out. Pure: no rerun.

use aibmi_proto::{RawChunk, StreamInfo};

/// The shown channels of a stream, every `decimate`-th sample.
#[derive(Debug, Clone, PartialEq)]
pub struct EegPicker {
    /// (index in the frame, label) of each shown channel.
    pub channels: Vec<(usize, String)>,
    decimate: u64,
}

/// One shown channel's values in a chunk.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelSeries {
    /// Channel label.
    pub label: String,
    /// Sample indices.
    pub samples: Vec<i64>,
    /// Values (uV).
    pub values: Vec<f64>,
}

impl EegPicker {
    /// The channels of `info` named in `wanted` (unknown names are skipped with a warning, so a cap
    /// without AF3 still shows the others).
    pub fn new(info: &StreamInfo, wanted: &[String], decimate: usize) -> EegPicker {
        let channels = wanted
            .iter()
            .filter_map(|w| {
                let found = info.channels.iter().position(|c| &c.label == w);
                if found.is_none() {
                    tracing::warn!(channel = %w, "viz: no such channel in the stream");
                }
                found.map(|i| (i, w.clone()))
            })
            .collect();
        EegPicker {
            channels,
            decimate: decimate.max(1) as u64,
        }
    }

    /// The shown samples of `chunk`: those whose index is a multiple of the decimation, so the
    /// picture does not depend on how the stream was chunked.
    pub fn pick(&self, chunk: &RawChunk) -> Vec<ChannelSeries> {
        let n_ch = chunk.n_channels as usize;
        let frames: Vec<(i64, usize)> = (0..chunk.n_frames())
            .filter(|f| (chunk.first_sample + *f as u64).is_multiple_of(self.decimate))
            .map(|f| ((chunk.first_sample + f as u64) as i64, f))
            .collect();
        self.channels
            .iter()
            .filter(|(i, _)| *i < n_ch)
            .map(|(i, label)| ChannelSeries {
                label: label.clone(),
                samples: frames.iter().map(|(s, _)| *s).collect(),
                values: frames
                    .iter()
                    .map(|(_, f)| f64::from(chunk.samples[f * n_ch + i]))
                    .collect(),
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use aibmi_proto::{ChannelInfo, ChannelKind};

    #[test]
    fn picks_named_channels_on_a_fixed_sample_grid() {
        let info = StreamInfo {
            source: "test".into(),
            rate_hz: 1000.0,
            channels: ["C3", "Cz", "C4"]
                .map(|l| ChannelInfo {
                    label: l.into(),
                    kind: ChannelKind::Eeg,
                    unit: "uV".into(),
                })
                .to_vec(),
        };
        let picker = EegPicker::new(&info, &["C4".into(), "XX".into(), "C3".into()], 10);
        assert_eq!(picker.channels, [(2, "C4".into()), (0, "C3".into())]);
        // frames 95..=125, value = 10 * sample + channel
        let chunk = RawChunk {
            first_sample: 95,
            n_channels: 3,
            samples: (95..126u64)
                .flat_map(|s| (0..3).map(move |c| (10 * s + c) as f32))
                .collect(),
        };
        let picked = picker.pick(&chunk);
        assert_eq!(picked[0].label, "C4");
        assert_eq!(picked[0].samples, [100, 110, 120]);
        assert_eq!(picked[0].values, [1002.0, 1102.0, 1202.0]);
        assert_eq!(picked[1].values, [1000.0, 1100.0, 1200.0]);
    }
}
