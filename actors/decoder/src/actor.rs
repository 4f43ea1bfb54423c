//! The decoder actor shell: each DSP window -> EEGNet (tract) -> Kalman filter -> decoded velocity.
//! New parameters from the CLDA trainer are applied at the next tick (a sync); a restarted decoder
//! resumes with the newest parameters it had synced.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use aibmi_proto::keys::DECODER_OUTPUT;
use aibmi_proto::{AnyMessage, DecoderOutput, EegWindow};
use aibmi_runtime::{
    BuildError, Checkpoint, Flow, LockStep, Node, NodeContext, NodeError, NodeFactory, Outbox,
    Received,
};
use serde::{Deserialize, Serialize};

use crate::decoder_dir::DecoderDir;
use crate::eegnet::EegNetRunner;
use crate::kalman::KalmanFilter;
use crate::params::KfParams;
use crate::params_msg::from_message;
use crate::step::DecoderStep;

/// Decoder actor settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DecoderConfig {
    /// The decoder directory to start from (`aibmi train eegnet --out`, or a state the trainer saved).
    pub decoder_dir: PathBuf,
    /// Closed-loop lock-step: decode a window only once the referee has answered the previous output
    /// (its tick's `task/state`) and, when that answer is a sync, once the new parameters arrived, so the
    /// loop replays bit for bit whatever the timing. Off when no referee answers (default false).
    pub lockstep: bool,
}

impl Default for DecoderConfig {
    fn default() -> Self {
        DecoderConfig {
            decoder_dir: PathBuf::from("decoder"),
            lockstep: false,
        }
    }
}

#[derive(Debug, Clone)]
struct DecoderCheckpoint {
    params: Arc<KfParams>,
    version: u64,
    cursor: [f64; 2],
}

/// The decoder node.
pub struct DecoderNode {
    name: String,
    dir: DecoderDir,
    step: DecoderStep,
    params: Arc<KfParams>,
    version: u64,
    pending: Option<(Arc<KfParams>, u64)>,
    cursor: [f64; 2],
    mismatch: Option<String>,
    /// Windows through EEGNet, waiting for the referee's answer to the last output (lock-step).
    gate: LockStep<Inferred>,
    /// Parameter version when the node opened, and sync answers seen since: the version the next window
    /// needs is their sum.
    base_version: u64,
    syncs_seen: u64,
    /// A share restarted on a host that came back decodes nothing before a screen told it the cursor.
    awaiting_screen: bool,
}

impl DecoderNode {
    /// Loads the decoder directory and compiles the model (batch 1).
    pub fn open(name: &str, config: &DecoderConfig) -> Result<DecoderNode, BuildError> {
        let dir = DecoderDir::load(&config.decoder_dir).map_err(|e| e.to_string())?;
        let m = &dir.manifest;
        let runner = EegNetRunner::load(&dir.model_path(), 1, m.channels.len(), m.samples)
            .map_err(|e| e.to_string())?;
        if runner.n_hidden() != m.hidden {
            return Err(BuildError(format!(
                "{}: model hidden state {} but manifest says {}",
                config.decoder_dir.display(),
                runner.n_hidden(),
                m.hidden
            )));
        }
        let kf = KalmanFilter::new(&dir.params, &m.kf).map_err(|e| e.to_string())?;
        Ok(DecoderNode {
            name: name.to_string(),
            params: Arc::new(dir.params.clone()),
            version: m.syncs,
            step: DecoderStep::new(runner, kf, m.channels.len(), m.samples),
            pending: None,
            cursor: [0.0, 0.0],
            mismatch: None,
            gate: LockStep::new(config.lockstep),
            base_version: m.syncs,
            syncs_seen: 0,
            awaiting_screen: false,
            dir,
        })
    }

    /// Factory for the runtime: a restart resumes with the newest synced parameters. A share a lab's
    /// coordinator restarted ([`NodeContext::resumed_share`]: its decoder directory the newest the CLDA
    /// trainer saved) waits for the referee's screen before its first window.
    pub fn factory(config: DecoderConfig) -> NodeFactory {
        Arc::new(move |ctx: &NodeContext, cp: Option<Checkpoint>| {
            let mut node = DecoderNode::open(&ctx.name, &config)?;
            node.awaiting_screen = ctx.resumed_share && config.lockstep;
            if let Some(cp) = cp.and_then(|c| c.downcast_ref::<DecoderCheckpoint>().cloned()) {
                node.step
                    .kf_mut()
                    .sync(&cp.params)
                    .map_err(|e| e.to_string())?;
                node.params = cp.params;
                node.version = cp.version;
                node.cursor = cp.cursor;
                node.base_version = cp.version;
                tracing::warn!(actor = %ctx.name, version = cp.version, "decoder restarted with its newest synced parameters");
            }
            Ok(Box::new(node) as Box<dyn Node>)
        })
    }

    /// Version of the parameters in use.
    pub fn version(&self) -> u64 {
        self.version
    }

    /// Decodes queued windows while the lock-step allows.
    fn drain(&mut self, out: &mut Outbox) -> Result<(), NodeError> {
        loop {
            // after a sync answer, the next window waits for the new parameters
            let newest = self.pending.as_ref().map_or(self.version, |(_, v)| *v);
            let ready = !self.awaiting_screen && newest >= self.base_version + self.syncs_seen;
            let Some(net) = self.gate.next(ready) else {
                return Ok(());
            };
            self.gate.sent(net.end_sample);
            self.step(net, out)?;
        }
    }

    /// EEGNet on one window (bad or non-finite channels zeroed and reported). Independent of the cursor
    /// and of the parameters, so in lock-step it runs as soon as the window arrives.
    fn infer(&mut self, w: &EegWindow) -> Result<Inferred, NodeError> {
        let started = Instant::now();
        if let Some(why) = &self.mismatch {
            return Err(NodeError::Rejected(why.clone()));
        }
        let m = &self.dir.manifest;
        if w.n_channels as usize != m.channels.len() || w.n_samples as usize != m.samples {
            return Err(NodeError::Rejected(format!(
                "window is {}x{}, the decoder takes {}x{}",
                w.n_channels,
                w.n_samples,
                m.channels.len(),
                m.samples
            )));
        }
        let net = self
            .step
            .infer(&w.samples, &w.bad_channels)
            .map_err(|e| NodeError::Fatal(e.to_string()))?;
        Ok(Inferred {
            end_sample: w.end_sample,
            logits: net.logits,
            hidden: net.hidden,
            bad: net.bad,
            compute: started.elapsed(),
        })
    }

    /// The Kalman filter step of SPEC 5's order (position from the task's cursor, then the update), after a
    /// pending sync; publishes the output.
    fn step(&mut self, net: Inferred, out: &mut Outbox) -> Result<(), NodeError> {
        let started = Instant::now();
        if let Some((params, version)) = self.pending.take() {
            self.step
                .kf_mut()
                .sync(&params)
                .map_err(|e| NodeError::Rejected(e.to_string()))?;
            self.params = params;
            self.version = version;
            tracing::debug!(actor = %self.name, version, "synced to new parameters");
        }
        let s = self
            .step
            .filter(&net.hidden, self.cursor)
            .map_err(|e| NodeError::Rejected(e.to_string()))?;
        let output = DecoderOutput {
            end_sample: net.end_sample,
            logits: net.logits,
            hidden: net.hidden,
            state: s,
            cursor: self.cursor.into(),
            velocity: self.step.velocity().into(),
            params_version: self.version,
            bad_channels: net.bad,
            latency_ns: (net.compute + started.elapsed()).as_nanos() as u64,
        };
        out.publish(&DECODER_OUTPUT, net.end_sample, &output);
        Ok(())
    }
}

/// EEGNet's outputs for one window, waiting for the Kalman filter step.
#[derive(Debug)]
struct Inferred {
    end_sample: u64,
    logits: Vec<f32>,
    hidden: Vec<f32>,
    bad: Vec<u16>,
    /// Time spent computing so far.
    compute: std::time::Duration,
}

impl Node for DecoderNode {
    fn on_message(&mut self, input: &Received<'_>, out: &mut Outbox) -> Result<Flow, NodeError> {
        match &input.message.body {
            AnyMessage::DspInfo(info) => {
                let m = &self.dir.manifest;
                self.mismatch = (info.channels != m.channels || info.window_samples as usize != m.samples)
                    .then(|| {
                        format!(
                            "the DSP sends {} channels x {} samples ({:?}...), the decoder {} was trained on {} x {} ({:?}...)",
                            info.channels.len(),
                            info.window_samples,
                            info.channels.iter().take(3).collect::<Vec<_>>(),
                            self.dir.path.display(),
                            m.channels.len(),
                            m.samples,
                            m.channels.iter().take(3).collect::<Vec<_>>()
                        )
                    });
                if let Some(why) = &self.mismatch {
                    tracing::error!(actor = %self.name, "{why}");
                }
                Ok(Flow::Wait)
            }
            AnyMessage::EegWindow(w) => {
                let net = self.infer(w)?;
                self.gate.push(net);
                self.drain(out)?;
                Ok(Flow::Wait)
            }
            AnyMessage::DecoderParams(p) => {
                if p.version <= self.version
                    || self.pending.as_ref().is_some_and(|(_, v)| *v >= p.version)
                {
                    return Ok(Flow::Wait); // already have these
                }
                let params = from_message(p).map_err(|e| NodeError::Rejected(e.to_string()))?;
                if params.n_obs() != self.step.kf().n_obs() {
                    return Err(NodeError::Rejected(format!(
                        "parameters for {} observations, the decoder has {}",
                        params.n_obs(),
                        self.step.kf().n_obs()
                    )));
                }
                self.pending = Some((Arc::new(params), p.version));
                self.drain(out)?;
                Ok(Flow::Wait)
            }
            AnyMessage::TaskState(t) => {
                self.cursor = *t.cursor;
                self.awaiting_screen = false;
                if self.gate.answered(t.end_sample) && t.sync {
                    self.syncs_seen += 1;
                }
                self.drain(out)?;
                Ok(Flow::Wait)
            }
            AnyMessage::EndOfStream(_) => Ok(Flow::Done),
            other => Err(NodeError::Rejected(format!("unexpected message {other:?}"))),
        }
    }

    fn checkpoint(&self) -> Option<Checkpoint> {
        Some(Arc::new(DecoderCheckpoint {
            params: self.params.clone(),
            version: self.version,
            cursor: self.cursor,
        }))
    }
}
