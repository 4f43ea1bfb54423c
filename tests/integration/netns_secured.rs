//! A secured lab in namespaces ([`NetLab::start_secured`]): mutual TLS on real links, certificates for
//! the hosts' addresses, access control.

use crate::netns::NetLab;
use std::path::Path;

/// A 2 s block of amplifier (amp-pc), DSP (decode-pc) and recorder (display-pc) on `lab`: the
/// recording's inspection.
fn streamed_across(lab: &NetLab, dir: &Path, session: &str) -> serde_json::Value {
    let block = crate::lab::streaming_block(dir, session, 2.0);
    let out = dir.join(format!("{session}-out"));
    let run = crate::lab::run_on_lab(lab.aibmi_on(crate::netns::DISPLAY), &lab.lab, &block, &out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    crate::lab::closed_recording(&out.join("block.mcap"))
}

#[test]
fn the_dsp_s_windows_cross_hosts_over_mutual_tls_as_over_tcp() {
    let dir = tempfile::tempdir().unwrap();
    for secured in [false, true] {
        let name = if secured { "ns-win-tls" } else { "ns-win-tcp" };
        let here = dir.path().join(name);
        std::fs::create_dir_all(&here).unwrap();
        let lab = if secured {
            NetLab::start_secured(&here, name, 10.0)
        } else {
            NetLab::start(&here, name, 10.0)
        };
        let Some(lab) = lab else { return };
        let ins = streamed_across(&lab, &here, name);
        assert_eq!(ins["raw"]["samples_per_channel"], 2000, "{name}: {ins}");
        assert_eq!(ins["windows"]["count"], 21, "{name}: {ins}");
    }
}
