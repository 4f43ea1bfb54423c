//! Message bodies, grouped by the part of the system that publishes them.

mod control;
mod copilot;
mod decoder;
mod dsp;
mod eeg;
mod robot;
mod task;

pub use control::{
    ActorEvent, ActorEventKind, EndOfStream, FaultInjection, FaultKind, RejectionReport, Resume,
};
pub use copilot::CopilotOutput;
pub use decoder::{DecoderOutput, DecoderParams};
pub use dsp::{Artefacts, DspInfo, EegWindow, GapReason, StreamGap};
pub use eeg::{ChannelInfo, ChannelKind, RawChunk, StreamInfo};
pub use robot::{
    ArmAction, ArmCommand, ArmStatus, CLASSES, COLOURS, CameraFrame, DetectionBox, Detections,
    SimWorld, TrackedObject, WorldObject,
};
pub use task::{TaskState, task_kind};

use serde::{Deserialize, Serialize};

/// Any message body, for receivers that take every kind (the recorder, inspection, export).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub enum AnyMessage {
    StreamInfo(StreamInfo),
    RawChunk(RawChunk),
    DspInfo(DspInfo),
    EegWindow(EegWindow),
    Artefacts(Artefacts),
    StreamGap(StreamGap),
    EndOfStream(EndOfStream),
    FaultInjection(FaultInjection),
    RejectionReport(RejectionReport),
    ActorEvent(ActorEvent),
    DecoderOutput(DecoderOutput),
    DecoderParams(DecoderParams),
    TaskState(TaskState),
    CopilotOutput(CopilotOutput),
    ArmCommand(ArmCommand),
    ArmStatus(ArmStatus),
    SimWorld(SimWorld),
    Detections(Detections),
    CameraFrame(CameraFrame),
    Resume(Resume),
}
