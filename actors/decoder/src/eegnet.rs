//! EEGNet inference from an ONNX file with tract. The contract (written by `aibmi train eegnet`): input
//! `input` [N, 1, C, T] float32 (a channel-major window), outputs `logits` [N, K] and `hidden` [N, H]
//! (H = 16, the Kalman filter's observation).

use std::path::Path;
use std::sync::Arc;

use tract_onnx::prelude::*;

use crate::DecoderError;

fn model_err(e: impl std::fmt::Display) -> DecoderError {
    DecoderError::Model(e.to_string())
}

/// Logits and hidden state of one window.
#[derive(Debug, Clone, PartialEq)]
pub struct EegNetOutput {
    /// The K class outputs.
    pub logits: Vec<f32>,
    /// The H hidden values (the flattened features before the dense layer).
    pub hidden: Vec<f32>,
}

/// An EEGNet compiled by tract once; [`EegNetPlan::runner`] makes runners with their own state from it
/// without compiling again (many decoders of one model, as copilot training runs them).
#[derive(Clone)]
pub struct EegNetPlan {
    plan: Arc<TypedRunnableModel>,
    batch: usize,
    channels: usize,
    samples: usize,
    n_logits: usize,
    n_hidden: usize,
}

impl std::fmt::Debug for EegNetPlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EegNetPlan")
            .field("batch", &self.batch)
            .field("channels", &self.channels)
            .field("samples", &self.samples)
            .finish()
    }
}

impl EegNetPlan {
    /// Compiles the ONNX file in `bytes` for `batch` windows of `channels` x `samples`.
    pub fn from_bytes(
        bytes: &[u8],
        batch: usize,
        channels: usize,
        samples: usize,
    ) -> Result<EegNetPlan, DecoderError> {
        aibmi_proto::files::without_panic(|| Self::compile(bytes, batch, channels, samples))
            .unwrap_or_else(|panic| {
                Err(model_err(format!(
                    "a malformed model (tract failed on it: {panic})"
                )))
            })
    }

    fn compile(
        bytes: &[u8],
        batch: usize,
        channels: usize,
        samples: usize,
    ) -> Result<EegNetPlan, DecoderError> {
        let mut reader = bytes;
        let model = tract_onnx::onnx()
            .model_for_read(&mut reader)
            .map_err(model_err)?
            .with_input_fact(0, f32::fact([batch, 1, channels, samples]).into())
            .and_then(|m| m.into_optimized())
            .map_err(|e| {
                DecoderError::Model(format!(
                    "the model does not take windows of {channels} channels x {samples} samples \
                     (input [{batch}, 1, {channels}, {samples}]; was it trained on another montage \
                     or window?): {e}"
                ))
            })?;
        if model.outputs.len() != 2 {
            return Err(DecoderError::Model(format!(
                "expected 2 outputs (logits, hidden), the model has {}",
                model.outputs.len()
            )));
        }
        let width = |i: usize| -> Result<usize, DecoderError> {
            let fact = model.outlet_fact(model.outputs[i]).map_err(model_err)?;
            let shape = fact
                .shape
                .as_concrete()
                .ok_or_else(|| DecoderError::Model("output shape is not concrete".into()))?;
            match shape {
                [b, n] if *b == batch => Ok(*n),
                other => Err(DecoderError::Model(format!(
                    "output {i} has shape {other:?}, expected [{batch}, n]"
                ))),
            }
        };
        let (n_logits, n_hidden) = (width(0)?, width(1)?);
        let plan = model.into_runnable().map_err(model_err)?;
        Ok(EegNetPlan {
            plan,
            batch,
            channels,
            samples,
            n_logits,
            n_hidden,
        })
    }

    /// A runner with its own state.
    pub fn runner(&self) -> Result<EegNetRunner, DecoderError> {
        Ok(EegNetRunner {
            state: self.plan.spawn().map_err(model_err)?,
            batch: self.batch,
            channels: self.channels,
            samples: self.samples,
            n_logits: self.n_logits,
            n_hidden: self.n_hidden,
        })
    }
}

/// An EEGNet compiled by tract for a fixed batch size.
pub struct EegNetRunner {
    state: TypedSimpleState,
    batch: usize,
    channels: usize,
    samples: usize,
    n_logits: usize,
    n_hidden: usize,
}

impl std::fmt::Debug for EegNetRunner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EegNetRunner")
            .field("batch", &self.batch)
            .field("channels", &self.channels)
            .field("samples", &self.samples)
            .field("n_logits", &self.n_logits)
            .field("n_hidden", &self.n_hidden)
            .finish()
    }
}

impl EegNetRunner {
    /// Loads `path` for windows of `channels` x `samples`, `batch` windows per run.
    pub fn load(
        path: &Path,
        batch: usize,
        channels: usize,
        samples: usize,
    ) -> Result<EegNetRunner, DecoderError> {
        let bytes = std::fs::read(path)
            .map_err(|e| DecoderError::Io(format!("{}: {e}", path.display())))?;
        Self::from_bytes(&bytes, batch, channels, samples).map_err(|e| match e {
            DecoderError::Model(m) => DecoderError::Model(format!("{}: {m}", path.display())),
            other => other,
        })
    }

    /// Like [`EegNetRunner::load`] from the bytes of an ONNX file.
    pub fn from_bytes(
        bytes: &[u8],
        batch: usize,
        channels: usize,
        samples: usize,
    ) -> Result<EegNetRunner, DecoderError> {
        EegNetPlan::from_bytes(bytes, batch, channels, samples)?.runner()
    }

    /// Batch size the model was compiled for.
    pub fn batch(&self) -> usize {
        self.batch
    }

    /// Number of class outputs K.
    pub fn n_logits(&self) -> usize {
        self.n_logits
    }

    /// Number of hidden values H.
    pub fn n_hidden(&self) -> usize {
        self.n_hidden
    }

    /// Runs `batch` windows, channel-major, concatenated (`batch * C * T` values).
    pub fn run(&mut self, windows: &[f32]) -> Result<Vec<EegNetOutput>, DecoderError> {
        let expected = self.batch * self.channels * self.samples;
        if windows.len() != expected {
            return Err(DecoderError::Shape(format!(
                "{} values, expected {} windows of {} x {}",
                windows.len(),
                self.batch,
                self.channels,
                self.samples
            )));
        }
        let input = Tensor::from_shape(&[self.batch, 1, self.channels, self.samples], windows)
            .map_err(model_err)?;
        let out = self.state.run(tvec!(input.into())).map_err(model_err)?;
        let logits = out[0].to_plain_array_view::<f32>().map_err(model_err)?;
        let hidden = out[1].to_plain_array_view::<f32>().map_err(model_err)?;
        let (logits, hidden): (Vec<f32>, Vec<f32>) = (
            logits.iter().copied().collect(),
            hidden.iter().copied().collect(),
        );
        Ok((0..self.batch)
            .map(|b| EegNetOutput {
                logits: logits[b * self.n_logits..(b + 1) * self.n_logits].to_vec(),
                hidden: hidden[b * self.n_hidden..(b + 1) * self.n_hidden].to_vec(),
            })
            .collect())
    }

    /// Runs any number of windows, in batches (the last one padded with zeros).
    pub fn run_all(&mut self, windows: &[f32]) -> Result<Vec<EegNetOutput>, DecoderError> {
        let per = self.channels * self.samples;
        if !windows.len().is_multiple_of(per) {
            return Err(DecoderError::Shape(format!(
                "{} values is not a whole number of windows",
                windows.len()
            )));
        }
        let n = windows.len() / per;
        let mut out = Vec::with_capacity(n);
        let mut buf = vec![0f32; self.batch * per];
        for start in (0..n).step_by(self.batch) {
            let take = (n - start).min(self.batch);
            buf[..take * per].copy_from_slice(&windows[start * per..(start + take) * per]);
            buf[take * per..].fill(0.0);
            let mut got = self.run(&buf)?;
            got.truncate(take);
            out.extend(got);
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixture() -> std::path::PathBuf {
        let dir = std::env::var_os("CARGO_MANIFEST_DIR").map_or_else(
            || env!("CARGO_MANIFEST_DIR").into(),
            std::path::PathBuf::from,
        );
        dir.join("../../tests/fixtures/decoder/model.onnx")
    }

    #[test]
    fn a_model_for_another_window_is_refused_naming_the_file_and_the_shape() {
        let runner = EegNetRunner::load(&fixture(), 1, 58, 100).unwrap();
        assert_eq!(runner.n_logits(), 4);
        let e = EegNetRunner::load(&fixture(), 1, 64, 100)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("model.onnx")
                && e.contains("does not take windows of 64 channels x 100 samples"),
            "{e}"
        );
        let dir = tempfile::tempdir().unwrap();
        let png = dir.path().join("model.onnx");
        std::fs::write(&png, b"\x89PNG\r\n\x1a\n not a model").unwrap();
        let e = EegNetRunner::load(&png, 1, 58, 100)
            .unwrap_err()
            .to_string();
        assert!(e.contains("model.onnx"), "{e}");
    }
}
