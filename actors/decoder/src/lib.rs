//! AI-BMI decoder: EEGNet served from ONNX by tract, the velocity Kalman filter (SPEC section 4) and its
//! closed-loop adaptation (SPEC section 5), with the two actor shells (decoder, CLDA trainer).
//!
//! Plain modules hold the algorithm ([`kalman`], [`riccati`], [`stats`], [`intention`], [`clda`],
//! [`offline`], [`eegnet`]); [`actor`] and [`trainer_actor`] are the shells that run them on the runtime.
#![deny(missing_docs)]

pub mod actor;
pub mod clda;
pub mod config;
pub mod decoder_dir;
pub mod eegnet;
pub mod error;
pub mod intention;
pub mod kalman;
pub mod kind;
pub mod npy;
pub mod offline;
pub mod params;
pub mod params_msg;
pub mod riccati;
pub mod state;
pub mod stats;
pub mod step;
pub mod trainer_actor;

pub use config::{CldaConfig, KfConfig};
pub use error::DecoderError;
pub use kalman::KalmanFilter;
pub use kind::{CldaKind, DecoderKind};
pub use params::KfParams;
