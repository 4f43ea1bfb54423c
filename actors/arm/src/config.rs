//! The arm actor's settings (the manifest's `[actors.arm.config]`).

use serde::{Deserialize, Serialize};

use crate::envelope::EnvelopeConfig;
use crate::sim::SimConfig;

/// Which arm the driver runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BackendKind {
    /// The simulated Panda ([`crate::sim`]).
    #[default]
    Sim,
    /// A real Panda over the Franka Control Interface (cargo feature `franka`).
    Franka,
}

/// The arm actor's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ArmConfig {
    /// Which arm.
    pub backend: BackendKind,
    /// The safety envelope (the same for every backend).
    pub envelope: EnvelopeConfig,
    /// The simulated Panda.
    pub sim: SimConfig,
    /// The amplifier's sample rate (Hz), when restated: the arm reads the commands' sample indices on
    /// the session clock, and a value that differs from it is refused.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sample_rate_hz: Option<f64>,
    /// One command moves the arm one tick of the session clock; restated here (s), it must agree.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tick_s: Option<f64>,
    /// The real arm's connection (read when `backend = "franka"`).
    pub franka: Option<toml::Table>,
    /// Where the arm keeps its state after every command ([`crate::saved`]), so that a driver started
    /// again on a lab host that came back goes on where the arm stood. A lab's agent sets it for every
    /// arm it runs; without it, a share with a simulated arm cannot start again mid-block.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub state_path: Option<std::path::PathBuf>,
}

impl Default for ArmConfig {
    fn default() -> Self {
        ArmConfig {
            backend: BackendKind::Sim,
            envelope: EnvelopeConfig::default(),
            sim: SimConfig::default(),
            sample_rate_hz: None,
            tick_s: None,
            franka: None,
            state_path: None,
        }
    }
}
