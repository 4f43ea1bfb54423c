//! AI-BMI DSP: SPEC section 2 as a streaming, causal chain, and the thin actor around it.
//!
//! The algorithm ([`Chain`] and its parts) knows nothing of Zenoh or ractor: it takes raw frames and gives
//! windows, artefact flags and gap marks. [`actor`] is the shell that feeds it from the runtime. The same
//! chain runs offline (`aibmi dsp`) and online, so an offline result is what the decoder saw.
//!
//! The design choice that matters: data are frame-major (`[time][channel]`) and every stage loops over
//! channels innermost, so the hot loops vectorise across independent channels.
#![deny(missing_docs)]

pub mod actor;
pub mod chain;
pub mod config;
pub mod design;
mod dispatch;
pub mod error;
pub mod kind;
pub mod laplacian;
pub mod montage;
pub mod normalize;
pub mod resample;
pub mod sos_bank;
pub mod window_ring;

pub use chain::{Chain, ChainOutput, Until};
pub use config::{DspConfig, LaplacianRing, NotchConfig, ResampleMethod};
pub use error::DspError;
pub use kind::DspKind;

#[cfg(test)]
mod chain_tests;
