//! The single encode/decode pair of the project (bincode 2 with its standard configuration for bodies,
//! a fixed little-endian layout for the header).

use crate::envelope::{HEADER_LEN, Header, Kind, MAGIC, PROTOCOL_VERSION};
use crate::messages::AnyMessage;
use crate::{Envelope, Message};

/// Largest body accepted on decode (64 MiB): garbage cannot make the decoder allocate more.
pub const MAX_BODY_BYTES: usize = 64 << 20;

fn config() -> impl bincode::config::Config {
    bincode::config::standard().with_limit::<MAX_BODY_BYTES>()
}

/// Why bytes could not be turned into a message. Every variant is a rejection to count and log.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum DecodeError {
    /// Fewer bytes than a header.
    #[error("truncated message: {len} bytes, the header alone is {HEADER_LEN}")]
    Truncated {
        /// Bytes received.
        len: usize,
    },
    /// The bytes do not start with the AI-BMI magic.
    #[error("garbage: bytes do not start with the AI-BMI magic")]
    BadMagic,
    /// A message of another schema version.
    #[error("wrong schema version {found} (this build speaks {expected})")]
    WrongVersion {
        /// Version in the message.
        found: u16,
        /// Version this build speaks.
        expected: u16,
    },
    /// The kind tag is not one this build knows.
    #[error("unknown message kind tag {0}")]
    UnknownKind(u8),
    /// A well-formed message, but not of the kind expected on this topic.
    #[error("wrong message kind {found:?} (expected {expected:?})")]
    WrongKind {
        /// Kind in the message.
        found: Kind,
        /// Kind expected.
        expected: Kind,
    },
    /// The body could not be decoded.
    #[error("corrupt body: {0}")]
    Body(String),
    /// Bytes left over after the body.
    #[error("{0} trailing bytes after the body")]
    Trailing(usize),
    /// The body decoded but breaks the message's invariants.
    #[error("invalid message: {0}")]
    Invalid(crate::InvalidMessage),
}

impl DecodeError {
    /// A short stable label for counters (`truncated`, `garbage`, `wrong_version`, ...).
    pub fn label(&self) -> &'static str {
        match self {
            DecodeError::Truncated { .. } => "truncated",
            DecodeError::BadMagic | DecodeError::Body(_) | DecodeError::Trailing(_) => "garbage",
            DecodeError::WrongVersion { .. } => "wrong_version",
            DecodeError::UnknownKind(_) | DecodeError::WrongKind { .. } => "wrong_kind",
            DecodeError::Invalid(_) => "invalid",
        }
    }
}

/// Why a message could not be encoded (only a body that serde cannot represent).
#[derive(Debug, thiserror::Error)]
#[error("cannot encode message: {0}")]
pub struct EncodeError(String);

/// Encodes a message with its header fields. `header.version` and `header.kind` are ignored: the current
/// [`PROTOCOL_VERSION`] and `T::KIND` are written.
pub fn encode<T: Message>(header: &Header, body: &T) -> Result<Vec<u8>, EncodeError> {
    let mut out = Vec::with_capacity(HEADER_LEN + 64);
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&PROTOCOL_VERSION.to_le_bytes());
    out.push(T::KIND as u8);
    out.extend_from_slice(&header.sample_index.to_le_bytes());
    out.extend_from_slice(&header.wall_time_ns.to_le_bytes());
    out.extend_from_slice(&header.seq.to_le_bytes());
    out.extend_from_slice(&header.epoch.to_le_bytes());
    bincode::serde::encode_into_std_write(body, &mut out, config())
        .map_err(|e| EncodeError(e.to_string()))?;
    Ok(out)
}

/// Fills in the sender's fields of an already encoded message (wall time, sequence number, restart
/// epoch), so a publisher can stamp it at the moment of sending. Bytes shorter than a header are left alone.
pub fn stamp(bytes: &mut [u8], wall_time_ns: u64, seq: u64, epoch: u32) {
    if bytes.len() < HEADER_LEN {
        return;
    }
    bytes[15..23].copy_from_slice(&wall_time_ns.to_le_bytes());
    bytes[23..31].copy_from_slice(&seq.to_le_bytes());
    bytes[31..35].copy_from_slice(&epoch.to_le_bytes());
}

/// Reads and checks the header alone: magic, version and a known kind.
pub fn decode_header(bytes: &[u8]) -> Result<Header, DecodeError> {
    if bytes.len() < HEADER_LEN {
        return Err(DecodeError::Truncated { len: bytes.len() });
    }
    if bytes[0..4] != MAGIC {
        return Err(DecodeError::BadMagic);
    }
    let u64_at = |at: usize| {
        let mut b = [0u8; 8];
        b.copy_from_slice(&bytes[at..at + 8]);
        u64::from_le_bytes(b)
    };
    let version = u16::from_le_bytes([bytes[4], bytes[5]]);
    if version != PROTOCOL_VERSION {
        return Err(DecodeError::WrongVersion {
            found: version,
            expected: PROTOCOL_VERSION,
        });
    }
    let kind = Kind::from_tag(bytes[6]).ok_or(DecodeError::UnknownKind(bytes[6]))?;
    Ok(Header {
        version,
        kind,
        sample_index: u64_at(7),
        wall_time_ns: u64_at(15),
        seq: u64_at(23),
        epoch: u32::from_le_bytes([bytes[31], bytes[32], bytes[33], bytes[34]]),
    })
}

fn decode_body<T: Message>(bytes: &[u8]) -> Result<T, DecodeError> {
    let body = &bytes[HEADER_LEN..];
    let (value, used): (T, usize) = bincode::serde::decode_from_slice(body, config())
        .map_err(|e| DecodeError::Body(e.to_string()))?;
    if used != body.len() {
        return Err(DecodeError::Trailing(body.len() - used));
    }
    value.validate().map_err(DecodeError::Invalid)?;
    Ok(value)
}

/// Decodes a message of the expected type `T`, checking header, body and the message's invariants.
pub fn decode<T: Message>(bytes: &[u8]) -> Result<Envelope<T>, DecodeError> {
    let header = decode_header(bytes)?;
    if header.kind != T::KIND {
        return Err(DecodeError::WrongKind {
            found: header.kind,
            expected: T::KIND,
        });
    }
    Ok(Envelope {
        header,
        body: decode_body(bytes)?,
    })
}

/// Decodes a message of whatever kind its header names (recorder, inspection, export).
pub fn decode_any(bytes: &[u8]) -> Result<Envelope<AnyMessage>, DecodeError> {
    let header = decode_header(bytes)?;
    let body = match header.kind {
        Kind::StreamInfo => AnyMessage::StreamInfo(decode_body(bytes)?),
        Kind::RawChunk => AnyMessage::RawChunk(decode_body(bytes)?),
        Kind::DspInfo => AnyMessage::DspInfo(decode_body(bytes)?),
        Kind::EegWindow => AnyMessage::EegWindow(decode_body(bytes)?),
        Kind::Artefacts => AnyMessage::Artefacts(decode_body(bytes)?),
        Kind::StreamGap => AnyMessage::StreamGap(decode_body(bytes)?),
        Kind::EndOfStream => AnyMessage::EndOfStream(decode_body(bytes)?),
        Kind::FaultInjection => AnyMessage::FaultInjection(decode_body(bytes)?),
        Kind::RejectionReport => AnyMessage::RejectionReport(decode_body(bytes)?),
        Kind::ActorEvent => AnyMessage::ActorEvent(decode_body(bytes)?),
        Kind::DecoderOutput => AnyMessage::DecoderOutput(decode_body(bytes)?),
        Kind::DecoderParams => AnyMessage::DecoderParams(decode_body(bytes)?),
        Kind::TaskState => AnyMessage::TaskState(decode_body(bytes)?),
        Kind::CopilotOutput => AnyMessage::CopilotOutput(decode_body(bytes)?),
        Kind::ArmCommand => AnyMessage::ArmCommand(decode_body(bytes)?),
        Kind::ArmStatus => AnyMessage::ArmStatus(decode_body(bytes)?),
        Kind::SimWorld => AnyMessage::SimWorld(decode_body(bytes)?),
        Kind::Detections => AnyMessage::Detections(decode_body(bytes)?),
        Kind::Resume => AnyMessage::Resume(decode_body(bytes)?),
        Kind::CameraFrame => AnyMessage::CameraFrame(decode_body(bytes)?),
    };
    Ok(Envelope { header, body })
}
