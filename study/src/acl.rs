//! A secured lab's access control, generated from where the lab places each kind of actor: Zenoh's
//! `access_control` for one host, whose subjects are the lab's hosts matched by their certificates'
//! common names (a peer proves its name with mutual TLS; Zenoh ids are not authenticated). Any other
//! peer is denied everything. Among the lab's hosts, what could move the arm, stop the session, crash an
//! actor or read the raw EEG is denied to every host but the one whose actors do it:
//!
//! - `arm/command` is taken only from the referee's host;
//! - `control/stop` and the coordinator's jobs only from the coordinator's (the operator's) host;
//! - `control/fault` from no host, or with the lab's `fault_injection`, only from the coordinator's;
//! - `eeg/raw` only by hosts that run a kind that takes it (by its default configuration).
//!
//! No rule names who may declare a liveliness token: Zenoh passes a peer's declarations on through the
//! other peers, so a rule on the declaring host's name refuses the copies that came another way, and
//! the token is lost (a robot-pc agent's token was lost for 60 s so).

use serde_json::{Value, json};

use crate::kinds::{ActorConfig, KINDS};
use crate::lab::LabFile;

/// Every message kind Zenoh's access control knows.
const MESSAGES: [&str; 9] = [
    "put",
    "delete",
    "declare_subscriber",
    "query",
    "declare_queryable",
    "reply",
    "liveliness_token",
    "declare_liveliness_subscriber",
    "liveliness_query",
];

/// True when a kind's actors take the raw EEG (or every topic) with their default configuration; a
/// kind that has none (the recorder needs its file) counts as taking it.
fn takes_raw(kind: &str) -> bool {
    ActorConfig::parse(kind, kind, None).map_or(true, |c| {
        let p = c.ports();
        p.everything
            || p.needs
                .iter()
                .chain(&p.may_take)
                .any(|t| *t == aibmi_proto::keys::EEG_RAW)
    })
}

/// The hosts of `lab` that run a kind whose actors take the raw EEG.
pub fn raw_eeg_hosts(lab: &LabFile) -> Vec<String> {
    let mut hosts: Vec<String> = KINDS
        .iter()
        .filter(|(k, _)| takes_raw(k))
        .map(|(k, _)| lab.host_of(k).to_owned())
        .collect();
    hosts.sort();
    hosts.dedup();
    hosts
}

/// `host`'s access control in `lab` (Zenoh's `access_control` section).
pub fn access_control(lab: &LabFile, host: &str) -> Value {
    let hosts: Vec<&String> = lab.hosts.keys().collect();
    let but = |allowed: &str| -> Vec<&String> {
        hosts.iter().copied().filter(|h| *h != allowed).collect()
    };
    let referee = lab.host_of("referee");
    let raw = raw_eeg_hosts(lab);
    let without_raw: Vec<&String> = hosts.iter().copied().filter(|h| !raw.contains(h)).collect();
    let rule = |id: &str,
                messages: &[&str],
                flows: &[&str],
                keys: Vec<String>,
                permission: &str| {
        json!({ "id": id, "messages": messages, "flows": flows, "key_exprs": keys, "permission": permission })
    };
    let rules = vec![
        rule(
            "lab-host",
            &MESSAGES,
            &["ingress", "egress"],
            vec!["**".into()],
            "allow",
        ),
        rule(
            "arm-command",
            &["put"],
            &["ingress"],
            vec!["aibmi/*/arm/command".into()],
            "deny",
        ),
        rule(
            "operator",
            &["put"],
            &["ingress"],
            vec![
                "aibmi/*/control/stop".into(),
                format!("aibmi-lab/{}/job/**", lab.lab),
            ],
            "deny",
        ),
        rule(
            "fault",
            &["put"],
            &["ingress"],
            vec!["aibmi/*/control/fault".into()],
            "deny",
        ),
        rule(
            "raw-in",
            &["put"],
            &["ingress"],
            vec!["aibmi/*/eeg/raw".into()],
            "deny",
        ),
        rule(
            "raw-out",
            &["put"],
            &["egress"],
            vec!["aibmi/*/eeg/raw".into()],
            "deny",
        ),
    ];
    let mut policies = vec![
        ("every lab host", "lab-host", hosts.clone()),
        (
            "arm commands only from the referee's host",
            "arm-command",
            but(referee),
        ),
        (
            "stop and jobs only from the operator's host",
            "operator",
            but(&lab.coordinator),
        ),
        (
            "faults only where the lab enables them, from the operator's host",
            "fault",
            if lab.fault_injection {
                but(&lab.coordinator)
            } else {
                hosts.clone()
            },
        ),
        (
            "raw EEG only to the hosts that take it",
            "raw-out",
            without_raw,
        ),
    ];
    if !raw.iter().any(|h| h == host) {
        policies.push(("no raw EEG on this host", "raw-in", hosts.clone()));
    }
    let policies: Vec<Value> = policies
        .into_iter()
        .filter(|(_, _, subjects)| !subjects.is_empty())
        .map(|(id, rule, subjects)| json!({ "id": id, "rules": [rule], "subjects": subjects }))
        .collect();
    let subjects: Vec<Value> = hosts
        .iter()
        .map(|h| json!({ "id": h, "cert_common_names": [h] }))
        .collect();
    json!({
        "enabled": true,
        "default_permission": "deny",
        "subjects": subjects,
        "rules": rules,
        "policies": policies,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lab() -> LabFile {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/lab/four-hosts.toml");
        LabFile::load(&path).unwrap()
    }

    /// The subjects of `acl`'s policy on `rule`.
    fn subjects(acl: &Value, rule: &str) -> Vec<String> {
        acl["policies"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|p| p["rules"][0] == rule)
            .flat_map(|p| {
                p["subjects"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|s| s.as_str().unwrap().to_owned())
            })
            .collect()
    }

    #[test]
    fn only_the_referee_s_host_commands_the_arm_and_only_the_operator_stops() {
        let acl = access_control(&lab(), "robot-pc");
        assert_eq!(acl["default_permission"], "deny");
        assert_eq!(
            subjects(&acl, "arm-command"),
            ["amp-pc", "decode-pc", "robot-pc"]
        );
        assert_eq!(
            subjects(&acl, "operator"),
            ["amp-pc", "decode-pc", "robot-pc"]
        );
        assert_eq!(subjects(&acl, "fault").len(), 4, "no faults from anyone");
        let mut with_faults = lab();
        with_faults.fault_injection = true;
        let acl = access_control(&with_faults, "robot-pc");
        assert_eq!(subjects(&acl, "fault"), ["amp-pc", "decode-pc", "robot-pc"]);
    }

    #[test]
    fn raw_eeg_reaches_only_the_hosts_that_take_it() {
        // the amplifier's and the recorder's kinds have no default configuration: counted as taking it
        assert_eq!(raw_eeg_hosts(&lab()), ["amp-pc", "decode-pc", "display-pc"]);
        let robot = access_control(&lab(), "robot-pc");
        assert_eq!(subjects(&robot, "raw-in").len(), 4);
        assert_eq!(subjects(&robot, "raw-out"), ["robot-pc"]);
        let decode = access_control(&lab(), "decode-pc");
        assert!(subjects(&decode, "raw-in").is_empty());
    }
}
