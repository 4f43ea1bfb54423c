//! The ractor actor that runs one [`Node`]: subscriptions in, publications out, fault injection,
//! rejection counting, liveliness.

use crate::node::{
    Checkpoint, Flow, Inputs, Node, NodeContext, NodeError, NodeSpec, Outbox, Received,
};
use crate::rejections::Rejections;
use aibmi_proto::keys::{
    CONTROL_FAULT, CONTROL_RESUME, CONTROL_STOP, STATUS_REJECTIONS, topic_by_suffix,
};
use aibmi_proto::{AnyMessage, FaultKind, SessionKeys, Topic, decode_any};
use ractor::{Actor, ActorProcessingErr, ActorRef, RpcReplyPort};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};
use zenoh::Wait;
use zenoh::qos::CongestionControl;

/// Capacity of a node's input queue; a full queue makes Zenoh wait (backpressure, nothing dropped).
const INPUT_QUEUE: usize = 256;
/// How long a starting node waits for the actors it needs.
const WAIT_FOR_PEERS: Duration = Duration::from_secs(60);
/// How long a finished source waits for its consumers to finish.
const WAIT_FOR_CONSUMERS: Duration = Duration::from_secs(600);
/// Least time between two rejection reports of one actor.
const REPORT_EVERY: Duration = Duration::from_millis(50);

/// A node's subscriptions and their queue. They outlive any one life of the node, so that what arrives
/// while it is being restarted waits in the queue (and Zenoh waits when the queue is full): a restart
/// loses at most the message that was being handled when the node failed.
pub(crate) struct Inbox {
    rx: flume::Receiver<(String, Vec<u8>)>,
    _subscribers: Vec<zenoh::pubsub::Subscriber<()>>,
}

/// What a node's lives share with its supervisor: the newest checkpoint, the fault still to inject and
/// the inbox.
#[derive(Default)]
pub(crate) struct ChildShared {
    pub checkpoint: Option<Checkpoint>,
    pub fault_at: Option<(u64, FaultKind)>,
    pub hang_at: Option<u64>,
    pub inbox: Option<Inbox>,
    /// The sample index of the last input message a life began to handle.
    pub last_sample: Option<u64>,
    /// The input message a life is handling (key, bytes), and whether it is already the second try:
    /// a life that fails on it leaves it to the next, which handles it once more before anything
    /// else. A message that fails its actor twice is dropped and counted (`failed_twice`).
    pub in_flight: Option<(String, Vec<u8>, bool)>,
}

pub(crate) struct NodeArgs {
    pub spec: NodeSpec,
    pub session: zenoh::Session,
    pub keys: SessionKeys,
    pub clock: aibmi_proto::Clock,
    pub epoch: u32,
    pub shared: Arc<Mutex<ChildShared>>,
}

pub(crate) enum NodeMsg {
    Input {
        key: String,
        bytes: Vec<u8>,
        done: RpcReplyPort<()>,
    },
    Tick,
    FlushReport,
}

pub(crate) struct NodeState {
    name: String,
    node: Box<dyn Node>,
    keys: SessionKeys,
    publishers: HashMap<String, zenoh::pubsub::Publisher<'static>>,
    session: zenoh::Session,
    hears_everything: bool,
    /// `control/fault` may arm a fault in this node ([`crate::NodeSpec::remote_faults`]).
    remote_faults: bool,
    /// What the node's kind declares it publishes (besides the runtime's own status topics).
    publishes: Vec<Topic>,
    seq: HashMap<String, u64>,
    epoch: u32,
    shared: Arc<Mutex<ChildShared>>,
    rejections: Rejections,
    last_report: Option<Instant>,
    report_scheduled: bool,
    tick_scheduled: bool,
    /// The node has closed up (its `finish` ran).
    finished: bool,
    _forwarder: AbortOnDrop,
    _token: zenoh::liveliness::LivelinessToken,
}

/// A task aborted when this is dropped.
pub struct AbortOnDrop(pub tokio::task::JoinHandle<()>);

impl Drop for AbortOnDrop {
    fn drop(&mut self) {
        self.0.abort();
    }
}

pub(crate) struct NodeActor;

/// Now, ns since the Unix epoch.
pub(crate) fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

impl NodeState {
    fn publisher_for(
        &mut self,
        topic: &Topic,
    ) -> Result<&zenoh::pubsub::Publisher<'static>, ActorProcessingErr> {
        let key = self.keys.topic_of(topic, &self.name);
        if !self.publishers.contains_key(&key) {
            let p = self
                .session
                .declare_publisher(key.clone())
                .congestion_control(if topic.qos.block {
                    CongestionControl::Block
                } else {
                    CongestionControl::Drop
                })
                .express(topic.qos.express)
                .wait()?;
            self.publishers.insert(key.clone(), p);
        }
        Ok(&self.publishers[&key])
    }

    /// Stamps and sends everything in the outbox; a node that hears everything also hears itself.
    fn flush(&mut self, mut out: Outbox) -> Result<Flow, ActorProcessingErr> {
        if let Some(e) = out.error.take() {
            return Err(format!("{}: {e}", self.name).into());
        }
        let mut flow = Flow::Wait;
        for (topic, _sample, mut bytes) in std::mem::take(&mut out.items) {
            if topic != STATUS_REJECTIONS && !self.publishes.contains(&topic) {
                return Err(format!(
                    "{}: published on {}, which its kind does not declare",
                    self.name, topic.suffix
                )
                .into());
            }
            let key = self.keys.topic_of(&topic, &self.name);
            let seq = self.seq.entry(key.clone()).or_insert(0);
            aibmi_proto::stamp(&mut bytes, now_ns(), *seq, self.epoch);
            *seq += 1;
            let echo = self.hears_everything.then(|| bytes.clone());
            let publisher = self.publisher_for(&topic)?;
            // A full local subscriber queue blocks inside put (its callback hands the thread over then).
            publisher.put(bytes).wait()?;
            if let Some(bytes) = echo {
                let message =
                    decode_any(&bytes).map_err(|e| format!("own message does not decode: {e}"))?;
                let mut echo = Outbox::default();
                let received = Received {
                    key: &key,
                    topic,
                    bytes: &bytes,
                    message: &message,
                };
                flow = merge(
                    flow,
                    self.node
                        .on_message(&received, &mut echo)
                        .map_err(|e| e.to_string())?,
                );
                if !echo.items.is_empty() {
                    return Err(format!(
                        "{}: a node that hears everything published while hearing itself",
                        self.name
                    )
                    .into());
                }
            }
        }
        Ok(flow)
    }

    fn reject(&mut self, key: &str, reason: &str, detail: &str) {
        let n = self.rejections.count(key, reason);
        if n.is_power_of_two() || n.is_multiple_of(1000) {
            tracing::warn!(actor = %self.name, %key, %reason, count = n, "rejected input: {detail}");
        }
    }

    fn maybe_report(&mut self, myself: &ActorRef<NodeMsg>) -> Result<(), ActorProcessingErr> {
        if !self.rejections.is_dirty() {
            return Ok(());
        }
        let due = self.last_report.is_none_or(|t| t.elapsed() >= REPORT_EVERY);
        if due {
            let report = self.rejections.take_report(&self.name);
            let mut out = Outbox::default();
            out.publish(&STATUS_REJECTIONS, 0, &report);
            self.last_report = Some(Instant::now());
            self.flush(out)?;
        } else if !self.report_scheduled {
            self.report_scheduled = true;
            myself.send_after(REPORT_EVERY, || NodeMsg::FlushReport);
        }
        Ok(())
    }

    fn save_checkpoint(&mut self) {
        if let Some(cp) = self.node.checkpoint() {
            self.shared
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .checkpoint = Some(cp);
        }
    }

    /// Notes that an input message of `sample` is about to be handled (for the next life, should this
    /// one fail on it), then injects an armed fault as [`NodeState::check_fault`] does.
    fn begin(&mut self, sample: u64) -> Result<(), ActorProcessingErr> {
        let mut shared = self.shared.lock().unwrap_or_else(|p| p.into_inner());
        shared.last_sample = Some(sample);
        self.fault_if_due(shared, sample)
    }

    /// Notes the input message about to be handled, for the next life should this one fail on it.
    fn hold(&mut self, key: &str, bytes: &[u8], retry: bool) {
        self.shared
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .in_flight = Some((key.to_owned(), bytes.to_vec(), retry));
    }

    /// The held message was handled.
    fn release_held(&mut self) {
        self.shared
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .in_flight = None;
    }

    /// True, once, when a message stamped at or past the sample the actor is to freeze at arrives.
    fn hang_due(&mut self, bytes: &[u8]) -> bool {
        let mut shared = self.shared.lock().unwrap_or_else(|p| p.into_inner());
        // the header is read only for an actor that is to freeze
        let Some(at) = shared.hang_at else {
            return false;
        };
        let due = aibmi_proto::decode_header(bytes).is_ok_and(|h| h.sample_index >= at);
        if due {
            shared.hang_at = None;
        }
        due
    }

    /// Fails (on purpose) when an armed fault's sample index has been reached: a panic, an error, or a
    /// handler that takes its time. A fault fires once: the next life of the actor does not inherit it.
    fn check_fault(&mut self, sample: u64) -> Result<(), ActorProcessingErr> {
        let shared = self.shared.lock().unwrap_or_else(|p| p.into_inner());
        self.fault_if_due(shared, sample)
    }

    fn fault_if_due(
        &self,
        mut shared: std::sync::MutexGuard<'_, ChildShared>,
        sample: u64,
    ) -> Result<(), ActorProcessingErr> {
        let Some((at, kind)) = shared.fault_at.filter(|(at, _)| sample >= *at) else {
            return Ok(());
        };
        shared.fault_at = None;
        drop(shared);
        let what = format!(
            "fault injected into {} at sample {sample} (asked for {at})",
            self.name
        );
        match kind {
            FaultKind::Panic => panic!("{what}"),
            FaultKind::Error => Err(what.into()),
            FaultKind::Slow(ms) => {
                tracing::warn!(actor = %self.name, ms, "{what}: a slow handler");
                // blocks its worker thread, as a handler stuck in a computation would
                std::thread::sleep(std::time::Duration::from_millis(u64::from(ms)));
                Ok(())
            }
        }
    }

    fn schedule(
        &mut self,
        myself: &ActorRef<NodeMsg>,
        flow: Flow,
    ) -> Result<(), ActorProcessingErr> {
        match flow {
            Flow::Continue if !self.tick_scheduled => {
                self.tick_scheduled = true;
                myself.cast(NodeMsg::Tick)?;
            }
            Flow::After(d) if !self.tick_scheduled => {
                self.tick_scheduled = true;
                myself.send_after(d, || NodeMsg::Tick);
            }
            Flow::Done => {
                // the last rejection report goes out (and to the recorder) before the node closes up
                self.maybe_report_now()?;
                let mut out = Outbox::default();
                self.finished = true;
                self.node.finish(&mut out).map_err(|e| e.to_string())?;
                self.flush(out)?;
                let wait = self.node.wait_for();
                if !wait.is_empty() {
                    let (session, keys) = (self.session.clone(), self.keys.clone());
                    if let Err(left) = crate::liveliness::wait_until_gone_blocking(
                        &session,
                        &keys,
                        &wait,
                        WAIT_FOR_CONSUMERS,
                    ) {
                        tracing::warn!(actor = %self.name, "consumers still alive after the stream ended: {left:?}");
                    }
                }
                myself.stop(Some("done".into()));
            }
            _ => {}
        }
        Ok(())
    }

    fn maybe_report_now(&mut self) -> Result<(), ActorProcessingErr> {
        if self.rejections.is_dirty() {
            let report = self.rejections.take_report(&self.name);
            let mut out = Outbox::default();
            out.publish(&STATUS_REJECTIONS, 0, &report);
            self.flush(out)?;
        }
        Ok(())
    }
}

/// Puts a received message in a node's input queue. The common case costs nothing; a full queue makes
/// the publisher wait (backpressure, never a drop), and on a Tokio worker lets Tokio move the thread's
/// other tasks elsewhere meanwhile (publishing itself then needs no hand-over).
fn enqueue(tx: &flume::Sender<(String, Vec<u8>)>, item: (String, Vec<u8>)) {
    if let Err(flume::TrySendError::Full(item)) = tx.try_send(item) {
        let on_worker = tokio::runtime::Handle::try_current()
            .is_ok_and(|h| h.runtime_flavor() == tokio::runtime::RuntimeFlavor::MultiThread);
        if on_worker {
            let _ = tokio::task::block_in_place(|| tx.send(item));
        } else {
            let _ = tx.send(item);
        }
    }
}

fn merge(a: Flow, b: Flow) -> Flow {
    match (a, b) {
        (Flow::Done, _) | (_, Flow::Done) => Flow::Done,
        (Flow::Wait, x) => x,
        (x, _) => x,
    }
}

impl Actor for NodeActor {
    type Msg = NodeMsg;
    type State = NodeState;
    type Arguments = NodeArgs;

    async fn pre_start(
        &self,
        myself: ActorRef<NodeMsg>,
        args: NodeArgs,
    ) -> Result<NodeState, ActorProcessingErr> {
        let NodeArgs {
            spec,
            session,
            keys,
            clock,
            epoch,
            shared,
        } = args;
        let (checkpoint, last_sample) = {
            let shared = shared.lock().unwrap_or_else(|p| p.into_inner());
            (shared.checkpoint.clone(), shared.last_sample)
        };
        let context = NodeContext {
            name: spec.name.clone(),
            session: keys.session().to_owned(),
            clock,
            epoch,
            last_sample: if epoch > 0 { last_sample } else { None },
            resumed_share: spec.first_epoch > 0 && epoch == spec.first_epoch,
        };
        let node =
            (spec.factory)(&context, checkpoint).map_err(|e| format!("{}: {e}", spec.name))?;

        let inputs = spec.ports.inputs();
        let hears_everything = inputs == Inputs::Everything;
        let mut input_keys = match &inputs {
            Inputs::Everything => vec![keys.all()],
            Inputs::Topics(topics) => topics.iter().map(|t| keys.topic(t)).collect(),
        };
        if !hears_everything {
            input_keys.push(keys.topic(&CONTROL_FAULT));
            input_keys.push(keys.topic(&CONTROL_STOP));
            input_keys.push(keys.topic(&CONTROL_RESUME));
        }
        let own_keys: Vec<String> = spec
            .ports
            .publishes
            .iter()
            .chain([STATUS_REJECTIONS].iter())
            .map(|t| keys.topic_of(t, &spec.name))
            .collect();

        // One bounded queue for all inputs keeps their arrival order; Zenoh waits when it is full. It is
        // made by the first life and kept by the supervisor for the next ones.
        let rx = {
            let mut guard = shared.lock().unwrap_or_else(|p| p.into_inner());
            match &guard.inbox {
                Some(inbox) => inbox.rx.clone(),
                None => {
                    let (tx, rx) = flume::bounded::<(String, Vec<u8>)>(INPUT_QUEUE);
                    let mut subscribers = Vec::new();
                    for key in input_keys {
                        let tx = tx.clone();
                        let skip = if hears_everything {
                            own_keys.clone()
                        } else {
                            Vec::new()
                        };
                        let sub = session
                            .declare_subscriber(key.clone())
                            .callback(move |s: zenoh::sample::Sample| {
                                let key = s.key_expr().as_str();
                                if skip.iter().any(|k| k == key) {
                                    return;
                                }
                                enqueue(&tx, (key.to_owned(), s.payload().to_bytes().into_owned()));
                            })
                            .wait()?;
                        subscribers.push(sub);
                    }
                    guard.inbox = Some(Inbox {
                        rx: rx.clone(),
                        _subscribers: subscribers,
                    });
                    rx
                }
            }
        };
        let actor = myself.clone();
        let forwarder = tokio::spawn(async move {
            while let Ok((key, bytes)) = rx.recv_async().await {
                match actor
                    .call(|done| NodeMsg::Input { key, bytes, done }, None)
                    .await
                {
                    Ok(r) if r.is_success() => {}
                    _ => break,
                }
            }
        });
        let token = session
            .liveliness()
            .declare_token(keys.alive(&spec.kind, &spec.name))
            .wait()?;
        let mut state = NodeState {
            name: spec.name.clone(),
            node,
            keys,
            publishers: HashMap::new(),
            session,
            hears_everything,
            remote_faults: spec.remote_faults,
            publishes: spec.ports.publishes.clone(),
            seq: HashMap::new(),
            epoch,
            shared,
            rejections: Rejections::default(),
            last_report: None,
            report_scheduled: false,
            tick_scheduled: false,
            finished: false,
            _forwarder: AbortOnDrop(forwarder),
            _token: token,
        };
        for topic in spec.ports.publishes {
            state.publisher_for(&topic)?;
        }
        Ok(state)
    }

    async fn post_start(
        &self,
        myself: ActorRef<NodeMsg>,
        state: &mut NodeState,
    ) -> Result<(), ActorProcessingErr> {
        let wait = state.node.wait_for();
        if !wait.is_empty() {
            tracing::info!(actor = %state.name, "waiting for {wait:?}");
            crate::liveliness::wait_until_alive(&state.session, &state.keys, &wait, WAIT_FOR_PEERS)
                .await
                .map_err(|missing| {
                    format!("{}: actors never came alive: {missing:?}", state.name)
                })?;
        }
        let mut out = Outbox::default();
        let flow = state
            .node
            .start(&mut out)
            .map_err(|e| format!("{}: {e}", state.name))?;
        let mut flow = merge(flow, state.flush(out)?);
        let held = state
            .shared
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .in_flight
            .take();
        match held {
            Some((key, _, true)) => {
                tracing::error!(actor = %state.name, %key, "a message that failed this actor twice: dropped");
                state.reject(&key, "failed_twice", "it failed the actor twice");
                state.maybe_report_now()?;
            }
            Some((key, bytes, false)) => {
                // the last life failed on it: handled once more, before anything queued after it
                tracing::warn!(actor = %state.name, %key, "handling again the message the last life failed on");
                state.hold(&key, &bytes, true);
                flow = merge(flow, self.on_input(state, &key, &bytes)?);
                state.release_held();
            }
            None => {}
        }
        state.schedule(&myself, flow)
    }

    async fn post_stop(
        &self,
        _myself: ActorRef<NodeMsg>,
        state: &mut NodeState,
    ) -> Result<(), ActorProcessingErr> {
        // A node that finished normally has no next life: stop listening, or a full queue would make
        // Zenoh wait for a reader that never comes.
        state.shared.lock().unwrap_or_else(|p| p.into_inner()).inbox = None;
        if !state.finished {
            // stopped from outside (the run was stopped): close up where it is, a recording readable
            state.finished = true;
            tracing::warn!(actor = %state.name, "stopped before its end: closing up");
            if let Err(e) = state.node.finish(&mut Outbox::default()) {
                tracing::error!(actor = %state.name, "closing up after a stop: {e}");
            }
        }
        Ok(())
    }

    async fn handle(
        &self,
        myself: ActorRef<NodeMsg>,
        msg: NodeMsg,
        state: &mut NodeState,
    ) -> Result<(), ActorProcessingErr> {
        match msg {
            NodeMsg::Input { key, bytes, done } => {
                if state.hang_due(&bytes) {
                    tracing::warn!(actor = %state.name, "frozen on purpose (hang_at_sample): it handles nothing more");
                    std::future::pending::<()>().await;
                }
                state.hold(&key, &bytes, false);
                let flow = self.on_input(state, &key, &bytes)?;
                state.release_held();
                let _ = done.send(());
                state.maybe_report(&myself)?;
                state.schedule(&myself, flow)?;
            }
            NodeMsg::Tick => {
                state.tick_scheduled = false;
                let mut out = Outbox::default();
                let flow = state
                    .node
                    .tick(&mut out)
                    .map_err(|e| format!("{}: {e}", state.name))?;
                let flow = merge(flow, state.flush(out)?);
                state.save_checkpoint();
                if let Some(position) = state.node.position() {
                    state.check_fault(position)?;
                }
                state.schedule(&myself, flow)?;
            }
            NodeMsg::FlushReport => {
                state.report_scheduled = false;
                state.maybe_report(&myself)?;
            }
        }
        Ok(())
    }
}

impl NodeActor {
    fn on_input(
        &self,
        state: &mut NodeState,
        key: &str,
        bytes: &[u8],
    ) -> Result<Flow, ActorProcessingErr> {
        let Some(topic) = state.keys.suffix_of(key).and_then(topic_by_suffix) else {
            state.reject(key, "unknown_topic", "no such topic");
            return Ok(Flow::Wait);
        };
        let message = match decode_any(bytes) {
            Ok(m) if m.header.kind == topic.kind => m,
            Ok(m) => {
                state.reject(
                    key,
                    "wrong_kind",
                    &format!("{:?} on a {:?} topic", m.header.kind, topic.kind),
                );
                return Ok(Flow::Wait);
            }
            Err(e) => {
                state.reject(key, e.label(), &e.to_string());
                return Ok(Flow::Wait);
            }
        };
        // Control topics are the runtime's; a node that hears everything also gets them as messages.
        let is_control = topic == CONTROL_FAULT || topic == CONTROL_STOP || topic == CONTROL_RESUME;
        let mut control_flow = Flow::Wait;
        if let AnyMessage::FaultInjection(f) = &message.body
            && f.actor == state.name
        {
            if state.remote_faults {
                tracing::warn!(actor = %state.name, at = f.at_sample, kind = ?f.kind, "fault injection armed");
                state
                    .shared
                    .lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .fault_at = Some((f.at_sample, f.kind));
            } else {
                state.reject(
                    key,
                    "refused",
                    "a fault injection, and this manifest does not enable them (fault_injection = true)",
                );
            }
        }
        if topic == CONTROL_STOP {
            tracing::info!(actor = %state.name, "stop requested");
            let mut out = Outbox::default();
            let flow = state
                .node
                .on_stop(&mut out)
                .map_err(|e| format!("{}: {e}", state.name))?;
            control_flow = merge(flow, state.flush(out)?);
        }
        if let AnyMessage::Resume(r) = &message.body {
            tracing::warn!(actor = %state.name, host = %r.host, ahead = r.ahead_samples, "the loop resumes after a lost host");
            let mut out = Outbox::default();
            let flow = state
                .node
                .on_resume(r, &mut out)
                .map_err(|e| format!("{}: {e}", state.name))?;
            control_flow = merge(flow, state.flush(out)?);
        }
        if is_control && !state.hears_everything {
            return Ok(control_flow);
        }
        if !is_control {
            state.begin(message.header.sample_index)?;
        }
        let mut out = Outbox::default();
        let received = Received {
            key,
            topic,
            bytes,
            message: &message,
        };
        let flow = match state.node.on_message(&received, &mut out) {
            Ok(flow) => flow,
            Err(NodeError::Rejected(why)) => {
                state.reject(key, "invalid", &why);
                Flow::Wait
            }
            Err(NodeError::Fatal(why)) => return Err(format!("{}: {why}", state.name).into()),
        };
        let flow = merge(merge(flow, control_flow), state.flush(out)?);
        state.save_checkpoint();
        Ok(flow)
    }
}
