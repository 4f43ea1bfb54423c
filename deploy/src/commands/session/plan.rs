//! What a simulated study day holds (`aibmi session --plan FILE`, TOML); every default SPEC's.

use aibmi_decoder::CldaConfig;
use aibmi_referee::config::{CenterOutConfig, DecorrelatedConfig, OpenLoopConfig};
use aibmi_referee::difficulty::DifficultyRule;
use aibmi_referee::robot::RobotTaskConfig;
use serde::{Deserialize, Serialize};

/// The blocks of a session and their lengths.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SessionPlan {
    /// Day 1's open-loop block (trains the seed EEGNet + KF).
    pub open_loop: OpenLoopConfig,
    /// Day 1's decorrelated block, adapting the seed decoder (its data trains the closed-loop EEGNet + KF).
    pub decorrelated: DecorrelatedConfig,
    /// The center-out blocks with CLDA (`radial_trials` each; the diameter follows `difficulty`).
    pub center_out: CenterOutConfig,
    /// Center-out blocks with CLDA on day 1.
    pub adaptation_blocks: usize,
    /// Center-out blocks with CLDA on each later day (none adapt in the `fixed` arm).
    pub later_adaptation_blocks: usize,
    /// Radial trials of each evaluation block (one block per difficulty level, no adaptation).
    pub evaluation_radial_trials: usize,
    /// Target sizes and when they shrink.
    pub difficulty: DifficultyRule,
    /// Online adaptation constants.
    pub clda: CldaConfig,
    /// Cap on training epochs per fold (SPEC: 500).
    pub max_epochs: usize,
    /// The robot block of `--task robot-paired|robot-sequence`.
    pub robot: RobotTaskConfig,
}

impl Default for SessionPlan {
    fn default() -> Self {
        SessionPlan {
            open_loop: OpenLoopConfig::default(),
            decorrelated: DecorrelatedConfig::default(),
            center_out: CenterOutConfig::default(),
            adaptation_blocks: 3,
            later_adaptation_blocks: 3,
            evaluation_radial_trials: 16,
            difficulty: DifficultyRule::default(),
            clda: CldaConfig::default(),
            max_epochs: 500,
            robot: RobotTaskConfig::default(),
        }
    }
}
