//! What offline loading and training could not do, typed by where it failed.

use aibmi_proto::FileError;

/// Why loading data, training or exporting failed.
#[derive(Debug, thiserror::Error)]
pub enum LearnError {
    /// A file could not be read or written.
    #[error(transparent)]
    File(#[from] FileError),
    /// An EEG source (an EDF file, the simulated participant) failed.
    #[error(transparent)]
    Source(#[from] aibmi_amplifier::SourceError),
    /// The simulated participant's profile could not be had.
    #[error(transparent)]
    Profile(#[from] aibmi_amplifier::sim::ProfileError),
    /// A recording could not be read.
    #[error(transparent)]
    Recording(#[from] aibmi_recorder::RecorderError),
    /// The DSP chain refused its settings or the data.
    #[error(transparent)]
    Dsp(#[from] aibmi_dsp::DspError),
    /// A decoder (directory, model, Kalman filter) could not be loaded or run.
    #[error(transparent)]
    Decoder(#[from] aibmi_decoder::DecoderError),
    /// A training environment failed (the simulated participant's pipeline, a copilot).
    #[error(transparent)]
    Env(#[from] crate::copilot::env::EnvError),
    /// The data cannot be trained on: what is missing or mismatched.
    #[error("{0}")]
    Data(String),
    /// A setting is wrong.
    #[error("{0}")]
    Config(String),
    /// Training or an exported model failed.
    #[error("{0}")]
    Model(String),
    /// An error, with where it happened (`windows of S001R03.edf: ...`).
    #[error("{context}: {source}")]
    In {
        /// Where.
        context: String,
        /// What.
        #[source]
        source: Box<LearnError>,
    },
}

/// Adds where an error happened, as `anyhow`'s context does for binaries.
pub trait Within<T> {
    /// The error, if any, as a [`LearnError::In`] `context()`.
    fn within(self, context: impl FnOnce() -> String) -> Result<T, LearnError>;
}

impl<T, E: Into<LearnError>> Within<T> for Result<T, E> {
    fn within(self, context: impl FnOnce() -> String) -> Result<T, LearnError> {
        self.map_err(|e| LearnError::In {
            context: context(),
            source: Box::new(e.into()),
        })
    }
}
