//! The `amplifier` actor kind.

use crate::actor::AmplifierNode;
use crate::config::{AmplifierConfig, SourceConfig};
use aibmi_proto::keys::{EEG_END, EEG_INFO, EEG_RAW, TASK_STATE};
use aibmi_proto::{Clock, ClockMismatch};
use aibmi_runtime::{ActorKind, NodeFactory, Ports};

/// A source of raw EEG: the simulated participant, an EDF/BDF file or an LSL amplifier.
pub struct AmplifierKind;

impl ActorKind for AmplifierKind {
    const NAME: &'static str = "amplifier";
    const SUMMARY: &'static str =
        "raw EEG from the simulated participant, an EDF/BDF file or an LSL amplifier";
    type Config = AmplifierConfig;

    fn ports(config: &AmplifierConfig) -> Ports {
        // a simulated participant who follows the task watches the screen
        let watches = matches!(
            config.source,
            SourceConfig::Sim {
                follow_task: true,
                ..
            }
        );
        let needs: &[_] = if watches { &[TASK_STATE] } else { &[] };
        Ports::new(needs, &[EEG_RAW, EEG_INFO, EEG_END])
    }

    fn any_ports() -> Ports {
        Ports::new(&[], &[EEG_RAW, EEG_INFO, EEG_END]).may_take(&[TASK_STATE])
    }

    fn check_clock(config: &AmplifierConfig, clock: &Clock) -> Result<(), ClockMismatch> {
        // the simulated participant's amplifier runs at one rate: the clock must be its
        if matches!(config.source, SourceConfig::Sim { .. }) {
            clock.check_raw_rate_hz("the simulated amplifier's rate", crate::sim::SIM_RATE_HZ)?;
        }
        // a participant in lock-step with the task streams one tick per chunk; other sources chunk as
        // their device or file does
        match config.source {
            SourceConfig::Sim {
                follow_task: true, ..
            } => match config.chunk_ms {
                Some(ms) => clock.check_tick_ms("amplifier chunk_ms", ms),
                None => Ok(()),
            },
            _ => Ok(()),
        }
    }

    fn check_host(config: &AmplifierConfig) -> Result<(), String> {
        match &config.source {
            SourceConfig::Lsl { library, .. } => {
                crate::lsl::check_library(library.as_deref()).map_err(|e| e.to_string())
            }
            _ => Ok(()),
        }
    }

    fn factory(config: AmplifierConfig) -> NodeFactory {
        AmplifierNode::factory(config)
    }
}
