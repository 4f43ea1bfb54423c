//! AI-BMI cursor copilot (SPEC section 8).
//!
//! A copilot sees the cursor and the decoded velocity each tick, never the goal, and puts a charge on
//! each candidate goal ([`candidates`]); the charges pull the cursor ([`charge`]) and the pull is blended
//! with the decoded velocity ([`blend`]). Two copilots implement [`copilot::Copilot`]: any recurrent
//! ONNX policy that meets the contract ([`policy`], served by tract) and Bayesian goal inference
//! ([`bayes`], no training). [`assist`] is one tick from observation to velocity, the same for the
//! actor, the training environment and the evaluation; [`actor`] is the shell between the decoder and
//! the referee.
#![deny(missing_docs)]

pub mod actor;
pub mod assist;
pub mod bayes;
pub mod blend;
pub mod candidates;
pub mod charge;
pub mod config;
pub mod copilot;
pub mod kind;
pub mod policy;

pub use assist::{Assist, Assisted, from_actions};
pub use blend::Blend;
pub use config::{CopilotChoice, CopilotConfig};
pub use copilot::{Copilot, CopilotError, Observation};
pub use kind::CopilotKind;
