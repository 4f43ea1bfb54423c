//! Self-description of each message kind, derived from the Rust types with serde-reflection, so that a
//! recording carries the layout of what it holds (the MCAP schema records).

use crate::Kind;
use crate::messages::*;
use serde_reflection::{Tracer, TracerConfig};

/// Encoding name written as the MCAP schema and message encoding.
pub const ENCODING: &str = "aibmi-bincode";

/// JSON description of a message kind: the protocol version, the header layout and the serde format of
/// the body and every type it contains.
pub fn describe(kind: Kind) -> String {
    let mut tracer = Tracer::new(TracerConfig::default());
    // enums inside the bodies must be traced on their own first, so every variant is known
    let enums = tracer
        .trace_simple_type::<ChannelKind>()
        .and_then(|_| tracer.trace_simple_type::<GapReason>())
        .and_then(|_| tracer.trace_simple_type::<ActorEventKind>())
        .and_then(|_| tracer.trace_simple_type::<ArmAction>())
        .and_then(|_| tracer.trace_simple_type::<FaultKind>())
        .map(|_| ());
    let traced = enums.and_then(|()| match kind {
        Kind::StreamInfo => tracer.trace_simple_type::<StreamInfo>().map(|_| ()),
        Kind::RawChunk => tracer.trace_simple_type::<RawChunk>().map(|_| ()),
        Kind::DspInfo => tracer.trace_simple_type::<DspInfo>().map(|_| ()),
        Kind::EegWindow => tracer.trace_simple_type::<EegWindow>().map(|_| ()),
        Kind::Artefacts => tracer.trace_simple_type::<Artefacts>().map(|_| ()),
        Kind::StreamGap => tracer.trace_simple_type::<StreamGap>().map(|_| ()),
        Kind::EndOfStream => tracer.trace_simple_type::<EndOfStream>().map(|_| ()),
        Kind::FaultInjection => tracer.trace_simple_type::<FaultInjection>().map(|_| ()),
        Kind::RejectionReport => tracer.trace_simple_type::<RejectionReport>().map(|_| ()),
        Kind::ActorEvent => tracer.trace_simple_type::<ActorEvent>().map(|_| ()),
        Kind::DecoderOutput => tracer.trace_simple_type::<DecoderOutput>().map(|_| ()),
        Kind::DecoderParams => tracer.trace_simple_type::<DecoderParams>().map(|_| ()),
        Kind::TaskState => tracer.trace_simple_type::<TaskState>().map(|_| ()),
        Kind::CopilotOutput => tracer.trace_simple_type::<CopilotOutput>().map(|_| ()),
        Kind::ArmCommand => tracer.trace_simple_type::<ArmCommand>().map(|_| ()),
        Kind::ArmStatus => tracer.trace_simple_type::<ArmStatus>().map(|_| ()),
        Kind::SimWorld => tracer.trace_simple_type::<SimWorld>().map(|_| ()),
        Kind::Detections => tracer.trace_simple_type::<Detections>().map(|_| ()),
        Kind::CameraFrame => tracer.trace_simple_type::<CameraFrame>().map(|_| ()),
        Kind::Resume => tracer.trace_simple_type::<Resume>().map(|_| ()),
    });
    let registry = traced
        .and_then(|()| tracer.registry())
        .map(|r| serde_json::to_value(r).unwrap_or_default())
        .unwrap_or_else(|e| serde_json::Value::String(format!("untraceable: {e}")));
    serde_json::json!({
        "name": kind.schema_name(),
        "protocol_version": crate::PROTOCOL_VERSION,
        "kind_tag": kind as u8,
        "header": "magic 'AIBM', version u16, kind u8, sample_index u64, wall_time_ns u64, seq u64, epoch u32 (little-endian)",
        "body": "bincode 2 standard config (varint integers, little-endian floats)",
        "types": registry,
    })
    .to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_is_fully_described() {
        for kind in Kind::ALL {
            let text = describe(kind);
            assert!(!text.contains("untraceable"), "{kind:?}: {text}");
            let v: serde_json::Value = serde_json::from_str(&text).unwrap();
            let short = kind.schema_name().trim_start_matches("aibmi.");
            assert!(
                v["types"].get(short).is_some(),
                "{kind:?} lacks its own type: {text}"
            );
        }
    }
}
