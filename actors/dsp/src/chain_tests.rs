//! Behaviour of the whole chain: windows on stride boundaries, chunking independence, gaps, bad channels.

use crate::{Chain, DspConfig};
use aibmi_proto::{ChannelInfo, ChannelKind, GapReason};

fn channels() -> Vec<ChannelInfo> {
    ["Fp1", "C3", "Cz", "C4", "FC3", "CP3", "C1", "C5", "EOG"]
        .iter()
        .map(|l| ChannelInfo {
            label: l.to_string(),
            kind: if *l == "EOG" {
                ChannelKind::Eog
            } else {
                ChannelKind::Eeg
            },
            unit: "uV".into(),
        })
        .collect()
}

fn signal(n_frames: usize, start: usize, c: usize) -> Vec<f32> {
    (start..start + n_frames)
        .flat_map(|t| {
            (0..c).map(move |ch| {
                (10.0 * ((t as f32) * 0.0628 * (ch as f32 + 1.0)).sin()) + (t % 7) as f32
            })
        })
        .collect()
}

#[test]
fn windows_land_on_every_stride_after_one_second_and_chunking_does_not_matter() {
    let config = DspConfig::default();
    let c = channels().len();
    let x = signal(3000, 0, c);

    let mut a = Chain::new(&config, &channels(), 1000.0, true).unwrap();
    let mut windows_a = Vec::new();
    for (k, chunk) in x.chunks(50 * c).enumerate() {
        windows_a.extend(a.push((k * 50) as u64, chunk).unwrap().windows);
    }
    let mut b = Chain::new(&config, &channels(), 1000.0, true).unwrap();
    let mut windows_b = Vec::new();
    let mut at = 0;
    for chunk in x.chunks(37 * c) {
        windows_b.extend(b.push(at, chunk).unwrap().windows);
        at += (chunk.len() / c) as u64;
    }
    assert_eq!(
        a.labels(),
        ["C3", "Cz", "C4", "FC3", "CP3", "C1", "C5"],
        "Fp1 and EOG dropped"
    );
    let ends: Vec<u64> = windows_a.iter().map(|w| w.end_sample).collect();
    assert_eq!(ends.first(), Some(&1000));
    assert_eq!(ends.len(), 41, "windows at 1000, 1050, ..., 3000");
    assert!(ends.windows(2).all(|p| p[1] - p[0] == 50));
    assert_eq!(windows_a, windows_b, "chunk size changed the windows");
    let w = &windows_a[30];
    assert_eq!((w.n_channels, w.n_samples, w.samples.len()), (7, 100, 700));
    assert!(w.samples.iter().all(|v| v.is_finite()));
    assert!(!w.after_gap && w.bad_channels.is_empty());
    // windows reaching into the first second (filters settling) are marked
    assert!(windows_a[0].after_gap && windows_a[19].after_gap && !windows_a[20].after_gap);
}

#[test]
fn a_jump_in_the_sample_index_is_a_marked_gap_and_restarts_the_windows() {
    let mut chain = Chain::new(&DspConfig::default(), &channels(), 1000.0, true).unwrap();
    let c = channels().len();
    for k in 0..30 {
        let out = chain.push(k * 50, &signal(50, k as usize * 50, c)).unwrap();
        assert!(out.gap.is_none());
    }
    let out = chain.push(2000, &signal(50, 2000, c)).unwrap();
    let gap = out.gap.expect("gap not reported");
    assert_eq!(
        (gap.from_sample, gap.to_sample, gap.reason),
        (1500, 2000, GapReason::MissingInput)
    );
    assert!(
        out.windows.is_empty(),
        "a window straddling a gap was emitted"
    );
    let mut first_after = None;
    for k in 41..70u64 {
        let out = chain.push(k * 50, &signal(50, k as usize * 50, c)).unwrap();
        if first_after.is_none()
            && let Some(w) = out.windows.first()
        {
            first_after = Some(w.clone());
        }
    }
    let w = first_after.unwrap();
    assert_eq!(
        w.end_sample, 3000,
        "first window after the gap needs a full second of new data"
    );
    assert!(w.after_gap);
    assert!(
        chain.push(100, &signal(50, 100, c)).is_err(),
        "a chunk from the past was accepted"
    );
}

#[test]
fn a_restart_is_reported_even_without_missing_samples() {
    let mut chain = Chain::new(&DspConfig::default(), &channels(), 1000.0, true).unwrap();
    chain.resume_after_restart(500);
    let gap = chain
        .push(500, &signal(50, 500, channels().len()))
        .unwrap()
        .gap
        .unwrap();
    assert_eq!(
        (gap.from_sample, gap.to_sample, gap.reason),
        (500, 500, GapReason::Restart)
    );
}

#[test]
fn nan_and_flat_channels_are_flagged_and_never_passed_on_as_numbers() {
    let mut chain = Chain::new(&DspConfig::default(), &channels(), 1000.0, true).unwrap();
    let c = channels().len();
    let mut windows = Vec::new();
    for k in 0..40u64 {
        let mut x = signal(50, k as usize * 50, c);
        if k == 30 {
            for f in 0..50 {
                x[f * c + 2] = f32::NAN; // Cz
                x[f * c + 3] = 7.0; // C4 flat
            }
        }
        let out = chain.push(k * 50, &x).unwrap();
        if k == 30 {
            let a = out.artefacts.clone().expect("artefacts not flagged");
            assert_eq!(a.non_finite, vec![2]);
            assert_eq!(a.flat, vec![3]);
        }
        windows.extend(out.windows);
    }
    let after = windows.iter().find(|w| w.end_sample == 1550).unwrap();
    assert!(
        after.samples.iter().all(|v| v.is_finite()),
        "NaN leaked into a window"
    );
    // kept channels: C3 Cz C4 ... -> Cz is 1, C4 is 2
    assert_eq!(after.bad_channels, vec![1, 2]);
    let before = windows.iter().find(|w| w.end_sample == 1500).unwrap();
    assert!(before.bad_channels.is_empty());
}

#[test]
fn an_amplitude_artefact_flags_the_very_window_that_holds_it() {
    let mut chain = Chain::new(&DspConfig::default(), &channels(), 1000.0, true).unwrap();
    let c = channels().len();
    let mut flagged = Vec::new();
    for k in 0..80u64 {
        let mut x = signal(50, k as usize * 50, c);
        if k == 50 {
            for f in 0..50 {
                x[f * c + 1] += if f % 2 == 0 { 5000.0 } else { -5000.0 }; // C3
            }
        }
        let out = chain.push(k * 50, &x).unwrap();
        if k == 50 {
            assert_eq!(out.artefacts.as_ref().unwrap().over_threshold, vec![1]);
        }
        for w in out.windows {
            if w.bad_channels.contains(&0) {
                flagged.push(w.end_sample);
            }
        }
    }
    // the chunk ends at 2550: every window from it until the artefact has left the window (plus the
    // resampler's delay) marks C3 (kept channel 0) bad
    assert_eq!(flagged.first(), Some(&2550));
    assert!(flagged.last().unwrap() >= &3550, "{flagged:?}");
    assert!(flagged.windows(2).all(|p| p[1] - p[0] == 50));
}
