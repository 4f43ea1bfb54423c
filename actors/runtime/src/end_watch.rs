//! When a sink actor (recorder, view) is done: once every stream it waits for has sent its end of
//! stream, or a grace period after the first one did.

use std::collections::BTreeSet;
use std::time::{Duration, Instant};

/// Ends of stream seen so far, against the topics awaited.
#[derive(Debug, Clone)]
pub struct EndWatch {
    topics: Vec<String>,
    ended: BTreeSet<String>,
    first: Option<Instant>,
    grace: Duration,
}

impl EndWatch {
    /// Waits for the end of stream on each of `topics` (suffixes), at most `grace` after the first.
    pub fn new(topics: Vec<String>, grace: Duration) -> EndWatch {
        EndWatch {
            topics,
            ended: BTreeSet::new(),
            first: None,
            grace,
        }
    }

    /// An end of stream arrived on `suffix`; true once all awaited ones have.
    pub fn seen(&mut self, suffix: &str) -> bool {
        self.ended.insert(suffix.to_owned());
        self.first.get_or_insert_with(Instant::now);
        self.missing().is_empty()
    }

    /// Whether the first end of stream came.
    pub fn started(&self) -> bool {
        self.first.is_some()
    }

    /// The grace period ran out with some ends still missing.
    pub fn expired(&self) -> bool {
        self.first.is_some_and(|t| t.elapsed() >= self.grace)
    }

    /// The awaited topics whose end has not come.
    pub fn missing(&self) -> Vec<&str> {
        self.topics
            .iter()
            .filter(|t| !self.ended.contains(*t))
            .map(String::as_str)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn done_when_all_ends_came_or_the_grace_ran_out() {
        let mut w = EndWatch::new(vec!["eeg/end".into(), "dsp/end".into()], Duration::ZERO);
        assert!(!w.started() && !w.expired());
        assert!(!w.seen("eeg/end"));
        assert_eq!(w.missing(), ["dsp/end"]);
        assert!(w.expired(), "no grace at all");
        assert!(w.seen("dsp/end"));
        let mut w = EndWatch::new(vec!["eeg/end".into()], Duration::from_secs(60));
        assert!(w.seen("eeg/end") && !w.expired());
    }
}
