//! Decoder and adaptation messages (SPEC sections 4-5).

use crate::{InvalidMessage, Kind, Message, Screen};
use serde::{Deserialize, Serialize};

/// One closed-loop tick of the decoder: EEGNet's outputs and the Kalman filter's state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DecoderOutput {
    /// Raw sample index one past the window's last sample (the tick's clock).
    pub end_sample: u64,
    /// The CNN's class outputs (K).
    pub logits: Vec<f32>,
    /// The CNN's hidden state, the KF observation (H).
    pub hidden: Vec<f32>,
    /// The KF state after the update: [p_x, p_y, v+x, v-x, v+y, v-y, 1].
    pub state: [f64; 7],
    /// The cursor position the state was set to before the step.
    pub cursor: Screen,
    /// Decoded 2-D velocity.
    pub velocity: Screen,
    /// Version of the parameters decoded with (0 = as trained, +1 per sync).
    pub params_version: u64,
    /// Channels zeroed because they were flagged bad or held non-finite values.
    pub bad_channels: Vec<u16>,
    /// Compute time from the window to the velocity (ns): EEGNet and the KF step (a lock-stepped
    /// decoder's wait for the referee excluded).
    pub latency_ns: u64,
}

impl Message for DecoderOutput {
    const KIND: Kind = Kind::DecoderOutput;
    fn validate(&self) -> Result<(), InvalidMessage> {
        if self
            .state
            .iter()
            .chain(&self.velocity)
            .chain(&self.cursor)
            .any(|v| !v.is_finite())
        {
            return Err("non-finite decoder state".into());
        }
        Ok(())
    }
}

/// A new parameter set for the decoder (a CLDA sync): the saved set of `KfParams`, flattened row-major.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DecoderParams {
    /// 1 for the first sync after training, +1 per sync.
    pub version: u64,
    /// Observation count m.
    pub n_obs: u16,
    /// R (7x7).
    pub r: Vec<f64>,
    /// S (m x 7).
    pub s: Vec<f64>,
    /// T (m x m).
    pub t: Vec<f64>,
    /// N.
    pub n: f64,
    /// A (7x7).
    pub a: Vec<f64>,
    /// W (7x7).
    pub w: Vec<f64>,
    /// P (7x7).
    pub p: Vec<f64>,
    /// K (7 x m).
    pub k: Vec<f64>,
}

impl Message for DecoderParams {
    const KIND: Kind = Kind::DecoderParams;
    fn validate(&self) -> Result<(), InvalidMessage> {
        let m = self.n_obs as usize;
        let shapes = [
            ("R", self.r.len(), 49),
            ("S", self.s.len(), m * 7),
            ("T", self.t.len(), m * m),
            ("A", self.a.len(), 49),
            ("W", self.w.len(), 49),
            ("P", self.p.len(), 49),
            ("K", self.k.len(), 7 * m),
        ];
        for (name, got, want) in shapes {
            if got != want {
                return Err(InvalidMessage(format!(
                    "{name} has {got} values, expected {want} for m = {m}"
                )));
            }
        }
        let all = [
            &self.r, &self.s, &self.t, &self.a, &self.w, &self.p, &self.k,
        ];
        if all.iter().any(|v| v.iter().any(|x| !x.is_finite())) || !self.n.is_finite() {
            return Err("non-finite parameters".into());
        }
        Ok(())
    }
}
