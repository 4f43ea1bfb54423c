//! The AI-BMI wire protocol: the one place that knows how messages look on the wire.
//!
//! Every message travels as an [`Envelope`]: a fixed 35-byte header (magic, schema version, message kind,
//! the session clock as a sample index, wall-clock time, a per-publisher sequence number and restart epoch)
//! followed by the message body encoded with bincode. [`codec::encode`] and [`codec::decode`] are the only
//! encode/decode pair in the project; changing the codec touches `codec.rs` alone.
//!
//! Key expressions (the Zenoh topics) and their quality of service are defined in [`keys`], nowhere else.
#![deny(missing_docs)]

pub mod clock;
pub mod codec;
pub mod envelope;
pub mod files;
pub mod frames;
pub mod keys;
pub mod messages;
pub mod montage;
pub mod schema;

pub use clock::{Clock, ClockMismatch};
pub use codec::{DecodeError, EncodeError, decode, decode_any, decode_header, encode, stamp};
pub use envelope::{Envelope, Header, Kind, PROTOCOL_VERSION};
pub use files::{FileError, io_in_words};
pub use frames::{Pixels, Screen, Table};
pub use keys::{BadSessionName, Qos, SessionKeys, Topic};
pub use messages::*;

/// A message type that can travel on the wire: its kind tag and its structural checks.
pub trait Message: serde::Serialize + serde::de::DeserializeOwned + Send + 'static {
    /// The kind tag written in the header for this type.
    const KIND: Kind;

    /// Checks the invariants a well-formed message of this type holds (array lengths agree with the
    /// declared shape, indices are in range). Called by [`decode`]; a failure is a rejection, not a panic.
    fn validate(&self) -> Result<(), InvalidMessage> {
        Ok(())
    }
}

/// Why a decoded message breaks its type's invariants, in words.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct InvalidMessage(pub String);

impl From<&str> for InvalidMessage {
    fn from(reason: &str) -> Self {
        InvalidMessage(reason.to_owned())
    }
}
