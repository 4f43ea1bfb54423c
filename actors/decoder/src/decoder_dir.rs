//! A decoder directory: `decoder.toml` (the manifest), `model.onnx` (EEGNet) and the Kalman filter's
//! parameter files (see [`crate::params`]). Written by `aibmi train eegnet`, updated at every CLDA sync,
//! read by the decoder actor, `aibmi kf run --params` and `aibmi eval decoder`.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::DecoderError;
use crate::config::KfConfig;
use crate::params::KfParams;
use crate::state::Action;

/// Version of the directory layout.
pub const DECODER_FORMAT: u32 = 1;
/// The manifest's file name.
pub const MANIFEST_FILE: &str = "decoder.toml";
/// The model's file name.
pub const MODEL_FILE: &str = "model.onnx";

/// What a decoder was trained on and how to feed it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DecoderManifest {
    /// Layout version ([`DECODER_FORMAT`]).
    pub format: u32,
    /// Program and version that wrote it.
    pub created_by: String,
    /// Decoding channel labels, in window order (C).
    pub channels: Vec<String>,
    /// Raw sample rate of the training data (Hz).
    pub raw_rate_hz: f64,
    /// Window sample rate (Hz).
    pub window_rate_hz: f64,
    /// Samples per window (T).
    pub samples: usize,
    /// Class order of the CNN's outputs.
    pub classes: Vec<Action>,
    /// Length of the hidden state (the KF observation).
    pub hidden: usize,
    /// The Kalman filter's constants.
    pub kf: KfConfig,
    /// The DSP settings the windows were made with (a `DspConfig` table).
    pub dsp: toml::Table,
    /// Training summary (metrics, folds, sources), free-form.
    #[serde(default)]
    pub training: toml::Table,
    /// Number of CLDA syncs applied since training.
    #[serde(default)]
    pub syncs: u64,
}

/// A loaded decoder directory.
#[derive(Debug, Clone)]
pub struct DecoderDir {
    /// Where it is.
    pub path: PathBuf,
    /// Its manifest.
    pub manifest: DecoderManifest,
    /// The Kalman filter's parameters.
    pub params: KfParams,
}

impl DecoderDir {
    /// Reads `dir`.
    pub fn load(dir: &Path) -> Result<DecoderDir, DecoderError> {
        let text = std::fs::read_to_string(dir.join(MANIFEST_FILE))
            .map_err(|e| DecoderError::Io(format!("{}: {e}", dir.join(MANIFEST_FILE).display())))?;
        let manifest: DecoderManifest = toml::from_str(&text).map_err(|e| {
            DecoderError::Config(format!("{}: {e}", dir.join(MANIFEST_FILE).display()))
        })?;
        if manifest.format != DECODER_FORMAT {
            return Err(DecoderError::Config(format!(
                "{}: decoder format {} (this program reads {DECODER_FORMAT})",
                dir.display(),
                manifest.format
            )));
        }
        let params = KfParams::load(dir)?;
        if params.n_obs() != manifest.hidden {
            return Err(DecoderError::Shape(format!(
                "{}: the Kalman filter observes {} values, the model's hidden state has {}",
                dir.display(),
                params.n_obs(),
                manifest.hidden
            )));
        }
        Ok(DecoderDir {
            path: dir.to_owned(),
            manifest,
            params,
        })
    }

    /// The model file.
    pub fn model_path(&self) -> PathBuf {
        self.path.join(MODEL_FILE)
    }

    /// Writes the manifest and parameters to `dir` (and copies the model there if `dir` is elsewhere).
    /// Files are written beside and renamed, so a crash never leaves a half-written decoder.
    pub fn save_to(&self, dir: &Path) -> Result<(), DecoderError> {
        let io = |e: std::io::Error| DecoderError::Io(format!("{}: {e}", dir.display()));
        std::fs::create_dir_all(dir).map_err(io)?;
        let staging = dir.join(".staging");
        let _ = std::fs::remove_dir_all(&staging);
        self.params.save(&staging)?;
        let text = toml::to_string_pretty(&self.manifest)
            .map_err(|e| DecoderError::Config(e.to_string()))?;
        std::fs::write(staging.join(MANIFEST_FILE), text).map_err(io)?;
        if dir != self.path {
            std::fs::copy(self.model_path(), dir.join(MODEL_FILE)).map_err(io)?;
        }
        for entry in std::fs::read_dir(&staging).map_err(io)? {
            let entry = entry.map_err(io)?;
            std::fs::rename(entry.path(), dir.join(entry.file_name())).map_err(io)?;
        }
        std::fs::remove_dir(&staging).map_err(io)
    }
}
