//! What the simulated user intends: a motor class and where the eyes look.

use rand::Rng;
use serde::{Deserialize, Serialize};

/// The four motor classes of the study and rest. Healthy prompts: left hand, right hand, both hands,
/// feet; they move the cursor left, right, up, down.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MotorClass {
    /// No imagery.
    Rest,
    /// Left hand: cursor left.
    LeftHand,
    /// Right hand: cursor right.
    RightHand,
    /// Both hands: cursor up.
    BothHands,
    /// Feet (or legs): cursor down.
    Feet,
}

impl MotorClass {
    /// The four active classes in the order of the KF's velocity states' directions: right, left, up, down.
    pub const ACTIVE: [MotorClass; 4] = [
        MotorClass::RightHand,
        MotorClass::LeftHand,
        MotorClass::BothHands,
        MotorClass::Feet,
    ];

    /// Code written on the trigger channel: 0 rest, 1 left, 2 right, 3 both, 4 feet.
    pub fn trigger_code(self) -> f32 {
        match self {
            MotorClass::Rest => 0.0,
            MotorClass::LeftHand => 1.0,
            MotorClass::RightHand => 2.0,
            MotorClass::BothHands => 3.0,
            MotorClass::Feet => 4.0,
        }
    }

    /// Unit direction on screen (x right, y up), zero for rest.
    pub fn direction(self) -> [f64; 2] {
        match self {
            MotorClass::Rest => [0.0, 0.0],
            MotorClass::LeftHand => [-1.0, 0.0],
            MotorClass::RightHand => [1.0, 0.0],
            MotorClass::BothHands => [0.0, 1.0],
            MotorClass::Feet => [0.0, -1.0],
        }
    }
}

/// The user's state at one moment.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intent {
    /// The imagined movement.
    pub class: MotorClass,
    /// Gaze position on the screen, a.u. (0, 0 = centre).
    pub gaze_au: [f64; 2],
}

impl Default for Intent {
    fn default() -> Self {
        Intent {
            class: MotorClass::Rest,
            gaze_au: [0.0, 0.0],
        }
    }
}

/// The open-loop text task's cue sequence (SPEC section 6): prompts randomised in groups of four, each
/// trial `trial_s` of the prompted action, then `rest_s` of rest.
#[derive(Debug, Clone)]
pub struct OpenLoopSchedule {
    trial_samples: u64,
    rest_samples: u64,
    order: Vec<MotorClass>,
}

impl OpenLoopSchedule {
    /// A schedule for `n_trials` trials at `rate_hz`, drawn with `rng`.
    pub fn new(
        rng: &mut impl Rng,
        rate_hz: f64,
        trial_s: f64,
        rest_s: f64,
        n_trials: usize,
    ) -> OpenLoopSchedule {
        let mut order = Vec::with_capacity(n_trials + 4);
        while order.len() < n_trials {
            let mut group = MotorClass::ACTIVE;
            for i in (1..4).rev() {
                group.swap(i, rng.gen_range(0..=i));
            }
            order.extend(group);
        }
        order.truncate(n_trials);
        OpenLoopSchedule {
            trial_samples: (trial_s * rate_hz).round() as u64,
            rest_samples: (rest_s * rate_hz).round() as u64,
            order,
        }
    }

    /// The prompted class at a sample index (rest between trials and after the last).
    pub fn class_at(&self, sample: u64) -> MotorClass {
        let period = self.trial_samples + self.rest_samples;
        let trial = (sample / period) as usize;
        match self.order.get(trial) {
            Some(c) if sample % period < self.trial_samples => *c,
            _ => MotorClass::Rest,
        }
    }

    /// Samples the whole schedule covers.
    pub fn total_samples(&self) -> u64 {
        self.order.len() as u64 * (self.trial_samples + self.rest_samples)
    }
}

/// The simulated user's policy in a cursor task: the action that moves the cursor toward the goal, chosen
/// after a reaction delay, sometimes wrong; a wrong action goes on until the user notices it.
#[derive(Debug, Clone)]
pub struct CursorPolicy {
    delay_samples: u64,
    error_rate: f64,
    /// How long a wrong action goes on before the user notices and decides again.
    notice_samples: u64,
    pending: Option<(u64, MotorClass)>,
    /// The best action as last seen: a new decision is made only when it changes.
    last_best: MotorClass,
    current: MotorClass,
    /// While the current action is a wrong one: when the user notices it.
    noticed_at: Option<u64>,
}

impl CursorPolicy {
    /// A policy reacting after `reaction_ms` at `rate_hz`, wrong with probability `error_rate`; a wrong
    /// action is never noticed (see [`CursorPolicy::noticing_errors_after`]).
    pub fn new(reaction_ms: f64, rate_hz: f64, error_rate: f64) -> CursorPolicy {
        CursorPolicy {
            delay_samples: (reaction_ms * rate_hz / 1000.0).round() as u64,
            error_rate,
            notice_samples: u64::MAX,
            pending: None,
            last_best: MotorClass::Rest,
            current: MotorClass::Rest,
            noticed_at: None,
        }
    }

    /// The same policy noticing a wrong action `samples` after it began, and deciding again (which may
    /// be wrong again, at the error rate). Without it a wrong action lasts until the best action
    /// changes, which for the opposite action (moving away keeps the same best action) is never.
    pub fn noticing_errors_after(mut self, samples: u64) -> CursorPolicy {
        self.notice_samples = samples.max(1);
        self
    }

    /// The best action for a cursor at `cursor` and a goal at `goal` (the dominant axis of the difference).
    pub fn best_action(cursor: [f64; 2], goal: [f64; 2]) -> MotorClass {
        let (dx, dy) = (goal[0] - cursor[0], goal[1] - cursor[1]);
        if dx.abs() < 1e-9 && dy.abs() < 1e-9 {
            MotorClass::Rest
        } else if dx.abs() >= dy.abs() {
            if dx > 0.0 {
                MotorClass::RightHand
            } else {
                MotorClass::LeftHand
            }
        } else if dy > 0.0 {
            MotorClass::BothHands
        } else {
            MotorClass::Feet
        }
    }

    /// Updates the policy with what the user sees at `sample` and returns the action performed now.
    pub fn step(
        &mut self,
        rng: &mut impl Rng,
        sample: u64,
        cursor: [f64; 2],
        goal: [f64; 2],
    ) -> MotorClass {
        let best = Self::best_action(cursor, goal);
        if self.noticed_at.is_some_and(|at| sample >= at) {
            // the user sees the cursor go the wrong way and decides again
            self.noticed_at = None;
            self.last_best = MotorClass::Rest;
        }
        if best != self.last_best {
            self.last_best = best;
            let mut wanted = best;
            if best != MotorClass::Rest && rng.gen_bool(self.error_rate.clamp(0.0, 1.0)) {
                // an error: one of the three other actions
                let others: Vec<MotorClass> = MotorClass::ACTIVE
                    .into_iter()
                    .filter(|c| *c != best)
                    .collect();
                wanted = others[rng.gen_range(0..others.len())];
            }
            self.pending = Some((sample + self.delay_samples, wanted));
        }
        if let Some((at, c)) = self.pending
            && sample >= at
        {
            self.current = c;
            self.pending = None;
            self.noticed_at =
                (c != self.last_best).then(|| sample.saturating_add(self.notice_samples));
        }
        self.current
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn prompts_come_in_shuffled_groups_of_four() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let s = OpenLoopSchedule::new(&mut rng, 1000.0, 20.0, 2.0, 12);
        for g in 0..3 {
            let mut seen: Vec<MotorClass> = (0..4)
                .map(|i| s.class_at((g * 4 + i) * 22_000 + 100))
                .collect();
            seen.sort_by_key(|c| c.trigger_code() as u32);
            assert_eq!(
                seen,
                vec![
                    MotorClass::LeftHand,
                    MotorClass::RightHand,
                    MotorClass::BothHands,
                    MotorClass::Feet
                ]
            );
        }
        assert_eq!(s.class_at(20_500), MotorClass::Rest, "rest between trials");
        assert_eq!(s.total_samples(), 12 * 22_000);
    }

    #[test]
    fn errors_happen_at_the_profile_rate_and_are_always_wrong() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let (mut wrong, mut decisions) = (0, 0);
        for trial in 0..2000u64 {
            let mut p = CursorPolicy::new(100.0, 1000.0, 0.2);
            let goal = [[0.5, 0.0], [-0.5, 0.0], [0.0, 0.5], [0.0, -0.5]][(trial % 4) as usize];
            let best = CursorPolicy::best_action([0.0, 0.0], goal);
            // the user watches every sample for longer than the reaction delay
            let mut action = MotorClass::Rest;
            for t in 0..300 {
                action = p.step(&mut rng, t, [0.0, 0.0], goal);
            }
            decisions += 1;
            if action != best {
                wrong += 1;
                assert_ne!(action, MotorClass::Rest);
            }
        }
        let rate = wrong as f64 / decisions as f64;
        assert!((rate - 0.2).abs() < 0.03, "error rate {rate}");
    }

    #[test]
    fn a_wrong_action_is_noticed_and_corrected() {
        // the goal is to the right; with every decision wrong the user never goes right, and each
        // wrong action lasts the notice time
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(6);
        let mut p = CursorPolicy::new(100.0, 1000.0, 1.0).noticing_errors_after(500);
        let mut changes = 0;
        let mut last = MotorClass::Rest;
        for t in 0..3000 {
            let a = p.step(&mut rng, t, [0.0, 0.0], [0.5, 0.0]);
            assert_ne!(a, MotorClass::RightHand);
            if a != last {
                changes += 1;
                last = a;
            }
        }
        // a decision every 100 + 500 samples; a new wrong one is sometimes the same as the last
        assert!((3..=5).contains(&changes), "{changes} changes");
        // with no errors it keeps the right action
        let mut p = CursorPolicy::new(100.0, 1000.0, 0.0).noticing_errors_after(500);
        let acts: Vec<MotorClass> = (0..3000)
            .map(|t| p.step(&mut rng, t, [0.0, 0.0], [0.5, 0.0]))
            .collect();
        assert!(acts[100..].iter().all(|a| *a == MotorClass::RightHand));
        // a wrong action the user never notices lasts while the best action stays the same
        let mut p = CursorPolicy::new(100.0, 1000.0, 1.0);
        let first = (0..200)
            .map(|t| p.step(&mut rng, t, [0.0, 0.0], [0.5, 0.0]))
            .last()
            .unwrap();
        assert!((200..3000).all(|t| p.step(&mut rng, t, [0.0, 0.0], [0.5, 0.0]) == first));
    }

    #[test]
    fn the_policy_reacts_after_its_delay() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let mut p = CursorPolicy::new(300.0, 1000.0, 0.0);
        assert_eq!(
            p.step(&mut rng, 0, [0.0, 0.0], [0.5, 0.1]),
            MotorClass::Rest
        );
        assert_eq!(
            p.step(&mut rng, 299, [0.0, 0.0], [0.5, 0.1]),
            MotorClass::Rest
        );
        assert_eq!(
            p.step(&mut rng, 300, [0.0, 0.0], [0.5, 0.1]),
            MotorClass::RightHand
        );
        assert_eq!(
            CursorPolicy::best_action([0.0, 0.0], [-0.1, -0.4]),
            MotorClass::Feet
        );
    }
}
