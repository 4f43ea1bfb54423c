//! A recorder killed without warning (SIGKILL, no unwinding) loses at most its last second: the file it
//! leaves is read back up to the last flush. Ctrl-C stops a session properly.

use crate::support::{aibmi, inspect, manifest};
use std::process::Stdio;
use std::time::{Duration, Instant};

/// Starts `aibmi run` on a real-time simulated session (60 s) recording into `<dir>/<name>.mcap`, flushed
/// every 500 ms.
fn spawn_realtime_session(dir: &std::path::Path, name: &str) -> std::process::Child {
    let path = manifest(
        dir,
        &format!("{name}.toml"),
        &format!(
            r#"
session = "{name}"
[actors.amplifier]
kind = "amplifier"
config = {{ source = {{ type = "sim", seed = 4, duration_s = 60.0 }}, speed = "realtime", wait_for = ["dsp", "recorder"] }}
[actors.dsp]
kind = "dsp"
[actors.recorder]
kind = "recorder"
config = {{ path = "{name}.mcap", flush_ms = 500 }}
"#
        ),
    );
    aibmi()
        .args(["run", "--manifest"])
        .arg(&path)
        .arg("--out")
        .arg(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

#[test]
fn a_killed_session_keeps_everything_but_the_last_second() {
    let dir = tempfile::tempdir().unwrap();
    let mut child = spawn_realtime_session(dir.path(), "crash");
    let recording = dir.path().join("crash.mcap");
    let started = Instant::now();
    while !recording.exists() && started.elapsed() < Duration::from_secs(20) {
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_secs(4));
    let streamed_s = started.elapsed().as_secs_f64();
    child.kill().unwrap();
    child.wait().unwrap();

    let ins = inspect(&recording);
    let kept_s = ins["raw"]["samples_per_channel"].as_f64().unwrap() / 1000.0;
    println!(
        "streamed about {streamed_s:.2} s in real time; the killed recording kept {kept_s:.2} s"
    );
    assert!(ins["raw"]["discontinuities"].as_array().unwrap().is_empty());
    // at most one second lost (flushes every 500 ms; 0.2 s for start-up and the kill itself)
    assert!(
        kept_s >= streamed_s - 1.0 - 0.2,
        "kept only {kept_s} s of about {streamed_s} s"
    );
    assert!(kept_s <= streamed_s + 0.1);
}

#[test]
fn ctrl_c_ends_a_realtime_session_with_a_finished_recording() {
    let dir = tempfile::tempdir().unwrap();
    let mut child = spawn_realtime_session(dir.path(), "stop");
    std::thread::sleep(Duration::from_secs(3));
    let interrupted = Instant::now();
    let status = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let deadline = Instant::now() + Duration::from_secs(20);
    let exit = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(
            Instant::now() < deadline,
            "the session did not stop after Ctrl-C"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    println!(
        "stopped {:.2} s after Ctrl-C",
        interrupted.elapsed().as_secs_f64()
    );
    assert!(exit.success(), "exit status {exit}");
    let ins = inspect(&dir.path().join("stop.mcap"));
    assert!(
        ins["damaged_tail"].is_null(),
        "the recording was not finished: {}",
        ins["damaged_tail"]
    );
    let kept = ins["raw"]["samples_per_channel"].as_u64().unwrap();
    assert!(
        (2_000..4_000).contains(&kept),
        "{kept} samples for about 3 s"
    );
    let end = ins["topics"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["key"].as_str().unwrap().ends_with("/eeg/end"))
        .expect("no end of stream");
    assert_eq!(
        end["sample_range"][0].as_u64().unwrap(),
        kept,
        "the end of stream is where the samples end"
    );
    assert!(
        ins["topics"]
            .as_array()
            .unwrap()
            .iter()
            .any(|t| t["key"].as_str().unwrap().ends_with("/dsp/end"))
    );
}
