//! The interface every task state machine implements, and the screen it shows.

use crate::geometry::Vec2;
use crate::trial::TrialRecord;
use aibmi_proto::TaskState;

/// One tick's input: its clock and the velocity that moves the cursor (none in open loop).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tick {
    /// Raw sample index one past the tick's last sample.
    pub end_sample: u64,
    /// Velocity to apply this tick (a.u./s).
    pub velocity: Option<Vec2>,
}

/// Adaptation flags common to every task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Adaptation {
    /// The CLDA trainer runs in this block.
    pub enabled: bool,
    /// Seconds into a trial before ticks may be used.
    pub after_s: f64,
}

impl Adaptation {
    /// The `adapt` flag of a tick ending `t_s` into its trial (never on the tick that ends the trial).
    pub fn adapt(&self, t_s: f64, trial_end: bool) -> bool {
        self.enabled && !trial_end && t_s > self.after_s + 1e-9
    }

    /// The flags of a closed-loop tick ending `t_s` into its trial: adapting past the first second, and
    /// a sync at each trial end of an adapting block.
    pub fn flags(&self, t_s: f64, trial_end: bool) -> Flags {
        Flags {
            adapt: self.adapt(t_s, trial_end),
            trial_end,
            sync: trial_end && self.enabled,
            done: false,
        }
    }
}

/// What is on the screen after a tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Screen {
    /// Cursor position (a.u.).
    pub cursor: Vec2,
    /// Target centre, if shown.
    pub target: Option<Vec2>,
    /// Its diameter or width (a.u.).
    pub diameter: f64,
    /// Prompted action (CNN output index).
    pub prompted: Option<u8>,
    /// Between trials.
    pub rest: bool,
}

/// Flags of one published state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Flags {
    /// The adaptation may use the tick.
    pub adapt: bool,
    /// The tick ended a trial.
    pub trial_end: bool,
    /// New decoder parameters follow (an adapting block's trial end).
    pub sync: bool,
    /// The block is over.
    pub done: bool,
}

impl Flags {
    /// The block is over: nothing else.
    pub const DONE: Flags = Flags {
        adapt: false,
        trial_end: false,
        sync: false,
        done: true,
    };
}

/// Builds the wire message for a screen.
pub fn task_state(
    task: u8,
    end_sample: u64,
    trial: u32,
    screen: Screen,
    flags: Flags,
) -> TaskState {
    TaskState {
        end_sample,
        task,
        trial,
        cursor: screen.cursor.into(),
        target: screen.target.map(aibmi_proto::Screen),
        target_diameter: screen.diameter,
        avoid: Vec::new(),
        prompted: screen.prompted,
        rest: screen.rest,
        adapt: flags.adapt,
        trial_end: flags.trial_end,
        sync: flags.sync,
        done: flags.done,
    }
}

/// A task's rules: a deterministic state machine stepped once a tick.
pub trait Task: Send {
    /// [`aibmi_proto::task_kind`] of this task.
    fn kind(&self) -> u8;
    /// Raw samples per task tick.
    fn tick_samples(&self) -> u64;
    /// The screen before the first tick, stamped `end_sample`.
    fn initial(&self, end_sample: u64) -> TaskState;
    /// Advances one tick and returns the screen after it.
    fn step(&mut self, tick: Tick) -> TaskState;
    /// The block is over.
    fn done(&self) -> bool;
    /// Trials finished so far.
    fn records(&self) -> &[TrialRecord];
}
