//! Errors of the decoder crate.

/// What can go wrong loading, running or adapting a decoder.
#[derive(Debug, thiserror::Error)]
pub enum DecoderError {
    /// A file could not be read or written.
    #[error("i/o: {0}")]
    Io(String),
    /// An array or matrix has the wrong shape.
    #[error("shape: {0}")]
    Shape(String),
    /// A configuration value is out of range.
    #[error("config: {0}")]
    Config(String),
    /// The ONNX model cannot be loaded or run.
    #[error("model: {0}")]
    Model(String),
    /// Numbers that are not finite where finite ones are required.
    #[error("not finite: {0}")]
    NotFinite(String),
}
