//! The runtime over an in-process Zenoh session: restarts with checkpoints, fault injection from the
//! control topic, escalation past the restart-intensity limit.

use aibmi_proto::keys::{CONTROL_FAULT, EEG_END, EEG_RAW};
use aibmi_proto::{
    AnyMessage, Clock, EndOfStream, FaultInjection, FaultKind, Header, Message, RawChunk,
    SessionKeys, Topic, encode,
};
use aibmi_runtime::{
    Checkpoint, Flow, Node, NodeContext, NodeError, NodeFactory, NodeSpec, Outbox, Ports, Received,
    RestartPolicy, RunReport, Session, ZenohConfig, open_session, publish_raw, run_nodes,
    wait_until_alive,
};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// What each life of a node was started with: `(epoch, checkpointed count)`.
type Lives = Arc<Mutex<Vec<(u32, Option<u64>)>>>;

/// Counts raw chunks; fails once (fatally) at `fail_at`; finishes at `done_at`.
struct Counter {
    count: u64,
    fail_at: Option<u64>,
    done_at: u64,
}

impl Node for Counter {
    fn on_message(&mut self, input: &Received<'_>, _out: &mut Outbox) -> Result<Flow, NodeError> {
        let AnyMessage::RawChunk(_) = &input.message.body else {
            return Err(NodeError::Rejected("not a chunk".into()));
        };
        self.count += 1;
        if Some(self.count) == self.fail_at {
            return Err(NodeError::Fatal(format!(
                "failing at message {}",
                self.count
            )));
        }
        Ok(if self.count >= self.done_at {
            Flow::Done
        } else {
            Flow::Wait
        })
    }
    fn checkpoint(&self) -> Option<Checkpoint> {
        Some(Arc::new(self.count))
    }
}

fn bytes<T: Message>(sample: u64, body: &T) -> Vec<u8> {
    let h = Header {
        seq: sample,
        ..Header::new(T::KIND, sample)
    };
    encode(&h, body).unwrap()
}

fn chunk(sample: u64) -> Vec<u8> {
    bytes(
        sample,
        &RawChunk {
            first_sample: sample,
            n_channels: 1,
            samples: vec![0.0],
        },
    )
}

/// A counter factory: the first life fails at message `first_life_fails_at` (if any), every life finishes
/// at `done_at`; each life's epoch and checkpoint are written into the returned list.
fn counter(
    first_life_fails_at: Option<u64>,
    every_life_fails_at: Option<u64>,
    done_at: u64,
) -> (NodeFactory, Lives) {
    let lives: Lives = Arc::default();
    let seen = lives.clone();
    let factory: NodeFactory = Arc::new(move |ctx: &NodeContext, cp: Option<Checkpoint>| {
        let start = cp.and_then(|c| c.downcast_ref::<u64>().copied());
        seen.lock().unwrap().push((ctx.epoch, start));
        let fail_at = if ctx.epoch == 0 {
            first_life_fails_at.or(every_life_fails_at)
        } else {
            every_life_fails_at
        };
        Ok(Box::new(Counter {
            count: start.unwrap_or(0),
            fail_at,
            done_at,
        }) as Box<dyn Node>)
    });
    (factory, lives)
}

type Run = tokio::task::JoinHandle<Result<RunReport, aibmi_runtime::RuntimeError>>;

/// Opens an in-process session and runs one node named `name` under a supervisor, `control/fault`
/// armed only with `remote_faults`; returns once it is alive.
async fn start(
    session_name: &str,
    name: &str,
    factory: NodeFactory,
    policy: RestartPolicy,
    remote_faults: bool,
) -> (Session, SessionKeys, Run) {
    let session = open_session(&ZenohConfig::default()).await.unwrap();
    let keys = SessionKeys::new(session_name).unwrap();
    let specs = vec![NodeSpec {
        name: name.into(),
        kind: "test".into(),
        ports: Ports::new(&[EEG_RAW], &[]),
        factory,
        fault_at_sample: None,
        hang_at_sample: None,
        first_epoch: 0,
        remote_faults,
    }];
    let run = {
        let (s, k) = (session.clone(), keys.clone());
        tokio::spawn(async move { run_nodes(&s, &k, Clock::default(), specs, policy).await })
    };
    wait_until_alive(&session, &keys, &[name.into()], Duration::from_secs(10))
        .await
        .unwrap();
    (session, keys, run)
}

/// Publishes chunks until the run ends (or 30 s pass).
async fn feed(session: &Session, keys: &SessionKeys, run: Run) -> RunReport {
    let key = keys.topic(&EEG_RAW);
    let mut sample = 0;
    let deadline = tokio::time::Instant::now() + Duration::from_secs(30);
    while !run.is_finished() {
        assert!(tokio::time::Instant::now() < deadline, "run did not end");
        publish_raw(session, &key, chunk(sample)).await.unwrap();
        sample += 1;
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    run.await.unwrap().unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_restarted_node_gets_the_checkpoint_of_its_previous_life() {
    let (factory, lives) = counter(Some(5), None, 12);
    let (session, keys, run) =
        start("cp", "counter", factory, RestartPolicy::default(), false).await;
    let report = feed(&session, &keys, run).await;
    assert_eq!(report.restarts, vec![("counter".to_string(), 1)]);
    assert!(report.gave_up.is_none());
    // the failing message itself is not checkpointed: the second life starts from message 4
    assert_eq!(*lives.lock().unwrap(), vec![(0, None), (1, Some(4))]);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_fault_requested_on_the_control_topic_fires_once_at_its_sample() {
    assert_eq!(
        fault_on_the_control_topic("ctl", true, FaultKind::Panic)
            .await
            .0,
        vec![(0, None), (1, Some(6))],
        "chunks 0..=5 handled; the one stamped 6 made it panic before it was counted"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn an_injected_error_restarts_the_actor_as_a_panic_does() {
    let (lives, report) = fault_on_the_control_topic("ctl-err", true, FaultKind::Error).await;
    assert_eq!(lives, vec![(0, None), (1, Some(6))]);
    assert_eq!(report.restarts, vec![("counter".to_string(), 1)]);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn an_injected_slow_handler_delays_the_actor_and_restarts_nothing() {
    let started = std::time::Instant::now();
    let (lives, report) = fault_on_the_control_topic("ctl-slow", true, FaultKind::Slow(400)).await;
    assert_eq!(lives, vec![(0, None)], "one life");
    assert!(
        report.restarts.iter().all(|(_, n)| *n == 0),
        "{:?}",
        report.restarts
    );
    assert!(
        started.elapsed() >= Duration::from_millis(400),
        "{:?}",
        started.elapsed()
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_fault_on_the_control_topic_is_refused_where_faults_are_not_enabled() {
    assert_eq!(
        fault_on_the_control_topic("ctl-off", false, FaultKind::Panic)
            .await
            .0,
        vec![(0, None)],
        "one life that handled every chunk"
    );
}

/// Runs the counter with `remote_faults`, asks `control/fault` for a fault at sample 6, feeds it, and
/// returns its lives (epoch, first message seen).
async fn fault_on_the_control_topic(
    session: &str,
    remote_faults: bool,
    kind: FaultKind,
) -> (Vec<(u32, Option<u64>)>, RunReport) {
    let (factory, lives) = counter(None, None, 20);
    let (session, keys, run) = start(
        session,
        "counter",
        factory,
        RestartPolicy::default(),
        remote_faults,
    )
    .await;
    let fault = FaultInjection {
        actor: "counter".into(),
        at_sample: 6,
        kind,
    };
    publish_raw(&session, &keys.topic(&CONTROL_FAULT), bytes(0, &fault))
        .await
        .unwrap();
    let report = feed(&session, &keys, run).await;
    let restarts = if remote_faults && !matches!(kind, FaultKind::Slow(_)) {
        1
    } else {
        0
    };
    assert_eq!(
        report.restarts.iter().map(|(_, n)| *n).sum::<u32>(),
        restarts,
        "{:?}",
        report.restarts
    );
    let lives = lives.lock().unwrap().clone();
    (lives, report)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn failing_more_often_than_the_limit_escalates() {
    let (factory, lives) = counter(None, Some(1), u64::MAX);
    let policy = RestartPolicy {
        max_restarts: 3,
        window_s: 30.0,
        backoff_initial_ms: 1.0,
        backoff_max_ms: 10.0,
    };
    let (session, keys, run) = start("esc", "flaky", factory, policy, false).await;
    let report = feed(&session, &keys, run).await;
    assert_eq!(report.gave_up.as_deref(), Some("flaky"));
    assert_eq!(
        report.restarts,
        vec![("flaky".to_string(), 3)],
        "restarted {:?}",
        report.restarts
    );
    assert_eq!(
        lives.lock().unwrap().len(),
        4,
        "first life and three restarts"
    );
}

#[test]
fn backoff_doubles_up_to_its_ceiling() {
    let p = RestartPolicy {
        backoff_initial_ms: 2.0,
        backoff_max_ms: 50.0,
        ..RestartPolicy::default()
    };
    let ms: Vec<u128> = (1..=7).map(|n| p.backoff(n).as_millis()).collect();
    assert_eq!(ms, vec![2, 4, 8, 16, 32, 50, 50]);
}

/// Publishes an end of stream on the first chunk and finishes.
struct Ender;

impl Node for Ender {
    fn on_message(&mut self, input: &Received<'_>, out: &mut Outbox) -> Result<Flow, NodeError> {
        let end = EndOfStream {
            end_sample: input.message.header.sample_index,
            source: "ender".into(),
        };
        out.publish(&EEG_END, end.end_sample, &end);
        Ok(Flow::Done)
    }
}

/// Runs an [`Ender`] whose kind declares `publishes`.
async fn run_ender(session_name: &str, publishes: &[Topic]) -> RunReport {
    let session = open_session(&ZenohConfig::default()).await.unwrap();
    let keys = SessionKeys::new(session_name).unwrap();
    let specs = vec![NodeSpec {
        name: "ender".into(),
        kind: "test".into(),
        ports: Ports::new(&[EEG_RAW], publishes),
        factory: Arc::new(|_, _| Ok(Box::new(Ender) as Box<dyn Node>)),
        fault_at_sample: None,
        hang_at_sample: None,
        first_epoch: 0,
        remote_faults: true,
    }];
    let policy = RestartPolicy {
        max_restarts: 2,
        window_s: 30.0,
        backoff_initial_ms: 1.0,
        backoff_max_ms: 10.0,
    };
    let run = {
        let (s, k) = (session.clone(), keys.clone());
        tokio::spawn(async move { run_nodes(&s, &k, Clock::default(), specs, policy).await })
    };
    wait_until_alive(&session, &keys, &["ender".into()], Duration::from_secs(10))
        .await
        .unwrap();
    feed(&session, &keys, run).await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_node_may_publish_only_what_its_kind_declares() {
    let declared = run_ender("declared", &[EEG_END]).await;
    assert!(declared.gave_up.is_none(), "{declared:?}");
    assert_eq!(declared.restarts, vec![("ender".to_string(), 0)]);
    // the same node with the topic left out of its ports fails on every life until it escalates
    let stray = run_ender("undeclared", &[]).await;
    assert_eq!(stray.gave_up.as_deref(), Some("ender"), "{stray:?}");
    assert_eq!(stray.restarts, vec![("ender".to_string(), 2)]);
}

/// Records the sample of every chunk it handled to its end; fails (fatally) on the chunk stamped
/// `poison` in its first `poisoned_lives` lives; finishes at sample `done_at`.
struct Handled {
    handled: Arc<Mutex<Vec<u64>>>,
    poison: u64,
    poisoned: bool,
    done_at: u64,
}

impl Node for Handled {
    fn on_message(&mut self, input: &Received<'_>, _out: &mut Outbox) -> Result<Flow, NodeError> {
        let sample = input.message.header.sample_index;
        if self.poisoned && sample == self.poison {
            return Err(NodeError::Fatal(format!("cannot handle sample {sample}")));
        }
        self.handled.lock().unwrap().push(sample);
        Ok(if sample >= self.done_at {
            Flow::Done
        } else {
            Flow::Wait
        })
    }
}

/// Runs a [`Handled`] node poisoned on sample 4 in its first `poisoned_lives` lives; returns the
/// samples handled, in order, and the rejections it reported.
async fn run_handled(session_name: &str, poisoned_lives: u32) -> (Vec<u64>, Vec<(String, u64)>) {
    let handled: Arc<Mutex<Vec<u64>>> = Arc::default();
    let seen = handled.clone();
    let factory: NodeFactory = Arc::new(move |ctx: &NodeContext, _| {
        Ok(Box::new(Handled {
            handled: seen.clone(),
            poison: 4,
            poisoned: ctx.epoch < poisoned_lives,
            done_at: 10,
        }) as Box<dyn Node>)
    });
    let (session, keys, run) = start(
        session_name,
        "handled",
        factory,
        RestartPolicy::default(),
        false,
    )
    .await;
    let (_sub, reports) = aibmi_runtime::subscribe_raw(
        &session,
        &keys.topic_of(&aibmi_proto::keys::STATUS_REJECTIONS, "handled"),
    )
    .await
    .unwrap();
    feed(&session, &keys, run).await;
    let mut rejected = Vec::new();
    while let Ok((_, bytes)) = reports.try_recv() {
        if let Ok(m) = aibmi_proto::decode_any(&bytes)
            && let AnyMessage::RejectionReport(r) = m.body
        {
            rejected.extend(r.counts.into_iter().map(|(_, reason, n)| (reason, n)));
        }
    }
    let handled = handled.lock().unwrap().clone();
    (handled, rejected)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn the_message_a_life_failed_on_is_handled_by_the_next_and_one_that_fails_twice_is_dropped() {
    // one poisoned life: its successor handles sample 4 first, and nothing is lost or repeated
    let (handled, rejected) = run_handled("retry-once", 1).await;
    assert_eq!(handled, (0..=10).collect::<Vec<_>>());
    assert!(rejected.is_empty(), "{rejected:?}");
    // two: the second try fails too, and the third life drops it, counted
    let (handled, rejected) = run_handled("retry-twice", 2).await;
    assert_eq!(handled, [0, 1, 2, 3, 5, 6, 7, 8, 9, 10]);
    assert_eq!(rejected, vec![("failed_twice".to_string(), 1)]);
}
