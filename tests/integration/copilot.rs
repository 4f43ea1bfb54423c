//! `aibmi eval copilot`: the copilots side by side through the referee's center-out rules.

use crate::support::{aibmi, run_ok};

#[test]
fn eval_copilot_prints_one_metrics_block_per_copilot_and_both_copilots_beat_none() {
    let out = run_ok(aibmi().args([
        "eval",
        "copilot",
        "--copilot",
        "none",
        "--copilot",
        "bayes",
        "--copilot",
        "ppo",
        "--user",
        "surrogate",
        "--target-diameter",
        "0.2",
        "--trials",
        "32",
        "--seed",
        "3",
        "--json",
    ]));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let results = v["results"].as_array().expect("results");
    assert_eq!(results.len(), 3);
    for (r, name) in results.iter().zip(["none", "bayes", "ppo"]) {
        assert_eq!(r["copilot"], name);
        assert_eq!(r["task"], "center_out");
        assert_eq!(r["trials"], 32);
        assert!((r["target_diameter"].as_f64().unwrap() - 0.2).abs() < 1e-12);
        for key in [
            "success_pct",
            "hit_rate_per_min",
            "median_trial_time_s",
            "median_dial_in_s",
            "path_efficiency_pct",
            "fitts_itr_bps",
        ] {
            assert!(r[key].is_number(), "{name}: {key} = {}", r[key]);
        }
    }
    let hits = |i: usize| results[i]["hit_rate_per_min"].as_f64().unwrap();
    assert!(
        hits(1) > 1.3 * hits(0),
        "bayes {} vs none {}",
        hits(1),
        hits(0)
    );
    // the shipped policy helps the surrogate user as much as it did when it was shipped (2.8x)
    assert!(
        hits(2) > 2.0 * hits(0),
        "ppo {} vs none {}",
        hits(2),
        hits(0)
    );
    assert_eq!(v["assist"]["charge"]["softmax_temperature"], 0.2);
    assert_eq!(v["assist"]["blend"]["form"], "alpha");
}

#[test]
fn eval_copilot_refuses_a_missing_model_clearly() {
    let out = aibmi()
        .args(["eval", "copilot", "--copilot", "/nonexistent/policy.onnx"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/nonexistent/policy.onnx"), "{err}");
    let out = aibmi()
        .args(["eval", "copilot", "--copilot", "mystery"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr)
            .contains("expected none, ppo, bayes, oracle or a FILE.onnx")
    );
}
