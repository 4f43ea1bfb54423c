//! What a simulated study day holds (`aibmi session --plan FILE`, TOML); every default SPEC's.

use crate::error::{Result, StudyError};
use aibmi_arm::ArmConfig;
use aibmi_decoder::CldaConfig;
use aibmi_dsp::DspConfig;
use aibmi_referee::config::{CenterOutConfig, DecorrelatedConfig, OpenLoopConfig};
use aibmi_referee::difficulty::DifficultyRule;
use aibmi_referee::robot::RobotTaskConfig;
use aibmi_vision::VisionConfig;
use serde::{Deserialize, Serialize};
use std::path::Path;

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
    /// The DSP of every closed-loop block and of the trainings between blocks; its mains frequency is the
    /// simulated participant's too.
    pub dsp: DspConfig,
    /// The robot blocks' arm driver.
    pub arm: ArmConfig,
    /// The robot block's camera and detector (the `vision` actor's keys). A rendered camera's seed is the
    /// session's, per block.
    pub vision: VisionConfig,
}

impl SessionPlan {
    /// The plan in the TOML file at `path` (SPEC's lengths for every key it leaves out), or the default
    /// plan. A key that does not exist is refused, naming it.
    pub fn load(path: Option<&Path>) -> Result<SessionPlan> {
        let Some(path) = path else {
            return Ok(SessionPlan::default());
        };
        let text = aibmi_proto::files::read_text(path)?;
        toml::from_str(&text)
            .map_err(|e| StudyError::Format(format!("the plan {}: {e}", path.display())))
    }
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
            dsp: DspConfig::default(),
            arm: ArmConfig::default(),
            vision: VisionConfig::default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plan_key_that_does_not_exist_is_refused_by_name() {
        let e = toml::from_str::<SessionPlan>("adaptation_blocks = 2\nevalution_radial_trials = 8")
            .unwrap_err()
            .to_string();
        assert!(e.contains("evalution_radial_trials"), "{e}");
        let e =
            toml::from_str::<SessionPlan>("[vision.detector]\nkind = \"colour_shape\"\nhue = 3")
                .unwrap_err()
                .to_string();
        assert!(e.contains("hue"), "{e}");
    }

    #[test]
    fn every_block_setting_is_reachable_from_the_plan() {
        let plan: SessionPlan = toml::from_str(
            "[dsp]\nline_hz = 50.0\n[arm.envelope]\ndeadman_s = 0.08\n[vision]\nframe_every_ticks = 2",
        )
        .unwrap();
        assert_eq!(plan.dsp.line_hz, 50.0);
        assert_eq!(plan.vision.frame_every_ticks, 2);
        assert_eq!(plan.arm.envelope.deadman_s, 0.08);
    }
}
