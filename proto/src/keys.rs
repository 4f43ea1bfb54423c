//! Every Zenoh key expression of AI-BMI, with the quality of service of its topic.
//!
//! A session's keys all live under `aibmi/<session>/`. Topics are declared here once; actors refer to
//! them by constant, never by string.

use crate::Kind;

/// How a topic is delivered. Links are TCP (or TLS), so no message is ever lost on the wire; what differs
/// per topic is what happens under congestion. (Zenoh 1.x has a per-publisher reliability setting only in
/// its unstable API, where it merely picks UDP over TCP links; AI-BMI deploys no UDP links.)
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// Under congestion, block the publisher (`true`: reliable end to end, nothing lost) or drop the
    /// message (`false`: best effort, the newest wins).
    pub block: bool,
    /// Send immediately without batching (lowest latency).
    pub express: bool,
}

impl Qos {
    /// EEG, commands, control: nothing may be lost; the publisher waits instead.
    pub const RELIABLE: Qos = Qos {
        block: true,
        express: true,
    };
    /// Previews (camera frames for the viewer): newest wins, drop under congestion.
    pub const BEST_EFFORT: Qos = Qos {
        block: false,
        express: false,
    };
}

/// A topic: its key suffix under the session prefix, the message kind it carries and its delivery.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Topic {
    /// Key suffix, e.g. `eeg/raw`.
    pub suffix: &'static str,
    /// The one message kind published on it.
    pub kind: Kind,
    /// Delivery.
    pub qos: Qos,
    /// One key per publishing actor: the actor's name is appended as the last key chunk
    /// (`status/rejections/dsp`), so that every publisher has its own key.
    pub per_actor: bool,
}

/// Raw EEG chunks from the amplifier.
pub const EEG_RAW: Topic = Topic {
    suffix: "eeg/raw",
    kind: Kind::RawChunk,
    qos: Qos::RELIABLE,
    per_actor: false,
};
/// Raw stream description from the amplifier.
pub const EEG_INFO: Topic = Topic {
    suffix: "eeg/info",
    kind: Kind::StreamInfo,
    qos: Qos::RELIABLE,
    per_actor: false,
};
/// End of the raw stream.
pub const EEG_END: Topic = Topic {
    suffix: "eeg/end",
    kind: Kind::EndOfStream,
    qos: Qos::RELIABLE,
    per_actor: false,
};
/// Decoder windows from the DSP.
pub const DSP_WINDOW: Topic = Topic {
    suffix: "dsp/window",
    kind: Kind::EegWindow,
    qos: Qos::RELIABLE,
    per_actor: false,
};
/// Window layout from the DSP.
pub const DSP_INFO: Topic = Topic {
    suffix: "dsp/info",
    kind: Kind::DspInfo,
    qos: Qos::RELIABLE,
    per_actor: false,
};
/// Artefact flags from the DSP.
pub const DSP_ARTEFACTS: Topic = Topic {
    suffix: "dsp/artefacts",
    kind: Kind::Artefacts,
    qos: Qos::RELIABLE,
    per_actor: false,
};
/// Gaps in the DSP output.
pub const DSP_GAP: Topic = Topic {
    suffix: "dsp/gap",
    kind: Kind::StreamGap,
    qos: Qos::RELIABLE,
    per_actor: false,
};
/// End of the DSP output (after the raw stream ended).
pub const DSP_END: Topic = Topic {
    suffix: "dsp/end",
    kind: Kind::EndOfStream,
    qos: Qos::RELIABLE,
    per_actor: false,
};
/// The operator ends the session (Ctrl-C on any host): sources end their streams, the rest finishes
/// as the ends arrive.
pub const CONTROL_STOP: Topic = Topic {
    suffix: "control/stop",
    kind: Kind::EndOfStream,
    qos: Qos::RELIABLE,
    per_actor: false,
};
/// Fault injection requests (tests).
pub const CONTROL_FAULT: Topic = Topic {
    suffix: "control/fault",
    kind: Kind::FaultInjection,
    qos: Qos::RELIABLE,
    per_actor: false,
};
/// A lost host's share was restarted: the loop goes on past the messages of the lost time (the lab's
/// coordinator publishes it).
pub const CONTROL_RESUME: Topic = Topic {
    suffix: "control/resume",
    kind: Kind::Resume,
    qos: Qos::RELIABLE,
    per_actor: false,
};
/// Rejected-input counts of every actor.
pub const STATUS_REJECTIONS: Topic = Topic {
    suffix: "status/rejections",
    kind: Kind::RejectionReport,
    qos: Qos::RELIABLE,
    per_actor: true,
};
/// Actor lifecycle events from the supervisors.
pub const STATUS_ACTORS: Topic = Topic {
    suffix: "status/actors",
    kind: Kind::ActorEvent,
    qos: Qos::RELIABLE,
    per_actor: true,
};

/// The decoder's output, one per closed-loop tick.
pub const DECODER_OUTPUT: Topic = Topic {
    suffix: "decoder/output",
    kind: Kind::DecoderOutput,
    qos: Qos::RELIABLE,
    per_actor: false,
};
/// New Kalman filter parameters from the CLDA trainer (applied by the decoder at the next tick).
pub const CLDA_PARAMS: Topic = Topic {
    suffix: "clda/params",
    kind: Kind::DecoderParams,
    qos: Qos::RELIABLE,
    per_actor: false,
};
/// The task referee's state after each tick.
pub const TASK_STATE: Topic = Topic {
    suffix: "task/state",
    kind: Kind::TaskState,
    qos: Qos::RELIABLE,
    per_actor: false,
};

/// The cursor copilot's output for each decoder output: charges, v_CP and the velocity the referee applies.
pub const COPILOT_OUTPUT: Topic = Topic {
    suffix: "copilot/output",
    kind: Kind::CopilotOutput,
    qos: Qos::RELIABLE,
    per_actor: false,
};

/// The robot referee's command to the arm driver, one per tick.
pub const ARM_COMMAND: Topic = Topic {
    suffix: "arm/command",
    kind: Kind::ArmCommand,
    qos: Qos::RELIABLE,
    per_actor: false,
};
/// The arm after each tick.
pub const ARM_STATUS: Topic = Topic {
    suffix: "arm/status",
    kind: Kind::ArmStatus,
    qos: Qos::RELIABLE,
    per_actor: false,
};
/// The simulated table's truth after each tick (simulation only).
pub const SIM_WORLD: Topic = Topic {
    suffix: "sim/world",
    kind: Kind::SimWorld,
    qos: Qos::RELIABLE,
    per_actor: false,
};
/// What vision tracks, one per tick.
pub const VISION_DETECTIONS: Topic = Topic {
    suffix: "vision/detections",
    kind: Kind::Detections,
    qos: Qos::RELIABLE,
    per_actor: false,
};
/// Camera frames for the viewer: newest wins.
pub const VISION_FRAME: Topic = Topic {
    suffix: "vision/frame",
    kind: Kind::CameraFrame,
    qos: Qos::BEST_EFFORT,
    per_actor: false,
};

/// Every data topic above (liveliness keys are not topics).
pub const ALL_TOPICS: [Topic; 22] = [
    EEG_RAW,
    EEG_INFO,
    EEG_END,
    DSP_WINDOW,
    DSP_END,
    DSP_INFO,
    DSP_ARTEFACTS,
    DSP_GAP,
    CONTROL_FAULT,
    CONTROL_STOP,
    CONTROL_RESUME,
    STATUS_REJECTIONS,
    STATUS_ACTORS,
    DECODER_OUTPUT,
    CLDA_PARAMS,
    TASK_STATE,
    COPILOT_OUTPUT,
    ARM_COMMAND,
    ARM_STATUS,
    SIM_WORLD,
    VISION_DETECTIONS,
    VISION_FRAME,
];

/// The topics of the session's data: all but the control topics and each actor's status topics.
pub fn data_topics() -> impl Iterator<Item = Topic> {
    ALL_TOPICS
        .into_iter()
        .filter(|t| !t.per_actor && !t.suffix.starts_with("control/"))
}

/// The topic with this key suffix, if any (`status/rejections/dsp` -> the rejections topic).
pub fn topic_by_suffix(suffix: &str) -> Option<Topic> {
    ALL_TOPICS.into_iter().find(|t| {
        if t.per_actor {
            suffix
                .strip_prefix(t.suffix)
                .and_then(|rest| rest.strip_prefix('/'))
                .is_some_and(|actor| !actor.is_empty() && !actor.contains('/'))
        } else {
            t.suffix == suffix
        }
    })
}

/// A session name that cannot be one chunk of a key expression.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("session name {0:?} is not a single key chunk (no /, *, $, ?, # or blanks)")]
pub struct BadSessionName(pub String);

/// Key expressions of one session (`aibmi/<session>/...`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SessionKeys {
    session: String,
}

impl SessionKeys {
    /// Keys for the named session. The name must be a single key chunk: no `/`, `*`, `$`, `?`, `#` or blanks.
    pub fn new(session: &str) -> Result<SessionKeys, BadSessionName> {
        let bad = |c: char| "/*$?#".contains(c) || c.is_whitespace();
        if session.is_empty() || session.chars().any(bad) {
            return Err(BadSessionName(session.to_owned()));
        }
        Ok(SessionKeys {
            session: session.to_owned(),
        })
    }

    /// The session name.
    pub fn session(&self) -> &str {
        &self.session
    }

    /// Full key of a topic: `aibmi/<session>/<suffix>`. For a per-actor topic this is the wildcard over
    /// all actors; use [`SessionKeys::topic_of`] to publish.
    pub fn topic(&self, topic: &Topic) -> String {
        if topic.per_actor {
            format!("aibmi/{}/{}/*", self.session, topic.suffix)
        } else {
            format!("aibmi/{}/{}", self.session, topic.suffix)
        }
    }

    /// Key an actor publishes a topic on: `aibmi/<session>/<suffix>`, plus `/<actor>` for per-actor topics.
    pub fn topic_of(&self, topic: &Topic, actor: &str) -> String {
        if topic.per_actor {
            format!("aibmi/{}/{}/{}", self.session, topic.suffix, actor)
        } else {
            format!("aibmi/{}/{}", self.session, topic.suffix)
        }
    }

    /// The wildcard matching every topic of the session (what the recorder subscribes to).
    pub fn all(&self) -> String {
        format!("aibmi/{}/**", self.session)
    }

    /// Liveliness token key of an actor of kind `kind`: `aibmi/<session>/alive/<kind>/<actor>` (the
    /// kind in the key lets a lab's access control take a host's tokens only for the kinds it runs).
    pub fn alive(&self, kind: &str, actor: &str) -> String {
        format!("aibmi/{}/alive/{kind}/{actor}", self.session)
    }

    /// Wildcard over every liveliness token of the session.
    pub fn alive_all(&self) -> String {
        format!("aibmi/{}/alive/*/*", self.session)
    }

    /// The actor's name in one of the session's liveliness token keys, if it is one.
    pub fn alive_name<'k>(&self, key: &'k str) -> Option<&'k str> {
        let rest = self.suffix_of(key)?.strip_prefix("alive/")?;
        rest.split_once('/').map(|(_, name)| name)
    }

    /// The topic suffix of a full key of this session (`aibmi/s/eeg/raw` -> `eeg/raw`), if it is one.
    pub fn suffix_of<'k>(&self, key: &'k str) -> Option<&'k str> {
        key.strip_prefix("aibmi/")?
            .strip_prefix(self.session.as_str())?
            .strip_prefix('/')
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_built_under_the_session_prefix() {
        let keys = SessionKeys::new("s1").unwrap();
        assert_eq!(keys.topic(&EEG_RAW), "aibmi/s1/eeg/raw");
        assert_eq!(keys.all(), "aibmi/s1/**");
        assert_eq!(keys.alive("dsp", "dsp"), "aibmi/s1/alive/dsp/dsp");
        assert_eq!(keys.alive_name("aibmi/s1/alive/arm/left"), Some("left"));
        assert_eq!(keys.alive_name("aibmi/s2/alive/arm/left"), None);
        assert_eq!(keys.suffix_of("aibmi/s1/dsp/window"), Some("dsp/window"));
        assert_eq!(keys.suffix_of("aibmi/s2/dsp/window"), None);
    }

    #[test]
    fn bad_session_names_are_refused() {
        for name in ["", "a/b", "a*", "a b", "$x"] {
            assert!(SessionKeys::new(name).is_err(), "{name:?} accepted");
        }
    }

    #[test]
    fn every_kind_of_topic_is_unique_and_suffixes_resolve() {
        for t in ALL_TOPICS {
            let keys = SessionKeys::new("s").unwrap();
            let key = keys.topic_of(&t, "dsp");
            assert_eq!(
                topic_by_suffix(keys.suffix_of(&key).unwrap()),
                Some(t),
                "{key}"
            );
        }
        assert_eq!(topic_by_suffix("status/rejections"), None);
        assert_eq!(topic_by_suffix("status/rejections/a/b"), None);
        assert_eq!(topic_by_suffix("eeg/raw/x"), None);
    }
}
