//! One clock: the manifest's `[clock]` reaches every node, with no setting restating it.

use crate::support::{manifest, run_manifest};
use aibmi_proto::AnyMessage;

#[test]
fn a_manifest_clock_of_100_samples_per_tick_makes_100_sample_chunks_and_windows_100_samples_apart()
{
    let dir = tempfile::tempdir().unwrap();
    let path = manifest(
        dir.path(),
        "clock.toml",
        r#"
session = "clock"
[clock]
raw_rate_hz = 1000.0
tick_samples = 100
[actors.amplifier]
kind = "amplifier"
config = { source = { type = "sim", seed = 3, duration_s = 3.0 }, wait_for = ["dsp", "recorder"] }
[actors.dsp]
kind = "dsp"
config = { stride_ms = 100.0 }
[actors.recorder]
kind = "recorder"
config = { path = "clock.mcap" }
"#,
    );
    run_manifest(&path, dir.path());
    let (mut chunks, mut windows) = (Vec::new(), Vec::new());
    aibmi_recorder::reader::read_recording(&dir.path().join("clock.mcap"), |m| {
        match m.message.body {
            AnyMessage::RawChunk(c) => chunks.push(c.n_frames()),
            AnyMessage::EegWindow(w) => windows.push(w.end_sample),
            _ => {}
        }
    })
    .unwrap();
    // 3 s at 1000 Hz in chunks of one 100-sample tick (the amplifier's chunk_ms is not written)
    assert_eq!(chunks.len(), 30, "{chunks:?}");
    assert!(chunks.iter().all(|&n| n == 100), "{chunks:?}");
    assert!(windows.len() >= 15, "{} windows", windows.len());
    assert!(
        windows.windows(2).all(|w| w[1] - w[0] == 100),
        "{windows:?}"
    );
}
