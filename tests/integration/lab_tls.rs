//! A secured lab on this machine: the four loopback hosts with mutual TLS on every link, on the
//! certificates `aibmi lab certs` made; and peers without a lab certificate, refused.

use crate::intruder::{block_session, check_attacked_block, refusals, robot_block};
use crate::lab::{Agents, closed_recording, loopback_lab, run_on_lab, streaming_block};
use crate::support::{aibmi, run_ok, wait_until};
use aibmi_runtime::{TlsFiles, ZenohConfig, linked_peers, open_session};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// [`loopback_lab`] with mutual TLS (`tls/` endpoints, `[security] certs = "certs"`), and its
/// certificates made by `aibmi lab certs` in `DIR/certs`.
pub fn loopback_tls_lab(dir: &Path, name: &str) -> PathBuf {
    secured(loopback_lab(dir, name), dir)
}

/// [`loopback_tls_lab`] with fault injection on (from display-pc only) and a fifth host, `intruder`:
/// a lab certificate, its own port, no actors and no agent.
pub fn loopback_tls_lab_with_intruder(dir: &Path, name: &str) -> PathBuf {
    let lab = loopback_lab(dir, name);
    let text = std::fs::read_to_string(&lab).unwrap();
    let file = aibmi_study::lab::LabFile::load(&lab).unwrap();
    let others: Vec<String> = file
        .hosts
        .values()
        .flat_map(|h| h.zenoh.listen.iter().map(|e| format!("\"{e}\"")))
        .collect();
    let intruder = format!(
        "[hosts.intruder]\nzenoh = {{ listen = [\"tcp/127.0.0.1:{}\"], connect = [{}] }}\n",
        crate::support::free_port(),
        others.join(", ")
    );
    let text = text.replacen("[place]", &format!("{intruder}[place]"), 1);
    std::fs::write(&lab, format!("fault_injection = true\n{text}")).unwrap();
    secured(lab, dir)
}

/// `lab` (in `dir`) made secure: `tls/` endpoints and the certificates of `aibmi lab certs` in
/// `DIR/certs`.
fn secured(lab: PathBuf, dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(&lab)
        .unwrap()
        .replace("\"tcp/", "\"tls/");
    std::fs::write(&lab, format!("{text}[security]\ncerts = \"certs\"\n")).unwrap();
    let out = run_ok(
        aibmi()
            .args(["lab", "certs", "--lab"])
            .arg(&lab)
            .arg("--out")
            .arg(dir.join("certs")),
    );
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(
        said.contains("display-pc: ") && said.contains("127.0.0.1"),
        "{said}"
    );
    lab
}

#[test]
fn a_block_runs_over_mutual_tls_on_the_lab_s_certificates() {
    let dir = tempfile::tempdir().unwrap();
    let lab = loopback_tls_lab(dir.path(), "lab-tls");
    let _agents = Agents::start(&lab, &dir.path().join("hosts"));
    let block = streaming_block(dir.path(), "lab-tls", 10.0);
    let out = dir.path().join("out");
    let run = run_on_lab(aibmi(), &lab, &block, &out)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // while the block runs, a peer without a certificate and one of another CA try display-pc
    wait_until("the block started", Duration::from_secs(30), || {
        crate::support::in_some_run(&dir.path().join("hosts/display-pc/runs"), "block.mcap")
            .is_some()
    });
    let file = aibmi_study::lab::LabFile::load(&lab).unwrap();
    let display = file.hosts["display-pc"].zenoh.listen[0].clone();
    let other = dir.path().join("other-ca");
    aibmi_study::certs::issue(&file, &other, None).unwrap();
    assert_eq!(peers_reached(&display.replacen("tls/", "tcp/", 1), None), 0);
    let foreign = TlsFiles {
        ca: other.join("ca.pem"),
        certificate: other.join("display-pc.pem"),
        key: other.join("display-pc.key"),
    };
    assert_eq!(peers_reached(&display, Some(foreign)), 0);
    let o = run.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // display-pc counted both (each try is several handshakes), and the session's report says so
    let r = refusals(&out);
    let refused: u64 = r["hosts"]["display-pc"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|x| x["peer"] == aibmi_runtime::refusals::UNKNOWN_PEER)
        .map(|x| x["count"].as_u64().unwrap())
        .sum();
    assert!(refused >= 2, "{r}");
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("display-pc refused a peer"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    let ins = closed_recording(&out.join("block.mcap"));
    assert_eq!(ins["raw"]["samples_per_channel"], 10_000, "{ins}");
    assert_eq!(
        ins["raw"]["discontinuities"],
        serde_json::json!([]),
        "{ins}"
    );
    // the DSP's windows (large messages) crossed to the recorder's host too
    assert_eq!(ins["windows"]["count"], 181, "{ins}");
}

/// How many peers a session connecting to `endpoint` with `tls` (or none) has a link to after 3 s.
fn peers_reached(endpoint: &str, tls: Option<TlsFiles>) -> usize {
    let runtime = tokio::runtime::Runtime::new().unwrap();
    runtime.block_on(async {
        let session = open_session(&ZenohConfig {
            connect: vec![endpoint.to_owned()],
            tls,
            ..ZenohConfig::default()
        })
        .await
        .unwrap();
        tokio::time::sleep(Duration::from_secs(3)).await;
        let n = linked_peers(&session).await.len();
        let _ = session.close().await;
        n
    })
}

#[test]
fn a_peer_without_a_lab_certificate_gets_no_link_even_one_named_like_a_lab_host() {
    let dir = tempfile::tempdir().unwrap();
    let lab = loopback_tls_lab(dir.path(), "lab-tls-refused");
    let _agents = Agents::start(&lab, &dir.path().join("hosts"));
    let file = aibmi_study::lab::LabFile::load(&lab).unwrap();
    let amp = file.hosts["amp-pc"].zenoh.listen[0].clone();
    let certs = dir.path().join("certs");
    // another CA's certificate for display-pc (the referee's host), as an intruder would make one
    let other = dir.path().join("other-ca");
    aibmi_study::certs::issue(&file, &other, None).unwrap();
    let files = |ca: &Path, of: &Path| {
        Some(TlsFiles {
            ca: ca.join("ca.pem"),
            certificate: of.join("display-pc.pem"),
            key: of.join("display-pc.key"),
        })
    };
    // the lab's own certificate reaches amp-pc (and, told of them, the other hosts): the test can tell
    // a refusal from a lab that is down
    let reached = peers_reached(&amp, files(&certs, &certs));
    assert!((1..=4).contains(&reached), "{reached}");
    // trusting the lab's CA, but with the other CA's certificate: amp-pc refuses it
    assert_eq!(peers_reached(&amp, files(&certs, &other)), 0);
    // wholly the other CA's: it does not trust amp-pc either
    assert_eq!(peers_reached(&amp, files(&other, &other)), 0);
    // no certificate at all: plain TCP to amp-pc's TLS port
    let plain = amp.replacen("tls/", "tcp/", 1);
    assert_eq!(peers_reached(&plain, None), 0);
}

#[test]
fn a_secured_lab_refuses_a_tcp_endpoint_and_an_agent_without_its_key_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let lab = loopback_tls_lab(dir.path(), "lab-tls-bad");
    // a tcp/ endpoint in a secured lab
    let text = std::fs::read_to_string(&lab).unwrap();
    let plain = dir.path().join("plain.toml");
    std::fs::write(&plain, text.replacen("\"tls/", "\"tcp/", 1)).unwrap();
    let err = agent_refused(&plain, "amp-pc", dir.path());
    assert!(
        err.contains("endpoint tcp/127.0.0.1:") && err.contains("every endpoint is tls/"),
        "{err}"
    );
    // robot-pc's key missing
    std::fs::remove_file(dir.path().join("certs/robot-pc.key")).unwrap();
    let err = agent_refused(&lab, "robot-pc", dir.path());
    assert!(err.contains("robot-pc.key: no such file"), "{err}");
}

/// Starts `host`'s agent of `lab` and expects it to refuse to start; returns what it said.
fn agent_refused(lab: &Path, host: &str, dir: &Path) -> String {
    let run = aibmi()
        .args(["agent", "--lab"])
        .arg(lab)
        .args(["--host", host, "--work"])
        .arg(dir.join("w"))
        .output()
        .unwrap();
    assert!(!run.status.success(), "the agent started");
    String::from_utf8_lossy(&run.stderr).into_owned()
}

#[test]
fn the_lab_s_access_control_takes_arm_commands_and_stops_only_from_their_hosts_and_no_raw_eeg_on_robot_pc()
 {
    let dir = tempfile::tempdir().unwrap();
    let lab = loopback_tls_lab(dir.path(), "lab-acl");
    let file = aibmi_study::lab::LabFile::load(&lab).unwrap();
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let heard = runtime.block_on(async {
        // robot-pc as the lab makes it (its endpoint, certificate and access control), and two lab
        // hosts connecting to it: display-pc (the referee's and the operator's) and amp-pc
        let robot = open_session(&file.zenoh_of("robot-pc").unwrap())
            .await
            .unwrap();
        let peer = |host: &str| {
            let own = file.zenoh_of(host).unwrap();
            ZenohConfig {
                connect: file.hosts["robot-pc"].zenoh.listen.clone(),
                listen: Vec::new(),
                ..own
            }
        };
        let display = open_session(&peer("display-pc")).await.unwrap();
        let amp = open_session(&peer("amp-pc")).await.unwrap();
        // arm/status is robot-pc's own; task/state is display-pc's, and no actor on robot-pc takes it
        let topics = [
            "arm/command",
            "control/stop",
            "control/fault",
            "eeg/raw",
            "arm/status",
            "task/state",
        ];
        let mut subs = Vec::new();
        for t in topics {
            subs.push(
                aibmi_runtime::subscribe_raw(&robot, &format!("aibmi/acl/{t}"))
                    .await
                    .unwrap(),
            );
        }
        tokio::time::sleep(Duration::from_secs(2)).await;
        for (from, session) in [("display-pc", &display), ("amp-pc", &amp)] {
            for t in topics {
                aibmi_runtime::publish_raw(session, &format!("aibmi/acl/{t}"), from.into())
                    .await
                    .unwrap();
            }
        }
        tokio::time::sleep(Duration::from_secs(1)).await;
        let heard: Vec<(String, String)> = subs
            .iter()
            .flat_map(|(_, rx)| rx.try_iter())
            .map(|(key, bytes)| {
                let topic = key.trim_start_matches("aibmi/acl/").to_owned();
                (topic, String::from_utf8(bytes).unwrap())
            })
            .collect();
        for s in [display, amp, robot] {
            let _ = s.close().await;
        }
        heard
    });
    let pairs: Vec<(&str, &str)> = heard
        .iter()
        .map(|(t, f)| (t.as_str(), f.as_str()))
        .collect();
    assert_eq!(
        pairs,
        [
            ("arm/command", "display-pc"),
            ("control/stop", "display-pc")
        ],
        "robot-pc takes the arm's commands and the stop from display-pc only, faults from no one, no raw EEG, \
         no arm statuses but its own, and no screens"
    );
}

/// (c) of the secured lab: a fifth host with a valid lab certificate publishes arm commands (moves,
/// picks, resets), stops and faults during a robot block, with fault injection on; and (a), (b), (d):
/// strangers get no link, and the intruder no raw EEG.
#[test]
fn a_lab_host_that_is_not_the_referee_s_cannot_move_stop_or_crash_a_robot_block() {
    let dir = tempfile::tempdir().unwrap();
    let lab = loopback_tls_lab_with_intruder(dir.path(), "lab-intruder");
    let _agents = Agents::start(&lab, &dir.path().join("hosts"));
    // the same robot block without the intruder, for the arm's trajectory
    let quiet = dir.path().join("quiet");
    run_ok(&mut robot_block(aibmi(), &lab, &quiet));
    // again, with the intruder at work from the block's start
    let attacked = dir.path().join("attacked");
    let session = robot_block(aibmi(), &lab, &attacked)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // the intruder stays on the network until the session has written its report
    let seen = crate::intruder::intrude(
        &lab,
        &block_session(&quiet),
        &attacked.join("refusals.json"),
    );
    println!("the intruder saw {seen:?}");
    let result = session.wait_with_output().unwrap();
    check_attacked_block(&quiet, &attacked, &result, &seen);
}

/// A visitor on a plain lab (no TLS, no access control) that joins during a robot block, takes the
/// arm's statuses for 3 s and leaves: the block runs on to its end.
#[test]
fn a_peer_that_joins_and_leaves_a_plain_lab_during_a_robot_block_does_not_stop_it() {
    let dir = tempfile::tempdir().unwrap();
    let lab = loopback_lab(dir.path(), "lab-visitor");
    let _agents = Agents::start(&lab, &dir.path().join("hosts"));
    let file = aibmi_study::lab::LabFile::load(&lab).unwrap();
    let out = dir.path().join("visited");
    let mut session = robot_block(aibmi(), &lab, &out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let runtime = tokio::runtime::Runtime::new().unwrap();
    runtime.block_on(async {
        let visitor = open_session(&ZenohConfig {
            connect: file
                .hosts
                .values()
                .flat_map(|h| h.zenoh.listen.clone())
                .collect(),
            ..ZenohConfig::default()
        })
        .await
        .unwrap();
        let (_s, statuses) = aibmi_runtime::subscribe_raw(&visitor, "aibmi/*/arm/status")
            .await
            .unwrap();
        let _ = tokio::time::timeout(Duration::from_secs(30), statuses.recv_async()).await;
        tokio::time::sleep(Duration::from_secs(3)).await;
        let _ = visitor.close().await;
    });
    let deadline = std::time::Instant::now() + Duration::from_secs(120);
    loop {
        if session.try_wait().unwrap().is_some() {
            let o = session.wait_with_output().unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            break;
        }
        if std::time::Instant::now() > deadline {
            let _ = session.kill();
            panic!("the block did not end within 120 s after the visitor left");
        }
        std::thread::sleep(Duration::from_millis(500));
    }
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert!(m["stopped"].is_null(), "{m}");
}
