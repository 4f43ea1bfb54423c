//! `aibmi dsp --until filter` on real EEG equals scipy's causal sosfilt of the same chain.

use crate::support::{aibmi, eegmmidb, read_npy, repo, run_ok};

#[test]
fn filter_stage_matches_scipy_on_eegmmidb_within_1e_9_of_rms() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("filtered.npy");
    let run = run_ok(
        aibmi()
            .args(["dsp", "--until", "filter", "--in"])
            .arg(eegmmidb().join("S001R04.edf"))
            .arg("--out")
            .arg(&out),
    );
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.contains("notch 120 Hz") && stderr.contains("skipped"),
        "no warning for notches above Nyquist: {stderr}"
    );

    let (shape, ours) = read_npy(&out);
    let (ref_shape, reference) = read_npy(&repo().join("tests/fixtures/S001R04_filter_scipy.npy"));
    assert_eq!(shape, ref_shape);
    assert_eq!(shape, vec![64, 20000]);
    let rms = (reference.iter().map(|v| v * v).sum::<f64>() / reference.len() as f64).sqrt();
    let worst = ours
        .iter()
        .zip(&reference)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    println!(
        "filter stage vs scipy: max |error| {worst:.3e}, signal RMS {rms:.3} uV, ratio {:.3e}",
        worst / rms
    );
    assert!(rms > 1.0, "reference looks empty");
    assert!(
        worst <= 1e-9 * rms,
        "max error {worst} exceeds 1e-9 x RMS {rms}"
    );
}

#[test]
fn every_stage_runs_and_the_resampled_output_has_the_window_rate() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("all.npy");
    run_ok(
        aibmi()
            .args(["dsp", "--decoding-channels", "--in"])
            .arg(eegmmidb().join("S001R04.edf"))
            .arg("--out")
            .arg(&out),
    );
    let (shape, values) = read_npy(&out);
    // EEGMMIDB has 64 channels; --decoding-channels drops Fp1, Fpz, Fp2
    assert_eq!(shape[0], 61);
    assert_eq!(shape[1], 20000 * 100 / 160);
    assert!(values.iter().all(|v| v.is_finite()));
    let tail = &values[(shape[1] as usize / 2)..shape[1] as usize];
    let rms = (tail.iter().map(|v| v * v).sum::<f64>() / tail.len() as f64).sqrt();
    assert!((0.5..2.0).contains(&rms), "normalised channel RMS {rms}");
}
