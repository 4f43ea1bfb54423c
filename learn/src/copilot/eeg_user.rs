//! The simulated EEG participant as a copilot's training user: the whole decoding pipeline of a session
//! block, in process and in lock-step with the environment's task, instead of SPEC 8's surrogate.
//!
//! Each tick the participant ([`SimSource`], watching the screen through its reaction delay) generates
//! the tick's raw EEG, the DSP chain ([`Chain`], the session's settings) makes the tick's window, EEGNet
//! (tract) gives its hidden state and the Kalman filter the decoded velocity, the cursor set from the
//! screen first: what the copilot actor receives from the decoder in a session block. The decoder is
//! fixed (no CLDA), as in `aibmi eval copilot --user sim-eeg`.
//!
//! A decoder fits one participant: the profile and seed that made it ([`EegParticipant`]); each
//! environment is a fresh block of that participant (its own noise and user stream).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use aibmi_amplifier::sim::Profile;
use aibmi_amplifier::sim_source::SimSource;
use aibmi_amplifier::{ReadOutcome, Source};
use aibmi_decoder::KalmanFilter;
use aibmi_decoder::decoder_dir::DecoderDir;
use aibmi_decoder::eegnet::EegNetPlan;
use aibmi_decoder::step::DecoderStep;
use aibmi_dsp::{Chain, DspConfig};
use aibmi_proto::TaskState;
use serde::{Deserialize, Serialize};

use crate::error::{LearnError, Within};

/// The raw rate of the simulated amplifier (Hz).
const RAW_HZ: f64 = aibmi_amplifier::sim::SIM_RATE_HZ;
/// The session's line frequency (Hz).
const LINE_HZ: f64 = 60.0;

/// A simulated participant and the decoder trained for it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EegParticipant {
    /// Profile name or file (as `--profile` takes it).
    pub profile: String,
    /// The participant's seed: the one its decoder was trained with (`aibmi session --seed`).
    pub seed: u64,
    /// Its decoder directory (e.g. `OUT/decoders/d1-b03-center_out-day1` of `aibmi eval copilot --user
    /// sim-eeg --out OUT`).
    pub decoder: PathBuf,
    /// Its turns among the participants' training environments: one with share 2 runs twice as many
    /// as one with share 1 (default 1).
    #[serde(default = "one_share")]
    pub share: u32,
}

fn one_share() -> u32 {
    1
}

/// A participant loaded once and shared by every environment of it.
#[derive(Debug)]
pub struct LoadedParticipant {
    /// What it is.
    pub spec: EegParticipant,
    profile: Profile,
    decoder: DecoderDir,
    /// EEGNet compiled once for every environment.
    model: EegNetPlan,
    dsp: DspConfig,
}

impl LoadedParticipant {
    /// Reads the decoder of `spec` and resolves its profile.
    pub fn load(spec: &EegParticipant) -> Result<Arc<LoadedParticipant>, LearnError> {
        let profile = Profile::resolve(&spec.profile)?;
        let decoder =
            DecoderDir::load(&spec.decoder).within(|| format!("participant {}", spec.profile))?;
        let model_path = decoder.model_path();
        let bytes =
            std::fs::read(&model_path).map_err(|e| aibmi_proto::FileError::new(&model_path, &e))?;
        let m = &decoder.manifest;
        let model = EegNetPlan::from_bytes(&bytes, 1, m.channels.len(), m.samples)
            .within(|| model_path.display().to_string())?;
        // the decoder's own DSP settings (what its windows were made with)
        let dsp: DspConfig = decoder.manifest.dsp.clone().try_into().map_err(|e| {
            LearnError::Config(format!("{}: its DSP settings: {e}", decoder.path.display()))
        })?;
        Ok(Arc::new(LoadedParticipant {
            spec: spec.clone(),
            profile,
            decoder,
            model,
            dsp,
        }))
    }

    /// The decoder's directory.
    pub fn decoder_path(&self) -> &Path {
        &self.decoder.path
    }
}

/// Why the pipeline could not give a tick's velocity.
#[derive(Debug, thiserror::Error)]
pub enum EegUserError {
    /// A piece of the pipeline failed.
    #[error("{0}")]
    Pipeline(String),
    /// The participant waited for a screen the environment had not shown (a reaction delay shorter than
    /// a tick cannot run in lock-step).
    #[error("the participant at sample {0} waits for a screen not shown yet")]
    Waiting(u64),
    /// The participant's stream ended.
    #[error("the participant's stream ended at sample {0}")]
    Ended(u64),
}

/// One block of a participant: amplifier, DSP and decoder in lock-step.
pub struct EegUser {
    source: SimSource,
    chain: Chain,
    step: DecoderStep,
    n_raw: usize,
    /// Raw samples per window stride (one tick).
    stride: u64,
    raw: Vec<f32>,
    /// Raw samples generated so far (the next one's index).
    generated: u64,
}

impl std::fmt::Debug for EegUser {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EegUser")
            .field("generated", &self.generated)
            .finish()
    }
}

impl EegUser {
    /// Block `block` of `p` (its noise and choices), streaming for at most `duration_s`.
    pub fn new(
        p: &LoadedParticipant,
        block: u32,
        duration_s: f64,
    ) -> Result<EegUser, EegUserError> {
        let err = |e: String| EegUserError::Pipeline(e);
        let source =
            SimSource::following_task(p.profile.clone(), p.spec.seed, 0, LINE_HZ, duration_s)
                .with_block(block);
        let info = source.info().clone();
        if info.rate_hz != RAW_HZ {
            return Err(err(format!(
                "the participant streams at {} Hz",
                info.rate_hz
            )));
        }
        let chain = Chain::new(&p.dsp, &info.channels, info.rate_hz, true)
            .map_err(|e| err(e.to_string()))?;
        let m = &p.decoder.manifest;
        if chain.labels().len() != m.channels.len() {
            return Err(err(format!(
                "the DSP gives {} channels, the decoder takes {}",
                chain.labels().len(),
                m.channels.len()
            )));
        }
        let runner = p.model.runner().map_err(|e| err(e.to_string()))?;
        let kf = KalmanFilter::new(&p.decoder.params, &m.kf).map_err(|e| err(e.to_string()))?;
        let stride = (p.dsp.stride_ms * info.rate_hz / 1000.0).round() as u64;
        Ok(EegUser {
            n_raw: info.channels.len(),
            stride,
            source,
            chain,
            step: DecoderStep::new(runner, kf, m.channels.len(), m.samples),
            raw: Vec::new(),
            generated: 0,
        })
    }

    /// Raw samples per tick (the DSP's window stride).
    pub fn tick_samples(&self) -> u64 {
        self.stride
    }

    /// The participant sees `state` (every screen, in order, as the referee publishes them).
    pub fn observe(&mut self, state: &TaskState) {
        self.source.observe(state);
    }

    /// Generates the raw EEG up to the next window and decodes it with the cursor at `cursor` (the
    /// screen's): the window's end sample and the decoded velocity (a.u./s). The first call gives the
    /// stream's first window (one window length in); each later one the window a tick later.
    pub fn decode(&mut self, cursor: [f64; 2]) -> Result<(u64, [f64; 2]), EegUserError> {
        let window = loop {
            let to_boundary = self.stride - self.generated % self.stride;
            self.raw.clear();
            let n = match self.source.read(to_boundary as usize, &mut self.raw) {
                Ok(ReadOutcome::Frames(n)) => n,
                Ok(ReadOutcome::Pending) => return Err(EegUserError::Waiting(self.generated)),
                Ok(ReadOutcome::End) => return Err(EegUserError::Ended(self.generated)),
                Err(e) => return Err(EegUserError::Pipeline(e.to_string())),
            };
            debug_assert_eq!(self.raw.len(), n * self.n_raw);
            let out = self
                .chain
                .push(self.generated, &self.raw)
                .map_err(|e| EegUserError::Pipeline(e.to_string()))?;
            self.generated += n as u64;
            if let Some(w) = out.windows.into_iter().last() {
                break w;
            }
        };
        let err = |e: aibmi_decoder::DecoderError| EegUserError::Pipeline(e.to_string());
        let net = self
            .step
            .infer(&window.samples, &window.bad_channels)
            .map_err(err)?;
        self.step.filter(&net.hidden, cursor).map_err(err)?;
        Ok((window.end_sample, self.step.velocity()))
    }
}
