//! A block whose loop stopped moving while every host stayed up: a frozen actor, a lost message, an
//! amplifier that stopped delivering. Nothing fails then and no host is lost, so nothing else would ever
//! end the block. [`StallWatch`] is told each message the coordinator hears of a running block and says
//! when the referee's screens have not moved on for the lab's `stall_s`, with the last sample heard on
//! every topic, so the operator sees where the loop stopped. Plain logic: the coordinator feeds it.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// Watches one block's screens (`task/state`) for progress.
#[derive(Debug)]
pub struct StallWatch {
    after: Duration,
    /// The last sample heard on each topic (by suffix).
    last: BTreeMap<String, u64>,
    /// When the screens last moved on, once they have.
    moved: Option<Instant>,
    /// The stream ended (`eeg/end`): what is left is the actors finishing, not the loop.
    ended: bool,
}

/// The topic whose progress is the loop's.
const SCREENS: &str = aibmi_proto::keys::TASK_STATE.suffix;
/// The topic that ends the loop.
const END: &str = aibmi_proto::keys::EEG_END.suffix;

impl StallWatch {
    /// A watch that calls the loop stalled after `after` without a new screen.
    pub fn new(after: Duration) -> StallWatch {
        StallWatch {
            after,
            last: BTreeMap::new(),
            moved: None,
            ended: false,
        }
    }

    /// A message on `topic` (its key suffix) stamped `sample` arrived at `now`.
    pub fn heard(&mut self, topic: &str, sample: u64, now: Instant) {
        if topic == END {
            self.ended = true;
        }
        let last = self.last.entry(topic.to_owned()).or_insert(sample);
        let newer = sample > *last || self.moved.is_none() && topic == SCREENS;
        *last = (*last).max(sample);
        if topic == SCREENS && newer {
            self.moved = Some(now);
        }
    }

    /// The loop waits for a reason the coordinator knows (a host lost, a share starting again): its
    /// time without progress counts from `now`.
    pub fn excuse(&mut self, now: Instant) {
        if self.moved.is_some() {
            self.moved = Some(now);
        }
    }

    /// Why the block is stalled at `now`, if it is: its screens moved once and not for `after` since,
    /// and the stream has not ended.
    pub fn stalled(&self, now: Instant) -> Option<String> {
        let moved = self.moved?;
        let still = now.saturating_duration_since(moved);
        if self.ended || still < self.after {
            return None;
        }
        let topics: Vec<String> = self
            .last
            .iter()
            .map(|(topic, sample)| format!("{topic} {sample}"))
            .collect();
        Some(format!(
            "the loop stalled: no new screen for {:.0} s after sample {}, with every host up (a frozen \
             actor, a lost message or an amplifier that stopped delivering); the last sample heard on \
             each topic: {}",
            still.as_secs_f64(),
            self.last.get(SCREENS).copied().unwrap_or(0),
            topics.join(", ")
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn screens_that_stop_moving_stall_the_block_and_the_report_names_every_topic_s_last_sample() {
        let t0 = Instant::now();
        let s = |x: u64| t0 + Duration::from_secs(x);
        let mut w = StallWatch::new(Duration::from_secs(10));
        assert_eq!(
            w.stalled(s(100)),
            None,
            "not started: the block waits for its peers"
        );
        w.heard("eeg/raw", 50, s(1));
        w.heard("task/state", 50, s(1));
        w.heard("decoder/output", 100, s(2));
        w.heard("task/state", 100, s(2));
        assert_eq!(w.stalled(s(11)), None, "9 s without a screen");
        // the same screen again (a repeated last screen) is no progress
        w.heard("task/state", 100, s(5));
        w.heard("eeg/raw", 450, s(6));
        let why = w.stalled(s(12)).expect("10 s without a new screen");
        assert!(
            why.contains("no new screen for 10 s after sample 100"),
            "{why}"
        );
        assert!(
            why.contains("decoder/output 100, eeg/raw 450, task/state 100"),
            "{why}"
        );
        // a host lost and back: the time counts again from then
        w.excuse(s(12));
        assert_eq!(w.stalled(s(21)), None);
        assert!(w.stalled(s(22)).is_some());
        // the stream ended: the actors finishing are no stall
        w.heard("eeg/end", 450, s(22));
        assert_eq!(w.stalled(s(60)), None);
    }
}
