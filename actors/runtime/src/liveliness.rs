//! Waiting on other actors' liveliness tokens.

use aibmi_proto::SessionKeys;
use std::time::Duration;

/// Names of the actors whose tokens are alive now (answered by the network within `timeout`).
pub async fn alive_actors(
    session: &zenoh::Session,
    keys: &SessionKeys,
    timeout: Duration,
) -> Vec<String> {
    let Ok(replies) = session
        .liveliness()
        .get(keys.alive_all())
        .timeout(timeout)
        .await
    else {
        return Vec::new();
    };
    let mut names = Vec::new();
    while let Ok(reply) = replies.recv_async().await {
        if let Ok(sample) = reply.result()
            && let Some(name) = keys.alive_name(sample.key_expr().as_str())
        {
            names.push(name.to_owned());
        }
    }
    names.sort();
    names.dedup();
    names
}

/// Polls the tokens until every named actor is alive (`want_alive`) or gone; `Err` lists the names not
/// yet in that state after `timeout`.
async fn wait_until(
    session: &zenoh::Session,
    keys: &SessionKeys,
    names: &[String],
    timeout: Duration,
    want_alive: bool,
) -> Result<(), Vec<String>> {
    let deadline = tokio::time::Instant::now() + timeout;
    loop {
        let alive = alive_actors(session, keys, Duration::from_millis(500)).await;
        let pending: Vec<String> = names
            .iter()
            .filter(|n| alive.contains(n) != want_alive)
            .cloned()
            .collect();
        if pending.is_empty() {
            return Ok(());
        }
        if tokio::time::Instant::now() >= deadline {
            return Err(pending);
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

/// Waits until every named actor holds its token; `Err` lists the missing ones after `timeout`.
pub async fn wait_until_alive(
    session: &zenoh::Session,
    keys: &SessionKeys,
    names: &[String],
    timeout: Duration,
) -> Result<(), Vec<String>> {
    wait_until(session, keys, names, timeout, true).await
}

/// Waits until none of the named actors holds a token; `Err` lists those still alive after `timeout`.
pub async fn wait_until_gone(
    session: &zenoh::Session,
    keys: &SessionKeys,
    names: &[String],
    timeout: Duration,
) -> Result<(), Vec<String>> {
    wait_until(session, keys, names, timeout, false).await
}

/// [`wait_until_gone`] from synchronous code inside the runtime (a finished source in its actor).
pub(crate) fn wait_until_gone_blocking(
    session: &zenoh::Session,
    keys: &SessionKeys,
    names: &[String],
    timeout: Duration,
) -> Result<(), Vec<String>> {
    tokio::task::block_in_place(|| {
        tokio::runtime::Handle::current().block_on(wait_until_gone(session, keys, names, timeout))
    })
}
