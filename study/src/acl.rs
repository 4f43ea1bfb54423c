//! A secured lab's access control, generated from where the lab places each kind of actor: Zenoh's
//! `access_control` for one host, whose subjects are the lab's hosts matched by their certificates'
//! common names (a peer proves its name with mutual TLS; Zenoh ids are not authenticated). Any other
//! peer is denied everything. Among the lab's hosts:
//!
//! - each data topic is put only by the hosts whose kinds publish it, and sent only to the hosts whose
//!   kinds take it (by [`crate::kinds::any_ports`], whatever their configuration). Two hosts take every
//!   topic: the coordinator's, as the coordinator watches the session from there, and the amplifier's,
//!   which holds the raw EEG everything else derives from, and where the latency benchmark records
//!   (on the amplifier's clock). So
//!   `arm/command` is taken only from the referee's host, and the raw EEG reaches only the hosts that
//!   take it;
//! - `control/stop`, `control/resume` and the coordinator's jobs come only from the coordinator's (the
//!   operator's) host;
//! - `control/fault` from no host, or with the lab's `fault_injection`, only from the coordinator's;
//! - each actor's status topics, liveliness and the lab's agent keys are open to every lab host.
//!
//! No rule names who may declare a liveliness token or a subscriber: Zenoh passes a peer's declarations
//! on through the other peers, so a rule on the declaring host's name refuses the copies that came
//! another way, and the declaration is lost (a robot-pc agent's token was lost for 60 s so). What a host
//! may receive is ruled where it is sent, on the sender's egress.

use aibmi_proto::Topic;
use aibmi_proto::keys::data_topics;
use serde_json::{Value, json};

use crate::kinds::{KINDS, any_ports};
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

/// The hosts of `lab` whose kinds publish `topic`, and those that take it (the coordinator's and the
/// amplifier's among them), each sorted.
pub fn topic_hosts(lab: &LabFile, topic: &Topic) -> (Vec<String>, Vec<String>) {
    let mut publishers = Vec::new();
    let mut takers = vec![lab.coordinator.clone(), lab.host_of("amplifier").to_owned()];
    for (kind, _) in KINDS {
        let Some(ports) = any_ports(kind) else {
            continue;
        };
        let host = lab.host_of(kind).to_owned();
        if ports.publishes.contains(topic) {
            publishers.push(host.clone());
        }
        if ports.takes(topic) {
            takers.push(host);
        }
    }
    for hosts in [&mut publishers, &mut takers] {
        hosts.sort();
        hosts.dedup();
    }
    (publishers, takers)
}

/// `host`'s access control in `lab` (Zenoh's `access_control` section).
pub fn access_control(lab: &LabFile, host: &str) -> Value {
    let hosts: Vec<String> = lab.hosts.keys().cloned().collect();
    let but = |allowed: &[String]| -> Vec<String> {
        hosts
            .iter()
            .filter(|h| !allowed.contains(h))
            .cloned()
            .collect()
    };
    let rule = |id: &str,
                messages: &[&str],
                flows: &[&str],
                keys: Vec<String>,
                permission: &str| {
        json!({ "id": id, "messages": messages, "flows": flows, "key_exprs": keys, "permission": permission })
    };
    let operator = std::slice::from_ref(&lab.coordinator);
    // (rule, the policy's id, the subjects it denies)
    let mut denials = vec![
        (
            rule(
                "operator",
                &["put"],
                &["ingress"],
                vec![
                    "aibmi/*/control/stop".into(),
                    "aibmi/*/control/resume".into(),
                    format!("aibmi-lab/{}/job/**", lab.lab),
                ],
                "deny",
            ),
            "stop, resume and jobs only from the operator's host".to_owned(),
            but(operator),
        ),
        (
            rule(
                "fault",
                &["put"],
                &["ingress"],
                vec!["aibmi/*/control/fault".into()],
                "deny",
            ),
            "faults only where the lab enables them, from the operator's host".to_owned(),
            if lab.fault_injection {
                but(operator)
            } else {
                hosts.clone()
            },
        ),
    ];
    for topic in data_topics() {
        let (publishers, takers) = topic_hosts(lab, &topic);
        let key = vec![format!("aibmi/*/{}", topic.suffix)];
        let (put_from, why) = if takers.iter().any(|h| h == host) {
            (
                but(&publishers),
                format!("{} only from the hosts that publish it", topic.suffix),
            )
        } else {
            (hosts.clone(), format!("no {} on this host", topic.suffix))
        };
        denials.push((
            rule(
                &format!("put:{}", topic.suffix),
                &["put"],
                &["ingress"],
                key.clone(),
                "deny",
            ),
            why,
            put_from,
        ));
        denials.push((
            rule(
                &format!("send:{}", topic.suffix),
                &["put"],
                &["egress"],
                key,
                "deny",
            ),
            format!("{} only to the hosts that take it", topic.suffix),
            but(&takers),
        ));
    }
    denials.retain(|(_, _, subjects)| !subjects.is_empty());
    let mut rules = vec![rule(
        "lab-host",
        &MESSAGES,
        &["ingress", "egress"],
        vec!["**".into()],
        "allow",
    )];
    let mut policies =
        vec![json!({ "id": "every lab host", "rules": ["lab-host"], "subjects": hosts })];
    for (rule, id, subjects) in denials {
        policies.push(json!({ "id": id, "rules": [rule["id"].clone()], "subjects": subjects }));
        rules.push(rule);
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
            subjects(&acl, "put:arm/command"),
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
    fn each_topic_is_put_by_its_publishers_hosts_and_sent_to_its_takers_hosts() {
        let lab = lab();
        let (publishers, takers) = topic_hosts(&lab, &aibmi_proto::keys::EEG_RAW);
        assert_eq!(publishers, ["amp-pc"]);
        assert_eq!(takers, ["amp-pc", "decode-pc", "display-pc"]);
        // robot-pc takes no raw EEG: from no one; amp-pc does not send it there
        let robot = access_control(&lab, "robot-pc");
        assert_eq!(subjects(&robot, "put:eeg/raw").len(), 4);
        assert_eq!(
            subjects(&access_control(&lab, "amp-pc"), "send:eeg/raw"),
            ["robot-pc"]
        );
        let decode = access_control(&lab, "decode-pc");
        assert_eq!(
            subjects(&decode, "put:eeg/raw"),
            ["decode-pc", "display-pc", "robot-pc"]
        );
        // the screen: from the referee's host only, to the hosts whose actors watch it (not robot-pc)
        assert_eq!(
            subjects(&decode, "put:task/state"),
            ["amp-pc", "decode-pc", "robot-pc"]
        );
        let display = access_control(&lab, "display-pc");
        assert_eq!(subjects(&display, "send:task/state"), ["robot-pc"]);
        // the arm's statuses come from robot-pc alone, and reach the referee's host
        assert_eq!(
            subjects(&display, "put:arm/status"),
            ["amp-pc", "decode-pc", "display-pc"]
        );
        assert!(
            subjects(&robot, "send:arm/status")
                .iter()
                .all(|h| h != "display-pc")
        );
    }
}
