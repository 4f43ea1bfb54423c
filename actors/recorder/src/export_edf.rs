//! Exporting the raw EEG of a recording as EDF+ (16-bit) or BDF+ (24-bit), 1-second records, each with
//! its time-keeping annotation; gap marks become annotations.

use crate::{RecorderError, read_recording};
use aibmi_proto::{AnyMessage, StreamInfo};
use edf_rs::EDFSpecifications;
use edf_rs::file::EDFFile;
use edf_rs::headers::annotation_list::AnnotationList;
use edf_rs::headers::signal_header::SignalHeader;
use edf_rs::record::Samples;
use std::path::Path;

/// What was exported.
#[derive(Debug, Clone, PartialEq)]
pub struct ExportSummary {
    /// Channels written.
    pub channels: usize,
    /// Whole 1-second records written (a trailing partial second is dropped).
    pub records: usize,
    /// Rate, Hz.
    pub rate_hz: f64,
}

fn edf_err(e: impl std::fmt::Display) -> RecorderError {
    RecorderError::Edf(e.to_string())
}

/// A physical limit as EDF's 8-character field can hold it, rounded outward.
fn edf_limit(x: f64, up: bool) -> f64 {
    let v = if up { x.ceil() } else { x.floor() };
    v.clamp(-9_999_999.0, 99_999_999.0)
}

/// Writes the raw EEG of `recording` to `out` (EDF+ or, with `bdf`, BDF+). The raw stream must be
/// contiguous and its rate a whole number of Hz.
pub fn export_edf(recording: &Path, out: &Path, bdf: bool) -> Result<ExportSummary, RecorderError> {
    let mut info: Option<StreamInfo> = None;
    let mut frames: Vec<f32> = Vec::new();
    let mut next: Option<u64> = None;
    let mut problem = None;
    let mut marks: Vec<(f64, String)> = Vec::new();
    read_recording(recording, |m| match &m.message.body {
        AnyMessage::StreamInfo(i) if info.is_none() => info = Some(i.clone()),
        AnyMessage::RawChunk(c) => {
            if next.is_some_and(|n| n != c.first_sample) && problem.is_none() {
                problem = Some(format!(
                    "raw stream jumps from sample {} to {}",
                    next.unwrap_or(0),
                    c.first_sample
                ));
            }
            next = Some(c.end_sample());
            frames.extend_from_slice(&c.samples);
        }
        AnyMessage::StreamGap(g) => marks.push((
            g.to_sample as f64,
            format!("gap in {} ({:?})", g.stream, g.reason),
        )),
        _ => {}
    })?;
    if let Some(p) = problem {
        return Err(RecorderError::Content(p));
    }
    let info =
        info.ok_or_else(|| RecorderError::Content("no stream info in the recording".into()))?;
    let c = info.channels.len();
    let rate = info.rate_hz.round() as usize;
    if (info.rate_hz - rate as f64).abs() > 1e-9 || rate == 0 {
        return Err(RecorderError::Content(format!(
            "rate {} Hz is not a whole number",
            info.rate_hz
        )));
    }
    let records = frames.len() / c / rate;
    if records == 0 {
        return Err(RecorderError::Content(
            "less than one second of raw EEG".into(),
        ));
    }
    if out.exists() {
        std::fs::remove_file(out).map_err(|source| RecorderError::Io {
            path: out.display().to_string(),
            cause: source,
        })?;
    }
    let spec = if bdf {
        EDFSpecifications::BDFPlus
    } else {
        EDFSpecifications::EDFPlus
    };
    let (dmin, dmax) = if bdf {
        (-8_388_608, 8_388_607)
    } else {
        (-32_768, 32_767)
    };
    let mut edf = EDFFile::new(out).map_err(edf_err)?;
    edf.header
        .with_specification(spec.clone())
        .with_is_continuous(true)
        .with_record_duration(1.0);
    let mut headers = Vec::with_capacity(c);
    for (ch, ci) in info.channels.iter().enumerate() {
        let column = frames
            .chunks_exact(c)
            .take(records * rate)
            .map(|f| f[ch] as f64);
        let (lo, hi) = column.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            if v.is_finite() {
                (lo.min(v), hi.max(v))
            } else {
                (lo, hi)
            }
        });
        let (lo, hi) = if lo.is_finite() {
            (edf_limit(lo, false), edf_limit(hi, true))
        } else {
            (-1.0, 1.0)
        };
        let hi = if hi <= lo { lo + 1.0 } else { hi };
        let mut s = SignalHeader::new();
        let label: String = ci
            .label
            .chars()
            .filter(|ch| ch.is_ascii())
            .take(16)
            .collect();
        let unit: String = ci.unit.chars().filter(|ch| ch.is_ascii()).take(8).collect();
        s.with_label(label)
            .with_physical_dimension(unit)
            .with_physical_range(lo, hi)
            .with_digital_range(dmin, dmax)
            .with_samples_count(rate);
        edf.insert_signal(ch, s.clone()).map_err(edf_err)?;
        headers.push(s);
    }
    let mut annotation = SignalHeader::new_annotation(0, spec);
    // room for the time-keeping TAL and the busiest second's gap marks (about 60 bytes each)
    let per_second = (0..records)
        .map(|r| {
            marks
                .iter()
                .filter(|(s, _)| (*s / info.rate_hz).floor() as usize == r)
                .count()
        })
        .max()
        .unwrap_or(0);
    let tal_bytes = 16 + marks.iter().map(|(_, t)| t.len() + 24).max().unwrap_or(0) * per_second;
    annotation.with_samples_count(tal_bytes.div_ceil(if bdf { 3 } else { 2 }).max(64));
    edf.insert_signal(c, annotation).map_err(edf_err)?;
    for r in 0..records {
        let mut record = edf.header.create_record();
        for (ch, s) in headers.iter().enumerate() {
            let k = (s.digital_maximum - s.digital_minimum) as f64
                / (s.physical_maximum - s.physical_minimum);
            let digital = (0..rate).map(|t| {
                let v = frames[(r * rate + t) * c + ch] as f64;
                let v = if v.is_finite() { v } else { s.physical_minimum };
                (((v - s.physical_minimum) * k + s.digital_minimum as f64).round() as i32)
                    .clamp(s.digital_minimum, s.digital_maximum)
            });
            record.raw_signal_samples[ch] = if bdf {
                Samples::Values24Bit(digital.collect())
            } else {
                Samples::Values16Bit(digital.map(|d| d as i16).collect())
            };
        }
        let t0 = r as f64;
        let mut tals = vec![AnnotationList::new_time_keeping(t0)];
        for (sample, text) in &marks {
            let onset = sample / info.rate_hz;
            if onset >= t0 && onset < t0 + 1.0 {
                tals.push(
                    AnnotationList::new((onset * 1000.0).round() / 1000.0, 0.0, vec![text.clone()])
                        .map_err(edf_err)?,
                );
            }
        }
        record.annotations[0] = tals;
        edf.append_record(record).map_err(edf_err)?;
    }
    edf.save().map_err(edf_err)?;
    if bdf {
        use std::io::{Seek, SeekFrom, Write};
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .open(out)
            .map_err(|source| RecorderError::Io {
                path: out.display().to_string(),
                cause: source,
            })?;
        f.seek(SeekFrom::Start(0))
            .and_then(|_| f.write_all(b"\xFFBIOSEMI"))
            .map_err(|source| RecorderError::Io {
                path: out.display().to_string(),
                cause: source,
            })?;
    }
    Ok(ExportSummary {
        channels: c,
        records,
        rate_hz: info.rate_hz,
    })
}
