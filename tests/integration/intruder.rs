//! An intruder on a secured lab: a host with a valid lab certificate and no actors, and strangers
//! without one. It tries everything a stranger on the lab's network would: links without a certificate
//! and with another CA's certificate named like the referee's host, and, on its lab certificate, arm
//! commands (moves, picks, resets), stops and faults, and a subscription to the raw EEG.

use aibmi_proto::{ArmAction, ArmCommand, EndOfStream, FaultInjection, Header, Kind, Table};
use aibmi_runtime::{TlsFiles, ZenohConfig, linked_peers, open_session};
use std::path::Path;
use std::time::Duration;

/// What the intruder saw.
#[derive(Debug)]
pub struct Intrusion {
    /// Links made by a peer without a certificate (plain TCP to display-pc's TLS port).
    pub plain_links: usize,
    /// Links made with a self-signed CA's certificate for display-pc.
    pub foreign_links: usize,
    /// Links made on the intruder's lab certificate.
    pub lab_links: usize,
    /// Arm statuses it heard (it is on the lab's network, and the block was running).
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
/// links without a certificate and with another CA's, named like display-pc; then, once it hears the
/// arm, 3 s of arm commands, stops and faults, while it subscribes to the raw EEG. It leaves the
/// network once `gone` exists.
pub fn intrude(lab: &Path, gone: &Path) -> Intrusion {
    let file = aibmi_study::lab::LabFile::load(lab).unwrap();
    let display = file.hosts["display-pc"].zenoh.listen[0].clone();
    let other = lab.with_file_name("other-ca");
    aibmi_study::certs::issue(&file, &other, None).unwrap();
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
        let first = tokio::time::timeout(Duration::from_secs(30), statuses.recv_async()).await;
        let sent = match &first {
            Ok(Ok((key, _))) => {
                let prefix = key.trim_end_matches("arm/status").to_owned();
                attack(&session, &prefix, Duration::from_secs(3)).await
            }
            _ => 0,
        };
        let seen = Intrusion {
            plain_links,
            foreign_links,
            lab_links,
            statuses: usize::from(matches!(first, Ok(Ok(_)))) + statuses.len(),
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
