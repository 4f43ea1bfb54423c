//! The envelope around every message: header fields and the kind tag.

use serde::{Deserialize, Serialize};

/// Version of the wire schema. Bump it whenever a message's fields or the header layout change; receivers
/// reject any other version with [`crate::DecodeError::WrongVersion`].
pub const PROTOCOL_VERSION: u16 = 6;

/// Magic bytes that start every encoded message, so that stray bytes are told apart from a message of a
/// different version.
pub const MAGIC: [u8; 4] = *b"AIBM";

/// Length in bytes of the fixed header: magic (4), version (2), kind (1), sample index (8), wall time (8),
/// sequence (8), epoch (4); all integers little-endian.
pub const HEADER_LEN: usize = 4 + 2 + 1 + 8 + 8 + 8 + 4;

/// Kind tag of a message body. The numeric values are part of the wire format: never reuse one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[repr(u8)]
pub enum Kind {
    /// [`crate::StreamInfo`]: what a raw EEG stream carries.
    StreamInfo = 1,
    /// [`crate::RawChunk`]: a block of raw EEG samples.
    RawChunk = 2,
    /// [`crate::DspInfo`]: channels and rate of the preprocessed windows.
    DspInfo = 3,
    /// [`crate::EegWindow`]: one preprocessed decoder window.
    EegWindow = 4,
    /// [`crate::Artefacts`]: bad channels found in a chunk.
    Artefacts = 5,
    /// [`crate::StreamGap`]: a marked discontinuity in a derived stream.
    StreamGap = 6,
    /// [`crate::EndOfStream`]: the source has no more samples.
    EndOfStream = 7,
    /// [`crate::FaultInjection`]: make an actor panic at a sample index (tests).
    FaultInjection = 8,
    /// [`crate::RejectionReport`]: counts of rejected input at a receiver.
    RejectionReport = 9,
    /// [`crate::ActorEvent`]: an actor started, failed or was restarted.
    ActorEvent = 10,
    /// [`crate::DecoderOutput`]: one decoder tick (CNN outputs, KF state, velocity).
    DecoderOutput = 11,
    /// [`crate::DecoderParams`]: new Kalman filter parameters from the CLDA trainer.
    DecoderParams = 12,
    /// [`crate::TaskState`]: the referee's cursor, target and trial flags for one tick.
    TaskState = 13,
    /// [`crate::CopilotOutput`]: the copilot's charges and the blended velocity for one tick.
    CopilotOutput = 14,
    /// [`crate::ArmCommand`]: the robot referee's command to the arm driver.
    ArmCommand = 15,
    /// [`crate::ArmStatus`]: the arm after a tick.
    ArmStatus = 16,
    /// [`crate::SimWorld`]: the simulated table's truth (for the rendered camera).
    SimWorld = 17,
    /// [`crate::Detections`]: what vision tracks.
    Detections = 18,
    /// [`crate::CameraFrame`]: a JPEG frame for the viewer.
    CameraFrame = 19,
    /// [`crate::Resume`]: a lost host's share was restarted; the loop goes on past the lost messages.
    Resume = 20,
}

impl Kind {
    /// Every kind, in tag order.
    pub const ALL: [Kind; 20] = [
        Kind::StreamInfo,
        Kind::RawChunk,
        Kind::DspInfo,
        Kind::EegWindow,
        Kind::Artefacts,
        Kind::StreamGap,
        Kind::EndOfStream,
        Kind::FaultInjection,
        Kind::RejectionReport,
        Kind::ActorEvent,
        Kind::DecoderOutput,
        Kind::DecoderParams,
        Kind::TaskState,
        Kind::CopilotOutput,
        Kind::ArmCommand,
        Kind::ArmStatus,
        Kind::SimWorld,
        Kind::Detections,
        Kind::CameraFrame,
        Kind::Resume,
    ];

    /// The kind with this tag, if any.
    pub fn from_tag(tag: u8) -> Option<Kind> {
        Kind::ALL.into_iter().find(|k| *k as u8 == tag)
    }

    /// A stable name for schemas and logs, e.g. `aibmi.RawChunk`.
    pub fn schema_name(self) -> &'static str {
        match self {
            Kind::StreamInfo => "aibmi.StreamInfo",
            Kind::RawChunk => "aibmi.RawChunk",
            Kind::DspInfo => "aibmi.DspInfo",
            Kind::EegWindow => "aibmi.EegWindow",
            Kind::Artefacts => "aibmi.Artefacts",
            Kind::StreamGap => "aibmi.StreamGap",
            Kind::EndOfStream => "aibmi.EndOfStream",
            Kind::FaultInjection => "aibmi.FaultInjection",
            Kind::RejectionReport => "aibmi.RejectionReport",
            Kind::ActorEvent => "aibmi.ActorEvent",
            Kind::DecoderOutput => "aibmi.DecoderOutput",
            Kind::DecoderParams => "aibmi.DecoderParams",
            Kind::TaskState => "aibmi.TaskState",
            Kind::CopilotOutput => "aibmi.CopilotOutput",
            Kind::ArmCommand => "aibmi.ArmCommand",
            Kind::ArmStatus => "aibmi.ArmStatus",
            Kind::SimWorld => "aibmi.SimWorld",
            Kind::Detections => "aibmi.Detections",
            Kind::Resume => "aibmi.Resume",
            Kind::CameraFrame => "aibmi.CameraFrame",
        }
    }
}

/// Header fields carried by every message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Header {
    /// Schema version the sender wrote ([`PROTOCOL_VERSION`] on encode).
    pub version: u16,
    /// Kind of the body.
    pub kind: Kind,
    /// The session clock: the amplifier sample index this message belongs to.
    pub sample_index: u64,
    /// Wall-clock time of sending, nanoseconds since the Unix epoch (informative only; never used for ordering).
    pub wall_time_ns: u64,
    /// Per-publisher sequence number, starting at 0 and increasing by one per message on a topic.
    pub seq: u64,
    /// How many times the publishing actor has been restarted (0 for its first life).
    pub epoch: u32,
}

impl Header {
    /// The header of a message of `kind` at `sample_index`, in this build's [`PROTOCOL_VERSION`], first of
    /// its publisher's first life; the runtime stamps wall time, sequence and epoch when it sends.
    pub fn new(kind: Kind, sample_index: u64) -> Header {
        Header {
            version: crate::PROTOCOL_VERSION,
            kind,
            sample_index,
            wall_time_ns: 0,
            seq: 0,
            epoch: 0,
        }
    }
}

/// A message body with its header.
#[derive(Debug, Clone, PartialEq)]
pub struct Envelope<T> {
    /// The header.
    pub header: Header,
    /// The body.
    pub body: T,
}
