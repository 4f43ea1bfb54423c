//! What every copilot is: something that, tick by tick, scores the candidate goals from what it sees.

use crate::candidates::Vec2;

/// What a copilot sees each tick (SPEC 8): the cursor and the decoded velocity. It never sees the goal.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Observation {
    /// Cursor position (a.u.).
    pub cursor: Vec2,
    /// The decoder's 2-D velocity (a.u./s).
    pub decoded: Vec2,
}

/// Why a copilot could not act.
#[derive(Debug, thiserror::Error)]
pub enum CopilotError {
    /// The model file could not be read or does not meet the contract.
    #[error("copilot model: {0}")]
    Model(String),
    /// The model ran but gave unusable output.
    #[error("copilot output: {0}")]
    Output(String),
}

/// A copilot: one action in [-1, 1] per candidate goal, each tick.
pub trait Copilot: Send {
    /// A short name for tables and logs.
    fn name(&self) -> String;
    /// Number of actions (candidate goals) it produces.
    fn n_actions(&self) -> usize;
    /// Forgets everything: called at each trial start.
    fn reset(&mut self);
    /// The actions for this tick.
    fn act(&mut self, obs: Observation) -> Result<Vec<f64>, CopilotError>;
}
