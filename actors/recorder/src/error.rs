//! Errors of the recorder.

/// Why a recording could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum RecorderError {
    /// File system.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// MCAP layer.
    #[error("mcap: {0}")]
    Mcap(#[from] mcap::McapError),
    /// Content that cannot be exported or inspected.
    #[error("{0}")]
    Content(String),
    /// EDF writer.
    #[error("edf: {0}")]
    Edf(String),
}
