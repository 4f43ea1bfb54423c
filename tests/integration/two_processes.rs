//! Two OS processes on 127.0.0.1: the amplifier in one, DSP and recorder in the other, a 10-minute
//! simulated session at full speed. The recording holds every raw sample and every window, in order.

use crate::support::{aibmi, count, free_port, inspect, manifest};
use std::process::Stdio;
use std::time::{Duration, Instant};

fn wait(child: &mut std::process::Child, name: &str, deadline: Instant) {
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            assert!(status.success(), "{name} exited with {status}");
            return;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("{name} did not finish in time");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn ten_minute_session_across_two_processes_loses_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let port = free_port();
    let path = manifest(
        dir.path(),
        "two.toml",
        &format!(
            r#"
session = "two"
[hosts.amp-pc]
zenoh = {{ listen = ["tcp/127.0.0.1:{port}"] }}
[hosts.decode-pc]
zenoh = {{ connect = ["tcp/127.0.0.1:{port}"] }}
[actors.amplifier]
kind = "amplifier"
host = "amp-pc"
config = {{ source = {{ type = "sim", profile = "healthy", seed = 3, duration_s = 600.0 }}, wait_for = ["dsp", "recorder"] }}
[actors.dsp]
kind = "dsp"
host = "decode-pc"
[actors.recorder]
kind = "recorder"
host = "decode-pc"
config = {{ path = "two.mcap" }}
"#
        ),
    );
    let started = Instant::now();
    let mut amp = aibmi()
        .args(["node", "--host", "amp-pc", "--manifest"])
        .arg(&path)
        .arg("--out")
        .arg(dir.path().join("amp"))
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let mut decode = aibmi()
        .args(["node", "--host", "decode-pc", "--manifest"])
        .arg(&path)
        .arg("--out")
        .arg(dir.path())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(600);
    wait(&mut decode, "decode-pc", deadline);
    wait(&mut amp, "amp-pc", deadline);
    let wall = started.elapsed().as_secs_f64();

    let ins = inspect(&dir.path().join("two.mcap"));
    println!(
        "10 simulated minutes over two processes in {wall:.1} s ({:.0}x real time)",
        600.0 / wall
    );
    let raw = &ins["raw"];
    assert_eq!(
        raw["samples_per_channel"], 600_000,
        "raw samples per channel"
    );
    assert_eq!(raw["channels"], 65);
    assert_eq!(raw["span"], serde_json::json!([0, 600_000]));
    assert_eq!(
        raw["discontinuities"].as_array().unwrap().len(),
        0,
        "raw stream has holes"
    );
    assert_eq!(count(&ins, "/eeg/raw"), 12_000);
    let w = &ins["windows"];
    // one window every 50 samples from 1000 to 600000
    assert_eq!(w["count"], 11_981);
    assert_eq!(w["stride"], 50);
    assert_eq!(w["in_order"], true);
    assert_eq!(w["unmarked_gaps"].as_array().unwrap().len(), 0);
    assert_eq!(w["marked_gaps"], 0);
    assert!(ins["gaps"].as_array().unwrap().is_empty());
    assert!(ins["damaged_tail"].is_null());
}
