//! What the runtime reports when it cannot do its work, and why a node could not be built.

/// A failure of the runtime itself: Zenoh, or the supervisor.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    /// A Zenoh configuration key was refused.
    #[error("zenoh config {key}: {reason}")]
    ZenohConfig {
        /// The key (`listen/endpoints`).
        key: String,
        /// Zenoh's reason.
        reason: String,
    },
    /// The Zenoh session could not be opened (an endpoint that cannot be bound, say).
    #[error("cannot open zenoh session: {0}")]
    Open(String),
    /// Zenoh refused a publication, subscription or query.
    #[error("zenoh: {0}")]
    Zenoh(String),
    /// The supervisor could not start, or ended without a report.
    #[error("supervisor: {0}")]
    Supervisor(String),
}

/// Why a node could not be built: a file that cannot be read, a configuration that disagrees with the
/// session's clock, a device that does not answer. The actor fails, and its supervisor retries.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct BuildError(pub String);

impl From<String> for BuildError {
    fn from(reason: String) -> Self {
        BuildError(reason)
    }
}

impl From<&str> for BuildError {
    fn from(reason: &str) -> Self {
        BuildError(reason.to_owned())
    }
}

impl From<aibmi_proto::ClockMismatch> for BuildError {
    fn from(e: aibmi_proto::ClockMismatch) -> Self {
        BuildError(e.to_string())
    }
}

impl From<aibmi_proto::FileError> for BuildError {
    fn from(e: aibmi_proto::FileError) -> Self {
        BuildError(e.to_string())
    }
}
