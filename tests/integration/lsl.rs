//! The LSL inlet against a real pylsl outlet, inside a network namespace made for the test (only its
//! own loopback exists there, so LSL's discovery traffic reaches nothing else). One channel is declared in
//! mV, and arrives in µV.

use crate::support::run_ok;
use std::process::Command;

const OUTLET: &str = r#"
import time, pylsl
info = pylsl.StreamInfo("AibmiTestAmp", "EEG", 3, 500, "float32", "aibmi-test")
chs = info.desc().append_child("channels")
for label, unit in [("C3", "microvolts"), ("Cz", "microvolts"), ("C4", "mV")]:
    c = chs.append_child("channel"); c.append_child_value("label", label); c.append_child_value("unit", unit)
out = pylsl.StreamOutlet(info)
i, t0 = 0, time.time()
while time.time() - t0 < 15:
    out.push_chunk([[float(i + k), float(-(i + k)), 7.0] for k in range(10)])
    i += 10
    time.sleep(0.02)
"#;

/// Runs a shell command in a new network namespace with only its own loopback: root makes the namespace
/// directly, anyone else through a user namespace where they are root.
fn in_private_netns(shell: &str) -> std::process::Output {
    let is_root = run_ok(Command::new("id").arg("-u"))
        .stdout
        .starts_with(b"0\n");
    let mut unshare = Command::new("unshare");
    unshare.arg("--net");
    if !is_root {
        unshare.arg("--map-root-user");
    }
    run_ok(unshare.args(["sh", "-c", shell]).env("RUST_LOG", "warn"))
}

fn liblsl() -> String {
    let out = run_ok(Command::new("python3").arg("-c").arg(
        "import os, pylsl; print(os.path.join(os.path.dirname(pylsl.__file__), 'lib', 'liblsl.so'))",
    ));
    String::from_utf8_lossy(&out.stdout).trim().to_owned()
}

#[test]
fn lsl_inlet_reads_a_pylsl_outlet_in_a_private_network_namespace() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("outlet.py");
    std::fs::write(&script, OUTLET).unwrap();
    let shell = format!(
        "ip link set lo up && (python3 {script} & echo $! > {script}.pid) && sleep 1 && {bin} lsl pull --name AibmiTestAmp --frames 300 --timeout-s 10 --library {lib}; status=$?; kill $(cat {script}.pid); exit $status",
        script = script.display(),
        bin = env!("CARGO_BIN_EXE_aibmi"),
        lib = liblsl(),
    );
    let out = in_private_netns(&shell);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout.lines().last().expect("no output");
    let v: serde_json::Value = serde_json::from_str(line).expect("no JSON");
    assert_eq!(v["source"], "lsl:AibmiTestAmp");
    assert_eq!(v["rate_hz"], 500.0);
    assert_eq!(v["labels"], serde_json::json!(["C3", "Cz", "C4"]));
    assert_eq!(v["frames"], 300);
    // the outlet counts up on channel 0 and down on channel 1; channel 2 is constant
    let first = v["first_frame"].as_array().unwrap();
    let last = v["last_frame"].as_array().unwrap();
    let (a, b) = (first[0].as_f64().unwrap(), last[0].as_f64().unwrap());
    assert_eq!(
        b - a,
        299.0,
        "frames missing or repeated between {a} and {b}"
    );
    assert_eq!(first[1].as_f64().unwrap(), -a);
    // C4 is declared in mV: its 7 mV arrive as 7000 µV
    assert_eq!(last[2].as_f64().unwrap(), 7000.0);
}

/// The whole path from a live LSL amplifier: LSL -> amplifier actor -> DSP -> recorder, stopped with
/// Ctrl-C, all inside a private network namespace.
#[test]
fn a_live_lsl_stream_is_recorded_and_processed_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("outlet.py");
    std::fs::write(&script, OUTLET).unwrap();
    let manifest = crate::support::manifest(
        dir.path(),
        "lsl.toml",
        &format!(
            r#"
session = "lsl"
[actors.amplifier]
kind = "amplifier"
config = {{ source = {{ type = "lsl", name = "AibmiTestAmp", library = "{lib}", resolve_timeout_s = 10.0 }}, wait_for = ["dsp", "recorder"] }}
[actors.dsp]
kind = "dsp"
[actors.recorder]
kind = "recorder"
config = {{ path = "lsl.mcap" }}
"#,
            lib = liblsl()
        ),
    );
    let shell = format!(
        "ip link set lo up && (python3 {script} & echo $! > {script}.pid) && sleep 1 && ({bin} run --manifest {manifest} --out {out} > {out}/run.log 2>&1 & echo $! > {out}/pid) && sleep 5 && kill -INT $(cat {out}/pid) && while kill -0 $(cat {out}/pid) 2>/dev/null; do sleep 0.1; done; kill $(cat {script}.pid); true",
        script = script.display(),
        bin = env!("CARGO_BIN_EXE_aibmi"),
        manifest = manifest.display(),
        out = dir.path().display(),
    );
    in_private_netns(&shell);
    let log = std::fs::read_to_string(dir.path().join("run.log")).unwrap_or_default();
    let ins = crate::support::inspect(&dir.path().join("lsl.mcap"));
    assert!(
        ins["damaged_tail"].is_null(),
        "unfinished recording; log:\n{log}"
    );
    let raw = &ins["raw"];
    assert_eq!(raw["rate_hz"], 500.0, "log:\n{log}");
    assert_eq!(raw["channels"], 3);
    let samples = raw["samples_per_channel"].as_u64().unwrap();
    println!(
        "recorded {samples} live samples ({:.1} s at 500 Hz)",
        samples as f64 / 500.0
    );
    assert!(
        samples >= 1000,
        "only {samples} samples in about 4 s; log:\n{log}"
    );
    assert!(raw["discontinuities"].as_array().unwrap().is_empty());
    // windows every 50 ms once a second of signal is in
    let w = &ins["windows"];
    assert!(w["count"].as_u64().unwrap() >= 20, "{w}");
    assert_eq!(w["stride"], 25, "50 ms at 500 Hz");
    assert_eq!(w["in_order"], true);
    // the outlet's counter arrives in order, sample by sample
    let mut previous: Option<f32> = None;
    let mut checked = 0;
    aibmi_recorder::read_messages(&dir.path().join("lsl.mcap"), |m| {
        if let aibmi_proto::AnyMessage::RawChunk(c) = &m.message.body {
            for t in 0..c.n_frames() {
                let v = c.frame(t)[0];
                if let Some(p) = previous {
                    assert_eq!(v, p + 1.0, "LSL samples lost or repeated");
                }
                previous = Some(v);
                checked += 1;
            }
        }
    })
    .unwrap();
    assert_eq!(checked, samples);
}
