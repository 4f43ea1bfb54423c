//! An LSL stream's metadata (its name, nominal rate, channel count and `desc/channels` entries, as
//! liblsl hands them over) turned into the session's [`StreamInfo`], or refused: the values come from
//! whatever program publishes the stream.

use crate::source::SourceError;
use crate::units;
use aibmi_proto::{ChannelInfo, StreamInfo};

/// The most channels a stream may declare (the largest caps have 256; a count past this is damage).
pub const MAX_CHANNELS: usize = 1024;

/// What liblsl reports of a stream.
#[derive(Debug, Clone, PartialEq)]
pub struct LslMeta {
    /// The stream's name.
    pub name: String,
    /// Its nominal sampling rate (Hz); 0 for an irregular stream.
    pub rate_hz: f64,
    /// Its channel count.
    pub channel_count: i64,
    /// `desc/channels/channel` entries: label and unit, in order (may be fewer than the channels).
    pub channels: Vec<(String, String)>,
}

impl LslMeta {
    /// The stream as the session sees it, and the factor each channel's samples are multiplied by:
    /// labels from the metadata (`chN` where none is given), the kind each label suggests, voltage
    /// channels in µV (scaled from mV, V or nV), other channels in their own unit. Refuses an irregular
    /// or non-finite rate, a channel count outside 1..=[`MAX_CHANNELS`] and a voltage channel whose
    /// unit is no voltage, naming the stream.
    pub fn stream_info(&self) -> Result<(StreamInfo, Vec<f32>), SourceError> {
        let refuse = |why: String| SourceError::Open(format!("LSL stream {:?}: {why}", self.name));
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0) {
            return Err(refuse(format!(
                "its nominal rate is {} Hz; an amplifier's stream has a fixed, positive rate",
                self.rate_hz
            )));
        }
        let n = usize::try_from(self.channel_count)
            .ok()
            .filter(|n| (1..=MAX_CHANNELS).contains(n))
            .ok_or_else(|| {
                refuse(format!(
                    "it declares {} channels (1 to {MAX_CHANNELS} expected)",
                    self.channel_count
                ))
            })?;
        let mut scales = Vec::with_capacity(n);
        let mut channels = Vec::with_capacity(n);
        for i in 0..n {
            let (label, unit) = self.channels.get(i).cloned().unwrap_or_default();
            let label = match label.trim() {
                "" => format!("ch{}", i + 1),
                l => l.to_owned(),
            };
            let kind = crate::edf::kind_of_label(&label);
            scales.push(units::scale_of(&label, kind, &unit).map_err(refuse)? as f32);
            channels.push(ChannelInfo {
                kind,
                unit: match unit.trim() {
                    _ if units::is_voltage(kind) => units::MICROVOLTS.into(),
                    "" => "a.u.".into(),
                    u => u.to_owned(),
                },
                label,
            });
        }
        let info = StreamInfo {
            source: format!("lsl:{}", self.name),
            rate_hz: self.rate_hz,
            channels,
        };
        Ok((info, scales))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn meta(rate_hz: f64, channel_count: i64) -> LslMeta {
        LslMeta {
            name: "ActiChamp-1".into(),
            rate_hz,
            channel_count,
            channels: vec![
                ("C3".into(), "microvolts".into()),
                (" ".into(), String::new()),
            ],
        }
    }

    #[test]
    fn metadata_becomes_the_stream_or_a_refusal_naming_it() {
        let (info, scales) = meta(500.0, 3).stream_info().unwrap();
        let labels: Vec<&str> = info.channels.iter().map(|c| c.label.as_str()).collect();
        assert_eq!(labels, ["C3", "ch2", "ch3"]);
        assert_eq!(info.channels[0].unit, "uV");
        assert_eq!(info.channels[1].unit, "a.u.");
        assert_eq!(scales, [1.0, 1.0, 1.0]);
        assert_eq!(info.source, "lsl:ActiChamp-1");
        let mut in_volts = meta(500.0, 2);
        in_volts.channels = vec![("C3".into(), "V".into()), ("EOG".into(), "mV".into())];
        let (info, scales) = in_volts.stream_info().unwrap();
        assert_eq!(scales, [1e6, 1e3]);
        assert!(info.channels.iter().all(|c| c.unit == "uV"));
        in_volts.channels[0].1 = "counts".into();
        let e = in_volts.stream_info().unwrap_err().to_string();
        assert!(
            e.contains("channel C3: its unit \"counts\" is not a voltage"),
            "{e}"
        );
        for (rate, n, want) in [
            (0.0, 3, "nominal rate is 0 Hz"),
            (f64::NAN, 3, "nominal rate is NaN Hz"),
            (500.0, 0, "declares 0 channels"),
            (500.0, -4, "declares -4 channels"),
            (500.0, 1 << 40, "declares 1099511627776 channels"),
        ] {
            let e = meta(rate, n).stream_info().unwrap_err().to_string();
            assert!(e.contains("\"ActiChamp-1\"") && e.contains(want), "{e}");
        }
    }
}
