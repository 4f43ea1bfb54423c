//! One decoder tick (SPEC 3-5): a window through EEGNet, then the Kalman filter with the position set to
//! the task's cursor. The decoder actor and the in-process participant of copilot training both decode
//! with it, so the two cannot drift apart.

use crate::DecoderError;
use crate::eegnet::EegNetRunner;
use crate::kalman::KalmanFilter;
use nalgebra::DVector;

/// EEGNet's outputs for one window.
#[derive(Debug, Clone)]
pub struct NetOut {
    /// Class logits.
    pub logits: Vec<f32>,
    /// The hidden state: the Kalman filter's observation.
    pub hidden: Vec<f32>,
    /// Channels zeroed before inference (listed bad, or holding a non-finite value), ascending.
    pub bad: Vec<u16>,
}

/// EEGNet and the Kalman filter of one decoder.
pub struct DecoderStep {
    runner: EegNetRunner,
    kf: KalmanFilter,
    samples: usize,
    input: Vec<f32>,
}

impl DecoderStep {
    /// A step over windows of `channels` x `samples` (batch 1).
    pub fn new(runner: EegNetRunner, kf: KalmanFilter, channels: usize, samples: usize) -> Self {
        DecoderStep {
            runner,
            kf,
            samples,
            input: vec![0.0; channels * samples],
        }
    }

    /// EEGNet on a channel-major window; channels in `bad_channels`, and any with a non-finite value, are
    /// zeroed first and reported. Independent of the cursor and of the Kalman parameters.
    pub fn infer(&mut self, samples: &[f32], bad_channels: &[u16]) -> Result<NetOut, DecoderError> {
        if samples.len() != self.input.len() {
            return Err(DecoderError::Shape(format!(
                "window of {} values, the decoder takes {}",
                samples.len(),
                self.input.len()
            )));
        }
        let t = self.samples;
        self.input.copy_from_slice(samples);
        let mut bad = bad_channels.to_vec();
        for (c, row) in self.input.chunks_exact(t).enumerate() {
            if !bad.contains(&(c as u16)) && row.iter().any(|v| !v.is_finite()) {
                bad.push(c as u16);
            }
        }
        bad.sort_unstable();
        for &c in &bad {
            if let Some(row) = self.input.chunks_exact_mut(t).nth(c as usize) {
                row.fill(0.0);
            }
        }
        let net = self.runner.run(&self.input)?.swap_remove(0);
        Ok(NetOut {
            logits: net.logits,
            hidden: net.hidden,
            bad,
        })
    }

    /// The Kalman filter step of SPEC 5's order: the position set to `cursor`, then the update with the
    /// hidden state as observation; the new state.
    pub fn filter(&mut self, hidden: &[f32], cursor: [f64; 2]) -> Result<[f64; 7], DecoderError> {
        let y = DVector::from_iterator(hidden.len(), hidden.iter().map(|v| f64::from(*v)));
        self.kf.set_position(cursor);
        let state = self.kf.step(&y)?;
        let mut s = [0.0; 7];
        s.copy_from_slice(state.as_slice());
        Ok(s)
    }

    /// The decoded 2-D velocity of the last step (a.u./s).
    pub fn velocity(&self) -> [f64; 2] {
        self.kf.velocity()
    }

    /// The Kalman filter (to sync new parameters).
    pub fn kf_mut(&mut self) -> &mut KalmanFilter {
        &mut self.kf
    }

    /// The Kalman filter.
    pub fn kf(&self) -> &KalmanFilter {
        &self.kf
    }
}
