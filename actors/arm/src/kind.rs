//! The `arm` actor kind.

use crate::{ArmConfig, ArmNode};
use aibmi_proto::keys::{ARM_COMMAND, ARM_STATUS, DSP_END, SIM_WORLD};
use aibmi_proto::{Clock, ClockMismatch};
use aibmi_runtime::{ActorKind, NodeFactory, Ports};

/// The arm driver: commands in, the arm's state out, inside the safety envelope whatever it is sent.
pub struct ArmKind;

impl ActorKind for ArmKind {
    const NAME: &'static str = "arm";
    const SUMMARY: &'static str =
        "the arm driver (simulated or Franka): workspace, speed, height and deadman enforced";
    type Config = ArmConfig;

    fn default_config() -> Option<ArmConfig> {
        Some(ArmConfig::default())
    }

    fn ports(_: &ArmConfig) -> Ports {
        Self::any_ports()
    }

    fn any_ports() -> Ports {
        Ports::new(&[ARM_COMMAND], &[ARM_STATUS, SIM_WORLD]).may_take(&[DSP_END])
    }

    fn check_clock(config: &ArmConfig, clock: &Clock) -> Result<(), ClockMismatch> {
        if let Some(tick_s) = config.tick_s {
            clock.check_tick_s("arm tick_s", tick_s)?;
        }
        if let Some(hz) = config.sample_rate_hz {
            clock.check_raw_rate_hz("arm sample_rate_hz", hz)?;
        }
        Ok(())
    }

    fn check_host(config: &ArmConfig) -> Result<(), String> {
        match config.backend {
            crate::config::BackendKind::Franka => crate::real::check(config),
            crate::config::BackendKind::Sim => Ok(()),
        }
    }

    fn factory(config: ArmConfig) -> NodeFactory {
        ArmNode::factory(config)
    }
}
