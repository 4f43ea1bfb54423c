//! What a coordinator asks of a host's agent, and what the agent answers: one block's share of a
//! manifest, with the files it needs from other hosts, each named by its SHA-256. JSON on the lab's keys.

use serde::{Deserialize, Serialize};

/// A file one host serves: its path under that host's work folder, and its SHA-256 (hex).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileRef {
    /// The host that has it.
    pub host: String,
    /// Its path, relative to that host's work folder (the same path on the host that fetches it).
    pub path: String,
    /// Its SHA-256, lowercase hex.
    pub sha256: String,
}

/// One job for one host: run the actors the manifest places on it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Job {
    /// Unique per coordinator run.
    pub id: u64,
    /// The manifest (TOML): its actors placed on hosts, paths relative to the agents' work folders.
    pub manifest: String,
    /// Files to fetch before starting.
    pub inputs: Vec<FileRef>,
}

/// How a job ended on one host.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobReport {
    /// The job.
    pub id: u64,
    /// The host that ran it.
    pub host: String,
    /// Why it failed, in words; `None` when every actor finished.
    pub error: Option<String>,
    /// The files it wrote (recordings, trial files, adapted decoders), now served by this host.
    pub outputs: Vec<FileRef>,
}
