//! EEGNet (SPEC section 3): the burn model, its exact fast forward, ONNX export and training.

pub mod config;
pub mod model;
pub mod moments;
pub mod onnx;

pub use config::EegNetConfig;
pub use model::{EegNet, Mode, Running};
pub use onnx::EegNetWeights;
pub mod folds;
pub mod train;
