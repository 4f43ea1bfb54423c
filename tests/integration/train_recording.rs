//! A recorded session trains like the stream it recorded: labels come from the recording's trigger
//! channel, and the windows (through the same DSP chain) are those of the simulated stream itself.

use crate::support::{aibmi, manifest, run_manifest, run_ok};

#[test]
fn training_from_a_recording_equals_training_from_its_stream() {
    let dir = tempfile::tempdir().unwrap();
    let path = manifest(
        dir.path(),
        "rec.toml",
        r#"
session = "trainrec"
[actors.amplifier]
kind = "amplifier"
config = { source = { type = "sim", profile = "healthy", seed = 4, duration_s = 480.0 }, wait_for = ["recorder"] }
[actors.recorder]
kind = "recorder"
config = { path = "open_loop.mcap" }
"#,
    );
    run_manifest(&path, dir.path());
    let train = |data: &str, out: &str| -> serde_json::Value {
        let o = run_ok(
            aibmi()
                .args([
                    "train",
                    "eegnet",
                    "--json",
                    "--no-baseline",
                    "--max-epochs",
                    "2",
                    "--data",
                    data,
                    "--out",
                ])
                .arg(dir.path().join(out)),
        );
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let recording = dir.path().join("open_loop.mcap");
    let from_recording = train(recording.to_str().unwrap(), "a");
    let from_stream = train("sim:healthy:4:8", "b");
    assert_eq!(
        from_recording["trials"], 22,
        "480 s of 20 s trials + 2 s rest"
    );
    for key in ["windows", "trials", "channels"] {
        assert_eq!(from_recording[key], from_stream[key], "{key}");
    }
    let acc = |v: &serde_json::Value| -> Vec<f64> {
        v["folds"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f["val_accuracy"].as_f64().unwrap())
            .collect()
    };
    let (a, b) = (acc(&from_recording), acc(&from_stream));
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() < 1e-6, "{a:?} vs {b:?}");
    }
}
