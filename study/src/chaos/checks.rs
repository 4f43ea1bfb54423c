//! The chaos run's invariants, each a plain bookkeeper fed with what was heard: sequence numbers per
//! publisher, the loop's lag per tick, the arm's envelope. Pure: no Zenoh, times passed in (ns).

use std::collections::{BTreeMap, HashMap};

use aibmi_arm::EnvelopeConfig;
use aibmi_proto::ArmStatus;

/// A run of messages missing from one publisher's sequence.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Hole {
    /// The key.
    pub key: String,
    /// The publisher's restart epoch.
    pub epoch: u32,
    /// The sequence number expected.
    pub expected: u64,
    /// The one that came.
    pub got: u64,
}

impl Hole {
    /// Messages missing.
    pub fn missing(&self) -> u64 {
        self.got - self.expected
    }
}

/// Every publisher's sequence numbers must run on without a hole: per key and restart epoch, 0, 1,
/// 2, ... (a first life heard late may start anywhere: what was sent before anyone listened is no
/// loss).
#[derive(Debug, Default)]
pub struct SeqCheck {
    next: HashMap<(String, u32), u64>,
    /// The holes found, in the order found.
    pub holes: Vec<Hole>,
    /// Messages that came again or out of order.
    pub out_of_order: u64,
    /// Messages checked.
    pub messages: u64,
}

impl SeqCheck {
    /// Takes in message `seq` of `key`'s publisher in `epoch`.
    pub fn see(&mut self, key: &str, epoch: u32, seq: u64) {
        self.messages += 1;
        let next = self
            .next
            .entry((key.to_owned(), epoch))
            .or_insert(if epoch == 0 { seq } else { 0 });
        if seq > *next {
            self.holes.push(Hole {
                key: key.to_owned(),
                epoch,
                expected: *next,
                got: seq,
            });
        } else if seq < *next {
            self.out_of_order += 1;
            return;
        }
        *next = seq + 1;
    }

    /// Messages missing over every hole.
    pub fn lost(&self) -> u64 {
        self.holes.iter().map(Hole::missing).sum()
    }
}

/// The closed loop's lag per tick: from the amplifier publishing a chunk to the referee publishing the
/// screen of its velocity, both on this host's clock. A tick is in step when its lag is at most
/// `in_step_ns`.
#[derive(Debug)]
pub struct LoopLag {
    in_step_ns: u64,
    chunks: BTreeMap<u64, u64>,
    /// (screen published, lag) per tick, in the order heard.
    screens: Vec<(u64, u64)>,
}

/// Chunks kept to pair with their screens (a minute of ticks at 20 Hz, far more than the loop ever lags).
const CHUNKS_KEPT: usize = 1200;

impl LoopLag {
    /// A loop in step when a screen follows its chunk within `in_step_ms`.
    pub fn new(in_step_ms: f64) -> LoopLag {
        LoopLag {
            in_step_ns: (in_step_ms * 1e6) as u64,
            chunks: BTreeMap::new(),
            screens: Vec::new(),
        }
    }

    /// The chunk ending at `end_sample` was published at `at_ns`; the first publication counts.
    pub fn chunk(&mut self, end_sample: u64, at_ns: u64) {
        self.chunks.entry(end_sample).or_insert(at_ns);
        while self.chunks.len() > CHUNKS_KEPT {
            self.chunks.pop_first();
        }
    }

    /// The screen of the tick ending at `end_sample` was published at `at_ns`; returns its lag (ns)
    /// when its chunk was heard.
    pub fn screen(&mut self, end_sample: u64, at_ns: u64) -> Option<u64> {
        let chunk = *self.chunks.get(&end_sample)?;
        let lag = at_ns.saturating_sub(chunk);
        self.screens.push((at_ns, lag));
        Some(lag)
    }

    /// When the chunk ending at or after `sample` was published, if it was heard.
    pub fn chunk_at(&self, sample: u64) -> Option<u64> {
        self.chunks.range(sample..).next().map(|(_, t)| *t)
    }

    /// The publication time of the first screen at or after `after_ns` that is in step.
    pub fn in_step_after(&self, after_ns: u64) -> Option<u64> {
        let from = self.screens.partition_point(|(t, _)| *t < after_ns);
        self.screens[from..]
            .iter()
            .find(|(_, lag)| *lag <= self.in_step_ns)
            .map(|(t, _)| *t)
    }

    /// When the loop was back in step after a disturbance that ended at `after_ns`: then, when the
    /// first screen published after it is in step (the loop was never behind); else when the first
    /// screen in step was published. `None` until a screen shows it.
    pub fn back_in_step(&self, after_ns: u64) -> Option<u64> {
        let from = self.screens.partition_point(|(t, _)| *t < after_ns);
        let (_, lag) = self.screens.get(from)?;
        if *lag <= self.in_step_ns {
            return Some(after_ns);
        }
        self.in_step_after(after_ns)
    }

    /// Ticks timed, and how many were in step.
    pub fn ticks(&self) -> (usize, usize) {
        let in_step = self
            .screens
            .iter()
            .filter(|(_, l)| *l <= self.in_step_ns)
            .count();
        (self.screens.len(), in_step)
    }

    /// The median and the 99th percentile of the ticks' lags (ms).
    pub fn spread_ms(&self) -> (f64, f64) {
        let mut lags: Vec<u64> = self.screens.iter().map(|(_, l)| *l).collect();
        if lags.is_empty() {
            return (0.0, 0.0);
        }
        lags.sort_unstable();
        let at = |q: f64| lags[((q * lags.len() as f64) as usize).min(lags.len() - 1)] as f64 / 1e6;
        (at(0.5), at(0.99))
    }

    /// The largest lag of any tick (ms).
    pub fn worst_ms(&self) -> f64 {
        self.screens.iter().map(|(_, l)| *l).max().unwrap_or(0) as f64 / 1e6
    }
}

/// What the arm reported, checked against its envelope: inside the workspace polygon, never faster
/// than the speed limit.
#[derive(Debug)]
pub struct EnvelopeCheck {
    envelope: EnvelopeConfig,
    /// Statuses checked.
    pub statuses: u64,
    /// Each status outside the envelope, in words.
    pub violations: Vec<String>,
}

/// How far outside the polygon a reported position may lie (m): the driver's own edge tolerance is far
/// below it, this is rounding in the simulated arm.
const POSITION_TOLERANCE_M: f64 = 1e-6;

impl EnvelopeCheck {
    /// Checks against `envelope`.
    pub fn new(envelope: EnvelopeConfig) -> EnvelopeCheck {
        EnvelopeCheck {
            envelope,
            statuses: 0,
            violations: Vec::new(),
        }
    }

    /// Takes in one status.
    pub fn see(&mut self, status: &ArmStatus) {
        self.statuses += 1;
        let [x, y, _] = status.position;
        if !self
            .envelope
            .workspace
            .contains([x, y], POSITION_TOLERANCE_M)
        {
            self.violations.push(format!(
                "sample {}: the hand at ({x:.4}, {y:.4}) m, outside the workspace",
                status.end_sample
            ));
        }
        let [vx, vy] = status.velocity.0;
        let speed = vx.hypot(vy);
        if speed > self.envelope.max_speed * (1.0 + 1e-9) {
            self.violations.push(format!(
                "sample {}: {speed:.4} m/s, above the limit of {} m/s",
                status.end_sample, self.envelope.max_speed
            ));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use aibmi_proto::frames::Table;

    #[test]
    fn a_hole_in_a_sequence_is_found_and_a_new_life_starts_at_zero() {
        let mut s = SeqCheck::default();
        for seq in [5, 6, 7, 9, 10] {
            s.see("aibmi/x/eeg/raw", 0, seq);
        }
        // a restarted publisher begins again at 0; its first message missing is a hole
        for seq in [1, 2] {
            s.see("aibmi/x/eeg/raw", 1, seq);
        }
        s.see("aibmi/x/eeg/raw", 1, 2);
        assert_eq!(
            s.holes,
            vec![
                Hole {
                    key: "aibmi/x/eeg/raw".into(),
                    epoch: 0,
                    expected: 8,
                    got: 9
                },
                Hole {
                    key: "aibmi/x/eeg/raw".into(),
                    epoch: 1,
                    expected: 0,
                    got: 1
                }
            ]
        );
        assert_eq!((s.lost(), s.out_of_order, s.messages), (2, 1, 8));
    }

    #[test]
    fn the_loop_is_back_in_step_at_its_first_prompt_screen() {
        let mut l = LoopLag::new(20.0);
        let ms = 1_000_000;
        for k in 0..10u64 {
            l.chunk(k * 50, k * 50 * ms);
        }
        // ticks 0-3 prompt (2 ms), 4-6 late after a stall ending at 360 ms, 7 catching up within
        // the bound (19 ms), 8-9 prompt again
        for k in 0..10u64 {
            let published = match k {
                4..=7 => 360 * ms + (k - 4) * 3 * ms,
                _ => k * 50 * ms + 2 * ms,
            };
            assert!(l.screen(k * 50, published).is_some());
        }
        assert_eq!(l.in_step_after(200 * ms), Some(369 * ms));
        assert_eq!(l.in_step_after(0), Some(2 * ms));
        assert_eq!(l.in_step_after(1000 * ms), None);
        // a stall ending at 340 ms: the next screen (360 ms) is late, so back at the first in step;
        // one ending at 380 ms is followed at once by a screen in step
        assert_eq!(l.back_in_step(340 * ms), Some(369 * ms));
        assert_eq!(l.back_in_step(380 * ms), Some(380 * ms));
        assert_eq!(l.back_in_step(1000 * ms), None);
        assert_eq!(l.ticks(), (10, 7));
        assert!((l.worst_ms() - 160.0).abs() < 1e-9, "{}", l.worst_ms());
        assert_eq!(l.spread_ms(), (2.0, 160.0));
        assert_eq!(l.chunk_at(101), Some(150 * ms));
        assert_eq!(
            l.screen(10_000, 0),
            None,
            "a screen without its chunk is not timed"
        );
    }

    #[test]
    fn a_hand_outside_the_workspace_or_too_fast_is_a_violation() {
        let mut e = EnvelopeCheck::new(EnvelopeConfig::default());
        let status = |x: f64, vx: f64| ArmStatus {
            end_sample: 7,
            position: [x, 0.0, 0.1],
            velocity: Table::new(vx, 0.0),
            gripper_closed: false,
            holding: false,
            busy: false,
            limits: 0,
            refused: None,
        };
        let (lo, hi) = EnvelopeConfig::default().workspace.bounds();
        let mid = (lo[0] + hi[0]) / 2.0;
        e.see(&status(mid, 0.05));
        assert!(e.violations.is_empty(), "{:?}", e.violations);
        e.see(&status(hi[0] + 0.01, 0.0));
        e.see(&status(mid, 0.06));
        assert_eq!(e.statuses, 3);
        assert_eq!(e.violations.len(), 2, "{:?}", e.violations);
        assert!(e.violations[0].contains("outside the workspace"));
        assert!(e.violations[1].contains("above the limit"));
    }
}
