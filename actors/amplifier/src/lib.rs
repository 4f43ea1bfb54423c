//! AI-BMI amplifier: three sources behind one [`Source`] trait, and the actor that streams them.
//!
//! - [`sim`]: the simulated participant of SPEC section 10 (the default; needs no hardware);
//! - [`edf`]: replay of EDF+/BDF+ recordings at their own rate;
//! - [`lsl`]: a live amplifier through Lab Streaming Layer (liblsl loaded at run time); [`lsl_meta`]:
//!   its metadata checked and turned into the stream's description.
//!
//! The sources know nothing of Zenoh or ractor; [`actor`] is the shell. Whatever the source, samples are
//! numbered from 0 at the first sample: that index is the session clock.
#![deny(missing_docs)]

pub mod actor;
pub mod config;
pub mod edf;
pub mod kind;
pub mod lsl;
pub mod lsl_meta;
pub mod sim;
pub mod sim_source;
pub mod source;
pub mod units;

pub use actor::{AmplifierNode, open_source};
pub use config::{AmplifierConfig, SourceConfig, Speed};
pub use kind::AmplifierKind;
pub use source::{ReadOutcome, Source, SourceError};
