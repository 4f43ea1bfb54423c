//! The AI-BMI runtime: every actor is a ractor actor whose inputs and outputs are Zenoh subscribers and
//! publishers, under a supervisor that restarts what fails.
//!
//! Actor crates implement [`Node`] (plain, synchronous, no Zenoh or ractor in sight), declare each kind of
//! actor they offer as an [`ActorKind`] (its name, config, [`Ports`] and factory), and hand a [`NodeSpec`]
//! to [`run_nodes`]. This crate is the only one that depends on Zenoh directly.
//!
//! What the runtime guarantees for every node:
//! - input arrives decoded and checked; garbage, wrong versions and wrong kinds are counted, logged and
//!   published as [`aibmi_proto::RejectionReport`], never handed to the node;
//! - input from all of a node's topics reaches it in arrival order, one message at a time, and the
//!   subscriber waits while the node is busy (backpressure to the publisher, nothing dropped); the queue
//!   outlives a restart, so a failure loses at most the message that was being handled;
//! - a liveliness token `aibmi/<session>/alive/<kind>/<name>` exists while the node is alive;
//! - when the node panics or fails, its supervisor restarts it with backoff, its config and its last
//!   checkpoint, and publishes an [`aibmi_proto::ActorEvent`]; too many failures in a window escalate.
#![deny(missing_docs)]

mod end_watch;
mod error;
mod kind;
mod lab;
mod liveliness;
mod lockstep;
mod node;
mod node_actor;
mod part_file;
pub mod refusals;
mod rejections;
mod session;
mod supervisor;
pub mod transfer;

pub use end_watch::EndWatch;
pub use error::{BuildError, RuntimeError};
pub use kind::{ActorKind, Ports};
pub use lab::{
    AgentHello, AgentPresence, LabKeys, agent_alive, announce_agent, announce_coordinator,
    ask_agent, refuse_second_agent, token_alive, watch_agents, watch_token,
};
pub use liveliness::{alive_actors, wait_until_alive, wait_until_gone};
pub use lockstep::LockStep;
pub use node::{
    Checkpoint, Flow, Inputs, Node, NodeContext, NodeError, NodeFactory, NodeSpec, Outbox,
    Received, deliver,
};
pub use node_actor::AbortOnDrop;
pub use part_file::{newest_part, next_part, part_path};
pub use session::{TlsFiles, ZENOH_FEATURES, ZenohConfig, linked_peers, open_session};
pub use supervisor::{RestartPolicy, RunReport, run_nodes, run_nodes_until};

/// Re-exported so that tests and tools can publish raw bytes without depending on Zenoh themselves.
pub use zenoh::Session;

/// A live subscription: samples arrive while it is kept.
pub type Subscription = zenoh::pubsub::Subscriber<()>;

/// A liveliness token on the network; dropping it withdraws it.
pub type Token = zenoh::liveliness::LivelinessToken;

/// Publishes raw bytes on a key (tests, tools). Reliable, blocking.
pub async fn publish_raw(session: &Session, key: &str, bytes: Vec<u8>) -> Result<(), RuntimeError> {
    session
        .put(key, bytes)
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .await
        .map_err(|e| RuntimeError::Zenoh(e.to_string()))
}

/// Subscribes to a key expression and forwards `(key, bytes)` of every sample into a channel (tests, tools).
/// Keep the returned guard alive as long as samples are wanted.
pub async fn subscribe_raw(
    session: &Session,
    key_expr: &str,
) -> Result<(Subscription, flume::Receiver<(String, Vec<u8>)>), RuntimeError> {
    let (tx, rx) = flume::unbounded();
    let sub = session
        .declare_subscriber(key_expr.to_owned())
        .callback(move |s: zenoh::sample::Sample| {
            let _ = tx.send((
                s.key_expr().as_str().to_owned(),
                s.payload().to_bytes().into_owned(),
            ));
        })
        .await
        .map_err(|e| RuntimeError::Zenoh(e.to_string()))?;
    Ok((sub, rx))
}

/// The topics of a session that some subscriber takes (tests, tools): each topic of
/// [`aibmi_proto::keys::ALL_TOPICS`] on whose key a publisher would find a matching subscriber, local or
/// remote.
pub async fn subscribed_topics(
    session: &Session,
    keys: &aibmi_proto::SessionKeys,
) -> Result<Vec<aibmi_proto::Topic>, RuntimeError> {
    let mut taken = Vec::new();
    for topic in aibmi_proto::keys::ALL_TOPICS {
        let probe = session
            .declare_publisher(keys.topic_of(&topic, "probe"))
            .await
            .map_err(|e| RuntimeError::Zenoh(e.to_string()))?;
        let status = probe
            .matching_status()
            .await
            .map_err(|e| RuntimeError::Zenoh(e.to_string()))?;
        if status.matching() {
            taken.push(topic);
        }
    }
    Ok(taken)
}
