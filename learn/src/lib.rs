//! AI-BMI training: EEGNet in burn (CPU backend "flex" with autodiff) exported to ONNX for the decoder,
//! labelled datasets from recordings, EDF files or the simulated participant, and the CSP + shrinkage LDA
//! baseline.
#![deny(missing_docs)]

pub mod baseline;
pub mod copilot;
pub mod dataset;
pub mod decodability;
pub mod eegnet;
pub mod error;
pub mod evaluate;
pub mod metrics;
pub mod onnx_writer;
pub mod train_decoder;

pub use error::{LearnError, Within};
