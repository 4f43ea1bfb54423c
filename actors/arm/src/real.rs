//! Connecting a real arm for the actor: the Franka backend when the crate is built with the `franka`
//! feature (the `aibmi` binary always is), a clear error otherwise.

use crate::config::ArmConfig;
use crate::driver::{ArmBackend, ArmError};

/// The real arm `config` names: a Panda over the Franka Control Interface, configured by `[franka]`.
#[cfg(feature = "franka")]
pub fn connect(config: &ArmConfig) -> Result<Box<dyn ArmBackend + Send>, ArmError> {
    let cfg: crate::franka::FrankaConfig = config
        .franka
        .clone()
        .unwrap_or_default()
        .try_into()
        .map_err(|e| ArmError::Connect(format!("[franka]: {e}")))?;
    crate::franka::FrankaArm::connect(cfg)
        .map(|a| Box::new(a) as Box<dyn ArmBackend + Send>)
        .map_err(|e| ArmError::Connect(e.to_string()))
}

/// The real arm `config` names: not built in.
#[cfg(not(feature = "franka"))]
pub fn connect(_config: &ArmConfig) -> Result<Box<dyn ArmBackend + Send>, ArmError> {
    Err(ArmError::Connect(
        "backend = \"franka\" needs aibmi_arm built with its `franka` feature (the aibmi binary is)"
            .into(),
    ))
}
