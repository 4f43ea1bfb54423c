//! A secured lab's access control, generated from where the lab places each kind of actor: Zenoh's
//! `access_control` for one host, whose subjects are the lab's hosts matched by their certificates'
//! common names (a peer proves its name with mutual TLS; Zenoh ids are not authenticated). Any other
//! peer is denied everything. Among the lab's hosts, what could move the arm, stop the session, crash an
//! actor or read the raw EEG is denied to every host but the one whose actors do it:
//!
//! - `arm/command` is taken only from the referee's host;
//! - `control/stop` and the coordinator's jobs only from the coordinator's (the operator's) host;
//! - `control/fault` from no host, or with the lab's `fault_injection`, only from the coordinator's;
//! - `eeg/raw` only by hosts that run a kind that takes it (by its default configuration);
//! - a host's agent keys (presence, hello, reports, files) and its actors' liveliness tokens (by the
//!   kinds placed on it) only from that host, so that no host can pose as another's agent or actor.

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

/// The keys only `host` may declare or put: its agent's presence, hello, reports and files (the
/// coordinator's presence and files too, on the coordinator's host), and the liveliness tokens of the
/// actors of the kinds the lab places on it.
fn owned_keys(lab: &LabFile, host: &str) -> Vec<String> {
    let lab_key = |what: &str, of: &str| format!("aibmi-lab/{}/{what}/{of}", lab.lab);
    let mut keys = vec![
        lab_key("agent", host),
        lab_key("hello", host),
        lab_key("report", host),
        lab_key("files", host),
        format!("{}/**", lab_key("files", host)),
    ];
    if host == lab.coordinator {
        keys.push(lab_key("coordinator", "*"));
        keys.push(lab_key("files", crate::coordinator::COORDINATOR));
        keys.push(format!(
            "{}/**",
            lab_key("files", crate::coordinator::COORDINATOR)
        ));
    }
    keys.extend(
        KINDS
            .iter()
            .filter(|(kind, _)| lab.host_of(kind) == host)
            .map(|(kind, _)| format!("aibmi/*/alive/{kind}/*")),
    );
    keys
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
    let mut policies: Vec<Value> = policies
        .into_iter()
        .filter(|(_, _, subjects)| !subjects.is_empty())
        .map(|(id, rule, subjects)| json!({ "id": id, "rules": [rule], "subjects": subjects }))
        .collect();
    let mut rules = rules;
    for owner in &hosts {
        let others = but(owner);
        if others.is_empty() {
            continue;
        }
        let id = format!("owned-by-{owner}");
        rules.push(rule(
            &id,
            &["put", "declare_queryable", "liveliness_token"],
            &["ingress"],
            owned_keys(lab, owner),
            "deny",
        ));
        policies.push(json!({
            "id": format!("only {owner} speaks for its agent and its actors"),
            "rules": [id],
            "subjects": others,
        }));
    }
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
    fn a_host_speaks_only_for_its_own_agent_and_the_actors_of_its_kinds() {
        let acl = access_control(&lab(), "display-pc");
        let owned = |host: &str| -> Vec<String> {
            let rule = acl["rules"]
                .as_array()
                .unwrap()
                .iter()
                .find(|r| r["id"] == format!("owned-by-{host}"))
                .unwrap();
            assert_eq!(rule["permission"], "deny");
            rule["key_exprs"]
                .as_array()
                .unwrap()
                .iter()
                .map(|k| k.as_str().unwrap().to_owned())
                .collect()
        };
        let robot = owned("robot-pc");
        assert!(
            robot.contains(&"aibmi-lab/four-hosts/agent/robot-pc".to_owned()),
            "{robot:?}"
        );
        assert!(
            robot.contains(&"aibmi/*/alive/arm/*".to_owned()),
            "{robot:?}"
        );
        assert!(
            !robot.contains(&"aibmi/*/alive/referee/*".to_owned()),
            "{robot:?}"
        );
        let display = owned("display-pc");
        assert!(display.contains(&"aibmi/*/alive/referee/*".to_owned()));
        assert!(display.contains(&"aibmi-lab/four-hosts/coordinator/*".to_owned()));
        assert_eq!(
            subjects(&acl, "owned-by-robot-pc"),
            ["amp-pc", "decode-pc", "display-pc"]
        );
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
