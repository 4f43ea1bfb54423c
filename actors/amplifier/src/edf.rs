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

/// The byte offset of signal `i`'s field in an EDF header of `ns` signals: the fixed 256 bytes, then
/// each field for every signal in turn (`offset` is the field's offset per signal: 96 the unit, 104 the
/// physical minimum, 216 the samples per record, ...), 8 bytes per signal for the numeric fields.
fn signal_field(ns: usize, offset: usize, i: usize) -> usize {
    256 + offset * ns + 8 * i
}

/// The header's promises a reader relies on, each refusal naming the field and its byte offset in
/// the header: a positive record duration, data signals with samples and a range to scale them by,
/// and a file as long as the records it declares.
fn check_header(
    h: &edf_rs::headers::edf_header::EDFHeader,
    file_len: u64,
    count_field: &str,
) -> Result<(), String> {
    // edf-rs reads a record count that is not a number as -1 ("still recording")
    match count_field.parse::<i64>() {
        Ok(-1) => {
            return Err(
                "the header's record count (bytes 236-243) is -1: the recorder never \
                        closed the file"
                    .into(),
            );
        }
        Ok(_) => {}
        Err(_) => {
            return Err(format!(
                "the header's record count (bytes 236-243) is {count_field:?}, not a number"
            ));
        }
    }
    let duration = h.get_record_duration();
    if !(duration.is_finite() && duration > 0.0) {
        return Err(format!(
            "the header's record duration (bytes 244-251) is {duration} s; it must be a positive number of seconds"
        ));
    }
    let signals = h.get_signals();
    let ns = signals.len();
    let field = |offset: usize, i: usize| signal_field(ns, offset, i);
    let mut data = 0;
    for (i, s) in signals
        .iter()
        .enumerate()
        .filter(|(_, s)| !s.is_annotation())
    {
        data += 1;
        let label = s.label.trim();
        if s.samples_count == 0 {
            return Err(format!(
                "signal {} ({label}) has 0 samples per data record (byte {})",
                i + 1,
                field(216, i)
            ));
        }
        let span = s.physical_maximum - s.physical_minimum;
        if !(span.is_finite() && span != 0.0) {
            return Err(format!(
                "signal {} ({label}): its physical minimum and maximum (bytes {} and {}) are both {}; \
                 the channel cannot be scaled to {}",
                i + 1,
                field(104, i),
                field(112, i),
                s.physical_minimum,
                s.physical_dimension.trim()
            ));
        }
        if s.digital_minimum >= s.digital_maximum {
            return Err(format!(
                "signal {} ({label}): its digital minimum {} (byte {}) is not below its maximum {} (byte {})",
                i + 1,
                s.digital_minimum,
                field(120, i),
                s.digital_maximum,
                field(128, i)
            ));
        }
    }
    if data == 0 {
        return Err("no data signals (only annotations)".into());
    }
    match h.get_record_count() {
        Some(0) => Err("the header's record count (bytes 236-243) is 0: no data".into()),
        Some(n) => {
            let want = h.get_header_bytes() as u64 + n as u64 * h.data_record_bytes() as u64;
            if want > file_len {
                let whole = file_len.saturating_sub(h.get_header_bytes() as u64)
                    / h.data_record_bytes().max(1) as u64;
                Err(format!(
                    "the header declares {n} data records ({want} bytes), the file has {file_len}: \
                     truncated in data record {} (at byte {})",
                    whole + 1,
                    h.get_header_bytes() as u64 + whole * h.data_record_bytes() as u64
                ))
            } else {
                Ok(())
            }
        }
        None => Ok(()),
    }
}

/// The bytes of an EDF/BDF file cut to its first `records` data records, its header's record count
/// set to match (small files for tests and fuzz seeds); `None` if the header cannot be read.
pub fn first_records(edf: &[u8], records: usize) -> Option<Vec<u8>> {
    let field = |at: usize, len: usize| -> Option<usize> {
        String::from_utf8_lossy(edf.get(at..at + len)?)
            .trim()
            .parse()
            .ok()
    };
    let ns = field(252, 4)?;
    let width = if edf.first() == Some(&0xff) { 3 } else { 2 };
    let per_record: usize = (0..ns)
        .map(|i| field(signal_field(ns, 216, i), 8))
        .sum::<Option<usize>>()?;
    let mut out = edf
        .get(..256 * (ns + 1) + records * per_record * width)?
        .to_vec();
    out[236..244].copy_from_slice(format!("{records:<8}").as_bytes());
    Some(out)
}

/// The first 256 bytes of the file (the fixed part of an EDF header), or what there is of them.
fn file_head(path: &Path) -> Vec<u8> {
    let mut head = Vec::with_capacity(256);
    let _ = std::fs::File::open(path)
        .and_then(|f| std::io::Read::read_to_end(&mut std::io::Read::take(f, 256), &mut head));
    head
}

/// Reads a whole EDF, EDF+, BDF or BDF+ file. All data signals must share one sampling rate.
pub fn read_edf(path: &Path) -> Result<EdfRecording, SourceError> {
    let name = path.display().to_string();
    let malformed = |panic: String| {
        SourceError::Open(format!(
            "{name}: a malformed EDF/BDF file (the EDF reader failed on it: {panic})"
        ))
    };
    let head = file_head(path);
    if head.len() >= 8 && head[..8] != *b"0       " && head[..8] != *b"\xffBIOSEMI" {
        return Err(SourceError::Open(format!(
            "{name}: not an EDF or BDF file: it begins with {:02x?}, where an EDF begins with \
             \"0\" and seven spaces and a BDF with \\xffBIOSEMI",
            &head[..8]
        )));
    }
    let mut edf = aibmi_proto::files::without_panic(|| EDFFile::open(path))
        .map_err(malformed)?
        .map_err(|e| SourceError::Open(format!("{name}: {}", in_words(&e))))?;
    let signals: Vec<SignalHeader> = edf.header.get_signals().clone();
    let duration = edf.header.get_record_duration();
    let file_len = std::fs::metadata(path).map(|m| m.len()).unwrap_or(u64::MAX);
    let count_field = head.get(236..244).map_or_else(String::new, |f| {
        String::from_utf8_lossy(f).trim().to_owned()
    });
    check_header(&edf.header, file_len, &count_field)
        .map_err(|e| SourceError::Open(format!("{name}: {e}")))?;
    let data_signals: Vec<usize> = (0..signals.len())
        .filter(|&i| !signals[i].is_annotation())
        .collect();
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
    // voltage channels are published in µV whatever the file's unit (an EDF in mV is common)
    let scales = data_signals
        .iter()
        .map(|&i| {
            let label = signals[i].label.trim();
            crate::units::scale_of(label, kind_of_label(label), &signals[i].physical_dimension)
                .map_err(|e| SourceError::Open(format!("{name}: signal {}: {e}", i + 1)))
        })
        .collect::<Result<Vec<f64>, _>>()?;
    let mut data = Vec::new();
    let mut annotations = Vec::new();
    let (header_bytes, record_bytes) = (
        edf.header.get_header_bytes(),
        edf.header.data_record_bytes(),
    );
    let mut records = 0usize;
    let place = |records: usize| {
        format!(
            "data record {} (byte {})",
            records + 1,
            header_bytes + records * record_bytes
        )
    };
    while let Some(record) = aibmi_proto::files::without_panic(|| edf.read_record())
        .map_err(|panic| malformed(format!("{}: {panic}", place(records))))?
        .map_err(|e| SourceError::Read(format!("{name}: {}: {}", place(records), in_words(&e))))?
    {
        records += 1;
        let start = data.len();
        data.resize(start + per_record * c, 0.0);
        for (k, &si) in data_signals.iter().enumerate() {
            let s = &signals[si];
            let values: Vec<i32> = match &record.raw_signal_samples[k] {
                Samples::Values16Bit(v) => v.iter().map(|&d| d as i32).collect(),
                Samples::Values24Bit(v) => v.clone(),
            };
            for (t, d) in values.into_iter().take(per_record).enumerate() {
                data[start + t * c + k] = digital_to_physical(d, s) * scales[k];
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
            let kind = kind_of_label(&label);
            ChannelInfo {
                kind,
                unit: if crate::units::is_voltage(kind) {
                    crate::units::MICROVOLTS.to_owned()
                } else {
                    signals[i].physical_dimension.trim().to_owned()
                },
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

    /// The repository's S001R04 cut to its first `records` data records.
    fn cut(records: usize) -> Vec<u8> {
        let b = std::fs::read(repo_data().join("S001R04.edf")).unwrap();
        first_records(&b, records).unwrap()
    }

    fn repo_data() -> std::path::PathBuf {
        // the directory cargo runs the test in, not the one it was compiled in: a target directory
        // shared between clones may hold a binary built from another clone's path
        let dir = std::env::var_os("CARGO_MANIFEST_DIR").map_or_else(
            || env!("CARGO_MANIFEST_DIR").into(),
            std::path::PathBuf::from,
        );
        dir.join("../../data/eegmmidb-s001")
    }

    #[test]
    fn a_corrupt_edf_is_refused_naming_the_file_the_field_and_its_place() {
        let dir = tempfile::tempdir().unwrap();
        let error = |name: &str, bytes: &[u8]| {
            let path = dir.path().join(name);
            std::fs::write(&path, bytes).unwrap();
            let e = read_edf(&path).unwrap_err().to_string();
            assert!(e.contains(name), "names the file: {e}");
            e
        };
        let good = cut(2);
        let ns = 65;
        let with = |at: usize, text: &str| {
            let mut b = good.clone();
            b[at..at + text.len()].copy_from_slice(text.as_bytes());
            b
        };
        let rec = read_edf(&{
            let p = dir.path().join("good.edf");
            std::fs::write(&p, &good).unwrap();
            p
        })
        .unwrap();
        assert_eq!(rec.n_frames(), 320, "two records of 160 frames");

        let e = error("truncated.edf", &good[..good.len() - 1000]);
        assert!(
            e.contains("truncated in data record 2 (at byte 37536)"),
            "{e}"
        );
        let e = error("header-only.edf", &good[..256 * (ns + 1)]);
        assert!(
            e.contains("truncated in data record 1 (at byte 16896)"),
            "{e}"
        );
        let e = error("zero-duration.edf", &with(244, "0       "));
        assert!(e.contains("record duration (bytes 244-251) is 0 s"), "{e}");
        let e = error("negative-duration.edf", &with(244, "-1      "));
        assert!(e.contains("record duration (bytes 244-251) is -1 s"), "{e}");
        let e = error("open.edf", &with(236, "-1      "));
        assert!(e.contains("record count (bytes 236-243) is -1"), "{e}");
        let e = error("no-records.edf", &with(236, "0       "));
        assert!(e.contains("record count (bytes 236-243) is 0"), "{e}");
        let e = error("count.edf", &with(236, "2x      "));
        assert!(
            e.contains("record count (bytes 236-243) is \"2x\", not a number"),
            "{e}"
        );
        // signal 3's physical maximum rewritten to its minimum
        let min =
            String::from_utf8_lossy(&good[256 + 104 * ns + 16..256 + 104 * ns + 24]).to_string();
        let e = error("flat.edf", &with(256 + 112 * ns + 16, &min));
        assert!(
            e.contains("signal 3 (Fc1.)")
                && e.contains(&format!(
                    "bytes {} and {}",
                    256 + 104 * ns + 16,
                    256 + 112 * ns + 16
                )),
            "{e}"
        );
        let e = error("samples.edf", &with(256 + 216 * ns, "0       "));
        assert!(
            e.contains("signal 1 (Fc5.) has 0 samples per data record"),
            "{e}"
        );
        // found by the fuzz target: an annotation whose header runs past its record made edf-rs panic
        let crash = repo_data()
            .join("../../fuzz/src/doors/__fuzz__/edf/corpus/crash-edf-rs-annotation-slice.edf");
        let e = error("annotation.edf", &std::fs::read(crash).unwrap());
        assert!(
            e.contains("a malformed EDF/BDF file (the EDF reader failed on it"),
            "{e}"
        );
        // the same file in mV: its values a thousandth, its samples the same in µV
        let mut in_mv = good.clone();
        for i in 0..64 {
            let at = 256 + 96 * ns + 8 * i;
            in_mv[at..at + 8].copy_from_slice(b"mV      ");
            for (field, scale) in [(104, 1e-3), (112, 1e-3)] {
                let at = 256 + field * ns + 8 * i;
                let v: f64 = String::from_utf8_lossy(&good[at..at + 8])
                    .trim()
                    .parse()
                    .unwrap();
                let text = format!("{:<8}", format!("{}", v * scale));
                in_mv[at..at + 8].copy_from_slice(&text.as_bytes()[..8]);
            }
        }
        let p = dir.path().join("mv.edf");
        std::fs::write(&p, &in_mv).unwrap();
        let mv = read_edf(&p).unwrap();
        assert!(mv.info.channels.iter().all(|c| c.unit == "uV"));
        let worst = mv
            .data
            .iter()
            .zip(&rec.data)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-6, "µV from a file in mV differ by {worst}");
        let mut in_degrees = good.clone();
        in_degrees[256 + 96 * ns + 8 * 9..256 + 96 * ns + 8 * 10].copy_from_slice(b"degC    ");
        let e = error("degrees.edf", &in_degrees);
        assert!(
            e.contains("signal 10: channel C1..: its unit \"degC\" is not a voltage"),
            "{e}"
        );
        let e = error("noise.edf", &[0x89; 600]);
        assert!(
            e.contains("not an EDF or BDF file: it begins with [89, 89"),
            "{e}"
        );
    }

    #[test]
    fn reads_a_real_eegmmidb_run() {
        let path = repo_data().join("S001R04.edf");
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
