//! What the study could not do, typed by where it failed.

use aibmi_proto::{BadSessionName, ClockMismatch, FileError};

/// Why a manifest, a plan or a session failed.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// A file could not be read or written.
    #[error(transparent)]
    File(#[from] FileError),
    /// Not TOML (or JSON) of the expected shape: a key that does not exist, a value of the wrong type.
    #[error("{0}")]
    Format(String),
    /// A manifest that cannot run: an unknown kind, a host or actor that is not there, an input nobody
    /// publishes.
    #[error("{0}")]
    Manifest(String),
    /// A setting restates the clock otherwise.
    #[error(transparent)]
    Clock(#[from] ClockMismatch),
    /// A session name that cannot be a key.
    #[error(transparent)]
    SessionName(#[from] BadSessionName),
    /// Options that do not go together, or an output folder that holds an earlier session.
    #[error("{0}")]
    Options(String),
    /// The simulated participant's profile.
    #[error(transparent)]
    Profile(#[from] aibmi_amplifier::sim::ProfileError),
    /// Zenoh or the supervisor.
    #[error(transparent)]
    Runtime(#[from] aibmi_runtime::RuntimeError),
    /// A block whose actors ran but whose outcome is unusable (an actor that failed too often, a
    /// missing trial file).
    #[error("{0}")]
    Block(String),
    /// A host of the lab whose agent left the network and did not come back in time.
    #[error(
        "host {host} (endpoints {endpoints:?}) was lost and did not come back within {after_s} s: the session stopped"
    )]
    HostLost {
        /// The host.
        host: String,
        /// Its listening endpoints.
        endpoints: Vec<String>,
        /// The lab's `lost_host_s`.
        after_s: f64,
    },
    /// A training between blocks.
    #[error(transparent)]
    Learn(#[from] aibmi_learn::LearnError),
    /// The live view.
    #[error(transparent)]
    Viz(#[from] aibmi_viz::VizError),
    /// An error, with where it happened (`block d1-b03-center_out-day1: ...`).
    #[error("{context}: {source}")]
    In {
        /// Where.
        context: String,
        /// What.
        #[source]
        source: Box<StudyError>,
    },
}

impl StudyError {
    /// `e` with where it happened.
    pub fn within(context: impl Into<String>, e: impl Into<StudyError>) -> StudyError {
        StudyError::In {
            context: context.into(),
            source: Box::new(e.into()),
        }
    }
}

/// A study result.
pub type Result<T, E = StudyError> = std::result::Result<T, E>;
