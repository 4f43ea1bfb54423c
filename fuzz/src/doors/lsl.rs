//! The LSL stream metadata an amplifier's program publishes (name, nominal rate, channel count,
//! `desc/channels`), as liblsl hands it to the inlet. Inputs are that metadata as lines: the name, the
//! rate, the count, then `label<TAB>unit` per channel. Seeds: a 64-channel EEGMMIDB-like stream and a
//! small stream with units and gaps, as pylsl outlets declare them.

use crate::{Door, fuzz_door};
use aibmi_amplifier::lsl_meta::{LslMeta, MAX_CHANNELS};

const LSL: Door = Door::new("lsl_meta");

fn meta_of(bytes: &[u8]) -> LslMeta {
    let text = String::from_utf8_lossy(bytes);
    let mut lines = text.lines();
    let name = lines.next().unwrap_or_default().to_owned();
    let rate_hz = lines
        .next()
        .and_then(|l| l.trim().parse().ok())
        .unwrap_or(f64::NAN);
    let channel_count = lines
        .next()
        .and_then(|l| l.trim().parse().ok())
        .unwrap_or(0);
    let channels = lines
        .map(|l| {
            let (label, unit) = l.split_once('\t').unwrap_or((l, ""));
            (label.to_owned(), unit.to_owned())
        })
        .collect();
    LslMeta {
        name,
        rate_hz,
        channel_count,
        channels,
    }
}

fn promise(door: &Door, input: &[u8]) {
    if let Ok((info, scales)) = door.open(input, |b| meta_of(b).stream_info()) {
        assert_eq!(scales.len(), info.channels.len());
        assert!(scales.iter().all(|f| f.is_finite() && *f > 0.0));
        assert!(
            info.rate_hz.is_finite() && info.rate_hz > 0.0,
            "{}",
            info.rate_hz
        );
        assert!((1..=MAX_CHANNELS).contains(&info.channels.len()));
        assert!(
            info.channels
                .iter()
                .all(|c| !c.label.trim().is_empty() && !c.unit.is_empty())
        );
    }
}

fuzz_door!(LSL, lsl_meta, lsl_meta_mutated, promise);
