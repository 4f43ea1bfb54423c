//! Errors of the DSP chain.

/// Why a DSP chain could not be built or run.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum DspError {
    /// A filter cannot be designed as configured (cut-off at or above Nyquist, order 0, ...).
    #[error("filter design: {0}")]
    Design(String),
    /// The input does not match the stream the chain was built for.
    #[error("input shape: {0}")]
    Shape(String),
    /// The configuration is inconsistent.
    #[error("config: {0}")]
    Config(String),
}
