//! A lab's host agents on the network: the keys of a lab, an agent's presence (a liveliness token, refused
//! when its host already has one) and its hello, which says which protocol it speaks.
//!
//! The hello is JSON, not the session's bincode: an agent of another version must still be understood well
//! enough to be refused with both versions in the message.

use std::time::Duration;

use serde::{Deserialize, Serialize};
use zenoh::Wait;

use crate::RuntimeError;

/// Key expressions of one lab (`aibmi-lab/<lab>/...`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LabKeys {
    lab: String,
}

impl LabKeys {
    /// Keys of the named lab (one key chunk, as a session name).
    pub fn new(lab: &str) -> Result<LabKeys, aibmi_proto::BadSessionName> {
        aibmi_proto::SessionKeys::new(lab)?;
        Ok(LabKeys {
            lab: lab.to_owned(),
        })
    }

    fn key(&self, what: &str, host: &str) -> String {
        format!("aibmi-lab/{}/{what}/{host}", self.lab)
    }

    /// The liveliness token of `host`'s agent.
    pub fn agent(&self, host: &str) -> String {
        self.key("agent", host)
    }

    /// Where `host`'s agent answers hellos.
    pub fn hello(&self, host: &str) -> String {
        self.key("hello", host)
    }

    /// Where `host`'s agent takes its jobs.
    pub fn job(&self, host: &str) -> String {
        self.key("job", host)
    }

    /// Where `host`'s agent reports on its jobs.
    pub fn report(&self, host: &str) -> String {
        self.key("report", host)
    }

    /// The liveliness token of a coordinator while it runs `run`.
    pub fn coordinator(&self, run: &str) -> String {
        self.key("coordinator", run)
    }

    /// The prefix of the files `host`'s agent serves.
    pub fn files(&self, host: &str) -> String {
        self.key("files", host)
    }
}

/// What an agent says about itself.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AgentHello {
    /// Its host.
    pub host: String,
    /// The wire protocol it speaks ([`aibmi_proto::PROTOCOL_VERSION`]).
    pub protocol: u16,
    /// Its build (`aibmi 0.1.0`).
    pub build: String,
    /// Its process id on its host.
    pub pid: u32,
}

/// An agent on the network: dropping it withdraws the token and the hello.
pub struct AgentPresence {
    _token: zenoh::liveliness::LivelinessToken,
    _hello: zenoh::query::Queryable<()>,
}

/// True when some agent holds `host`'s token (asked for `timeout`).
pub async fn agent_alive(
    session: &zenoh::Session,
    keys: &LabKeys,
    host: &str,
    timeout: Duration,
) -> Result<bool, RuntimeError> {
    token_alive(session, &keys.agent(host), timeout).await
}

/// True when some peer holds the liveliness token `key` now, asked within `timeout` (a query: it does
/// not depend on a watch having heard every change).
pub async fn token_alive(
    session: &zenoh::Session,
    key: &str,
    timeout: Duration,
) -> Result<bool, RuntimeError> {
    let replies = session
        .liveliness()
        .get(key)
        .timeout(timeout)
        .await
        .map_err(|e| RuntimeError::Zenoh(format!("asking for {key}: {e}")))?;
    while let Ok(reply) = replies.recv_async().await {
        if reply.result().is_ok() {
            return Ok(true);
        }
    }
    Ok(false)
}

/// Waits until the session has a connected peer, for at most `wait`; true when it has one. A session
/// opens before its links do, and a query sent on no link is answered by nobody.
pub async fn wait_for_peers(session: &zenoh::Session, wait: Duration) -> bool {
    let deadline = tokio::time::Instant::now() + wait;
    loop {
        if session.info().peers_zid().await.next().is_some() {
            return true;
        }
        if tokio::time::Instant::now() >= deadline {
            return false;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// Refuses to be a second agent of `hello.host`: an error naming both processes when some agent holds
/// the host's token (asked for `wait`, once a peer is connected).
pub async fn refuse_second_agent(
    session: &zenoh::Session,
    keys: &LabKeys,
    hello: &AgentHello,
    wait: Duration,
) -> Result<(), RuntimeError> {
    if !wait_for_peers(session, wait).await {
        return Ok(()); // nobody on the network: no other agent either
    }
    let host = &hello.host;
    if agent_alive(session, keys, host, wait).await? {
        let other = ask_agent(session, keys, host, wait).await.ok().flatten();
        return Err(RuntimeError::Supervisor(format!(
            "host {host} already has an agent{}: this one (pid {}) stops",
            other.map_or(String::new(), |o| format!(" (pid {}, {})", o.pid, o.build)),
            hello.pid
        )));
    }
    Ok(())
}

/// Announces the agent of `hello.host`: refused when that host already has an agent on the network.
pub async fn announce_agent(
    session: &zenoh::Session,
    keys: &LabKeys,
    hello: AgentHello,
    wait: Duration,
) -> Result<AgentPresence, RuntimeError> {
    refuse_second_agent(session, keys, &hello, wait).await?;
    let host = hello.host.clone();
    let text = serde_json::to_vec(&hello)
        .map_err(|e| RuntimeError::Supervisor(format!("the hello as JSON: {e}")))?;
    let hello_key = keys.hello(&host);
    let answer = hello_key.clone();
    let queryable = session
        .declare_queryable(&hello_key)
        .callback(move |query| {
            if let Err(e) = query.reply(answer.clone(), text.clone()).wait() {
                tracing::warn!("a hello was not answered: {e}");
            }
        })
        .await
        .map_err(|e| RuntimeError::Zenoh(format!("declaring {hello_key}: {e}")))?;
    let token = session
        .liveliness()
        .declare_token(keys.agent(&host))
        .await
        .map_err(|e| RuntimeError::Zenoh(format!("announcing {host}'s agent: {e}")))?;
    Ok(AgentPresence {
        _token: token,
        _hello: queryable,
    })
}

/// `host`'s agent's hello, or `None` when none answered within `timeout`. Asked again every half
/// second: a query sent before the links are up, or before the agent's hello is known, gets no answer.
pub async fn ask_agent(
    session: &zenoh::Session,
    keys: &LabKeys,
    host: &str,
    timeout: Duration,
) -> Result<Option<AgentHello>, RuntimeError> {
    let deadline = tokio::time::Instant::now() + timeout;
    loop {
        let left = deadline.saturating_duration_since(tokio::time::Instant::now());
        if let Some(hello) =
            ask_once(session, keys, host, left.min(Duration::from_millis(500))).await?
        {
            return Ok(Some(hello));
        }
        if tokio::time::Instant::now() >= deadline {
            return Ok(None);
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

async fn ask_once(
    session: &zenoh::Session,
    keys: &LabKeys,
    host: &str,
    timeout: Duration,
) -> Result<Option<AgentHello>, RuntimeError> {
    let replies = session
        .get(keys.hello(host))
        .timeout(timeout)
        .await
        .map_err(|e| RuntimeError::Zenoh(format!("asking {host}'s agent: {e}")))?;
    while let Ok(reply) = replies.recv_async().await {
        if let Ok(sample) = reply.result() {
            let hello: AgentHello =
                serde_json::from_slice(&sample.payload().to_bytes()).map_err(|e| {
                    RuntimeError::Supervisor(format!("{host}'s agent answered no hello: {e}"))
                })?;
            return Ok(Some(hello));
        }
    }
    Ok(None)
}

/// The agents of the lab coming and going: `(host, true)` when one appears (and for each already there),
/// `(host, false)` when one leaves the network (its process ended, or its link went down). Keep the
/// returned subscription as long as the events are wanted.
pub async fn watch_agents(
    session: &zenoh::Session,
    keys: &LabKeys,
) -> Result<(crate::Subscription, flume::Receiver<(String, bool)>), RuntimeError> {
    let (tx, rx) = flume::unbounded();
    let prefix = keys.agent("");
    let subscription = session
        .liveliness()
        .declare_subscriber(format!("{prefix}*"))
        .history(true)
        .callback(move |s: zenoh::sample::Sample| {
            if let Some(host) = s.key_expr().as_str().strip_prefix(prefix.as_str()) {
                let alive = s.kind() == zenoh::sample::SampleKind::Put;
                let _ = tx.send((host.to_owned(), alive));
            }
        })
        .await
        .map_err(|e| RuntimeError::Zenoh(format!("watching the lab's agents: {e}")))?;
    Ok((subscription, rx))
}

/// Declares that a coordinator runs `run`: the agents running its jobs watch this token, and stop
/// their actors when it stays gone. Dropping it withdraws it.
pub async fn announce_coordinator(
    session: &zenoh::Session,
    keys: &LabKeys,
    run: &str,
) -> Result<zenoh::liveliness::LivelinessToken, RuntimeError> {
    session
        .liveliness()
        .declare_token(keys.coordinator(run))
        .await
        .map_err(|e| RuntimeError::Zenoh(format!("announcing the coordinator of {run}: {e}")))
}

/// The liveliness token `key` coming (`true`, also when it is already there) and going (`false`: its
/// process ended, or its link went down). Keep the subscription as long as the events are wanted.
pub async fn watch_token(
    session: &zenoh::Session,
    key: &str,
) -> Result<(crate::Subscription, flume::Receiver<bool>), RuntimeError> {
    let (tx, rx) = flume::unbounded();
    let subscription = session
        .liveliness()
        .declare_subscriber(key)
        .history(true)
        .callback(move |s: zenoh::sample::Sample| {
            let _ = tx.send(s.kind() == zenoh::sample::SampleKind::Put);
        })
        .await
        .map_err(|e| RuntimeError::Zenoh(format!("watching {key}: {e}")))?;
    Ok((subscription, rx))
}
