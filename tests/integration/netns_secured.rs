//! A secured lab in namespaces ([`NetLab::start_secured`]): mutual TLS on real links, certificates for
//! the hosts' addresses, access control, and an intruder in a namespace of its own.

use crate::intruder::{
    block_session, check_attacked_block, intruder_process, robot_block, seen_by,
};
use crate::netns::{DISPLAY, INTRUDER, NetLab};
use crate::support::run_ok;
use std::path::Path;
use std::process::Stdio;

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

/// Item 5 of the secured lab, in namespaces: a fifth host (10.77.0.5) with a lab certificate tries
/// links without a certificate and with another CA's, then sends arm commands, stops and faults during
/// a robot block and listens for the raw EEG. The block runs as it does without it, and every host
/// counts what it refused.
#[test]
fn an_intruder_on_the_lab_s_network_cannot_move_stop_or_crash_a_robot_block_or_read_the_eeg() {
    let dir = tempfile::tempdir().unwrap();
    let Some(lab) = NetLab::start_secured(dir.path(), "ns-intruder", 10.0) else {
        return;
    };
    let quiet = dir.path().join("quiet");
    run_ok(&mut robot_block(lab.aibmi_on(DISPLAY), &lab.lab, &quiet));
    let attacked = dir.path().join("attacked");
    let session = robot_block(lab.aibmi_on(DISPLAY), &lab.lab, &attacked)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let seen = dir.path().join("intruder.json");
    let intruder = intruder_process(
        lab.exec_on(INTRUDER, std::env::current_exe().unwrap()),
        &lab.lab,
        &block_session(&quiet),
        &attacked.join("refusals.json"),
        &seen,
    )
    .stdout(Stdio::piped())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    let result = session.wait_with_output().unwrap();
    let seen = seen_by(&intruder.wait_with_output().unwrap(), &seen);
    println!("the intruder saw {seen:?}");
    check_attacked_block(&quiet, &attacked, &result, &seen);
}
