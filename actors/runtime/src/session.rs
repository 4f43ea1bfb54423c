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
    /// A link that carries nothing, not even a keep-alive, for this long (ms) is closed, and the peer
    /// behind it counted gone: Zenoh's lease (its default, 10 s, when not given).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lease_ms: Option<u64>,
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
    if let Some(ms) = config.lease_ms {
        if ms < 100 {
            return Err(RuntimeError::ZenohConfig {
                key: "lease_ms".into(),
                reason: format!("{ms} ms: at least 100 ms"),
            });
        }
        // four keep-alives per lease, Zenoh's own ratio
        set(&mut c, "transport/link/tx/lease", &ms.to_string())?;
        set(&mut c, "transport/link/tx/keep_alive", "4")?;
    }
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
