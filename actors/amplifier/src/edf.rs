//! EDF+/BDF+ files: reading a whole recording (edf-rs), and replaying it as an amplifier source.

use crate::source::{ReadOutcome, Source, SourceError};
use aibmi_proto::montage::{normalize_label, position};
use aibmi_proto::{ChannelInfo, ChannelKind, StreamInfo};
use edf_rs::error::edf_error::EDFError;
use edf_rs::file::EDFFile;
use edf_rs::headers::signal_header::SignalHeader;
use edf_rs::record::Samples;
use std::path::Path;

/// One EDF+ annotation.
#[derive(Debug, Clone, PartialEq)]
pub struct Annotation {
    /// Onset, seconds from the start of the file.
    pub onset_s: f64,
    /// Duration, seconds (0 if none was given).
    pub duration_s: f64,
    /// The text (`T1`).
    pub text: String,
}

/// A whole EDF+/BDF+ recording in memory, in physical units.
#[derive(Debug, Clone)]
pub struct EdfRecording {
    /// Stream description (labels as in the file, rate, units).
    pub info: StreamInfo,
    /// Samples, frame-major (`data[frame * channels + channel]`), physical units.
    pub data: Vec<f64>,
    /// Annotations of the file.
    pub annotations: Vec<Annotation>,
}

impl EdfRecording {
    /// Frames in the recording.
    pub fn n_frames(&self) -> usize {
        self.data.len() / self.info.channels.len().max(1)
    }
}

fn digital_to_physical(d: i32, s: &SignalHeader) -> f64 {
    let span = (s.digital_maximum - s.digital_minimum) as f64;
    if span == 0.0 {
        return s.physical_minimum;
    }
    s.physical_minimum
        + (d - s.digital_minimum) as f64 * (s.physical_maximum - s.physical_minimum) / span
}

/// The channel kind a label suggests.
pub fn kind_of_label(label: &str) -> ChannelKind {
    let upper = label.to_ascii_uppercase();
    if upper.contains("EOG") {
        ChannelKind::Eog
    } else if upper.contains("TRIG") || upper.contains("STATUS") || upper.contains("MARKER") {
        ChannelKind::Trigger
    } else if position(&normalize_label(label)).is_some() || upper.starts_with("EEG") {
        ChannelKind::Eeg
    } else {
        ChannelKind::Other
    }
}

/// What went wrong with an EDF file, in words a lab can act on (edf-rs's own text is its Debug output).
fn in_words(e: &EDFError) -> String {
    use std::io::ErrorKind;
    match e {
        EDFError::FileReadError(io) | EDFError::FileWriteError(io) => match io.kind() {
            ErrorKind::UnexpectedEof => {
                "the file ends before its header or last data record does (truncated?)".into()
            }
            _ => aibmi_proto::io_in_words(io),
        },
        EDFError::ReadWhileRecording => {
            "the header's record count is -1: the recorder never closed the file".into()
        }
        EDFError::InvalidHeaderSize => {
            "the header size field does not match the signal count".into()
        }
        EDFError::InvalidRecordCount => "the header's record count is not a number".into(),
        EDFError::InvalidRecordDuration => "the header's record duration is not a number".into(),
        EDFError::InvalidSignalCount => "the header's signal count is not a number".into(),
        EDFError::InvalidPhysicalRange => {
            "a signal's physical minimum or maximum is not a number".into()
        }
        EDFError::InvalidDigitalRange => {
            "a signal's digital minimum or maximum is not a number".into()
        }
        EDFError::InvalidSamplesCount => "a signal's samples per record is not a number".into(),
        EDFError::InvalidStartDate | EDFError::InvalidStartTime => {
            "the header's start date or time is not dd.mm.yy / hh.mm.ss".into()
        }
        EDFError::InvalidASCII | EDFError::IllegalCharacters => {
            "the header holds characters that are not printable ASCII: not an EDF/BDF file?".into()
        }
        EDFError::InvalidHeaderTAL | EDFError::MissingAnnotations => {
            "an EDF+ annotation record is malformed".into()
        }
        other => format!("not a readable EDF/BDF file ({other:?})"),
    }
}

/// Reads a whole EDF, EDF+, BDF or BDF+ file. All data signals must share one sampling rate.
pub fn read_edf(path: &Path) -> Result<EdfRecording, SourceError> {
    let name = path.display().to_string();
    let mut edf =
        EDFFile::open(path).map_err(|e| SourceError::Open(format!("{name}: {}", in_words(&e))))?;
    let signals: Vec<SignalHeader> = edf.header.get_signals().clone();
    let duration = edf.header.get_record_duration();
    if !(duration.is_finite() && duration > 0.0) {
        return Err(SourceError::Open(format!(
            "{name}: the header's record duration is {duration} s; it must be a positive number of seconds"
        )));
    }
    let data_signals: Vec<usize> = (0..signals.len())
        .filter(|&i| !signals[i].is_annotation())
        .collect();
    if data_signals.is_empty() {
        return Err(SourceError::Open(format!("{name}: no data signals")));
    }
    let rates: Vec<f64> = data_signals
        .iter()
        .map(|&i| signals[i].samples_count as f64 / duration)
        .collect();
    if rates.iter().any(|r| (r - rates[0]).abs() > 1e-9) {
        return Err(SourceError::Open(format!(
            "{name}: signals have different rates {rates:?}; resample first"
        )));
    }
    let per_record = signals[data_signals[0]].samples_count;
    let c = data_signals.len();
    let mut data = Vec::new();
    let mut annotations = Vec::new();
    while let Some(record) = edf
        .read_record()
        .map_err(|e| SourceError::Read(format!("{name}: {}", in_words(&e))))?
    {
        let start = data.len();
        data.resize(start + per_record * c, 0.0);
        for (k, &si) in data_signals.iter().enumerate() {
            let s = &signals[si];
            let values: Vec<i32> = match &record.raw_signal_samples[k] {
                Samples::Values16Bit(v) => v.iter().map(|&d| d as i32).collect(),
                Samples::Values24Bit(v) => v.clone(),
            };
            for (t, d) in values.into_iter().take(per_record).enumerate() {
                data[start + t * c + k] = digital_to_physical(d, s);
            }
        }
        for tals in &record.annotations {
            for tal in tals {
                let texts = if tal.is_time_keeping() {
                    &tal.annotations[1..]
                } else {
                    &tal.annotations[..]
                };
                for text in texts.iter().filter(|t| !t.is_empty()) {
                    annotations.push(Annotation {
                        onset_s: tal.onset,
                        duration_s: tal.duration,
                        text: text.clone(),
                    });
                }
            }
        }
    }
    let channels = data_signals
        .iter()
        .map(|&i| {
            let label = signals[i].label.trim().to_owned();
            ChannelInfo {
                kind: kind_of_label(&label),
                unit: signals[i].physical_dimension.trim().to_owned(),
                label,
            }
        })
        .collect();
    let file = path
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or(name);
    Ok(EdfRecording {
        info: StreamInfo {
            source: format!("edf:{file}"),
            rate_hz: rates[0],
            channels,
        },
        data,
        annotations,
    })
}

/// Replays an EDF recording at its own rate.
pub struct EdfSource {
    recording: EdfRecording,
    next_frame: usize,
}

impl EdfSource {
    /// Opens and reads the file.
    pub fn open(path: &Path) -> Result<EdfSource, SourceError> {
        Ok(EdfSource {
            recording: read_edf(path)?,
            next_frame: 0,
        })
    }
}

impl Source for EdfSource {
    fn info(&self) -> &StreamInfo {
        &self.recording.info
    }

    fn read(&mut self, max_frames: usize, out: &mut Vec<f32>) -> Result<ReadOutcome, SourceError> {
        let total = self.recording.n_frames();
        if self.next_frame >= total {
            return Ok(ReadOutcome::End);
        }
        let n = max_frames.min(total - self.next_frame);
        let c = self.recording.info.channels.len();
        out.extend(
            self.recording.data[self.next_frame * c..(self.next_frame + n) * c]
                .iter()
                .map(|&v| v as f32),
        );
        self.next_frame += n;
        Ok(ReadOutcome::Frames(n))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_errors_name_the_file_and_say_what_is_wrong_in_words() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("nowhere.edf");
        let text = read_edf(&missing).unwrap_err().to_string();
        assert!(
            text.contains("nowhere.edf") && text.contains("no such file"),
            "{text}"
        );
        assert!(!text.contains("FileReadError"), "{text}");
        let short = dir.path().join("short.edf");
        std::fs::write(&short, b"0       ").unwrap();
        let text = read_edf(&short).unwrap_err().to_string();
        assert!(
            text.contains("short.edf") && text.contains("truncated"),
            "{text}"
        );
    }

    #[test]
    fn reads_a_real_eegmmidb_run() {
        // the directory cargo runs the test in, not the one it was compiled in: a target directory
        // shared between clones may hold a binary built from another clone's path
        let dir = std::env::var_os("CARGO_MANIFEST_DIR").map_or_else(
            || env!("CARGO_MANIFEST_DIR").into(),
            std::path::PathBuf::from,
        );
        let path = dir.join("../../data/eegmmidb-s001/S001R04.edf");
        if !path.exists() {
            panic!("the repository's EEG data is missing at {}", path.display());
        }
        let rec = read_edf(&path).unwrap();
        assert_eq!(rec.info.rate_hz, 160.0);
        assert_eq!(rec.info.channels.len(), 64);
        assert_eq!(rec.info.channels[0].label, "Fc5.");
        assert!(
            rec.info.channels.iter().all(|c| c.kind == ChannelKind::Eeg),
            "{:?}",
            rec.info.channels
        );
        assert!(rec.n_frames() >= 19_000, "{} frames", rec.n_frames());
        let t: Vec<&str> = rec.annotations.iter().map(|a| a.text.as_str()).collect();
        assert!(
            t.contains(&"T1") && t.contains(&"T2") && t.contains(&"T0"),
            "{t:?}"
        );
        let rms = (rec.data.iter().map(|v| v * v).sum::<f64>() / rec.data.len() as f64).sqrt();
        assert!(rms > 5.0 && rms < 500.0, "rms {rms} uV");
    }
}
