//! The DSP panics at a chosen sample: it is back within 100 ms, the recording keeps every raw sample,
//! and the windows go on without a gap (the new life continues its last life's chain and handles the
//! chunk it failed on again).

use crate::support::{aibmi, inspect, manifest, run_ok};

#[test]
fn dsp_panic_is_restarted_fast_and_no_window_is_lost() {
    let dir = tempfile::tempdir().unwrap();
    let fault_at = 30_000u64;
    let path = manifest(
        dir.path(),
        "fault.toml",
        &format!(
            r#"
session = "fault"
[actors.amplifier]
kind = "amplifier"
config = {{ source = {{ type = "sim", seed = 5, duration_s = 60.0 }}, wait_for = ["dsp", "recorder"] }}
[actors.dsp]
kind = "dsp"
fault_at_sample = {fault_at}
[actors.recorder]
kind = "recorder"
config = {{ path = "fault.mcap" }}
"#
        ),
    );
    let out = run_ok(
        aibmi()
            .args(["run", "--manifest"])
            .arg(&path)
            .arg("--out")
            .arg(dir.path()),
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("(\"dsp\", 1)"),
        "dsp was not restarted exactly once: {stdout}"
    );

    let ins = inspect(&dir.path().join("fault.mcap"));
    // every raw sample is there
    assert_eq!(ins["raw"]["samples_per_channel"], 60_000);
    assert!(ins["raw"]["discontinuities"].as_array().unwrap().is_empty());
    // the failure and the restart were recorded, and the restart took < 100 ms
    let events = ins["actor_events"].as_array().unwrap();
    let failed = events
        .iter()
        .find(|e| e["actor"] == "dsp" && e["event"].get("Failed").is_some())
        .expect("no failure event");
    assert!(
        failed["event"]["Failed"]
            .as_str()
            .unwrap()
            .contains("fault injected"),
        "{failed}"
    );
    let restarted = events
        .iter()
        .find(|e| e["actor"] == "dsp" && e["event"].get("Restarted").is_some())
        .expect("no restart event");
    let downtime_us = restarted["event"]["Restarted"]["downtime_us"]
        .as_u64()
        .unwrap();
    println!("DSP restarted after {downtime_us} us");
    assert!(downtime_us < 100_000, "restart took {downtime_us} us");
    assert_eq!(restarted["epoch"], 1);
    // the new life went on from the chain its last life left and handled again the chunk that life
    // failed on: no gap, every window, in order
    let gaps = ins["gaps"].as_array().unwrap();
    assert!(gaps.is_empty(), "{gaps:?}");
    let w = &ins["windows"];
    assert!(
        w["unmarked_gaps"].as_array().unwrap().is_empty(),
        "an unmarked gap: {w}"
    );
    assert_eq!(w["in_order"], true);
    assert_eq!(
        w["count"].as_u64().unwrap(),
        (60_000 - 1000) / 50 + 1,
        "{w}"
    );
    assert!(
        ins["topics"].as_array().unwrap().iter().any(|t| t["key"]
            .as_str()
            .unwrap()
            .ends_with("dsp/window")
            && t["sample_range"][1].as_u64().unwrap() == 60_000),
        "windows did not resume to the end"
    );
}
