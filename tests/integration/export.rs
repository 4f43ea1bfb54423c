//! `aibmi export edf` writes EDF+ and BDF+ that MNE reads back with the recorded values.

use crate::support::{aibmi, manifest, run_manifest, run_ok};
use std::process::Command;

#[test]
fn exported_edf_and_bdf_are_read_by_mne_with_the_recorded_values() {
    let dir = tempfile::tempdir().unwrap();
    let path = manifest(
        dir.path(),
        "export.toml",
        r#"
session = "export"
[actors.amplifier]
kind = "amplifier"
config = { source = { type = "sim", seed = 2, duration_s = 5.0 }, wait_for = ["dsp", "recorder"] }
[actors.dsp]
kind = "dsp"
[actors.recorder]
kind = "recorder"
config = { path = "export.mcap" }
"#,
    );
    run_manifest(&path, dir.path());
    let recording = dir.path().join("export.mcap");
    for (ext, flag, tolerance_uv) in [("edf", None, 2.0), ("bdf", Some("--bdf"), 0.01)] {
        let out = dir.path().join(format!("export.{ext}"));
        let mut cmd = aibmi();
        cmd.args(["export", "edf"]).arg(&recording).arg(&out);
        if let Some(f) = flag {
            cmd.arg(f);
        }
        run_ok(&mut cmd);
        // MNE reads it: channel names, rate, duration, and the values against the recording's raw EEG
        let script = format!(
            r#"
import json, mne, numpy as np
raw = mne.io.read_raw_{ext}(r"{out}", preload=True, verbose="error")
d = raw.get_data(units="uV")
print(json.dumps({{"names": raw.ch_names, "sfreq": raw.info["sfreq"], "n": int(raw.n_times),
                  "mean": d.mean(axis=1).tolist(), "std": d.std(axis=1).tolist(), "cz": d[raw.ch_names.index("Cz"), :5].tolist()}}))
"#,
            out = out.display()
        );
        let py = run_ok(Command::new("python3").arg("-c").arg(&script));
        let v: serde_json::Value = serde_json::from_slice(&py.stdout).expect("mne printed no JSON");
        assert_eq!(v["sfreq"], 1000.0, "{ext}");
        assert_eq!(v["n"], 5000, "{ext}");
        let names: Vec<&str> = v["names"]
            .as_array()
            .unwrap()
            .iter()
            .map(|n| n.as_str().unwrap())
            .collect();
        assert_eq!(names.len(), 65, "{ext}: {names:?}");
        assert!(names.contains(&"Cz") && names.contains(&"EOG") && names.contains(&"TRIGGER"));
        // every EEG/EOG channel's mean and spread as the recorder holds them (MNE reads TRIGGER as a stim channel)
        let (means, stds) = channel_stats(&recording);
        for ch in (0..65).filter(|&ch| names[ch] != "TRIGGER") {
            let (m, sd) = (
                v["mean"][ch].as_f64().unwrap(),
                v["std"][ch].as_f64().unwrap(),
            );
            assert!(
                (m - means[ch]).abs() <= tolerance_uv,
                "{ext} {}: mean {m} vs {}",
                names[ch],
                means[ch]
            );
            assert!(
                (sd - stds[ch]).abs() <= tolerance_uv,
                "{ext} {}: std {sd} vs {}",
                names[ch],
                stds[ch]
            );
        }
        // the first Cz samples as the recorder holds them
        let recorded = first_cz_samples(&recording);
        for (i, got) in v["cz"].as_array().unwrap().iter().enumerate() {
            let got = got.as_f64().unwrap();
            assert!(
                (got - recorded[i]).abs() <= tolerance_uv,
                "{ext} Cz[{i}]: {got} vs {}",
                recorded[i]
            );
        }
    }
}

fn first_cz_samples(recording: &std::path::Path) -> Vec<f64> {
    let mut out = Vec::new();
    let mut cz = None;
    aibmi_recorder::read_messages(recording, |m| match &m.message.body {
        aibmi_proto::AnyMessage::StreamInfo(i) if cz.is_none() => {
            cz = i.channels.iter().position(|c| c.label == "Cz")
        }
        aibmi_proto::AnyMessage::RawChunk(c) if out.is_empty() => {
            let ch = cz.expect("stream info after raw chunk");
            out = (0..5).map(|t| c.frame(t)[ch] as f64).collect();
        }
        _ => {}
    })
    .unwrap();
    out
}

fn channel_stats(recording: &std::path::Path) -> (Vec<f64>, Vec<f64>) {
    let (mut sum, mut sq, mut n) = (vec![0.0f64; 65], vec![0.0f64; 65], 0usize);
    aibmi_recorder::read_messages(recording, |m| {
        if let aibmi_proto::AnyMessage::RawChunk(c) = &m.message.body {
            for t in 0..c.n_frames() {
                for (ch, v) in c.frame(t).iter().enumerate() {
                    sum[ch] += *v as f64;
                    sq[ch] += (*v as f64) * (*v as f64);
                }
                n += 1;
            }
        }
    })
    .unwrap();
    let means: Vec<f64> = sum.iter().map(|s| s / n as f64).collect();
    let stds = sq
        .iter()
        .zip(&means)
        .map(|(q, m)| (q / n as f64 - m * m).max(0.0).sqrt())
        .collect();
    (means, stds)
}
