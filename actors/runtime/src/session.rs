//! Opening a Zenoh session as a peer, with the project's defaults (loopback, no multicast scouting).

use std::path::{Path, PathBuf};

use crate::RuntimeError;
use serde::{Deserialize, Serialize};

/// The Zenoh build's features (its transports), for the logs.
pub const ZENOH_FEATURES: &str = zenoh::FEATURES;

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
    /// Mutual TLS on every link (a secured lab): only `tls/` endpoints are taken then, and a peer is
    /// accepted only with a certificate of the same CA (and one for the address it is reached at).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tls: Option<TlsFiles>,
    /// Zenoh's `access_control` section (JSON), a secured lab's generated one: which peer, by its
    /// certificate's common name, may put, subscribe to or query what.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub access_control: Option<String>,
}

/// A host's files for mutual TLS (PEM): the lab's CA, its certificate and its private key.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TlsFiles {
    /// The lab CA's certificate: a peer's certificate must be signed by it.
    pub ca: PathBuf,
    /// This host's certificate (common name: the host's name).
    pub certificate: PathBuf,
    /// This host's private key.
    pub key: PathBuf,
}

/// Refuses `endpoints` that do not match the session's security: with TLS on only `tls/`, without it
/// no `tls/` (it would need certificates).
fn check_endpoints(config: &ZenohConfig) -> Result<(), RuntimeError> {
    for (key, endpoints) in [("listen", &config.listen), ("connect", &config.connect)] {
        for e in endpoints {
            let tls = e.starts_with("tls/");
            let reason = match (config.tls.is_some(), tls) {
                (true, false) => format!("{e}: with TLS on, only tls/ endpoints are taken"),
                (false, true) => format!(
                    "{e}: a tls/ endpoint needs the host's certificates (the lab's [security])"
                ),
                _ => continue,
            };
            return Err(RuntimeError::ZenohConfig {
                key: key.into(),
                reason,
            });
        }
    }
    Ok(())
}

/// Zenoh's TLS settings for `tls`, after checking that each file can be read.
fn tls_settings(tls: &TlsFiles) -> Result<Vec<(&'static str, String)>, RuntimeError> {
    let path = |what: &str, p: &Path| {
        std::fs::File::open(p)
            .map(|_| serde_json::to_string(&p.display().to_string()).unwrap_or_default())
            .map_err(|e| RuntimeError::ZenohConfig {
                key: format!("tls {what}"),
                reason: aibmi_proto::FileError::new(p, &e).to_string(),
            })
    };
    let (ca, cert, key) = (
        path("ca", &tls.ca)?,
        path("certificate", &tls.certificate)?,
        path("key", &tls.key)?,
    );
    Ok(vec![
        ("transport/link/tls/root_ca_certificate", ca),
        ("transport/link/tls/listen_certificate", cert.clone()),
        ("transport/link/tls/listen_private_key", key.clone()),
        ("transport/link/tls/connect_certificate", cert),
        ("transport/link/tls/connect_private_key", key),
        ("transport/link/tls/enable_mtls", "true".into()),
        ("transport/link/tls/verify_name_on_connect", "true".into()),
    ])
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
    check_endpoints(config)?;
    set(&mut c, "mode", "\"peer\"")?;
    if let Some(tls) = &config.tls {
        for (key, value) in tls_settings(tls)? {
            set(&mut c, key, &value)?;
        }
    }
    if let Some(acl) = &config.access_control {
        set(&mut c, "access_control", acl)?;
    }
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

/// The Zenoh ids of the peers `session` has a link to now.
pub async fn linked_peers(session: &zenoh::Session) -> Vec<String> {
    session
        .info()
        .peers_zid()
        .await
        .map(|z| z.to_string())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_usrpwd_section_is_refused_not_silently_ignored() {
        // zenoh without `auth_usrpwd` (not built here) parses the section and ignores it: a lab must
        // not believe it has passwords
        let e =
            serde_json::from_str::<ZenohConfig>(r#"{"usrpwd": {"user": "lab", "password": "x"}}"#)
                .unwrap_err()
                .to_string();
        assert!(e.contains("unknown field `usrpwd`"), "{e}");
        assert!(!ZENOH_FEATURES.contains("auth_usrpwd"), "{ZENOH_FEATURES}");
    }

    #[test]
    fn endpoints_must_match_the_session_s_security() {
        let tls = TlsFiles {
            ca: "ca.pem".into(),
            certificate: "h.pem".into(),
            key: "h.key".into(),
        };
        let config = |endpoint: &str, tls: Option<TlsFiles>| ZenohConfig {
            connect: vec![endpoint.into()],
            tls,
            ..ZenohConfig::default()
        };
        assert!(check_endpoints(&config("tls/10.0.0.1:7447", Some(tls.clone()))).is_ok());
        assert!(check_endpoints(&config("tcp/10.0.0.1:7447", None)).is_ok());
        let e = check_endpoints(&config("tcp/10.0.0.1:7447", Some(tls.clone()))).unwrap_err();
        assert!(
            e.to_string().contains("tcp/10.0.0.1:7447: with TLS on"),
            "{e}"
        );
        let e = check_endpoints(&config("tls/10.0.0.1:7447", None)).unwrap_err();
        assert!(
            e.to_string().contains("needs the host's certificates"),
            "{e}"
        );
        let e = tls_settings(&tls).unwrap_err().to_string();
        assert!(
            e.contains("tls ca") && e.contains("ca.pem: no such file"),
            "{e}"
        );
    }
}
