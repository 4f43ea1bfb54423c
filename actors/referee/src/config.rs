//! The referee's configuration: one task per block, every default SPEC section 6's.

use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Centimetres per workspace unit on the study's monitor (SPEC: 1 a.u. = 11.675 cm).
pub const CM_PER_AU: f64 = 11.675;

/// The open-loop text task (SPEC 6): prompts randomised in groups of four.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OpenLoopConfig {
    /// Trials in the block (55 x 22 s is about 20 minutes).
    pub trials: usize,
    /// Length of a trial of repeated action (s).
    pub trial_s: f64,
    /// Rest between trials, the red box (s).
    pub rest_s: f64,
    /// Screen ticks per second.
    pub tick_hz: f64,
}

impl Default for OpenLoopConfig {
    fn default() -> Self {
        OpenLoopConfig {
            trials: 55,
            trial_s: 20.0,
            rest_s: 2.0,
            tick_hz: 100.0,
        }
    }
}

/// The decorrelated closed-loop task (SPEC 6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DecorrelatedConfig {
    /// Trials in the block (a multiple of 8 puts every location equally often).
    pub trials: usize,
    /// Distance of the prompt box from the centre (a.u.).
    pub radius: f64,
    /// Width of the prompt box (a.u.).
    pub width: f64,
    /// How long each target is shown (s).
    pub shown_s: f64,
    /// The cursor moves only in the last this many seconds of a trial.
    pub moving_s: f64,
}

impl Default for DecorrelatedConfig {
    fn default() -> Self {
        DecorrelatedConfig {
            trials: 64,
            radius: 0.8,
            width: 0.4,
            shown_s: 7.0,
            moving_s: 5.0,
        }
    }
}

/// The center-out 8 task (SPEC 6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CenterOutConfig {
    /// Radial trials in the block (each followed by a centre trial); a multiple of 8 gives whole sets.
    pub radial_trials: usize,
    /// Distance of the radial targets from the centre (a.u.).
    pub radius: f64,
    /// Target diameter (a.u.); the session shrinks it between blocks ([`crate::difficulty`]).
    pub diameter: f64,
    /// Contiguous time inside the target that acquires it (s).
    pub hold_s: f64,
    /// A trial not acquired after this long fails (s).
    pub timeout_s: f64,
    /// The cursor is bounded to [-bound, bound]^2 (a.u.).
    pub bound: f64,
}

impl Default for CenterOutConfig {
    fn default() -> Self {
        CenterOutConfig {
            radial_trials: 32,
            radius: 0.7,
            diameter: 0.6,
            hold_s: 0.5,
            timeout_s: 24.0,
            bound: 1.0,
        }
    }
}

/// Which task a block runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TaskConfig {
    /// Open-loop text prompts.
    OpenLoop(OpenLoopConfig),
    /// Decorrelated closed loop.
    Decorrelated(DecorrelatedConfig),
    /// Center-out 8.
    CenterOut(CenterOutConfig),
    /// Robot arm, paired pick-and-place.
    RobotPaired(crate::robot::RobotTaskConfig),
    /// Robot arm, sequence pick-and-place.
    RobotSequence(crate::robot::RobotTaskConfig),
}

impl Default for TaskConfig {
    fn default() -> Self {
        TaskConfig::CenterOut(CenterOutConfig::default())
    }
}

impl TaskConfig {
    /// The task's name as metrics and file names use it.
    pub fn name(&self) -> &'static str {
        match self {
            TaskConfig::OpenLoop(_) => "open_loop",
            TaskConfig::Decorrelated(_) => "decorrelated",
            TaskConfig::CenterOut(_) => "center_out",
            TaskConfig::RobotPaired(_) => "robot_paired",
            TaskConfig::RobotSequence(_) => "robot_sequence",
        }
    }

    /// A robot arm task.
    pub fn is_robot(&self) -> bool {
        matches!(
            self,
            TaskConfig::RobotPaired(_) | TaskConfig::RobotSequence(_)
        )
    }
}

/// The referee actor's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RefereeConfig {
    /// The block's task.
    pub task: TaskConfig,
    /// Seed of the target and prompt orders.
    pub seed: u64,
    /// The CLDA trainer adapts during this block: ticks past `adapt_after_s` into a trial are marked
    /// `adapt`, and trial ends are syncs (the decoder waits for the new parameters).
    pub adapt: bool,
    /// Seconds into each trial before the adaptation may use a tick (SPEC 5: 1 s).
    pub adapt_after_s: f64,
    /// Closed-loop tick (s), when restated: the referee ticks on the session clock, and a value that
    /// differs from it is refused. One decoder output is one tick.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tick_s: Option<f64>,
    /// Raw samples per second, when restated (as `tick_s`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub raw_rate_hz: Option<f64>,
    /// Raw samples before the decoder's first window (its length): the first screen is stamped one tick
    /// before it, so a participant watching with a delay sees it until the first decoded tick.
    pub warmup_samples: u64,
    /// Where the block's trial records are appended (JSON lines) as trials end.
    pub trials_path: Option<PathBuf>,
    /// Actors that must be alive before the first screen goes out: whoever watches it (the amplifier of
    /// a simulated participant), so the first screen is not lost.
    pub wait_for: Vec<String>,
    /// Whose velocity moves the cursor in closed loop.
    pub velocity_from: VelocityFrom,
}

/// Whose velocity moves the cursor in closed loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum VelocityFrom {
    /// The decoder's (`decoder/output`): no copilot.
    #[default]
    Decoder,
    /// The copilot's blend (`copilot/output`).
    Copilot,
}

impl Default for RefereeConfig {
    fn default() -> Self {
        RefereeConfig {
            task: TaskConfig::default(),
            seed: 1,
            adapt: false,
            adapt_after_s: 1.0,
            tick_s: None,
            raw_rate_hz: None,
            warmup_samples: 1000,
            trials_path: None,
            wait_for: Vec::new(),
            velocity_from: VelocityFrom::Decoder,
        }
    }
}
