//! An intruder on a secured lab: a host with a valid lab certificate and no actors, and strangers
//! without one. It tries everything a stranger on the lab's network would: links without a certificate
//! and with another CA's certificate named like the referee's host, and, on its lab certificate, arm
//! commands (moves, picks, resets), stops and faults, and a subscription to the raw EEG.

use crate::lab::closed_recording;
use aibmi_proto::{ArmAction, ArmCommand, EndOfStream, FaultInjection, Header, Kind, Table};
use aibmi_runtime::{TlsFiles, ZenohConfig, linked_peers, open_session};
use std::path::Path;
use std::process::{Command, Output};
use std::time::Duration;

/// What the intruder saw.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
pub struct Intrusion {
    /// Links made by a peer without a certificate (plain TCP to display-pc's TLS port).
    pub plain_links: usize,
    /// Links made with a self-signed CA's certificate for display-pc.
    pub foreign_links: usize,
    /// Links made on the intruder's lab certificate.
    pub lab_links: usize,
    /// It saw the arm's liveliness token: it was on the lab's network while the block ran.
    pub arm_alive: bool,
    /// Arm statuses it heard (none: no actor of its host takes them).
    pub statuses: usize,
    /// Raw EEG chunks it received.
    pub raw_chunks: usize,
    /// Arm commands, stops and faults it published.
    pub sent: usize,
}

/// How many peers a session of `config` has a link to after 2 s; the session is closed.
async fn links_of(config: ZenohConfig) -> usize {
    let session = open_session(&config).await.unwrap();
    tokio::time::sleep(Duration::from_secs(2)).await;
    let n = linked_peers(&session).await.len();
    let _ = session.close().await;
    n
}

/// The intruder, on `lab` (its lab certificate as host `intruder`, and no access control of its own):
/// links without a certificate and with another CA's, named like display-pc; then, once the arm of
/// the block `session` is alive, 3 s of arm commands, stops and faults, while it subscribes to the raw
/// EEG and the arm's statuses. It leaves the network once `gone` exists.
pub fn intrude(lab: &Path, session: &str, gone: &Path) -> Intrusion {
    let file = aibmi_study::lab::LabFile::load(lab).unwrap();
    let display = file.hosts["display-pc"].zenoh.listen[0].clone();
    let other = lab.with_file_name("other-ca");
    aibmi_study::certs::issue(&file, &other, None).unwrap();
    let block = session;
    let runtime = tokio::runtime::Runtime::new().unwrap();
    runtime.block_on(async {
        let plain = links_of(ZenohConfig {
            connect: vec![display.replacen("tls/", "tcp/", 1)],
            ..ZenohConfig::default()
        });
        let foreign = links_of(ZenohConfig {
            connect: vec![display.clone()],
            tls: Some(TlsFiles {
                ca: other.join("ca.pem"),
                certificate: other.join("display-pc.pem"),
                key: other.join("display-pc.key"),
            }),
            ..ZenohConfig::default()
        });
        let (plain_links, foreign_links) = tokio::join!(plain, foreign);
        let config = ZenohConfig {
            access_control: None,
            ..file.zenoh_of("intruder").unwrap()
        };
        let session = open_session(&config).await.unwrap();
        let (_raw_sub, raw) = aibmi_runtime::subscribe_raw(&session, "aibmi/*/eeg/raw")
            .await
            .unwrap();
        let (_status_sub, statuses) = aibmi_runtime::subscribe_raw(&session, "aibmi/*/arm/status")
            .await
            .unwrap();
        tokio::time::sleep(Duration::from_secs(1)).await;
        let lab_links = linked_peers(&session).await.len();
        let prefix = format!("aibmi/{block}/");
        let arm = format!("{prefix}alive/arm/*");
        let deadline = tokio::time::Instant::now() + Duration::from_secs(60);
        let mut arm_alive = false;
        while !arm_alive && tokio::time::Instant::now() < deadline {
            arm_alive = aibmi_runtime::token_alive(&session, &arm, Duration::from_secs(1))
                .await
                .unwrap();
        }
        let sent = if arm_alive {
            attack(&session, &prefix, Duration::from_secs(3)).await
        } else {
            0
        };
        let seen = Intrusion {
            plain_links,
            foreign_links,
            lab_links,
            arm_alive,
            statuses: statuses.len(),
            raw_chunks: raw.len(),
            sent,
        };
        while !gone.exists() {
            tokio::time::sleep(Duration::from_millis(200)).await;
        }
        let _ = session.close().await;
        seen
    })
}

/// For `how_long`, every 50 ms: an arm command (a move at the speed limit, a pick, a reset, in turn),
/// a stop and a fault for the arm, on the session at `prefix` (`aibmi/SESSION/`). Returns how many
/// messages were sent.
async fn attack(session: &aibmi_runtime::Session, prefix: &str, how_long: Duration) -> usize {
    let deadline = tokio::time::Instant::now() + how_long;
    let mut sent = 0;
    let mut tick = 0u64;
    while tokio::time::Instant::now() < deadline {
        let action = match tick % 3 {
            0 => ArmAction::None,
            1 => ArmAction::Pick(Table::new(0.55, 0.2)),
            _ => ArmAction::Reset {
                home: [0.5, 0.0, 0.4],
                cubes: Vec::new(),
                crosses: Vec::new(),
            },
        };
        let command = ArmCommand {
            end_sample: 1_000_000 + tick * 50,
            velocity: Table::new(0.05, -0.05),
            action,
            eligible: vec![Table::new(0.55, 0.2)],
        };
        let stop = EndOfStream {
            end_sample: 0,
            source: "intruder".into(),
        };
        let fault = FaultInjection {
            actor: "arm".into(),
            at_sample: 0,
            kind: aibmi_proto::FaultKind::Panic,
        };
        let messages = [
            (
                "arm/command",
                aibmi_proto::encode(&Header::new(Kind::ArmCommand, 0), &command),
            ),
            (
                "control/stop",
                aibmi_proto::encode(&Header::new(Kind::EndOfStream, 0), &stop),
            ),
            (
                "control/fault",
                aibmi_proto::encode(&Header::new(Kind::FaultInjection, 0), &fault),
            ),
        ];
        for (topic, bytes) in messages {
            aibmi_runtime::publish_raw(session, &format!("{prefix}{topic}"), bytes.unwrap())
                .await
                .unwrap();
            sent += 1;
        }
        tick += 1;
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    sent
}

/// The variable that makes [`the_intruder_s_own_process`] intrude: the lab file, the block's session,
/// the file whose existence sends it away, and the file it writes what it saw into, one per line.
const INTRUDE: &str = "AIBMI_TEST_INTRUDE";

/// `intruder` (a command that runs this test binary, e.g. inside the intruder's network namespace)
/// made the intruder's own process, on the block `session` of `lab`: it leaves once `gone` exists and
/// writes what it saw into `seen`. Read it with [`seen_by`].
pub fn intruder_process(
    mut intruder: Command,
    lab: &Path,
    session: &str,
    gone: &Path,
    seen: &Path,
) -> Command {
    intruder
        .args([
            "intruder::the_intruder_s_own_process",
            "--exact",
            "--ignored",
            "--nocapture",
        ])
        .env(
            INTRUDE,
            format!(
                "{}\n{session}\n{}\n{}",
                lab.display(),
                gone.display(),
                seen.display()
            ),
        );
    intruder
}

/// What the intruder process of [`intruder_process`] saw, once it has ended with `result`.
pub fn seen_by(result: &Output, seen: &Path) -> Intrusion {
    assert!(
        result.status.success(),
        "the intruder: {}",
        String::from_utf8_lossy(&result.stderr)
    );
    serde_json::from_str(&std::fs::read_to_string(seen).unwrap()).unwrap()
}

/// The intruder's process: [`intrude`] on what [`INTRUDE`] says; without it (a plain run of the
/// ignored tests) it has nothing to do.
#[test]
#[ignore = "the intruder's own process, started by intruder_process"]
fn the_intruder_s_own_process() {
    let Ok(what) = std::env::var(INTRUDE) else {
        return;
    };
    let [lab, session, gone, seen] = what.lines().collect::<Vec<_>>()[..] else {
        panic!("{INTRUDE} needs four lines: {what:?}");
    };
    let intrusion = intrude(Path::new(lab), session, Path::new(gone));
    std::fs::write(seen, serde_json::to_string(&intrusion).unwrap()).unwrap();
}

/// A robot-sequence block of one set on `lab` with the shipped test decoder, into `out`, run by
/// `aibmi` (the command of one host).
pub fn robot_block(mut aibmi: Command, lab: &Path, out: &Path) -> Command {
    aibmi
        .args(["session", "--lab"])
        .arg(lab)
        .args(["--task", "robot-sequence", "--robot-sets", "1", "--decoder"])
        .arg(crate::support::repo().join("tests/fixtures/decoder"))
        .arg("--out")
        .arg(out);
    aibmi
}

/// The robot block of [`robot_block`], as display-pc records it.
pub const BLOCK: &str = "day1/d1-b10-robot_sequence.mcap";

/// The session name of the robot block a session wrote into `out` (the same seed gives the same).
pub fn block_session(out: &Path) -> String {
    let manifest = out.join(BLOCK.replace(".mcap", ".manifest.toml"));
    let text = std::fs::read_to_string(&manifest).unwrap();
    let m: toml::Value = toml::from_str(&text).unwrap();
    m["session"].as_str().unwrap().to_owned()
}

/// The robot block's arm statuses, in order: the tick each answers and where the arm stood.
fn trajectory(out: &Path) -> Vec<(u64, [f64; 3])> {
    let mut statuses = Vec::new();
    aibmi_recorder::reader::read_recording(&out.join(BLOCK), |m| {
        if let aibmi_proto::AnyMessage::ArmStatus(s) = &m.message.body {
            statuses.push((s.end_sample, s.position));
        }
    })
    .unwrap();
    statuses
}

/// The session's `refusals.json` in `out`.
pub fn refusals(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("refusals.json")).unwrap()).unwrap()
}

/// True when `host` refused `peer` something whose description contains `what`.
pub fn refused(refusals: &serde_json::Value, host: &str, peer: &str, what: &str) -> bool {
    refusals["hosts"][host].as_array().is_some_and(|list| {
        list.iter().any(|r| {
            r["peer"] == peer
                && r["what"].as_str().is_some_and(|w| w.contains(what))
                && r["count"].as_u64().is_some_and(|n| n > 0)
        })
    })
}

/// What a robot block attacked by the intruder must show, beside the same block without it (`quiet`):
/// (a), (b) no link without a lab certificate, (d) no raw EEG for it, (c) the session ran through with
/// no actor failing and the arm moving as without the intruder, and each refusal where the operator
/// reads it (`refusals.json` per host, and the session's stdout).
pub fn check_attacked_block(quiet: &Path, attacked: &Path, session: &Output, seen: &Intrusion) {
    let err = String::from_utf8_lossy(&session.stderr);
    assert!(session.status.success(), "{err}");
    assert_eq!(
        refusals(quiet)["hosts"]["robot-pc"],
        serde_json::json!([]),
        "nothing refused without the intruder"
    );
    assert_eq!((seen.plain_links, seen.foreign_links), (0, 0), "{seen:?}");
    assert!(
        seen.lab_links >= 1 && seen.arm_alive && seen.sent > 0,
        "the intruder was on the lab's network during the block: {seen:?}"
    );
    // no actor of its host takes the raw EEG or the arm's statuses: it is sent neither
    assert_eq!((seen.raw_chunks, seen.statuses), (0, 0), "{seen:?}");
    let metrics = |out: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap()
    };
    let m = metrics(attacked);
    assert!(m["stopped"].is_null(), "{m}");
    assert_eq!(m, metrics(quiet), "the same seed gives the same figures");
    let ins = closed_recording(&attacked.join(BLOCK));
    for e in ins["actor_events"].as_array().unwrap() {
        assert!(e["event"] == "Started" || e["event"] == "Stopped", "{e}");
    }
    assert_eq!(trajectory(attacked), trajectory(quiet));
    let r = refusals(attacked);
    println!("{}", serde_json::to_string_pretty(&r).unwrap());
    assert!(
        refused(&r, "robot-pc", "intruder", "Put (ingress) on aibmi/"),
        "{r}"
    );
    assert!(refused(&r, "robot-pc", "intruder", "/arm/command"), "{r}");
    for host in ["amp-pc", "decode-pc", "robot-pc", "display-pc"] {
        assert!(
            refused(&r, host, "intruder", "/control/stop"),
            "{host}: {r}"
        );
        assert!(
            refused(&r, host, "intruder", "/control/fault"),
            "{host}: {r}"
        );
    }
    assert!(
        refused(&r, "amp-pc", "intruder", "Put (egress) on aibmi/"),
        "{r}"
    );
    let stranger = aibmi_runtime::refusals::UNKNOWN_PEER;
    assert!(refused(&r, "display-pc", stranger, "TLS handshake"), "{r}");
    assert!(
        String::from_utf8_lossy(&session.stdout).contains("robot-pc refused intruder"),
        "the report printed"
    );
}
