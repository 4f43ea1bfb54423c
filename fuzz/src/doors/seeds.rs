//! The seeds of the doors' corpora, written from the repository's own files and from what the
//! project makes (`cargo test -p aibmi_fuzz -- --ignored write_seeds` writes them again). Crash
//! inputs are committed beside them by hand, named `crash-*`, and are never rewritten here.

use aibmi_learn::onnx_writer::{Attr, Dim, GraphBuilder};
use aibmi_proto::{Header, Kind, PROTOCOL_VERSION, Resume};
use aibmi_vision::onnx::{Label, OnnxDetectorConfig};
use aibmi_vision::{CalibrationConfig, CameraModel, Class, Colour};
use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The detector settings the detector door loads its models with (the contract test's labels).
pub(crate) fn detector_config(path: PathBuf) -> OnnxDetectorConfig {
    OnnxDetectorConfig {
        path,
        input_size: [64, 40],
        channel_order: Default::default(),
        scale: 1.0 / 255.0,
        min_score: 0.5,
        labels: vec![
            Label {
                class: Class::Cube,
                colour: Colour::Green,
            },
            Label {
                class: Class::Cross,
                colour: Colour::Orange,
            },
        ],
        mask_margin_m: 0.04,
    }
}

/// One message of every kind: a header, and the golden body of its kind from `proto/tests/codec.rs`.
fn messages() -> Vec<(Kind, Vec<u8>)> {
    let text = std::fs::read_to_string(repo().join("proto/tests/codec.rs")).unwrap();
    let golden = &text[text.find("const GOLDEN").expect("the golden table")..];
    let header = |kind: Kind| {
        let h = Header {
            version: PROTOCOL_VERSION,
            kind,
            sample_index: 7,
            wall_time_ns: 9,
            seq: 3,
            epoch: 1,
        };
        let resume = Resume {
            host: String::new(),
            ahead_samples: 0,
        };
        let mut bytes = aibmi_proto::encode(&h, &resume).unwrap();
        bytes.truncate(35);
        bytes[6] = kind as u8;
        bytes
    };
    golden
        .split("Kind::")
        .skip(1)
        .filter_map(|entry| {
            let name = entry.split(|c: char| !c.is_alphanumeric()).next()?;
            let kind = *Kind::ALL.iter().find(|k| format!("{k:?}") == name)?;
            let hex = entry.split('"').nth(1)?;
            let mut bytes = header(kind);
            bytes.extend(
                (0..hex.len())
                    .step_by(2)
                    .map(|i| u8::from_str_radix(&hex[i..i + 2], 16).unwrap()),
            );
            Some((kind, bytes))
        })
        .collect()
}

/// A detector on the contract with two fixed boxes (as the contract test writes one).
fn detector_model() -> Vec<u8> {
    let mut g = GraphBuilder::new("fuzz-detector", "two fixed boxes");
    g.input(
        "images",
        &[Dim::Fixed(1), Dim::Fixed(3), Dim::Fixed(40), Dim::Fixed(64)],
    );
    let b = g.constant(
        "boxes_c",
        &[2, 4],
        vec![4.0, 4.0, 12.0, 12.0, 30.0, 10.0, 40.0, 20.0],
    );
    let s = g.constant("scores_c", &[2], vec![0.9, 0.8]);
    let l = g.constant("labels_c", &[2], vec![0.0, 1.0]);
    let zero = g.constant("zero", &[1], vec![0.0]);
    let mean = g.node(
        "ReduceMean",
        &["images"],
        &["mean"],
        &[("keepdims", Attr::Int(0))],
    );
    let none = g.node("Mul", &[&mean, &zero], &["none"], &[]);
    let live = g.node("Add", &[&s, &none], &["scores_live"], &[]);
    for (name, src, dims) in [
        ("boxes", &b, vec![Dim::Fixed(2), Dim::Fixed(4)]),
        ("scores", &live, vec![Dim::Fixed(2)]),
        ("labels", &l, vec![Dim::Fixed(2)]),
    ] {
        g.node("Identity", &[src], &[name], &[]);
        g.output(name, &dims);
    }
    g.to_bytes("aibmi-fuzz-seeds")
}

/// A recording of two seconds of two channels at 100 Hz (for a BDF+ export).
fn two_seconds_of_eeg(dir: &Path) -> PathBuf {
    use aibmi_proto::{ChannelInfo, ChannelKind, RawChunk, StreamInfo};
    let path = dir.join("eeg.mcap");
    let mut sink = aibmi_recorder::writer::McapSink::create(&path).unwrap();
    let h = |kind, sample_index| Header {
        version: PROTOCOL_VERSION,
        kind,
        sample_index,
        wall_time_ns: sample_index * 10_000_000,
        seq: sample_index,
        epoch: 0,
    };
    let channel = |label: &str| ChannelInfo {
        label: label.into(),
        kind: ChannelKind::Eeg,
        unit: "uV".into(),
    };
    let info = StreamInfo {
        source: "sim:healthy:seed=1".into(),
        rate_hz: 100.0,
        channels: vec![channel("C3"), channel("C4")],
    };
    let info_header = h(Kind::StreamInfo, 0);
    let bytes = aibmi_proto::encode(&info_header, &info).unwrap();
    sink.write("aibmi/fuzz/eeg/info", &info_header, &bytes)
        .unwrap();
    for first in (0..200u64).step_by(50) {
        let samples = (0..100)
            .map(|i| {
                (20.0 * ((first as f32 + (i / 2) as f32) * 0.3).sin())
                    * if i % 2 == 0 { 1.0 } else { -0.5 }
            })
            .collect();
        let chunk = RawChunk {
            first_sample: first,
            n_channels: 2,
            samples,
        };
        let header = h(Kind::RawChunk, first + 50);
        let bytes = aibmi_proto::encode(&header, &chunk).unwrap();
        sink.write("aibmi/fuzz/eeg/raw", &header, &bytes).unwrap();
    }
    sink.finish().unwrap();
    path
}

fn put(door: &str, name: &str, bytes: &[u8]) {
    let dir = crate::corpus_dir(door);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(name), bytes).unwrap();
}

fn copy(door: &str, from: &str) {
    let path = repo().join(from);
    let name = path.file_name().unwrap().to_string_lossy().into_owned();
    put(
        door,
        &name,
        &std::fs::read(&path).unwrap_or_else(|e| panic!("{from}: {e}")),
    );
}

#[test]
#[ignore = "writes the seed corpora; run by hand when a format changes"]
fn write_seeds() {
    let messages = messages();
    assert_eq!(
        messages.len(),
        Kind::ALL.len(),
        "one golden message per kind"
    );
    for (kind, bytes) in &messages {
        put("messages", &format!("{kind:?}.bin"), bytes);
    }

    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("session.mcap");
    let mut sink = aibmi_recorder::writer::McapSink::create(&rec).unwrap();
    for (kind, bytes) in &messages {
        let header = aibmi_proto::decode_header(bytes).unwrap();
        sink.write(&format!("aibmi/fuzz/{kind:?}"), &header, bytes)
            .unwrap();
    }
    sink.finish().unwrap();
    let finished = std::fs::read(&rec).unwrap();
    put("mcap", "session.mcap", &finished);
    put(
        "mcap",
        "session-cut.mcap",
        &finished[..finished.len() * 2 / 3],
    );
    let bdf = dir.path().join("session.bdf");
    aibmi_recorder::export_edf::export_edf(&two_seconds_of_eeg(dir.path()), &bdf, true).unwrap();
    put("edf", "session.bdf", &std::fs::read(&bdf).unwrap());
    for run in ["S001R03", "S001R04"] {
        let path = repo().join(format!("data/eegmmidb-s001/{run}.edf"));
        let cut = aibmi_amplifier::edf::first_records(&std::fs::read(&path).unwrap(), 2).unwrap();
        put("edf", &format!("{run}-2s.edf"), &cut);
    }

    for m in [
        "deploy/single.toml",
        "deploy/lab.toml",
        "deploy/manifests/invalid/bad_source.toml",
        "deploy/manifests/invalid/tick_mismatch.toml",
        "deploy/manifests/invalid/unknown_host.toml",
    ] {
        copy("manifest", m);
    }
    for l in [
        "deploy/lab/four-hosts.toml",
        "deploy/lab/loopback.toml",
        "deploy/lab/loopback-tls.toml",
    ] {
        copy("lab", l);
    }
    let plan = toml::to_string(&aibmi_study::SessionPlan::default()).unwrap();
    put("plan", "default.toml", plan.as_bytes());
    let profile = aibmi_amplifier::sim::profile::Profile::low_snr();
    put(
        "profile",
        "low-snr.toml",
        toml::to_string(&profile).unwrap().as_bytes(),
    );
    put(
        "profile",
        "override.toml",
        b"base = \"low-snr\"\nerd_depth = 0.45\nname = \"mine\"\n",
    );
    let calib = dir.path().join("calibration.toml");
    CalibrationConfig::for_camera(&CameraModel::nominal())
        .save(&calib)
        .unwrap();
    put(
        "calibration",
        "nominal.toml",
        &std::fs::read(&calib).unwrap(),
    );
    let colour = aibmi_vision::DetectorConfig::default();
    put(
        "detector_config",
        "colour_shape.toml",
        toml::to_string(&colour).unwrap().as_bytes(),
    );
    let onnx = aibmi_vision::DetectorConfig::Onnx(detector_config("missing.onnx".into()));
    put(
        "detector_config",
        "onnx.toml",
        toml::to_string(&onnx).unwrap().as_bytes(),
    );

    let rec =
        aibmi_amplifier::edf::read_edf(&repo().join("data/eegmmidb-s001/S001R04.edf")).unwrap();
    let mut eegmmidb = format!(
        "EEGMMIDB-S001\n{}\n{}\n",
        rec.info.rate_hz,
        rec.info.channels.len()
    );
    for c in &rec.info.channels {
        eegmmidb.push_str(&format!("{}\t{}\n", c.label, c.unit));
    }
    put("lsl_meta", "eegmmidb.txt", eegmmidb.as_bytes());
    put(
        "lsl_meta",
        "pylsl.txt",
        b"ActiChamp-1\n500.0\n4\nC3\tmicrovolts\nC4\tmicrovolts\n\t\nEOG\tmV\n",
    );
    copy("eegnet_model", "tests/fixtures/decoder/model.onnx");
    copy("eegnet_model", "tests/fixtures/decoder/model_standard.onnx");
    copy("copilot_model", "models/copilot/ppo.onnx");
    put("detector_model", "two-boxes.onnx", &detector_model());
}
