//! Real EEG: EEGNet trained on EEGMMIDB S001 runs 3-8 (4 classes), held out on runs 9-10, beside the
//! CSP + shrinkage LDA baseline on the same split; then `aibmi eval decoder` on the held-out runs.

use crate::support::{aibmi, eegmmidb, run_ok};

fn runs(numbers: &[u32]) -> Vec<String> {
    numbers
        .iter()
        .map(|r| {
            eegmmidb()
                .join(format!("S001R{r:02}.edf"))
                .display()
                .to_string()
        })
        .collect()
}

#[test]
fn eegnet_on_real_eeg_beats_chance_and_matches_csp_lda() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("decoder");
    let output = run_ok(
        aibmi()
            .args(["train", "eegnet", "--json", "--data"])
            .args(runs(&[3, 4, 5, 6, 7, 8]))
            .arg("--holdout")
            .args(runs(&[9, 10]))
            .arg("--out")
            .arg(&out),
    );
    let s: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(
        s["channels"].as_array().unwrap().len(),
        61,
        "64 minus Fp1, Fpz, Fp2"
    );
    assert_eq!(s["folds"].as_array().unwrap().len(), 5);
    let acc = |k: &str, level: &str| s[k][level].as_f64().unwrap();
    let (cnn_w, cnn_t) = (
        acc("holdout", "window_accuracy"),
        acc("holdout", "trial_accuracy"),
    );
    let (csp_w, csp_t) = (
        acc("baseline_holdout", "window_accuracy"),
        acc("baseline_holdout", "trial_accuracy"),
    );
    eprintln!(
        "held out: EEGNet {cnn_w:.3} / {cnn_t:.3}, CSP+LDA {csp_w:.3} / {csp_t:.3} (window / trial)"
    );
    for a in [cnn_w, cnn_t, csp_w, csp_t] {
        assert!(a > 0.25 + 0.05, "not above chance: {a}");
    }
    assert!(cnn_w >= csp_w - 0.05, "EEGNet {cnn_w} vs CSP+LDA {csp_w}");
    // the decoder directory evaluates to the same numbers
    let eval = run_ok(
        aibmi()
            .args(["eval", "decoder", "--json", "--decoder"])
            .arg(&out)
            .arg("--data")
            .args(runs(&[9, 10])),
    );
    let e: serde_json::Value = serde_json::from_slice(&eval.stdout).unwrap();
    assert!((e["window_accuracy"].as_f64().unwrap() - cnn_w).abs() < 1e-9);
    assert!((e["trial_accuracy"].as_f64().unwrap() - cnn_t).abs() < 1e-9);
    assert_eq!(
        e["classes"],
        serde_json::json!(["left", "right", "up", "down"])
    );
    let confusion = e["confusion"].as_array().unwrap();
    assert_eq!(confusion.len(), 4);
    let total: u64 = confusion
        .iter()
        .flat_map(|r| r.as_array().unwrap())
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert_eq!(total, e["windows"].as_u64().unwrap());
    for f in [
        "model.onnx",
        "model_standard.onnx",
        "decoder.toml",
        "K.npy",
        "training.json",
        "confusion_fold1.csv",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
}
