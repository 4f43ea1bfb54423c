//! The cursor copilot's training side (SPEC 8): the surrogate user and the environment it is trained
//! and evaluated in.

pub mod env;
pub mod surrogate;
