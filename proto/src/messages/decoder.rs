//! Decoder, adaptation and task-state messages (SPEC sections 4-6).

use crate::{Kind, Message};
use serde::{Deserialize, Serialize};

/// One closed-loop tick of the decoder: EEGNet's outputs and the Kalman filter's state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DecoderOutput {
    /// Raw sample index one past the window's last sample (the tick's clock).
    pub end_sample: u64,
    /// The CNN's class outputs (K).
    pub logits: Vec<f32>,
    /// The CNN's hidden state, the KF observation (H).
    pub hidden: Vec<f32>,
    /// The KF state after the update: [p_x, p_y, v+x, v-x, v+y, v-y, 1].
    pub state: [f64; 7],
    /// The cursor position the state was set to before the step (a.u.).
    pub cursor: [f64; 2],
    /// Decoded 2-D velocity (a.u./s).
    pub velocity: [f64; 2],
    /// Version of the parameters decoded with (0 = as trained, +1 per sync).
    pub params_version: u64,
    /// Channels zeroed because they were flagged bad or held non-finite values.
    pub bad_channels: Vec<u16>,
    /// Compute time from the window to the velocity (ns): EEGNet and the KF step (a lock-stepped
    /// decoder's wait for the referee excluded).
    pub latency_ns: u64,
}

impl Message for DecoderOutput {
    const KIND: Kind = Kind::DecoderOutput;
    fn validate(&self) -> Result<(), String> {
        if self
            .state
            .iter()
            .chain(&self.velocity)
            .chain(&self.cursor)
            .any(|v| !v.is_finite())
        {
            return Err("non-finite decoder state".into());
        }
        Ok(())
    }
}

/// A new parameter set for the decoder (a CLDA sync): the saved set of `KfParams`, flattened row-major.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DecoderParams {
    /// 1 for the first sync after training, +1 per sync.
    pub version: u64,
    /// Observation count m.
    pub n_obs: u16,
    /// R (7x7).
    pub r: Vec<f64>,
    /// S (m x 7).
    pub s: Vec<f64>,
    /// T (m x m).
    pub t: Vec<f64>,
    /// N.
    pub n: f64,
    /// A (7x7).
    pub a: Vec<f64>,
    /// W (7x7).
    pub w: Vec<f64>,
    /// P (7x7).
    pub p: Vec<f64>,
    /// K (7 x m).
    pub k: Vec<f64>,
}

impl Message for DecoderParams {
    const KIND: Kind = Kind::DecoderParams;
    fn validate(&self) -> Result<(), String> {
        let m = self.n_obs as usize;
        let shapes = [
            ("R", self.r.len(), 49),
            ("S", self.s.len(), m * 7),
            ("T", self.t.len(), m * m),
            ("A", self.a.len(), 49),
            ("W", self.w.len(), 49),
            ("P", self.p.len(), 49),
            ("K", self.k.len(), 7 * m),
        ];
        for (name, got, want) in shapes {
            if got != want {
                return Err(format!(
                    "{name} has {got} values, expected {want} for m = {m}"
                ));
            }
        }
        let all = [
            &self.r, &self.s, &self.t, &self.a, &self.w, &self.p, &self.k,
        ];
        if all.iter().any(|v| v.iter().any(|x| !x.is_finite())) || !self.n.is_finite() {
            return Err("non-finite parameters".into());
        }
        Ok(())
    }
}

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
    /// Cursor after this tick's move (a.u.): the position the decoder uses next tick.
    pub cursor: [f64; 2],
    /// The current target's centre, if one is shown.
    pub target: Option<[f64; 2]>,
    /// The target's diameter (a.u.; 0 when none is shown).
    pub target_diameter: f64,
    /// Other places on the screen where an assistant acts when the cursor comes within
    /// `target_diameter / 2` of them (a.u.): with the robot's vision copilot, the cubes or crosses it
    /// would pick or place at that are not the goal. A participant who knows the rule steers around
    /// them. Empty in the cursor tasks and without a copilot.
    pub avoid: Vec<[f64; 2]>,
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
    fn validate(&self) -> Result<(), String> {
        let all = self.cursor.iter().chain(self.target.iter().flatten());
        if all.clone().any(|v| !v.is_finite()) {
            return Err("non-finite cursor or target".into());
        }
        if self.avoid.len() > MAX_AVOID {
            return Err(format!(
                "{} places to avoid (at most {MAX_AVOID})",
                self.avoid.len()
            ));
        }
        if self.avoid.iter().flatten().any(|v| !v.is_finite()) {
            return Err("non-finite place to avoid".into());
        }
        if self.prompted.is_some_and(|p| p > 3) {
            return Err(format!("prompted action {:?} out of range", self.prompted));
        }
        if self.task > task_kind::ROBOT_SEQUENCE {
            return Err(format!("unknown task kind {}", self.task));
        }
        if !(self.target_diameter.is_finite() && self.target_diameter >= 0.0) {
            return Err(format!(
                "target diameter {} out of range",
                self.target_diameter
            ));
        }
        Ok(())
    }
}
