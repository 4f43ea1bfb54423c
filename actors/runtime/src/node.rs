//! The interface an actor crate implements: a synchronous [`Node`] that turns input messages into
//! output messages, with no Zenoh or ractor in it.

use aibmi_proto::{AnyMessage, Envelope, Message, Topic};
use std::any::Any;
use std::sync::Arc;
use std::time::Duration;

/// State a node leaves behind for its next life after a restart (downcast by its own factory).
pub type Checkpoint = Arc<dyn Any + Send + Sync>;

/// What a node listens to.
#[derive(Debug, Clone, PartialEq)]
pub enum Inputs {
    /// These topics of the session.
    Topics(Vec<Topic>),
    /// Every topic of the session (`aibmi/<session>/**`): the recorder.
    Everything,
}

/// One received, decoded, checked message.
#[derive(Debug)]
pub struct Received<'a> {
    /// Full key it arrived on.
    pub key: &'a str,
    /// Its topic.
    pub topic: Topic,
    /// The bytes as they arrived (the recorder stores these).
    pub bytes: &'a [u8],
    /// The decoded message.
    pub message: &'a Envelope<AnyMessage>,
}

/// What the runtime does next with a node.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Call [`Node::tick`] again as soon as pending input has been handled (a source streaming at full speed).
    Continue,
    /// Call [`Node::tick`] after this long (a paced source).
    After(Duration),
    /// Wait for input.
    Wait,
    /// The node has finished its work: stop it normally (it is not restarted).
    Done,
}

/// Why a node could not handle something.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// The input was well-formed but unusable (wrong shape for this stream, out of range): counted and
    /// logged as a rejection; the node keeps running.
    #[error("rejected input: {0}")]
    Rejected(String),
    /// The node cannot go on: the actor fails and its supervisor restarts it.
    #[error("{0}")]
    Fatal(String),
}

/// Messages a node wants published, collected while it runs and sent by the runtime afterwards.
#[derive(Debug, Default)]
pub struct Outbox {
    pub(crate) items: Vec<(Topic, u64, Vec<u8>)>,
    pub(crate) error: Option<String>,
}

impl Outbox {
    /// Queues `body` on `topic`, stamped with `sample_index` (the session clock).
    pub fn publish<T: Message>(&mut self, topic: &Topic, sample_index: u64, body: &T) {
        if topic.kind != T::KIND {
            self.error = Some(format!(
                "{:?} published on {} which carries {:?}",
                T::KIND,
                topic.suffix,
                topic.kind
            ));
            return;
        }
        let header = aibmi_proto::Header::new(T::KIND, sample_index);
        match aibmi_proto::encode(&header, body) {
            Ok(bytes) => self.items.push((*topic, sample_index, bytes)),
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    /// Number of queued messages.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// True when nothing is queued.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// The queued messages, decoded, with their topics' suffixes (for a node's tests); a message the
    /// node could not queue is an error.
    pub fn decoded(&self) -> Result<Vec<(&'static str, Envelope<AnyMessage>)>, String> {
        if let Some(e) = &self.error {
            return Err(e.clone());
        }
        self.items
            .iter()
            .map(|(topic, _, bytes)| {
                aibmi_proto::decode_any(bytes)
                    .map(|m| (topic.suffix, m))
                    .map_err(|e| e.to_string())
            })
            .collect()
    }
}

/// Hands `body` on `topic` at `sample_index` to `node` as the runtime would, outside it (for testing a
/// node alone, without Zenoh); returns the node's flow and what it published.
pub fn deliver<T: Message>(
    node: &mut dyn Node,
    topic: &Topic,
    sample_index: u64,
    body: &T,
) -> Result<(Flow, Outbox), NodeError> {
    let bytes = aibmi_proto::encode(&aibmi_proto::Header::new(T::KIND, sample_index), body)
        .map_err(|e| NodeError::Fatal(e.to_string()))?;
    let message = aibmi_proto::decode_any(&bytes).map_err(|e| NodeError::Fatal(e.to_string()))?;
    let key = format!("test/{}", topic.suffix);
    let mut out = Outbox::default();
    let flow = node.on_message(
        &Received {
            key: &key,
            topic: *topic,
            bytes: &bytes,
            message: &message,
        },
        &mut out,
    )?;
    Ok((flow, out))
}

/// What a node is told about itself when it is built.
#[derive(Debug, Clone)]
pub struct NodeContext {
    /// Actor name (manifest key).
    pub name: String,
    /// Session name.
    pub session: String,
    /// The session clock (raw sample rate, tick): the one value of the tick every node reads.
    pub clock: aibmi_proto::Clock,
    /// 0 on first start, +1 per restart.
    pub epoch: u32,
    /// After a restart: the sample index of the last message the previous life began to handle
    /// (the one it failed on, lost, if it failed in `on_message`). A node that peers wait on can answer
    /// it, so that a lock-step goes on (the referee does). `None` on first start.
    pub last_sample: Option<u64>,
    /// True in the first life of a share that a lab's coordinator started again mid-block (its host
    /// came back): the node has no checkpoint, its state is what was on disk, and the loop resumes
    /// past the lost messages ([`Node::on_resume`]).
    pub resumed_share: bool,
}

/// An actor's algorithm behind the runtime. Implementations are plain synchronous code.
///
/// What it subscribes to and may publish is its kind's [`crate::Ports`], declared beside the node and
/// carried by its [`NodeSpec`].
pub trait Node: Send + 'static {
    /// Actors that must be alive before the node starts ticking, and gone before it is considered finished
    /// (a source waits for its consumers). Default: none.
    fn wait_for(&self) -> Vec<String> {
        Vec::new()
    }

    /// Called once the node is subscribed and its peers in [`Node::wait_for`] are alive.
    fn start(&mut self, _out: &mut Outbox) -> Result<Flow, NodeError> {
        Ok(Flow::Wait)
    }

    /// Handles one input message.
    fn on_message(&mut self, input: &Received<'_>, out: &mut Outbox) -> Result<Flow, NodeError>;

    /// The operator asked the session to stop (the `control/stop` topic). Sources end their stream here;
    /// the default keeps going until the node's inputs end.
    fn on_stop(&mut self, _out: &mut Outbox) -> Result<Flow, NodeError> {
        Ok(Flow::Wait)
    }

    /// A lab host's share was restarted and the loop goes on past the messages of the lost time (the
    /// `control/resume` topic). The default does nothing.
    fn on_resume(
        &mut self,
        _resume: &aibmi_proto::Resume,
        _out: &mut Outbox,
    ) -> Result<Flow, NodeError> {
        Ok(Flow::Wait)
    }

    /// Produces output without input (sources). Called when the last [`Flow`] asked for it.
    fn tick(&mut self, _out: &mut Outbox) -> Result<Flow, NodeError> {
        Ok(Flow::Wait)
    }

    /// State to hand to the next life of this node if it is restarted (called after every message).
    fn checkpoint(&self) -> Option<Checkpoint> {
        None
    }

    /// The sample index the node has reached, for fault injection on sources (which get no input).
    fn position(&self) -> Option<u64> {
        None
    }

    /// Called when the node stops normally (flush files). Not called after a panic.
    fn finish(&mut self, _out: &mut Outbox) -> Result<(), NodeError> {
        Ok(())
    }
}

/// Builds a node for one life: the context and the checkpoint of the previous life, if any.
pub type NodeFactory = Arc<
    dyn Fn(&NodeContext, Option<Checkpoint>) -> Result<Box<dyn Node>, crate::BuildError>
        + Send
        + Sync,
>;

/// How to run one actor.
#[derive(Clone)]
pub struct NodeSpec {
    /// Actor name, unique in the session.
    pub name: String,
    /// Its kind (`dsp`, `arm`, ...): in its liveliness token's key.
    pub kind: String,
    /// The topics it takes and publishes.
    pub ports: crate::Ports,
    /// Builds the node (on start and on every restart).
    pub factory: NodeFactory,
    /// Make the actor panic when it first reaches this sample index (fault-injection tests).
    pub fault_at_sample: Option<u64>,
    /// Make the actor freeze when it first reaches this sample index: alive, handling nothing more, as
    /// an actor stuck in a loop or a driver call would (stall rehearsals and tests).
    pub hang_at_sample: Option<u64>,
    /// Arm a fault when `control/fault` names this actor (fault-injection tests). Off, such a message is
    /// refused and counted as a rejection: a peer cannot crash the actor from the network.
    pub remote_faults: bool,
    /// The life the actor starts in: 0, or more for a share a lab's coordinator restarted on a host
    /// that came back (its nodes see `epoch > 0` and no checkpoint: their state is what was on disk).
    pub first_epoch: u32,
}

impl std::fmt::Debug for NodeSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NodeSpec")
            .field("name", &self.name)
            .field("kind", &self.kind)
            .field("ports", &self.ports)
            .field("fault_at_sample", &self.fault_at_sample)
            .field("hang_at_sample", &self.hang_at_sample)
            .field("remote_faults", &self.remote_faults)
            .field("first_epoch", &self.first_epoch)
            .finish()
    }
}
