//! The lock-step gate of an actor in the closed loop: it holds its next output until the referee has
//! answered the last one (the task state stamped with that output's sample), so that a session replays
//! bit for bit whatever the timing. Plain logic: the decoder and the copilot keep one each.

use std::collections::VecDeque;

/// Work waiting for the referee's answer to the last output (in arrival order).
#[derive(Debug)]
pub struct LockStep<T> {
    enabled: bool,
    queue: VecDeque<T>,
    unanswered: Option<u64>,
}

impl<T> LockStep<T> {
    /// A gate; a disabled one lets everything through at once (no referee answers).
    pub fn new(enabled: bool) -> LockStep<T> {
        LockStep {
            enabled,
            queue: VecDeque::new(),
            unanswered: None,
        }
    }

    /// Queues work.
    pub fn push(&mut self, item: T) {
        self.queue.push_back(item);
    }

    /// The next work, when the referee has answered the last output and the actor is `ready` for it
    /// (its own condition, e.g. the parameters of a sync have arrived). Once taken, tell [`LockStep::sent`]
    /// which sample the output it makes is stamped with.
    pub fn next(&mut self, ready: bool) -> Option<T> {
        if self.enabled && (self.unanswered.is_some() || !ready) {
            return None;
        }
        self.queue.pop_front()
    }

    /// An output stamped `end_sample` was published: the gate waits for its answer.
    pub fn sent(&mut self, end_sample: u64) {
        if self.enabled {
            self.unanswered = Some(end_sample);
        }
    }

    /// A task state stamped `end_sample` arrived; true when it answers the output the gate waits for
    /// (the gate opens).
    pub fn answered(&mut self, end_sample: u64) -> bool {
        if self.unanswered == Some(end_sample) {
            self.unanswered = None;
            true
        } else {
            false
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_enabled_gate_lets_one_output_out_per_answer() {
        let mut g = LockStep::new(true);
        g.push(50);
        g.push(100);
        assert_eq!(g.next(true), Some(50));
        g.sent(50);
        assert_eq!(g.next(true), None, "the answer to 50 has not come");
        assert!(!g.answered(40), "a screen for another tick is no answer");
        assert_eq!(g.next(true), None);
        assert!(g.answered(50));
        assert_eq!(g.next(false), None, "the actor itself is not ready");
        assert_eq!(g.next(true), Some(100));
    }

    #[test]
    fn a_disabled_gate_waits_for_nothing() {
        let mut g = LockStep::new(false);
        g.push(1);
        g.push(2);
        assert_eq!(g.next(false), Some(1));
        g.sent(1);
        assert_eq!(g.next(false), Some(2));
        assert!(!g.answered(1), "nothing was awaited");
    }
}
