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

/// Port of the control unit's command channel, which libfranka connects to first.
#[cfg(feature = "franka")]
const FCI_COMMAND_PORT: u16 = 1337;

/// Whether this host can reach the control unit `config` names: its `[franka]` table reads, and the
/// FCI's command port answers a TCP connection within 2 s. Nothing is sent to the robot.
#[cfg(feature = "franka")]
pub fn check(config: &ArmConfig) -> Result<(), String> {
    use std::net::ToSocketAddrs;
    let cfg: crate::franka::FrankaConfig = config
        .franka
        .clone()
        .unwrap_or_default()
        .try_into()
        .map_err(|e| format!("[franka]: {e}"))?;
    let target = format!("{}:{FCI_COMMAND_PORT}", cfg.address);
    let addrs: Vec<_> = target
        .to_socket_addrs()
        .map_err(|e| format!("the Franka control unit {target}: {e}"))?
        .collect();
    let timeout = std::time::Duration::from_secs(2);
    let mut last = String::from("no address");
    for addr in addrs {
        match std::net::TcpStream::connect_timeout(&addr, timeout) {
            Ok(_) => return Ok(()),
            Err(e) => last = e.to_string(),
        }
    }
    Err(format!(
        "the Franka control unit at {target} does not answer from this host: {last}"
    ))
}

/// Whether this host can run the real arm: not in a build without the backend.
#[cfg(not(feature = "franka"))]
pub fn check(_config: &ArmConfig) -> Result<(), String> {
    Err("backend = \"franka\" needs aibmi_arm built with its `franka` feature (the aibmi binary is)".into())
}

#[cfg(all(test, feature = "franka"))]
mod tests {
    use super::*;

    #[test]
    fn a_control_unit_that_does_not_answer_is_named_with_its_port() {
        let mut table = toml::Table::new();
        table.insert("address".into(), "127.0.0.1".into());
        let config = ArmConfig {
            backend: crate::config::BackendKind::Franka,
            franka: Some(table),
            ..ArmConfig::default()
        };
        let e = check(&config).unwrap_err();
        assert!(
            e.contains("the Franka control unit at 127.0.0.1:1337 does not answer"),
            "{e}"
        );
    }
}
