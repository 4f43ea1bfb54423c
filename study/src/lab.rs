//! A lab: its hosts, where each kind of actor runs, and how long a lost host may stay away
//! (`deploy/lab/*.toml`). The coordinator places every block's actors by it; each host's agent joins
//! with its own endpoints.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{Result, StudyError};
use crate::kinds::KINDS;
use crate::manifest::{HostEntry, ManifestFile};

/// What the study runs besides actors: the trainings between blocks.
pub const TRAINING: &str = "training";

/// A lab file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LabFile {
    /// The lab's name: its agents' keys are `aibmi-lab/<lab>/...`.
    pub lab: String,
    /// The host the coordinator (`aibmi session --lab`) runs on.
    pub coordinator: String,
    /// Seconds a lost host may stay away before the session stops (default 60).
    #[serde(default = "default_lost_host_s")]
    pub lost_host_s: f64,
    /// Seconds a block's screens may stand still, with every host up, before the block stops as stalled
    /// (a frozen actor, a lost message, an amplifier that stopped delivering; default 30).
    #[serde(default = "default_stall_s")]
    pub stall_s: f64,
    /// Milliseconds a silent link may last before its peer counts as gone (the Zenoh lease of every
    /// host that does not set its own; default 750: a host whose link goes down is noticed within 1 s).
    #[serde(default = "default_lease_ms")]
    pub lease_ms: u64,
    /// The hosts and their Zenoh peers.
    pub hosts: BTreeMap<String, HostEntry>,
    /// Which host runs each kind of actor (`dsp = "decode-pc"`), and the trainings (`training`).
    pub place: BTreeMap<String, String>,
    /// Mutual TLS on every link, when given, and access control generated from `[place]`
    /// ([`crate::acl`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub security: Option<Security>,
    /// A secured lab takes `control/fault` from the coordinator's host (fault-injection tests); off, from
    /// no host.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub fault_injection: bool,
}

/// A secured lab: every link is mutual TLS on the lab's certificates (`aibmi lab certs`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Security {
    /// The folder of the lab's certificates, relative to the lab file's folder: `ca.pem`, and on each
    /// host its own `HOST.pem` and `HOST.key`.
    pub certs: PathBuf,
}

fn default_lost_host_s() -> f64 {
    60.0
}

fn default_stall_s() -> f64 {
    30.0
}

fn default_lease_ms() -> u64 {
    750
}

impl LabFile {
    /// Parses and checks a lab file: every kind and the trainings placed on a host of the file.
    pub fn parse(text: &str) -> Result<LabFile> {
        let lab: LabFile =
            toml::from_str(text).map_err(|e| StudyError::Format(format!("lab file: {e}")))?;
        aibmi_proto::SessionKeys::new(&lab.lab)?;
        let known = |h: &str| lab.hosts.contains_key(h);
        if !known(&lab.coordinator) {
            return Err(StudyError::Manifest(format!(
                "the coordinator's host {:?} is not in [hosts]",
                lab.coordinator
            )));
        }
        for (what, host) in &lab.place {
            if what != TRAINING && !KINDS.iter().any(|(k, _)| k == what) {
                return Err(StudyError::Manifest(format!(
                    "[place] {what}: not a kind of actor ({}) nor {TRAINING}",
                    KINDS.iter().map(|(k, _)| *k).collect::<Vec<_>>().join(", ")
                )));
            }
            if !known(host) {
                return Err(StudyError::Manifest(format!(
                    "[place] {what} = {host:?}: no such host in [hosts]"
                )));
            }
        }
        for what in KINDS.iter().map(|(k, _)| *k).chain([TRAINING]) {
            if !lab.place.contains_key(what) {
                return Err(StudyError::Manifest(format!(
                    "[place] does not say which host runs {what}"
                )));
            }
        }
        if lab.security.is_some() {
            for (host, entry) in &lab.hosts {
                let z = &entry.zenoh;
                if let Some(e) = z
                    .listen
                    .iter()
                    .chain(&z.connect)
                    .find(|e| !e.starts_with("tls/"))
                {
                    return Err(StudyError::Manifest(format!(
                        "host {host}: endpoint {e}: with [security] every endpoint is tls/"
                    )));
                }
            }
        }
        if lab.lease_ms < 100 {
            return Err(StudyError::Manifest(format!(
                "lease_ms = {}: at least 100 ms",
                lab.lease_ms
            )));
        }
        for (key, s) in [("lost_host_s", lab.lost_host_s), ("stall_s", lab.stall_s)] {
            if !(s.is_finite() && s > 0.0) {
                return Err(StudyError::Manifest(format!(
                    "{key} = {s}: must be a positive number of seconds"
                )));
            }
        }
        Ok(lab)
    }

    /// Reads and checks a lab file.
    pub fn load(path: &Path) -> Result<LabFile> {
        let text = aibmi_proto::files::read_text(path)?;
        let mut lab = LabFile::parse(&text)
            .map_err(|e| StudyError::within(format!("in {}", path.display()), e))?;
        if let Some(s) = &mut lab.security
            && s.certs.is_relative()
        {
            s.certs = path.parent().unwrap_or(Path::new(".")).join(&s.certs);
        }
        Ok(lab)
    }

    /// Fails, naming the lab's hosts, when `host` is not one of them.
    pub fn check_host(&self, host: &str) -> Result<()> {
        if self.hosts.contains_key(host) {
            return Ok(());
        }
        Err(StudyError::Options(format!(
            "host {host:?} is not in the lab {} (hosts: {:?})",
            self.lab,
            self.hosts.keys().collect::<Vec<_>>()
        )))
    }

    /// `host`'s Zenoh peer: its endpoints, with the lab's lease unless it sets its own.
    pub fn zenoh_of(&self, host: &str) -> Option<aibmi_runtime::ZenohConfig> {
        self.hosts.get(host).map(|h| aibmi_runtime::ZenohConfig {
            lease_ms: h.zenoh.lease_ms.or(Some(self.lease_ms)),
            tls: h.zenoh.tls.clone().or_else(|| {
                self.security.as_ref().map(|s| aibmi_runtime::TlsFiles {
                    ca: s.certs.join(crate::certs::CA_CERT),
                    certificate: crate::certs::host_cert(&s.certs, host),
                    key: crate::certs::host_key(&s.certs, host),
                })
            }),
            access_control: h.zenoh.access_control.clone().or_else(|| {
                self.security
                    .as_ref()
                    .map(|_| crate::acl::access_control(self, host).to_string())
            }),
            ..h.zenoh.clone()
        })
    }

    /// The host that runs `kind` (or the trainings).
    pub fn host_of(&self, kind: &str) -> &str {
        self.place
            .get(kind)
            .map_or(self.coordinator.as_str(), String::as_str)
    }

    /// `manifest` with each actor on its kind's host, and the lab's hosts.
    pub fn place(&self, mut manifest: ManifestFile) -> ManifestFile {
        for entry in manifest.actors.values_mut() {
            entry.host = Some(self.host_of(&entry.kind).to_owned());
        }
        manifest.hosts = self.hosts.clone();
        manifest
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped(name: &str) -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../deploy/lab")
            .join(name)
    }

    #[test]
    fn the_shipped_labs_place_every_kind_on_its_host() {
        for name in ["four-hosts.toml", "loopback.toml", "loopback-tls.toml"] {
            let lab = LabFile::load(&shipped(name)).unwrap();
            assert_eq!(lab.hosts.len(), 4, "{name}");
            assert_eq!(lab.coordinator, "display-pc");
            assert_eq!(lab.host_of("amplifier"), "amp-pc");
            assert_eq!(lab.host_of("decoder"), "decode-pc");
            assert_eq!(lab.host_of(TRAINING), "decode-pc");
            assert_eq!(lab.host_of("arm"), "robot-pc");
            assert_eq!(lab.host_of("referee"), "display-pc");
            assert_eq!(lab.lost_host_s, 60.0);
            // every host's peer gets the lab's 750 ms lease
            assert_eq!(lab.zenoh_of("robot-pc").unwrap().lease_ms, Some(750));
        }
    }

    #[test]
    fn a_secured_lab_gives_each_host_its_own_certificate_beside_the_lab_file_and_takes_only_tls() {
        let lab = LabFile::load(&shipped("loopback-tls.toml")).unwrap();
        let tls = lab.zenoh_of("robot-pc").unwrap().tls.unwrap();
        let certs = shipped("certs/loopback-tls");
        assert_eq!(tls.ca, certs.join("ca.pem"));
        assert_eq!(tls.certificate, certs.join("robot-pc.pem"));
        assert_eq!(tls.key, certs.join("robot-pc.key"));
        assert!(
            LabFile::load(&shipped("loopback.toml"))
                .unwrap()
                .zenoh_of("robot-pc")
                .unwrap()
                .tls
                .is_none()
        );
        let text = std::fs::read_to_string(shipped("loopback-tls.toml")).unwrap();
        let e = LabFile::parse(&text.replacen("tls/127.0.0.1:7473", "tcp/127.0.0.1:7473", 1))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("endpoint tcp/127.0.0.1:7473") && e.contains("every endpoint is tls/"),
            "{e}"
        );
    }

    #[test]
    fn a_lab_that_places_a_kind_nowhere_or_on_no_host_is_refused_naming_it() {
        let text = std::fs::read_to_string(shipped("loopback.toml")).unwrap();
        let e = LabFile::parse(&text.replace("arm = \"robot-pc\"\n", ""))
            .unwrap_err()
            .to_string();
        assert!(e.contains("which host runs arm"), "{e}");
        let e = LabFile::parse(&text.replace("arm = \"robot-pc\"", "arm = \"robo-pc\""))
            .unwrap_err()
            .to_string();
        assert!(e.contains("arm = \"robo-pc\": no such host"), "{e}");
        let e = LabFile::parse(&text.replace("dsp = ", "dps = "))
            .unwrap_err()
            .to_string();
        assert!(e.contains("[place] dps: not a kind"), "{e}");
        let e = LabFile::parse(&text.replace("lost_host_s = 60.0", "lost_host_s = 0.0"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("lost_host_s"), "{e}");
        let e = LabFile::parse(&text.replace("stall_s = 30.0", "stall_s = -1"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("stall_s = -1: must be a positive"), "{e}");
        let e = LabFile::parse(&text.replace("lease_ms = 750", "lease_ms = 50"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("lease_ms = 50: at least 100 ms"), "{e}");
    }
}
