//! Opening a Zenoh session as a peer, with the project's defaults (loopback, no multicast scouting).

use crate::RuntimeError;
use serde::{Deserialize, Serialize};

/// Where a process's Zenoh peer listens and whom it connects to.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ZenohConfig {
    /// Endpoints to listen on, e.g. `tcp/127.0.0.1:7447` (default none: a single-process run needs no socket).
    pub listen: Vec<String>,
    /// Endpoints of other peers to connect to (default none).
    pub connect: Vec<String>,
}

fn json_list(v: &[String]) -> String {
    serde_json::to_string(v).unwrap_or_else(|_| "[]".into())
}

/// Opens a peer session: multicast scouting off (peers are configured, never discovered on the LAN), only
/// the configured endpoints. Must run inside a multi-threaded Tokio runtime.
pub async fn open_session(config: &ZenohConfig) -> Result<zenoh::Session, RuntimeError> {
    let mut c = zenoh::Config::default();
    let set = |c: &mut zenoh::Config, k: &str, v: &str| {
        c.insert_json5(k, v).map_err(|e| RuntimeError::ZenohConfig {
            key: k.to_owned(),
            reason: e.to_string(),
        })
    };
    set(&mut c, "mode", "\"peer\"")?;
    set(&mut c, "scouting/multicast/enabled", "false")?;
    set(&mut c, "listen/endpoints", &json_list(&config.listen))?;
    set(&mut c, "connect/endpoints", &json_list(&config.connect))?;
    set(&mut c, "open/return_conditions/connect_scouted", "false")?;
    // Reconnect quickly when a peer restarts.
    set(
        &mut c,
        "connect/retry",
        r#"{ period_init_ms: 100, period_max_ms: 1000, period_increase_factor: 2 }"#,
    )?;
    zenoh::open(c)
        .await
        .map_err(|e| RuntimeError::Open(e.to_string()))
}
