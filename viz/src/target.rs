//! Where the view goes: a viewer this process spawns, a viewer already running, or a `.rrd` file.

use std::path::PathBuf;

use rerun::{RecordingStream, RecordingStreamBuilder};
use serde::{Deserialize, Serialize};

use crate::{APP_ID, RERUN_VERSION};

/// The viewer's default gRPC address (what `rerun` listens on when started without options).
pub const DEFAULT_URL: &str = "rerun+http://127.0.0.1:9876/proxy";

/// Where a rerun recording is sent.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "snake_case", deny_unknown_fields)]
pub enum RerunTarget {
    /// Start a viewer (the `rerun` binary on PATH), or use the one already listening on the default
    /// port.
    Spawn,
    /// Stream to a running viewer over gRPC.
    Connect {
        /// Its proxy URL (default `rerun+http://127.0.0.1:9876/proxy`).
        #[serde(default = "default_url")]
        url: String,
    },
    /// Write a `.rrd` file (open it later with `rerun FILE.rrd`).
    Save {
        /// The file.
        path: PathBuf,
    },
}

fn default_url() -> String {
    DEFAULT_URL.into()
}

/// Why a recording could not be opened or read.
#[derive(Debug, thiserror::Error)]
pub enum VizError {
    /// rerun refused.
    #[error("rerun: {0}")]
    Rerun(String),
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    File {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The command line did not name a target.
    #[error("{0}")]
    Usage(String),
}

impl RerunTarget {
    /// From the command line's words: `spawn`, `connect [URL]` or `save FILE.rrd`.
    pub fn from_words(words: &[String]) -> Result<RerunTarget, VizError> {
        let usage = || {
            VizError::Usage(format!(
                "--rerun takes `spawn`, `connect [URL]` or `save FILE.rrd`, not {words:?}"
            ))
        };
        match words {
            [m] if m == "spawn" => Ok(RerunTarget::Spawn),
            [m] if m == "connect" => Ok(RerunTarget::Connect { url: default_url() }),
            [m, url] if m == "connect" => Ok(RerunTarget::Connect { url: url.clone() }),
            [m, path] if m == "save" => Ok(RerunTarget::Save { path: path.into() }),
            _ => Err(usage()),
        }
    }

    /// Opens a recording with id `recording`.
    pub fn open(&self, recording: &str) -> Result<RecordingStream, VizError> {
        let builder = RecordingStreamBuilder::new(APP_ID).recording_id(recording);
        match self {
            RerunTarget::Spawn => builder.spawn().map_err(|e| {
                VizError::Rerun(format!(
                    "could not start a viewer ({e}); install the matching one with \
                     `pip install rerun-sdk=={RERUN_VERSION}` so that `rerun` is on PATH"
                ))
            }),
            RerunTarget::Connect { url } => builder
                .connect_grpc_opts(url.clone())
                .map_err(|e| VizError::Rerun(format!("could not connect to {url}: {e}"))),
            RerunTarget::Save { path } => {
                if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                    std::fs::create_dir_all(dir).map_err(|e| VizError::File {
                        path: dir.to_owned(),
                        message: e.to_string(),
                    })?;
                }
                builder.save(path).map_err(|e| VizError::File {
                    path: path.clone(),
                    message: e.to_string(),
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn words(w: &[&str]) -> Vec<String> {
        w.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn command_line_words_name_a_target() {
        assert_eq!(
            RerunTarget::from_words(&words(&["spawn"])).unwrap(),
            RerunTarget::Spawn
        );
        assert_eq!(
            RerunTarget::from_words(&words(&["connect"])).unwrap(),
            RerunTarget::Connect {
                url: DEFAULT_URL.into()
            }
        );
        assert_eq!(
            RerunTarget::from_words(&words(&["save", "a.rrd"])).unwrap(),
            RerunTarget::Save {
                path: "a.rrd".into()
            }
        );
        let err = RerunTarget::from_words(&words(&["save"])).unwrap_err();
        assert!(err.to_string().contains("save FILE.rrd"), "{err}");
        assert!(RerunTarget::from_words(&words(&["show"])).is_err());
    }
}
