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
    /// The amplifier's sample rate (Hz): the session clock in the commands' sample indices.
    pub sample_rate_hz: f64,
    /// One command moves the arm this long (s): the closed-loop tick.
    pub tick_s: f64,
    /// The real arm's connection (read when `backend = "franka"`).
    pub franka: Option<toml::Table>,
}

impl Default for ArmConfig {
    fn default() -> Self {
        ArmConfig {
            backend: BackendKind::Sim,
            envelope: EnvelopeConfig::default(),
            sim: SimConfig::default(),
            sample_rate_hz: 1000.0,
            tick_s: 0.05,
            franka: None,
        }
    }
}
