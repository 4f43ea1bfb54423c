//! The `copilot` actor kind.

use crate::CopilotConfig;
use crate::actor::CopilotNode;
use aibmi_proto::keys::{COPILOT_OUTPUT, DECODER_OUTPUT, DSP_END, TASK_STATE};
use aibmi_proto::{Clock, ClockMismatch};
use aibmi_runtime::{ActorKind, NodeFactory, Ports};

/// The cursor copilot: the decoded velocity in, the blended velocity out.
pub struct CopilotKind;

impl ActorKind for CopilotKind {
    const NAME: &'static str = "copilot";
    const SUMMARY: &'static str = "the cursor copilot (PPO policy or Bayesian): infers the goal, blends its pull with the decoder";
    type Config = CopilotConfig;

    fn default_config() -> Option<CopilotConfig> {
        Some(CopilotConfig::default())
    }

    fn ports(_: &CopilotConfig) -> Ports {
        Self::any_ports()
    }

    fn any_ports() -> Ports {
        // the task state marks trial starts: without it the policy's memory is never reset
        Ports::new(&[DECODER_OUTPUT], &[COPILOT_OUTPUT]).may_take(&[TASK_STATE, DSP_END])
    }

    fn check_clock(config: &CopilotConfig, clock: &Clock) -> Result<(), ClockMismatch> {
        match config.tick_s {
            Some(tick_s) => clock.check_tick_s("copilot tick_s", tick_s),
            None => Ok(()),
        }
    }

    fn factory(config: CopilotConfig) -> NodeFactory {
        CopilotNode::factory(config)
    }
}
