//! Actor kinds: what each kind of actor is called, which topics it takes and publishes, and how its node is
//! built. Each actor crate declares its kinds here once; the manifest loader, the runtime's subscriptions
//! and the docs' table of kinds all read the declaration.

use crate::node::{Inputs, NodeFactory, NodeSpec};
use aibmi_proto::Topic;

/// The topics an actor exchanges with its session, derived from its configuration.
///
/// The runtime subscribes to exactly `needs` and `may_take` (or to everything) and refuses a publication on
/// a topic outside `publishes`, so the declaration cannot drift from what the actor does.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Ports {
    /// Inputs it cannot work without: a deployment must have an actor that publishes each.
    pub needs: Vec<Topic>,
    /// Inputs it takes when some actor publishes them and does without otherwise (end markers, optional
    /// parameters).
    pub may_take: Vec<Topic>,
    /// It listens to every topic of the session (the recorder); `needs` and `may_take` are then empty.
    pub everything: bool,
    /// The topics it publishes, and the only ones it may.
    pub publishes: Vec<Topic>,
}

impl Ports {
    /// Ports with the given needed inputs and outputs, and nothing optional.
    pub fn new(needs: &[Topic], publishes: &[Topic]) -> Ports {
        Ports {
            needs: needs.to_vec(),
            publishes: publishes.to_vec(),
            ..Ports::default()
        }
    }

    /// Adds inputs taken when they are published.
    pub fn may_take(mut self, topics: &[Topic]) -> Ports {
        self.may_take.extend_from_slice(topics);
        self
    }

    /// Ports of an actor that hears every topic of its session and publishes `publishes`.
    pub fn everything(publishes: &[Topic]) -> Ports {
        Ports {
            everything: true,
            publishes: publishes.to_vec(),
            ..Ports::default()
        }
    }

    /// True when the actor takes `topic` (listed, or every topic).
    pub fn takes(&self, topic: &Topic) -> bool {
        self.everything || self.needs.contains(topic) || self.may_take.contains(topic)
    }

    /// The first topic these ports take or publish that `any` does not, in words (`takes eeg/raw`),
    /// or `None` when `any` covers them.
    pub fn outside(&self, any: &Ports) -> Option<String> {
        if self.everything && !any.everything {
            return Some("takes every topic".to_owned());
        }
        let taken = self.needs.iter().chain(&self.may_take);
        if let Some(t) = taken.into_iter().find(|t| !any.takes(t)) {
            return Some(format!("takes {}", t.suffix));
        }
        self.publishes
            .iter()
            .find(|t| !any.publishes.contains(t))
            .map(|t| format!("publishes {}", t.suffix))
    }

    /// What the runtime subscribes to.
    pub fn inputs(&self) -> Inputs {
        if self.everything {
            Inputs::Everything
        } else {
            Inputs::Topics(self.needs.iter().chain(&self.may_take).copied().collect())
        }
    }
}

/// A kind of actor, as a manifest names it (`kind = "dsp"`).
pub trait ActorKind {
    /// The name manifests use.
    const NAME: &'static str;
    /// One line on what it does, for the docs' table of kinds.
    const SUMMARY: &'static str;
    /// Its configuration (a manifest's `[actors.NAME.config]` table).
    type Config: serde::de::DeserializeOwned
        + serde::Serialize
        + Clone
        + std::fmt::Debug
        + Send
        + Sync
        + 'static;

    /// The configuration used when a manifest gives none, or `None` (the default) when one must be
    /// written.
    fn default_config() -> Option<Self::Config> {
        None
    }

    /// The topics an actor so configured takes and publishes.
    fn ports(config: &Self::Config) -> Ports;

    /// Every topic an actor of this kind may take or publish, whatever its configuration: the union of
    /// [`ActorKind::ports`] over all of them. A secured lab's access control is made from it when a
    /// host's agent starts, before any block is configured, so a configuration whose ports it does not
    /// cover is refused by the manifest loader.
    fn any_ports() -> Ports;

    /// Refuses a configuration whose restated tick or raw rate disagrees with the session's clock, naming
    /// both values. The manifest loader calls it, and so does every node's factory with the clock of its
    /// context. Default: the kind restates neither.
    fn check_clock(
        _config: &Self::Config,
        _clock: &aibmi_proto::Clock,
    ) -> Result<(), aibmi_proto::ClockMismatch> {
        Ok(())
    }

    /// What the host lacks to run an actor so configured (a library, a device, a build feature, an
    /// address that answers), in words. A lab's agent checks it before a block starts there, so that a
    /// missing camera is reported before the participant sits down, not half-way. Default: nothing.
    fn check_host(_config: &Self::Config) -> Result<(), String> {
        Ok(())
    }

    /// Builds its node, on start and on every restart. The node takes the tick and the raw rate from its
    /// context's clock, never from the configuration.
    fn factory(config: Self::Config) -> NodeFactory;

    /// How to run one actor of this kind: its factory refuses a clock the configuration disagrees with.
    fn spec(name: &str, config: Self::Config, fault_at_sample: Option<u64>) -> NodeSpec
    where
        Self: 'static,
    {
        let ports = Self::ports(&config);
        let build = Self::factory(config.clone());
        let factory: NodeFactory = std::sync::Arc::new(move |ctx, checkpoint| {
            Self::check_clock(&config, &ctx.clock)?;
            build(ctx, checkpoint)
        });
        NodeSpec {
            name: name.to_owned(),
            kind: Self::NAME.to_owned(),
            ports,
            factory,
            fault_at_sample,
            hang_at_sample: None,
            first_epoch: 0,
            remote_faults: false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use aibmi_proto::keys::{ARM_COMMAND, DECODER_OUTPUT, EEG_RAW, TASK_STATE};

    #[test]
    fn ports_outside_their_kind_s_any_ports_name_the_first_topic() {
        let any = Ports::new(&[DECODER_OUTPUT], &[TASK_STATE]).may_take(&[EEG_RAW]);
        assert_eq!(Ports::new(&[EEG_RAW], &[TASK_STATE]).outside(&any), None);
        assert_eq!(
            Ports::new(&[DECODER_OUTPUT], &[ARM_COMMAND]).outside(&any),
            Some("publishes arm/command".into())
        );
        assert_eq!(
            Ports::new(&[ARM_COMMAND], &[]).outside(&any),
            Some("takes arm/command".into())
        );
        assert_eq!(
            Ports::everything(&[]).outside(&any),
            Some("takes every topic".into())
        );
        assert_eq!(
            Ports::new(&[ARM_COMMAND], &[]).outside(&Ports::everything(&[])),
            None
        );
    }
}
