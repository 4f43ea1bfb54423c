//! The supervisor: starts every node of a process, restarts failed ones with backoff, gives up (and
//! escalates) when one fails too often, and reports when all have finished.

use crate::RuntimeError;
use crate::node::NodeSpec;
use crate::node_actor::{ChildShared, NodeActor, NodeArgs};
use aibmi_proto::keys::STATUS_ACTORS;
use aibmi_proto::{
    ActorEvent, ActorEventKind, Clock, FaultKind, Header, Kind, SessionKeys, encode,
};
use ractor::{Actor, ActorId, ActorProcessingErr, ActorRef, SupervisionEvent};
use serde::{Deserialize, Serialize};
use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use zenoh::Wait;

/// When and how often a failed actor is restarted.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RestartPolicy {
    /// More failures than this within `window_s` escalate: the supervisor gives up (default 5).
    pub max_restarts: u32,
    /// The window of the restart-intensity limit, seconds (default 10).
    pub window_s: f64,
    /// Delay before the first restart after a failure, ms (default 2); doubles per recent failure.
    pub backoff_initial_ms: f64,
    /// Longest delay before a restart, ms (default 1000).
    pub backoff_max_ms: f64,
}

impl Default for RestartPolicy {
    fn default() -> Self {
        RestartPolicy {
            max_restarts: 5,
            window_s: 10.0,
            backoff_initial_ms: 2.0,
            backoff_max_ms: 1000.0,
        }
    }
}

impl RestartPolicy {
    /// Delay before restarting after the `n`th recent failure (1-based).
    pub fn backoff(&self, n: u32) -> Duration {
        let ms = self.backoff_initial_ms * 2f64.powi(n.saturating_sub(1).min(30) as i32);
        Duration::from_secs_f64(ms.min(self.backoff_max_ms).max(0.0) / 1000.0)
    }
}

/// How a run of nodes ended.
#[derive(Debug, Clone, PartialEq)]
pub struct RunReport {
    /// Restarts per actor.
    pub restarts: Vec<(String, u32)>,
    /// The actor that failed too often, if the run was escalated.
    pub gave_up: Option<String>,
    /// The run was stopped from outside before its actors finished (their files closed).
    pub stopped: bool,
}

struct Child {
    spec: NodeSpec,
    shared: Arc<Mutex<ChildShared>>,
    epoch: u32,
    failures: VecDeque<Instant>,
    running: bool,
}

struct SupervisorState {
    children: HashMap<String, Child>,
    by_id: HashMap<ActorId, String>,
    session: zenoh::Session,
    keys: SessionKeys,
    clock: Clock,
    policy: RestartPolicy,
    done: Option<tokio::sync::oneshot::Sender<RunReport>>,
    gave_up: Option<String>,
}

struct SupervisorArgs {
    specs: Vec<NodeSpec>,
    session: zenoh::Session,
    keys: SessionKeys,
    clock: Clock,
    policy: RestartPolicy,
    done: tokio::sync::oneshot::Sender<RunReport>,
}

struct Supervisor;

impl SupervisorState {
    fn publish(&self, actor: &str, epoch: u32, event: ActorEventKind) {
        let body = ActorEvent {
            actor: actor.to_owned(),
            epoch,
            event,
        };
        // stamped with the time of the event, so that a watcher can time a recovery from it
        let header = Header {
            epoch,
            wall_time_ns: crate::node_actor::now_ns(),
            ..Header::new(Kind::ActorEvent, 0)
        };
        let Ok(bytes) = encode(&header, &body) else {
            return;
        };
        let key = self.keys.topic_of(&STATUS_ACTORS, actor);
        let put = tokio::task::block_in_place(|| {
            self.session
                .put(key, bytes)
                .congestion_control(zenoh::qos::CongestionControl::Block)
                .wait()
        });
        if let Err(e) = put {
            tracing::warn!("cannot publish actor event: {e}");
        }
    }

    async fn spawn(
        &mut self,
        name: &str,
        supervisor: &ActorRef<()>,
    ) -> Result<(), ActorProcessingErr> {
        let child = &self.children[name];
        let args = NodeArgs {
            spec: child.spec.clone(),
            session: self.session.clone(),
            keys: self.keys.clone(),
            clock: self.clock,
            epoch: child.epoch,
            shared: child.shared.clone(),
        };
        let (actor, _) = Actor::spawn_linked(None, NodeActor, args, supervisor.get_cell()).await?;
        self.by_id.insert(actor.get_id(), name.to_owned());
        if let Some(c) = self.children.get_mut(name) {
            c.running = true;
        }
        Ok(())
    }

    fn report(&mut self) {
        let mut restarts: Vec<(String, u32)> = self
            .children
            .iter()
            .map(|(n, c)| (n.clone(), c.epoch))
            .collect();
        restarts.sort();
        if let Some(done) = self.done.take() {
            let _ = done.send(RunReport {
                restarts,
                gave_up: self.gave_up.clone(),
                stopped: false,
            });
        }
    }
}

impl Actor for Supervisor {
    type Msg = ();
    type State = SupervisorState;
    type Arguments = SupervisorArgs;

    async fn pre_start(
        &self,
        myself: ActorRef<()>,
        args: SupervisorArgs,
    ) -> Result<SupervisorState, ActorProcessingErr> {
        let mut state = SupervisorState {
            children: HashMap::new(),
            by_id: HashMap::new(),
            session: args.session,
            keys: args.keys,
            clock: args.clock,
            policy: args.policy,
            done: Some(args.done),
            gave_up: None,
        };
        for spec in &args.specs {
            let shared = Arc::new(Mutex::new(ChildShared {
                checkpoint: None,
                fault_at: spec.fault_at_sample.map(|at| (at, FaultKind::Panic)),
                hang_at: spec.hang_at_sample,
                inbox: None,
                last_sample: None,
                in_flight: None,
            }));
            let child = Child {
                spec: spec.clone(),
                shared,
                epoch: spec.first_epoch,
                failures: VecDeque::new(),
                running: false,
            };
            if state.children.insert(spec.name.clone(), child).is_some() {
                return Err(format!("two actors named {}", spec.name).into());
            }
        }
        for spec in &args.specs {
            state
                .spawn(&spec.name, &myself)
                .await
                .map_err(|e| format!("{} did not start: {e}", spec.name))?;
        }
        // announced once all are up, so that a recorder among them hears every start
        for spec in &args.specs {
            state.publish(&spec.name, spec.first_epoch, ActorEventKind::Started);
        }
        Ok(state)
    }

    async fn handle_supervisor_evt(
        &self,
        myself: ActorRef<()>,
        event: SupervisionEvent,
        state: &mut SupervisorState,
    ) -> Result<(), ActorProcessingErr> {
        match event {
            SupervisionEvent::ActorFailed(cell, err) => {
                let Some(name) = state.by_id.remove(&cell.get_id()) else {
                    return Ok(());
                };
                let failed_at = Instant::now();
                let epoch = state.children[&name].epoch;
                tracing::error!(actor = %name, epoch, "failed: {err}");
                state.publish(&name, epoch, ActorEventKind::Failed(err.to_string()));
                loop {
                    let window = Duration::from_secs_f64(state.policy.window_s);
                    let child = state.children.get_mut(&name).ok_or("unknown child")?;
                    child.running = false;
                    child.failures.push_back(failed_at);
                    while child.failures.front().is_some_and(|t| t.elapsed() > window) {
                        child.failures.pop_front();
                    }
                    let recent = child.failures.len() as u32;
                    if recent > state.policy.max_restarts {
                        tracing::error!(actor = %name, "failed {recent} times in {window:?}: giving up");
                        let epoch = child.epoch;
                        child.shared.lock().unwrap_or_else(|p| p.into_inner()).inbox = None;
                        state.publish(&name, epoch, ActorEventKind::GaveUp);
                        state.gave_up = Some(name.clone());
                        state.report();
                        myself.stop(Some(format!("{name} failed too often")));
                        return Ok(());
                    }
                    tokio::time::sleep(state.policy.backoff(recent)).await;
                    child.epoch += 1;
                    let epoch = child.epoch;
                    match state.spawn(&name, &myself).await {
                        Ok(()) => {
                            let downtime_us = failed_at.elapsed().as_micros() as u64;
                            tracing::warn!(actor = %name, epoch, downtime_us, "restarted");
                            state.publish(&name, epoch, ActorEventKind::Restarted { downtime_us });
                            break;
                        }
                        Err(e) => {
                            tracing::error!(actor = %name, epoch, "restart failed: {e}");
                            state.publish(&name, epoch, ActorEventKind::Failed(e.to_string()));
                        }
                    }
                }
            }
            SupervisionEvent::ActorTerminated(cell, _, reason) => {
                let Some(name) = state.by_id.remove(&cell.get_id()) else {
                    return Ok(());
                };
                tracing::info!(actor = %name, "stopped: {}", reason.as_deref().unwrap_or("-"));
                if let Some(child) = state.children.get_mut(&name) {
                    child.running = false;
                    let epoch = child.epoch;
                    state.publish(&name, epoch, ActorEventKind::Stopped);
                }
                if state.children.values().all(|c| !c.running) {
                    state.report();
                    myself.stop(None);
                }
            }
            _ => {}
        }
        Ok(())
    }
}

/// Runs the nodes under one supervisor until every one has finished (or one failed too often), on an
/// open session, every node told the session's `clock`. Returns when the run is over.
pub async fn run_nodes(
    session: &zenoh::Session,
    keys: &SessionKeys,
    clock: Clock,
    specs: Vec<NodeSpec>,
    policy: RestartPolicy,
) -> Result<RunReport, RuntimeError> {
    run_nodes_until(session, keys, clock, specs, policy, std::future::pending()).await
}

/// How long stopped nodes may take to close their files.
const STOP_GRACE: std::time::Duration = std::time::Duration::from_secs(10);

/// [`run_nodes`], or until `stop` completes: then every node is stopped where it is and closes up (a
/// recorder finishes its file), and the report says `stopped`.
pub async fn run_nodes_until(
    session: &zenoh::Session,
    keys: &SessionKeys,
    clock: Clock,
    specs: Vec<NodeSpec>,
    policy: RestartPolicy,
    stop: impl std::future::Future<Output = ()>,
) -> Result<RunReport, RuntimeError> {
    if specs.is_empty() {
        return Ok(RunReport {
            restarts: Vec::new(),
            gave_up: None,
            stopped: false,
        });
    }
    let (done, finished) = tokio::sync::oneshot::channel();
    let args = SupervisorArgs {
        specs,
        session: session.clone(),
        keys: keys.clone(),
        clock,
        policy,
        done,
    };
    let (supervisor, handle) = Actor::spawn(None, Supervisor, args)
        .await
        .map_err(|e| RuntimeError::Supervisor(e.to_string()))?;
    tokio::select! {
        report = finished => {
            supervisor.stop(None);
            let _ = handle.await;
            report.map_err(|_| RuntimeError::Supervisor("it ended without a report".into()))
        }
        () = stop => {
            tracing::warn!(session = %keys.session(), "stopping every actor where it is");
            supervisor
                .stop_children_and_wait(Some("stopped".into()), Some(STOP_GRACE))
                .await;
            supervisor.stop(None);
            let _ = handle.await;
            Ok(RunReport {
                restarts: Vec::new(),
                gave_up: None,
                stopped: true,
            })
        }
    }
}
