//! What the task referee shows and expects each tick: the screen, and the flags the CLDA trainer and
//! the lock-stepped decoder act on.

use crate::{InvalidMessage, Kind, Message, Screen};
use serde::{Deserialize, Serialize};

/// Which task a [`TaskState`] belongs to.
pub mod task_kind {
    /// Open-loop text prompts (no cursor).
    pub const OPEN_LOOP: u8 = 0;
    /// Decorrelated closed loop (rotated, projected cursor; targets not selectable).
    pub const DECORRELATED: u8 = 1;
    /// Center-out 8.
    pub const CENTER_OUT: u8 = 2;
    /// Robot arm, paired pick-and-place (the cursor is the end effector on the operator's view).
    pub const ROBOT_PAIRED: u8 = 3;
    /// Robot arm, sequence pick-and-place.
    pub const ROBOT_SEQUENCE: u8 = 4;
}

/// At most this many places to avoid in a [`TaskState`] (a table holds 8 objects).
const MAX_AVOID: usize = 64;

/// What the task referee shows and expects on one tick (published after the tick's move): what is on
/// the screen (which the simulated participant watches, with its reaction delay, and a person's display
/// draws) and the flags the CLDA trainer and the lock-stepped decoder act on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskState {
    /// Raw sample index of the tick (matches the decoder output it answers).
    pub end_sample: u64,
    /// The task ([`task_kind`]).
    pub task: u8,
    /// Trial number in the block.
    pub trial: u32,
    /// Cursor after this tick's move: the position the decoder uses next tick.
    pub cursor: Screen,
    /// The current target's centre, if one is shown.
    pub target: Option<Screen>,
    /// The target's diameter (a.u.; 0 when none is shown).
    pub target_diameter: f64,
    /// Other places on the screen where an assistant acts when the cursor comes within
    /// `target_diameter / 2` of them (a.u.): with the robot's vision copilot, the cubes or crosses it
    /// would pick or place at that are not the goal. A participant who knows the rule steers around
    /// them. Empty in the cursor tasks and without a copilot.
    pub avoid: Vec<Screen>,
    /// The prompted action (CNN output index) of an open-loop or decorrelated trial.
    pub prompted: Option<u8>,
    /// Between trials (the open-loop red box): nothing to do.
    pub rest: bool,
    /// The adaptation may use this tick (adaptation block, past the trial's first second).
    pub adapt: bool,
    /// This tick ends a trial.
    pub trial_end: bool,
    /// The CLDA trainer sends new parameters for this tick; a lock-stepped decoder waits for them.
    pub sync: bool,
    /// The block is over: sources end their streams.
    pub done: bool,
}

impl Message for TaskState {
    const KIND: Kind = Kind::TaskState;
    fn validate(&self) -> Result<(), InvalidMessage> {
        let all = self.cursor.iter().chain(self.target.iter().flatten());
        if all.clone().any(|v| !v.is_finite()) {
            return Err("non-finite cursor or target".into());
        }
        if self.avoid.len() > MAX_AVOID {
            return Err(InvalidMessage(format!(
                "{} places to avoid (at most {MAX_AVOID})",
                self.avoid.len()
            )));
        }
        if self.avoid.iter().flatten().any(|v| !v.is_finite()) {
            return Err("non-finite place to avoid".into());
        }
        if self.prompted.is_some_and(|p| p > 3) {
            return Err(InvalidMessage(format!(
                "prompted action {:?} out of range",
                self.prompted
            )));
        }
        if self.task > task_kind::ROBOT_SEQUENCE {
            return Err(InvalidMessage(format!("unknown task kind {}", self.task)));
        }
        if !(self.target_diameter.is_finite() && self.target_diameter >= 0.0) {
            return Err(InvalidMessage(format!(
                "target diameter {} out of range",
                self.target_diameter
            )));
        }
        Ok(())
    }
}
