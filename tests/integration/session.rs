//! `aibmi session`: a short simulated day end to end (open loop -> training -> decorrelated -> training
//! -> center-out with CLDA -> evaluation), its metrics.json, and the same seed giving the same bytes.

use crate::support::{aibmi, run_ok};
use std::path::Path;

fn short_session(out: &Path) -> serde_json::Value {
    run_ok(aibmi().args([
        "session",
        "--seed",
        "3",
        "--out",
        out.to_str().unwrap(),
        "--open-loop-trials",
        "20",
        "--decorrelated-trials",
        "24",
        "--radial-trials",
        "24",
        "--evaluation-trials",
        "8",
        "--adaptation-blocks",
        "1",
        "--max-epochs",
        "12",
    ]));
    let text = std::fs::read_to_string(out.join("metrics.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

#[test]
fn a_short_day_runs_end_to_end_and_the_same_seed_gives_the_same_metrics() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let m = short_session(&a);
    let blocks = m["blocks"].as_array().unwrap();
    let tasks: Vec<&str> = blocks.iter().map(|b| b["task"].as_str().unwrap()).collect();
    // open loop, decorrelated, one CLDA block, one evaluation block per target size
    assert_eq!(
        tasks,
        [
            "open_loop",
            "decorrelated",
            "center_out",
            "center_out",
            "center_out",
            "center_out",
            "center_out"
        ]
    );
    for key in [
        "task",
        "day",
        "copilot",
        "target_diameter",
        "trials",
        "success_pct",
        "hit_rate_per_min",
        "median_trial_time_s",
        "median_first_touch_s",
        "median_dial_in_s",
        "path_efficiency_pct",
        "fitts_itr_bps",
    ] {
        assert!(
            blocks[2].get(key).is_some(),
            "{key} missing from {}",
            blocks[2]
        );
    }
    assert_eq!(blocks[0]["trials"], 20);
    assert_eq!(blocks[1]["trials"], 24);
    let sizes: Vec<f64> = blocks[3..]
        .iter()
        .map(|b| b["target_diameter_cm"].as_f64().unwrap())
        .collect();
    assert_eq!(sizes, [7.0, 4.7, 3.5, 2.9]);
    // the participant controls the cursor: the big targets are acquired well above chance
    let success = blocks[3]["success_pct"].as_f64().unwrap();
    assert!(success >= 50.0, "7 cm evaluation success {success} %");
    assert!(blocks[3]["median_trial_time_s"].as_f64().unwrap() < 24.0);
    // every block kept its recording and trials
    for b in blocks {
        let name = b["name"].as_str().unwrap();
        assert!(a.join("day1").join(format!("{name}.mcap")).exists());
        assert!(a.join("day1").join(format!("{name}.trials.jsonl")).exists());
    }
    // the eye-artefact check runs on the session and reports both decoders
    run_ok(aibmi().args([
        "analyze",
        "decodability",
        "--session",
        a.to_str().unwrap(),
        "--max-epochs",
        "12",
        "--json",
    ]));
    let d: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(a.join("analysis/decodability.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(d["chance"], 0.125);
    assert_eq!(
        d["test_trials"], 32,
        "four evaluation blocks of 8 radial trials"
    );
    for key in [
        "decorrelated_decoder_accuracy",
        "center_out_decoder_accuracy",
    ] {
        let acc = d[key].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&acc), "{key} {acc}");
    }
    // the same seed again: byte-identical metrics
    short_session(&b);
    let (ja, jb) = (
        std::fs::read(a.join("metrics.json")).unwrap(),
        std::fs::read(b.join("metrics.json")).unwrap(),
    );
    assert!(ja == jb, "metrics.json differs between two runs of seed 3");
}
