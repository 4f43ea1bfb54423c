//! What a coordinator asks of a host's agent, and what the agent answers: one block's share of a
//! manifest, or a training, with the files it needs from other hosts, each named by its SHA-256. JSON on
//! the lab's keys.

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

/// What a job does.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Work {
    /// Run the actors a manifest places on this host.
    Block {
        /// The manifest (TOML): its actors placed on hosts, paths relative to the run's folder.
        manifest: String,
        /// 0 for the block's start; n when this host came back mid-block and its share starts again
        /// for the n-th time, from what it saved ([`crate::resume::start_from_saved`]).
        #[serde(default)]
        life: u32,
    },
    /// Check that this host has what its actors of a manifest need (a library, a device, an address),
    /// and fetch their inputs, before the block starts anywhere.
    Check {
        /// The manifest, as for [`Work::Block`].
        manifest: String,
    },
    /// Train EEGNet + KF on recordings, as the session does between blocks.
    Train(TrainingJob),
    /// Stop the running job `job` where it is: its actors close their files, and its report lists them.
    Stop {
        /// The job to stop.
        job: u64,
    },
    /// Leave the lab's network and join it again with a new Zenoh session (an idle agent whose link was
    /// down: Zenoh 1.10 can misroute a session's data after its link flaps, eclipse-zenoh/zenoh#980).
    Rejoin,
}

/// A training between blocks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainingJob {
    /// The recordings to train on, relative to the run's folder.
    pub data: Vec<String>,
    /// The decoder directory to write, relative to the run's folder.
    pub out: String,
    /// The session's DSP (TOML: decimal numbers read back exactly).
    pub dsp: String,
    /// Cap on epochs per fold.
    pub max_epochs: usize,
}

/// One job for one host.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Job {
    /// Unique per coordinator run.
    pub id: u64,
    /// The coordinator's run: the agent keeps the job's inputs and outputs in `runs/<run>/` of its work
    /// folder, so that two sessions never share a file.
    pub run: String,
    /// What to do.
    pub work: Work,
    /// Files to fetch before starting, to the same path under the run's folder.
    pub inputs: Vec<FileRef>,
}

/// What a training found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainedSummary {
    /// Training windows.
    pub windows: usize,
    /// The fold chosen (1-based).
    pub chosen_fold: usize,
    /// Its validation accuracy, as the bits of the f64: the session's metrics hold it byte for byte as
    /// a training in the coordinator's process would.
    pub val_accuracy_bits: u64,
    /// Wall time of the training (s).
    pub training_seconds: f64,
}

/// The training between blocks, the same on a lab's training host as in one process: EEGNet + KF on
/// `data` with the session's DSP (the windows the decoder will see online), into `out`.
pub fn training_options(
    data: Vec<String>,
    out: std::path::PathBuf,
    dsp: aibmi_dsp::DspConfig,
    max_epochs: usize,
) -> aibmi_learn::train_decoder::TrainOptions {
    aibmi_learn::train_decoder::TrainOptions {
        dsp,
        ..aibmi_learn::train_decoder::TrainOptions::defaults(data, out, max_epochs, false)
    }
}

impl TrainedSummary {
    /// The figures of a training's summary.
    pub fn of(summary: &aibmi_learn::train_decoder::TrainSummary) -> TrainedSummary {
        TrainedSummary {
            windows: summary.windows,
            chosen_fold: summary.chosen_fold,
            val_accuracy_bits: summary.folds[summary.chosen_fold - 1]
                .val_accuracy
                .to_bits(),
            training_seconds: summary.training_seconds,
        }
    }

    /// The chosen fold's validation accuracy.
    pub fn val_accuracy(&self) -> f64 {
        f64::from_bits(self.val_accuracy_bits)
    }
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
    /// The run's folder under the agent's work folder: the outputs' paths start with it.
    pub root: String,
    /// The files it wrote (recordings, trial files, adapted or trained decoders), now served by this host.
    pub outputs: Vec<FileRef>,
    /// A training's figures.
    pub trained: Option<TrainedSummary>,
    /// What this host's TLS and access control refused while the job ran, each peer named by its lab
    /// host when its certificate gave one.
    #[serde(default)]
    pub refusals: Vec<aibmi_runtime::refusals::Refusal>,
}
