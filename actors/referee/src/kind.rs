//! The `referee` actor kind.

use crate::actor::RefereeNode;
use crate::{RefereeConfig, TaskConfig, VelocityFrom};
use aibmi_proto::keys::{
    ARM_COMMAND, ARM_STATUS, COPILOT_OUTPUT, DECODER_OUTPUT, DSP_END, EEG_END, EEG_RAW, TASK_STATE,
    VISION_DETECTIONS,
};
use aibmi_proto::{Clock, ClockMismatch};
use aibmi_runtime::{ActorKind, NodeFactory, Ports};

/// The task referee: runs the block's task, moves the cursor or commands the arm, writes the trials.
pub struct RefereeKind;

impl ActorKind for RefereeKind {
    const NAME: &'static str = "referee";
    const SUMMARY: &'static str =
        "the task: screens, trials and their records; the only actor that commands the arm";
    type Config = RefereeConfig;

    fn default_config() -> Option<RefereeConfig> {
        Some(RefereeConfig::default())
    }

    fn ports(config: &RefereeConfig) -> Ports {
        match (&config.task, config.velocity_from) {
            // the open-loop task is paced by the raw stream itself
            (TaskConfig::OpenLoop(_), _) => {
                Ports::new(&[EEG_RAW], &[TASK_STATE]).may_take(&[EEG_END])
            }
            (task, _) if task.is_robot() => Ports::new(
                &[DECODER_OUTPUT, ARM_STATUS, VISION_DETECTIONS],
                &[ARM_COMMAND, TASK_STATE],
            )
            .may_take(&[DSP_END]),
            (_, VelocityFrom::Decoder) => {
                Ports::new(&[DECODER_OUTPUT], &[TASK_STATE]).may_take(&[DSP_END])
            }
            (_, VelocityFrom::Copilot) => {
                Ports::new(&[COPILOT_OUTPUT], &[TASK_STATE]).may_take(&[DSP_END])
            }
        }
    }

    fn any_ports() -> Ports {
        Ports::new(&[], &[TASK_STATE, ARM_COMMAND]).may_take(&[
            EEG_RAW,
            EEG_END,
            DECODER_OUTPUT,
            COPILOT_OUTPUT,
            ARM_STATUS,
            VISION_DETECTIONS,
            DSP_END,
        ])
    }

    fn check_clock(config: &RefereeConfig, clock: &Clock) -> Result<(), ClockMismatch> {
        if let Some(tick_s) = config.tick_s {
            clock.check_tick_s("referee tick_s", tick_s)?;
        }
        if let Some(hz) = config.raw_rate_hz {
            clock.check_raw_rate_hz("referee raw_rate_hz", hz)?;
        }
        Ok(())
    }

    fn factory(config: RefereeConfig) -> NodeFactory {
        RefereeNode::factory(config)
    }
}
