//! Codec properties: every message round-trips; arbitrary bytes never panic; the format does not drift.

use aibmi_proto::*;
use proptest::prelude::*;

fn header(sample_index: u64, seq: u64) -> Header {
    Header {
        version: PROTOCOL_VERSION,
        kind: Kind::RawChunk,
        sample_index,
        wall_time_ns: 17,
        seq,
        epoch: 2,
    }
}

fn roundtrip<T: Message + PartialEq + std::fmt::Debug + Clone>(h: Header, body: T) {
    let bytes = encode(&h, &body).unwrap();
    let env = decode::<T>(&bytes).unwrap();
    assert_eq!(env.body, body);
    assert_eq!(env.header.kind, T::KIND);
    assert_eq!(
        (env.header.sample_index, env.header.seq, env.header.epoch),
        (h.sample_index, h.seq, h.epoch)
    );
    let any = decode_any(&bytes).unwrap();
    assert_eq!(any.header, env.header);
}

fn label() -> impl Strategy<Value = String> {
    "[A-Za-z0-9 _.:-]{0,12}"
}

fn idx() -> impl Strategy<Value = Vec<u16>> {
    prop::collection::vec(0u16..8, 0..4)
}

proptest! {
    #[test]
    fn raw_chunks_round_trip(first in any::<u64>(), c in 1u16..70, frames in 0usize..60, seed in any::<u32>()) {
        let samples = (0..c as usize * frames).map(|i| (i as f32 * 0.37 + seed as f32).sin() * 1e3).collect();
        roundtrip(header(first, 3), RawChunk { first_sample: first, n_channels: c, samples });
    }

    #[test]
    fn stream_info_round_trips(source in label(), rate in 1.0f64..10_000.0, labels in prop::collection::vec(label(), 1..70)) {
        let channels = labels.into_iter().enumerate().map(|(i, label)| ChannelInfo {
            label,
            kind: [ChannelKind::Eeg, ChannelKind::Eog, ChannelKind::Trigger, ChannelKind::Other][i % 4],
            unit: "uV".into(),
        }).collect();
        roundtrip(header(0, 0), StreamInfo { source, rate_hz: rate, channels });
    }

    #[test]
    fn windows_round_trip(end in any::<u64>(), c in 1u16..64, t in 1u16..120, bad in idx(), gap in any::<bool>()) {
        let bad_channels = bad.into_iter().filter(|&b| b < c).collect();
        let samples = (0..c as usize * t as usize).map(|i| i as f32).collect();
        roundtrip(header(end, 9), EegWindow { end_sample: end, n_channels: c, n_samples: t, samples, bad_channels, after_gap: gap });
    }

    #[test]
    fn small_messages_round_trip(s in any::<u64>(), n in any::<u32>(), a in idx(), b in idx(), d in idx(), name in label(), w in 0u64..1000) {
        roundtrip(header(s, 1), Artefacts { first_sample: s, n_frames: n, non_finite: a, flat: b, over_threshold: d });
        roundtrip(header(s, 1), StreamGap { stream: name.clone(), from_sample: s / 2, to_sample: s, reason: GapReason::Restart });
        roundtrip(header(s, 1), EndOfStream { end_sample: s, source: name.clone() });
        roundtrip(header(s, 1), FaultInjection { actor: name.clone(), at_sample: s, kind: FaultKind::Panic });
        roundtrip(header(s, 1), FaultInjection { actor: name.clone(), at_sample: s, kind: FaultKind::Slow(w as u32) });
        roundtrip(header(s, 1), RejectionReport { actor: name.clone(), counts: vec![(name.clone(), "garbage".into(), w)] });
        roundtrip(header(s, 1), DspInfo { channels: vec![name.clone()], rate_hz: 100.0, window_samples: 100, raw_rate_hz: 1000.0, delay_ms: 40.0 });
        for event in [ActorEventKind::Started, ActorEventKind::Failed(name.clone()), ActorEventKind::Restarted { downtime_us: w }, ActorEventKind::GaveUp, ActorEventKind::Stopped] {
            roundtrip(header(s, 1), ActorEvent { actor: name.clone(), epoch: n, event });
        }
    }

    #[test]
    fn decoder_messages_round_trip(s in any::<u64>(), m in 1u16..20, x in -10.0f64..10.0, v in any::<u64>(), flags in any::<(bool, bool)>(), bad in idx()) {
        let m_us = m as usize;
        roundtrip(header(s, 2), DecoderOutput {
            end_sample: s,
            logits: vec![x as f32; 4],
            hidden: vec![-x as f32; m_us],
            state: [x, -x, 0.1, 0.2, 0.3, 0.4, 1.0],
            cursor: [x / 10.0, 0.0].into(),
            velocity: [0.5 * x, -0.25].into(),
            params_version: v,
            bad_channels: bad,
            latency_ns: v / 3,
        });
        let mat = |n: usize| (0..n).map(|i| i as f64 * x).collect::<Vec<f64>>();
        roundtrip(header(s, 2), DecoderParams {
            version: v, n_obs: m, r: mat(49), s: mat(m_us * 7), t: mat(m_us * m_us), n: x.abs(),
            a: mat(49), w: mat(49), p: mat(49), k: mat(7 * m_us),
        });
        roundtrip(header(s, 2), TaskState {
            end_sample: s, task: (v % 3) as u8, trial: (v % 1000) as u32, cursor: [x / 10.0, -x / 10.0].into(),
            target: flags.0.then_some([0.7, 0.0].into()), target_diameter: 0.6, avoid: vec![[x, 0.1].into(); (v % 3) as usize], prompted: flags.1.then_some((v % 4) as u8),
            rest: flags.1, adapt: flags.0, trial_end: flags.1, sync: flags.0, done: flags.1,
        });
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let _ = decode_any(&bytes);
        let _ = decode::<RawChunk>(&bytes);
        let _ = decode::<EegWindow>(&bytes);
    }

    #[test]
    fn corrupted_messages_never_panic(flip in 0usize..200, value in any::<u8>(), cut in 0usize..200) {
        let body = RawChunk { first_sample: 5, n_channels: 3, samples: vec![1.0; 30] };
        let mut bytes = encode(&header(5, 0), &body).unwrap();
        let at = flip % bytes.len();
        bytes[at] = value;
        bytes.truncate(cut.max(1).min(bytes.len()));
        let _ = decode_any(&bytes);
        let _ = decode::<RawChunk>(&bytes);
    }
}

#[test]
fn golden_bytes_of_a_raw_chunk_do_not_drift() {
    let body = RawChunk {
        first_sample: 1000,
        n_channels: 2,
        samples: vec![1.0, -2.5],
    };
    let h = Header {
        version: PROTOCOL_VERSION,
        kind: Kind::RawChunk,
        sample_index: 1000,
        wall_time_ns: 0x0102,
        seq: 7,
        epoch: 1,
    };
    let bytes = encode(&h, &body).unwrap();
    let expected: Vec<u8> = [
        b"AIBM".as_slice(),
        &[6, 0],                  // version 6
        &[2],                     // kind RawChunk
        &1000u64.to_le_bytes(),   // sample index
        &0x0102u64.to_le_bytes(), // wall time
        &7u64.to_le_bytes(),      // seq
        &1u32.to_le_bytes(),      // epoch
        &[251, 0xe8, 0x03],       // first_sample 1000 as bincode varint (251 = u16 follows)
        &[2],                     // n_channels 2 (varint)
        &[2],                     // samples length 2 (varint)
        &1.0f32.to_le_bytes(),
        &(-2.5f32).to_le_bytes(),
    ]
    .concat();
    assert_eq!(
        bytes, expected,
        "wire format changed: bump PROTOCOL_VERSION and update this test"
    );
}

#[test]
fn typed_errors_for_bad_input() {
    let body = EndOfStream {
        end_sample: 3,
        source: "amp".into(),
    };
    let good = encode(&header(3, 0), &body).unwrap();

    assert_eq!(
        decode::<EndOfStream>(&good[..10]),
        Err(DecodeError::Truncated { len: 10 })
    );
    let mut garbage = good.clone();
    garbage[0] = b'X';
    assert_eq!(decode::<EndOfStream>(&garbage), Err(DecodeError::BadMagic));
    let mut version = good.clone();
    version[4] = 9;
    assert_eq!(
        decode::<EndOfStream>(&version),
        Err(DecodeError::WrongVersion {
            found: 9,
            expected: PROTOCOL_VERSION
        })
    );
    assert_eq!(
        decode::<RawChunk>(&good),
        Err(DecodeError::WrongKind {
            found: Kind::EndOfStream,
            expected: Kind::RawChunk
        })
    );
    let mut unknown = good.clone();
    unknown[6] = 200;
    assert_eq!(
        decode_any(&unknown).unwrap_err(),
        DecodeError::UnknownKind(200)
    );
    let mut trailing = good.clone();
    trailing.push(0);
    assert_eq!(
        decode::<EndOfStream>(&trailing),
        Err(DecodeError::Trailing(1))
    );
    let short_body = &good[..good.len() - 1];
    assert!(matches!(
        decode::<EndOfStream>(short_body),
        Err(DecodeError::Body(_))
    ));
}

#[test]
fn invalid_shapes_are_rejected_not_accepted() {
    let ragged = RawChunk {
        first_sample: 0,
        n_channels: 3,
        samples: vec![0.0; 10],
    };
    let bytes = encode(&header(0, 0), &ragged).unwrap();
    assert!(matches!(
        decode::<RawChunk>(&bytes),
        Err(DecodeError::Invalid(_))
    ));
    let window = EegWindow {
        end_sample: 0,
        n_channels: 2,
        n_samples: 3,
        samples: vec![0.0; 6],
        bad_channels: vec![2],
        after_gap: false,
    };
    let bytes = encode(&header(0, 0), &window).unwrap();
    assert!(matches!(
        decode::<EegWindow>(&bytes),
        Err(DecodeError::Invalid(_))
    ));
}

#[test]
fn huge_declared_lengths_do_not_allocate() {
    let mut bytes = encode(
        &header(0, 0),
        &RawChunk {
            first_sample: 0,
            n_channels: 1,
            samples: vec![],
        },
    )
    .unwrap();
    bytes.truncate(bytes.len() - 1);
    bytes.extend_from_slice(&[253, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x0f]); // length ~2^60
    assert!(matches!(
        decode::<RawChunk>(&bytes),
        Err(DecodeError::Body(_))
    ));
}

/// One canonical message of every kind, and its bytes as hex: any change to a message's fields or order
/// changes these and fails the test (then bump PROTOCOL_VERSION and update the table).
#[test]
fn golden_bytes_of_every_kind_do_not_drift() {
    let h = |kind| Header {
        version: PROTOCOL_VERSION,
        kind,
        sample_index: 7,
        wall_time_ns: 9,
        seq: 3,
        epoch: 1,
    };
    let ch = ChannelInfo {
        label: "C3".into(),
        kind: ChannelKind::Eeg,
        unit: "uV".into(),
    };
    let encoded: Vec<(Kind, Vec<u8>)> = vec![
        (
            Kind::StreamInfo,
            encode(
                &h(Kind::StreamInfo),
                &StreamInfo {
                    source: "s".into(),
                    rate_hz: 1000.0,
                    channels: vec![ch],
                },
            )
            .unwrap(),
        ),
        (
            Kind::RawChunk,
            encode(
                &h(Kind::RawChunk),
                &RawChunk {
                    first_sample: 7,
                    n_channels: 1,
                    samples: vec![0.5],
                },
            )
            .unwrap(),
        ),
        (
            Kind::DspInfo,
            encode(
                &h(Kind::DspInfo),
                &DspInfo {
                    channels: vec!["C3".into()],
                    rate_hz: 100.0,
                    window_samples: 100,
                    raw_rate_hz: 1000.0,
                    delay_ms: 40.0,
                },
            )
            .unwrap(),
        ),
        (
            Kind::EegWindow,
            encode(
                &h(Kind::EegWindow),
                &EegWindow {
                    end_sample: 1000,
                    n_channels: 1,
                    n_samples: 1,
                    samples: vec![1.0],
                    bad_channels: vec![0],
                    after_gap: true,
                },
            )
            .unwrap(),
        ),
        (
            Kind::Artefacts,
            encode(
                &h(Kind::Artefacts),
                &Artefacts {
                    first_sample: 7,
                    n_frames: 50,
                    non_finite: vec![1],
                    flat: vec![2],
                    over_threshold: vec![3],
                },
            )
            .unwrap(),
        ),
        (
            Kind::StreamGap,
            encode(
                &h(Kind::StreamGap),
                &StreamGap {
                    stream: "dsp/window".into(),
                    from_sample: 1,
                    to_sample: 2,
                    reason: GapReason::Restart,
                },
            )
            .unwrap(),
        ),
        (
            Kind::EndOfStream,
            encode(
                &h(Kind::EndOfStream),
                &EndOfStream {
                    end_sample: 9,
                    source: "a".into(),
                },
            )
            .unwrap(),
        ),
        (
            Kind::FaultInjection,
            encode(
                &h(Kind::FaultInjection),
                &FaultInjection {
                    actor: "dsp".into(),
                    at_sample: 5,
                    kind: FaultKind::Slow(300),
                },
            )
            .unwrap(),
        ),
        (
            Kind::RejectionReport,
            encode(
                &h(Kind::RejectionReport),
                &RejectionReport {
                    actor: "dsp".into(),
                    counts: vec![("k".into(), "garbage".into(), 2)],
                },
            )
            .unwrap(),
        ),
        (
            Kind::ActorEvent,
            encode(
                &h(Kind::ActorEvent),
                &ActorEvent {
                    actor: "dsp".into(),
                    epoch: 1,
                    event: ActorEventKind::Restarted { downtime_us: 300 },
                },
            )
            .unwrap(),
        ),
        (
            Kind::DecoderOutput,
            encode(
                &h(Kind::DecoderOutput),
                &DecoderOutput {
                    end_sample: 1000,
                    logits: vec![0.5],
                    hidden: vec![-1.0],
                    state: [0.0, 0.0, 0.25, 0.0, 0.0, 0.0, 1.0],
                    cursor: [0.0, 0.5].into(),
                    velocity: [0.125, 0.0].into(),
                    params_version: 2,
                    bad_channels: vec![3],
                    latency_ns: 100,
                },
            )
            .unwrap(),
        ),
        (
            Kind::DecoderParams,
            encode(
                &h(Kind::DecoderParams),
                &DecoderParams {
                    version: 1,
                    n_obs: 1,
                    r: vec![1.0; 49],
                    s: vec![0.5; 7],
                    t: vec![2.0],
                    n: 3.0,
                    a: vec![0.0; 49],
                    w: vec![0.0; 49],
                    p: vec![0.0; 49],
                    k: vec![0.25; 7],
                },
            )
            .unwrap(),
        ),
        (
            Kind::TaskState,
            encode(
                &h(Kind::TaskState),
                &TaskState {
                    end_sample: 50,
                    task: 2,
                    trial: 3,
                    cursor: [0.5, -0.5].into(),
                    target: Some([0.7, 0.0].into()),
                    target_diameter: 0.6,
                    avoid: vec![[0.25, -0.25].into()],
                    prompted: None,
                    rest: false,
                    adapt: true,
                    trial_end: false,
                    sync: false,
                    done: false,
                },
            )
            .unwrap(),
        ),
        (
            Kind::CopilotOutput,
            encode(
                &h(Kind::CopilotOutput),
                &CopilotOutput {
                    end_sample: 50,
                    cursor: [0.5, 0.0].into(),
                    decoded: [0.25, 0.0].into(),
                    field_velocity: [1.0, 0.0].into(),
                    velocity: [0.5, 0.0].into(),
                    goals: vec![[0.7, 0.0].into()],
                    charges: vec![1.0],
                    reset: true,
                    latency_ns: 9,
                },
            )
            .unwrap(),
        ),
        (
            Kind::ArmCommand,
            encode(
                &h(Kind::ArmCommand),
                &ArmCommand {
                    end_sample: 50,
                    velocity: [0.5, 0.0].into(),
                    action: ArmAction::Pick([0.5, 0.25].into()),
                    eligible: vec![[0.5, 0.25].into()],
                },
            )
            .unwrap(),
        ),
        (
            Kind::ArmStatus,
            encode(
                &h(Kind::ArmStatus),
                &ArmStatus {
                    end_sample: 50,
                    position: [0.5, 0.0, 0.25],
                    velocity: [0.0, 0.5].into(),
                    gripper_closed: true,
                    holding: true,
                    busy: false,
                    limits: 4,
                    refused: Some("x".into()),
                },
            )
            .unwrap(),
        ),
        (
            Kind::SimWorld,
            encode(
                &h(Kind::SimWorld),
                &SimWorld {
                    end_sample: 50,
                    objects: vec![WorldObject {
                        class: 1,
                        colour: 5,
                        position: [0.5, 0.25].into(),
                        lift: 0.0,
                    }],
                    ee: [0.5, 0.0, 0.25],
                    gripper_closed: false,
                },
            )
            .unwrap(),
        ),
        (
            Kind::Detections,
            encode(
                &h(Kind::Detections),
                &Detections {
                    end_sample: 50,
                    fresh: true,
                    detector: "c".into(),
                    objects: vec![TrackedObject {
                        class: 0,
                        colour: 2,
                        position: [0.5, 0.25].into(),
                        seen: true,
                        held: false,
                        origin: None,
                        on: Some(0),
                    }],
                    boxes: vec![DetectionBox {
                        class: 0,
                        colour: 2,
                        centre: [1.0, 2.0].into(),
                        size: [3.0, 4.0].into(),
                    }],
                    detect_ms: 1.5,
                },
            )
            .unwrap(),
        ),
        (
            Kind::CameraFrame,
            encode(
                &h(Kind::CameraFrame),
                &CameraFrame {
                    end_sample: 50,
                    width: 1280,
                    height: 800,
                    jpeg: vec![0xff, 0xd8, 0xff, 0xd9],
                },
            )
            .unwrap(),
        ),
        (
            Kind::Resume,
            encode(
                &h(Kind::Resume),
                &Resume {
                    host: "d".into(),
                    ahead_samples: 300,
                },
            )
            .unwrap(),
        ),
    ];
    let hex = |b: &[u8]| b.iter().map(|x| format!("{x:02x}")).collect::<String>();
    let golden: [(Kind, &str); 20] = GOLDEN;
    assert_eq!(
        encoded.len(),
        Kind::ALL.len(),
        "one canonical message per kind"
    );
    for ((kind, bytes), (gkind, ghex)) in encoded.iter().zip(golden) {
        assert_eq!(*kind, gkind);
        assert_eq!(
            hex(&bytes[35..]),
            ghex,
            "{kind:?} body changed: bump PROTOCOL_VERSION and update GOLDEN"
        );
        assert_eq!(bytes[6], *kind as u8);
    }
}

const GOLDEN: [(Kind, &str); 20] = [
    (Kind::StreamInfo, "01730000000000408f400102433300027556"),
    (Kind::RawChunk, "0701010000003f"),
    (
        Kind::DspInfo,
        "010243330000000000005940640000000000408f400000000000004440",
    ),
    (Kind::EegWindow, "fbe8030101010000803f010001"),
    (Kind::Artefacts, "0732010101020103"),
    (Kind::StreamGap, "0a6473702f77696e646f77010200"),
    (Kind::EndOfStream, "090161"),
    (Kind::FaultInjection, "036473700502fb2c01"),
    (Kind::RejectionReport, "0364737001016b076761726261676502"),
    (Kind::ActorEvent, "036473700102fb2c01"),
    (
        Kind::DecoderOutput,
        "fbe803010000003f01000080bf00000000000000000000000000000000000000000000d03f000000000000000000000000000000000000000000000000000000000000f03f0000000000000000000000000000e03f000000000000c03f000000000000000002010364",
    ),
    (
        Kind::DecoderParams,
        "010131000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f000000000000f03f07000000000000e03f000000000000e03f000000000000e03f000000000000e03f000000000000e03f000000000000e03f000000000000e03f010000000000000040000000000000084031000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000031000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000031000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000007000000000000d03f000000000000d03f000000000000d03f000000000000d03f000000000000d03f000000000000d03f000000000000d03f",
    ),
    (
        Kind::TaskState,
        "320203000000000000e03f000000000000e0bf01666666666666e63f0000000000000000333333333333e33f01000000000000d03f000000000000d0bf000001000000",
    ),
    (
        Kind::CopilotOutput,
        "32000000000000e03f0000000000000000000000000000d03f0000000000000000000000000000f03f0000000000000000000000000000e03f000000000000000001666666666666e63f000000000000000001000000000000f03f0109",
    ),
    (
        Kind::ArmCommand,
        "32000000000000e03f000000000000000001000000000000e03f000000000000d03f01000000000000e03f000000000000d03f",
    ),
    (
        Kind::ArmStatus,
        "32000000000000e03f0000000000000000000000000000d03f0000000000000000000000000000e03f01010004010178",
    ),
    (
        Kind::SimWorld,
        "32010105000000000000e03f000000000000d03f0000000000000000000000000000e03f0000000000000000000000000000d03f00",
    ),
    (
        Kind::Detections,
        "32010163010002000000000000e03f000000000000d03f01000001000100020000803f0000004000004040000080400000c03f",
    ),
    (Kind::CameraFrame, "32fb0005fb200304ffd8ffd9"),
    (Kind::Resume, "0164fb2c01"),
];
