//! What Zenoh refuses on a secured host, made visible: a TLS handshake it refused (no certificate, one
//! not signed by the lab's CA), a peer whose certificate names no lab host, and each message its access
//! control dropped. Zenoh drops these inside and says so only in its log, so [`layer`] reads its log
//! events and counts them by peer and by what was refused; [`observed`] returns the counts so far.
//!
//! The patterns are those of Zenoh 1.10.2 (the workspace pins it); a test over Zenoh fails when they
//! change. A refused handshake names its reason but not its address: Zenoh's listener does not log it.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::sync::{Mutex, MutexGuard};

use serde::{Deserialize, Serialize};
use tracing::{Level, Metadata};
use tracing_subscriber::filter::DynFilterFn;
use tracing_subscriber::layer::{Context, Layer};

/// Zenoh's access control logs each decision here (a denial at trace level).
const ACL_TARGET: &str = "zenoh::net::routing::interceptor::access_control";
/// Zenoh's TLS listener logs a refused handshake here (at warn level).
const TLS_TARGET: &str = "zenoh_link_tls";
/// What Zenoh's TLS listener appends to every accept error.
const TLS_HINT: &str = ". Hint: increase the system open file limit.";
/// The peer named when a refused handshake's peer is unknown.
pub const UNKNOWN_PEER: &str = "a peer (TLS refused it before it was named)";

/// One kind of refusal and how often it happened.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Refusal {
    /// Who was refused: the subject Zenoh matched (its certificate's common name among its parts,
    /// `Interface(eth0)+CertCommonName(display-pc)+Transport(Tls)+ZID`, see [`Refusal::host_among`]), `peer ZID` when none, or [`UNKNOWN_PEER`] for a refused handshake.
    pub peer: String,
    /// What was refused: `Put (ingress) on aibmi/lab/arm/command`, `every message: its certificate names
    /// no lab host`, or `TLS handshake: invalid peer certificate: UnknownIssuer`.
    pub what: String,
    /// How many times.
    pub count: u64,
}

impl Refusal {
    /// The lab host among `hosts` this refusal's peer is (a part of Zenoh's subject name, which joins the
    /// interface, the certificate's common name, the link protocol and the Zenoh id with `+`).
    pub fn host_among<'a>(&self, hosts: &'a [String]) -> Option<&'a str> {
        self.peer
            .split('+')
            .filter_map(|part| {
                part.strip_prefix("CertCommonName(")
                    .and_then(|p| p.strip_suffix(')'))
            })
            .find_map(|name| hosts.iter().find(|h| *h == name))
            .map(String::as_str)
    }
}

/// One refusal read from one log event.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Seen {
    /// Access control is about to work out, for a key, every permission of a peer at once, to cache
    /// them: the decisions it logs next for that key on this thread refuse nothing yet.
    Caching { key: String },
    /// Access control dropped a message: the peer's Zenoh id, its subject when the event names it
    /// (a cached decision names only the id), and what.
    Denied {
        zid: String,
        subject: Option<String>,
        what: String,
    },
    /// A peer matched no subject: every message it sends is denied, with no further log.
    Stranger { zid: String },
    /// A TLS handshake refused, and why.
    Handshake { reason: String },
}

/// Reads a refusal from one of Zenoh's log lines (`target`, `message`), if it is one.
fn parse(target: &str, message: &str) -> Option<Seen> {
    if target.starts_with(TLS_TARGET) {
        let reason = message.strip_suffix(TLS_HINT)?;
        return Some(Seen::Handshake {
            reason: reason.to_owned(),
        });
    }
    if target != ACL_TARGET {
        return None;
    }
    if let Some((_, rest)) = message.split_once("): caching permissions for `") {
        let key = rest.split_once('`').map_or(rest, |(k, _)| k);
        return Some(Seen::Caching {
            key: key.to_owned(),
        });
    }
    if let Some((zid, _)) = message.split_once(" did not match any configured ACL subject") {
        return Some(Seen::Stranger {
            zid: zid.to_owned(),
        });
    }
    let (who, rest) = message.split_once(" is unauthorized to ")?;
    let (action, key) = rest.split_once(" on ")?;
    let what = format!("{action} on {}", unwrap_some(key));
    Some(match who.strip_prefix("Using cached result: ") {
        Some(zid) => Seen::Denied {
            zid: zid.to_owned(),
            subject: None,
            what,
        },
        None => {
            let (zid, subject) = who.split_once(" on ")?;
            Seen::Denied {
                zid: zid.to_owned(),
                subject: Some(subject.to_owned()),
                what,
            }
        }
    })
}

/// An undeclaration's key is logged as `Some(KEY)`.
fn unwrap_some(key: &str) -> &str {
    key.strip_prefix("Some(")
        .and_then(|k| k.strip_suffix(')'))
        .unwrap_or(key)
}

/// The counts of one process, and the subject last seen for each Zenoh id (a cached decision's event
/// names only the id).
#[derive(Debug, Default)]
struct Store {
    subjects: BTreeMap<String, String>,
    counts: BTreeMap<(String, String), u64>,
}

impl Store {
    /// Counts `seen`, unless it is a decision worked out for the cache of `caching` (the key this thread
    /// is caching permissions for); returns the key being cached after it.
    fn count_unless_caching(&mut self, seen: Seen, caching: Option<String>) -> Option<String> {
        match &seen {
            Seen::Caching { key } => return Some(key.clone()),
            Seen::Denied {
                zid,
                subject: Some(subject),
                what,
            } if caching
                .as_ref()
                .is_some_and(|key| what.ends_with(&format!(" on {key}"))) =>
            {
                self.subjects.insert(zid.clone(), subject.clone());
                return caching;
            }
            _ => {}
        }
        self.count(seen);
        None
    }

    fn count(&mut self, seen: Seen) {
        let (peer, what) = match seen {
            Seen::Caching { .. } => return,
            Seen::Denied { zid, subject, what } => {
                let peer = match subject {
                    Some(s) => {
                        self.subjects.insert(zid, s.clone());
                        s
                    }
                    None => self
                        .subjects
                        .get(&zid)
                        .cloned()
                        .unwrap_or_else(|| format!("peer {zid}")),
                };
                (peer, what)
            }
            Seen::Stranger { zid } => (
                format!("peer {zid}"),
                "every message: its certificate names no lab host".to_owned(),
            ),
            Seen::Handshake { reason } => {
                (UNKNOWN_PEER.to_owned(), format!("TLS handshake: {reason}"))
            }
        };
        *self.counts.entry((peer, what)).or_insert(0) += 1;
    }

    fn observed(&self) -> Vec<Refusal> {
        self.counts
            .iter()
            .map(|((peer, what), count)| Refusal {
                peer: peer.clone(),
                what: what.clone(),
                count: *count,
            })
            .collect()
    }
}

static STORE: Mutex<Store> = Mutex::new(Store {
    subjects: BTreeMap::new(),
    counts: BTreeMap::new(),
});

fn store() -> MutexGuard<'static, Store> {
    STORE
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Every refusal this process has seen so far, by peer and what.
pub fn observed() -> Vec<Refusal> {
    store().observed()
}

/// What was refused between `before` (an earlier [`observed`]) and `after`: the counts that grew, by
/// how much.
pub fn since(before: &[Refusal], after: &[Refusal]) -> Vec<Refusal> {
    after
        .iter()
        .filter_map(|a| {
            let earlier = before
                .iter()
                .find(|b| b.peer == a.peer && b.what == a.what)
                .map_or(0, |b| b.count);
            (a.count > earlier).then(|| Refusal {
                count: a.count - earlier,
                ..a.clone()
            })
        })
        .collect()
}

/// True for the log events that may be refusals: the access control's (trace and up) and the TLS
/// listener's warnings.
fn may_be_refusal(meta: &Metadata<'_>) -> bool {
    let target = meta.target();
    target == ACL_TARGET || (target.starts_with(TLS_TARGET) && *meta.level() <= Level::WARN)
}

/// The layer that counts refusals, with its own filter: add it beside the log's, which keeps Zenoh's
/// trace events out of the log.
pub fn layer<S>() -> impl Layer<S>
where
    S: tracing::Subscriber + for<'a> tracing_subscriber::registry::LookupSpan<'a>,
{
    // decided once per callsite: every other log line stays disabled at its callsite, as without it
    RefusalLayer.with_filter(
        DynFilterFn::new(|meta, _| may_be_refusal(meta)).with_callsite_filter(|meta| {
            if may_be_refusal(meta) {
                tracing::subscriber::Interest::always()
            } else {
                tracing::subscriber::Interest::never()
            }
        }),
    )
}

/// Counts each refusal among the events it is given.
struct RefusalLayer;

thread_local! {
    /// The key whose permissions access control is caching on this thread, if it is.
    static CACHING: std::cell::RefCell<Option<String>> = const { std::cell::RefCell::new(None) };
}

impl<S: tracing::Subscriber> Layer<S> for RefusalLayer {
    fn on_event(&self, event: &tracing::Event<'_>, _ctx: Context<'_, S>) {
        let mut message = MessageText(String::new());
        event.record(&mut message);
        let Some(seen) = parse(event.metadata().target(), &message.0) else {
            return;
        };
        CACHING.with(|caching| {
            let mut caching = caching.borrow_mut();
            let now = store().count_unless_caching(seen, caching.take());
            *caching = now;
        });
    }
}

/// An event's `message` field as text.
struct MessageText(String);

impl tracing::field::Visit for MessageText {
    fn record_debug(&mut self, field: &tracing::field::Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            let _ = write!(self.0, "{value:?}");
        }
    }

    fn record_str(&mut self, field: &tracing::field::Field, value: &str) {
        if field.name() == "message" {
            self.0.push_str(value);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_denial_names_its_peer_even_when_the_decision_was_cached() {
        let mut store = Store::default();
        let first = parse(
            ACL_TARGET,
            "a1b2 on Interface(lo)+CertCommonName(display-pc)+Transport(Tls)+a1b2 is unauthorized to Put (ingress) on aibmi/lab/arm/command",
        )
        .unwrap();
        store.count(first);
        let cached = parse(
            ACL_TARGET,
            "Using cached result: a1b2 is unauthorized to Put (ingress) on aibmi/lab/arm/command",
        )
        .unwrap();
        store.count(cached);
        let seen = store.observed();
        assert_eq!(seen.len(), 1, "{seen:?}");
        assert_eq!(seen[0].count, 2);
        assert_eq!(seen[0].what, "Put (ingress) on aibmi/lab/arm/command");
        let hosts = ["amp-pc".to_owned(), "display-pc".to_owned()];
        assert_eq!(seen[0].host_among(&hosts), Some("display-pc"));
    }

    #[test]
    fn the_decisions_worked_out_for_a_cache_refuse_nothing_until_a_message_uses_them() {
        let mut store = Store::default();
        let events = [
            "ACL (ingress): caching permissions for `aibmi/s/arm/command` ...",
            "a1b2 on Interface(lo)+CertCommonName(intruder)+Transport(Tls)+a1b2 is unauthorized to Put (ingress) on aibmi/s/arm/command",
            "a1b2 on Interface(lo)+CertCommonName(intruder)+Transport(Tls)+a1b2 is unauthorized to Declare/Undeclare Queryable (ingress) on aibmi/s/arm/command",
        ];
        let mut caching = None;
        for e in events {
            caching = store.count_unless_caching(parse(ACL_TARGET, e).unwrap(), caching);
        }
        assert!(store.observed().is_empty(), "{:?}", store.observed());
        // the intruder's put, decided from the cache: counted, and named by the cache's events
        let put =
            "Using cached result: a1b2 is unauthorized to Put (ingress) on aibmi/s/arm/command";
        caching = store.count_unless_caching(parse(ACL_TARGET, put).unwrap(), caching);
        assert_eq!(caching, None);
        let seen = store.observed();
        assert_eq!(seen.len(), 1);
        assert!(
            seen[0].peer.contains("CertCommonName(intruder)"),
            "{seen:?}"
        );
    }

    #[test]
    fn allowed_messages_and_other_logs_are_not_refusals() {
        assert_eq!(
            parse(
                ACL_TARGET,
                "Using cached result: a1b2 is authorized to Put (ingress) on aibmi/lab/eeg/raw"
            ),
            None
        );
        assert_eq!(parse("zenoh::net::runtime", "peer refused"), None);
        assert_eq!(
            parse(
                "zenoh_link_tls::unicast",
                "Accepted TLS connection on 1: 2. None."
            ),
            None
        );
    }

    #[test]
    fn a_refused_handshake_and_a_stranger_are_counted_with_their_reason() {
        let mut store = Store::default();
        store.count(
            parse(
                "zenoh_link_tls::unicast",
                "invalid peer certificate: UnknownIssuer. Hint: increase the system open file limit.",
            )
            .unwrap(),
        );
        store.count(
            parse(
                ACL_TARGET,
                "c3d4 did not match any configured ACL subject. Default permission `Deny` will be applied on all messages",
            )
            .unwrap(),
        );
        store.count(
            parse(
                ACL_TARGET,
                "Using cached result: c3d4 is unauthorized to Undeclare Subscriber (ingress) on Some(aibmi/x/y)",
            )
            .unwrap(),
        );
        let seen = store.observed();
        assert_eq!(seen.len(), 3, "{seen:?}");
        assert!(seen.iter().any(|r| r.peer == UNKNOWN_PEER
            && r.what == "TLS handshake: invalid peer certificate: UnknownIssuer"));
        assert!(
            seen.iter().any(|r| r.peer == "peer c3d4"
                && r.what == "Undeclare Subscriber (ingress) on aibmi/x/y")
        );
        assert!(
            seen.iter()
                .any(|r| r.peer == "peer c3d4" && r.what.starts_with("every message"))
        );
    }

    #[test]
    fn since_keeps_what_grew_by_how_much() {
        let r = |what: &str, count| Refusal {
            peer: "p".into(),
            what: what.into(),
            count,
        };
        let before = [r("a", 2), r("b", 1)];
        let after = [r("a", 5), r("b", 1), r("c", 1)];
        assert_eq!(since(&before, &after), [r("a", 3), r("c", 1)]);
    }
}
