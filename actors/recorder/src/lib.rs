//! AI-BMI recorder: every message of a session into one MCAP file, flushed at least once a second so a
//! crash loses at most the last second; reading recordings back (inspection, gap checks) and exporting the
//! raw EEG as EDF+/BDF+.
//!
//! Messages are stored exactly as they travelled (the protocol's bytes), one MCAP channel per key, with
//! the message kind's self-description as the channel's schema. [`actor`] is the shell.
#![deny(missing_docs)]

pub mod actor;
pub mod config;
pub mod error;
pub mod export_edf;
pub mod inspect;
pub mod kind;
pub mod reader;
pub mod tail;
pub mod writer;

pub use config::RecorderConfig;
pub use error::RecorderError;
pub use inspect::{Inspection, TopicSummary, inspect};
pub use kind::RecorderKind;
pub use reader::{RecordedMessage, read_messages, read_recording, recording_parts};
pub use tail::LiveTail;
pub use writer::McapSink;
