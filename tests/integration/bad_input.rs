//! Garbage bytes, a wrong schema version and wrong kinds on every topic: counted and logged by the
//! receivers, no crash, no bad value passed on, the session's data intact.

use crate::support::inspect;
use aibmi_amplifier::{AmplifierConfig, AmplifierKind, SourceConfig, Speed};
use aibmi_dsp::{DspConfig, DspKind};
use aibmi_proto::keys::ALL_TOPICS;
use aibmi_proto::{Clock, EndOfStream, Header, Kind, PROTOCOL_VERSION, SessionKeys, encode};
use aibmi_recorder::{RecorderConfig, RecorderKind};
use aibmi_runtime::{
    ActorKind, RestartPolicy, ZenohConfig, open_session, publish_raw, run_nodes, wait_until_alive,
};
use std::time::Duration;

fn bad_messages() -> Vec<(&'static str, Vec<u8>)> {
    let header = Header {
        version: PROTOCOL_VERSION,
        kind: Kind::EndOfStream,
        sample_index: 5,
        wall_time_ns: 0,
        seq: 0,
        epoch: 0,
    };
    let valid_end = encode(
        &header,
        &EndOfStream {
            end_sample: 5,
            source: "intruder".into(),
        },
    )
    .unwrap();
    let mut wrong_version = valid_end.clone();
    wrong_version[4] = 99;
    let mut truncated = valid_end.clone();
    truncated.truncate(20);
    let mut corrupt_body = valid_end.clone();
    corrupt_body.truncate(valid_end.len() - 3);
    vec![
        (
            "garbage",
            b"\x00\x01 definitely not an AI-BMI message \xff\xfe".to_vec(),
        ),
        ("wrong_version", wrong_version),
        ("truncated", truncated),
        ("garbage", corrupt_body),
    ]
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn every_topic_survives_garbage_and_wrong_versions() {
    crate::support::init_logs();
    let dir = tempfile::tempdir().unwrap();
    let keys = SessionKeys::new("bad").unwrap();
    let session = open_session(&ZenohConfig::default()).await.unwrap();
    let amplifier = AmplifierConfig {
        source: SourceConfig::Sim {
            profile: "healthy".into(),
            seed: 9,
            day: 0,
            line_hz: 60.0,
            duration_s: 10.0,
            follow_task: false,
            block: 0,
        },
        chunk_ms: None,
        speed: Speed::Fast,
        wait_for: vec!["dsp".into(), "recorder".into(), "tester".into()],
    };
    let recording = dir.path().join("bad.mcap");
    let specs = vec![
        AmplifierKind::spec("amplifier", amplifier, None),
        DspKind::spec("dsp", DspConfig::default(), None),
        RecorderKind::spec("recorder", RecorderConfig::new(recording.clone()), None),
    ];
    let run = {
        let (session, keys) = (session.clone(), keys.clone());
        tokio::spawn(async move {
            run_nodes(
                &session,
                &keys,
                Clock::default(),
                specs,
                RestartPolicy::default(),
            )
            .await
        })
    };
    wait_until_alive(
        &session,
        &keys,
        &["dsp".into(), "recorder".into()],
        Duration::from_secs(20),
    )
    .await
    .unwrap();
    let mut sent = 0;
    for topic in ALL_TOPICS {
        let key = keys.topic_of(&topic, "intruder");
        for (_, bytes) in bad_messages() {
            publish_raw(&session, &key, bytes).await.unwrap();
            sent += 1;
        }
    }
    // a well-formed message of the wrong kind where raw EEG is expected
    let header = Header {
        version: PROTOCOL_VERSION,
        kind: Kind::EndOfStream,
        sample_index: 0,
        wall_time_ns: 0,
        seq: 0,
        epoch: 0,
    };
    let end = encode(
        &header,
        &EndOfStream {
            end_sample: 0,
            source: "intruder".into(),
        },
    )
    .unwrap();
    publish_raw(
        &session,
        &keys.topic_of(&aibmi_proto::keys::EEG_RAW, "x"),
        end,
    )
    .await
    .unwrap();
    // let the receivers work through the queue, then let the amplifier start
    tokio::time::sleep(Duration::from_millis(300)).await;
    // the amplifier waits for "tester" to appear before streaming and to vanish before it finishes
    let token = session
        .liveliness()
        .declare_token(keys.alive("test", "tester"))
        .await
        .unwrap();
    tokio::time::sleep(Duration::from_millis(500)).await;
    drop(token);
    let report = tokio::time::timeout(Duration::from_secs(60), run)
        .await
        .expect("run hung")
        .unwrap()
        .unwrap();
    assert!(report.gave_up.is_none());
    assert!(
        report.restarts.iter().all(|(_, n)| *n == 0),
        "an actor was restarted: {:?}",
        report.restarts
    );

    let ins = inspect(&recording);
    // nothing bad was recorded or passed on: the data are exactly the session's
    assert_eq!(ins["raw"]["samples_per_channel"], 10_000);
    assert!(ins["raw"]["discontinuities"].as_array().unwrap().is_empty());
    assert_eq!(ins["windows"]["count"], (10_000 - 1000) / 50 + 1);
    assert!(ins["gaps"].as_array().unwrap().is_empty());
    assert!(
        !ins["topics"]
            .as_array()
            .unwrap()
            .iter()
            .any(|t| t["key"].as_str().unwrap().contains("intruder"))
    );
    // every rejection was counted, by reason
    let rejections = ins["rejections"].as_array().unwrap();
    let total = |actor: &str, reason: &str| -> u64 {
        rejections
            .iter()
            .filter(|r| r[0] == actor && r[2] == reason)
            .map(|r| r[3].as_u64().unwrap())
            .sum()
    };
    println!("rejections: {rejections:?}");
    // the recorder hears every topic: 4 bad messages on each of the topics plus the wrong kind
    assert_eq!(
        total("recorder", "garbage")
            + total("recorder", "wrong_version")
            + total("recorder", "truncated"),
        sent as u64
    );
    assert_eq!(total("recorder", "wrong_version"), ALL_TOPICS.len() as u64);
    assert_eq!(total("recorder", "wrong_kind"), 1);
    // the DSP hears its three inputs and the three control topics
    let dsp_topics = 6;
    assert_eq!(total("dsp", "wrong_version"), dsp_topics);
    assert_eq!(total("dsp", "garbage"), 2 * dsp_topics);
    assert_eq!(total("dsp", "truncated"), dsp_topics);
    assert_eq!(total("dsp", "wrong_kind"), 1);
    session.close().await.unwrap();
}
