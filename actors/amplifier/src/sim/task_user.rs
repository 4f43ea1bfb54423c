//! The simulated user watching the task referee's screen (`task/state`) through a reaction delay, and
//! choosing what to imagine and where to look from what it sees.
//!
//! Lock-step without a round trip per tick: the user at sample `s` sees the screen as it was at
//! `s - lag`, so the amplifier can run up to `lag` ahead of the referee. Which screen that is depends only
//! on the states' sample stamps, never on when they arrived, so a seed replays bit for bit.

use std::collections::VecDeque;

use aibmi_proto::{TaskState, task_kind};
use rand::Rng;

use super::intent::{CursorPolicy, Intent, MotorClass};
use super::steer;

/// The motor class of each action in the CNN's output order (left, right, up, down).
pub const ACTION_CLASSES: [MotorClass; 4] = [
    MotorClass::LeftHand,
    MotorClass::RightHand,
    MotorClass::BothHands,
    MotorClass::Feet,
];

/// What the user does at a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Seen {
    /// The screen of `s - lag` has not arrived yet: wait.
    NotYet,
    /// The block is over (as seen).
    Done,
    /// Imagine and look.
    Act(Intent),
}

/// The user's view of the screen and its cursor policy.
#[derive(Debug, Clone)]
pub struct TaskUser {
    lag_samples: u64,
    states: VecDeque<TaskState>,
    policy: CursorPolicy,
    /// Inside this fraction of the target's radius the user stops imagining movement.
    rest_fraction: f64,
    /// Where the eyes rest in a closed-loop task.
    fixations: Fixations,
    /// How far the hand keeps from the places to avoid, in multiples of the target's radius.
    clearance: f64,
    /// Until this sample the newest screen counts as seen even when no later one arrived (the loop lost
    /// its messages: see [`TaskUser::release`]).
    released_until: u64,
}

/// The eyes' rhythm in a closed-loop task: they dwell on the target and glance at the cursor, in turn.
/// The dwell and the glance differ in length, so the saccades' order in a 1 s window says on which side
/// the target is (with equal lengths only its axis would show after the DSP's high-pass).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Fixations {
    /// Samples on the target (0: the eyes stay on the target).
    pub target_samples: u64,
    /// Samples on the cursor after each dwell on the target.
    pub cursor_samples: u64,
}

impl Fixations {
    /// Whether the eyes are on the cursor at `sample`.
    pub fn on_cursor(&self, sample: u64) -> bool {
        let period = self.target_samples + self.cursor_samples;
        self.target_samples > 0 && self.cursor_samples > 0 && sample % period >= self.target_samples
    }

    /// Samples from `sample` to the next saccade (`u64::MAX` if the eyes never move).
    pub fn samples_to_switch(&self, sample: u64) -> u64 {
        let period = self.target_samples + self.cursor_samples;
        if self.target_samples == 0 || self.cursor_samples == 0 {
            return u64::MAX;
        }
        let phase = sample % period;
        if phase < self.target_samples {
            self.target_samples - phase
        } else {
            period - phase
        }
    }
}

impl TaskUser {
    /// A user reacting `lag_samples` late, choosing a wrong action with probability `error_rate` and
    /// noticing it `notice_samples` after it began, looking at the target and the cursor in turn as
    /// `fixations` says.
    pub fn new(
        lag_samples: u64,
        error_rate: f64,
        notice_samples: u64,
        fixations: Fixations,
    ) -> TaskUser {
        TaskUser {
            lag_samples: lag_samples.max(1),
            states: VecDeque::new(),
            // the lag is the reaction delay: decisions take effect at once on the delayed view
            policy: CursorPolicy::new(0.0, 1000.0, error_rate)
                .noticing_errors_after(notice_samples),
            rest_fraction: 0.5,
            fixations,
            clearance: 0.0,
            released_until: 0,
        }
    }

    /// The loop lost the screens of a lost host's time: until sample `until` the user acts on the
    /// newest screen it has, as a person looks at a frozen screen.
    pub fn release(&mut self, until: u64) {
        self.released_until = self.released_until.max(until);
    }

    /// The same user keeping `clearance` target radii from the screen's places to avoid
    /// ([`TaskState::avoid`]) on its way to the target (see [`super::steer::aim`]).
    pub fn steering_clear(mut self, clearance: f64) -> TaskUser {
        self.clearance = clearance;
        self
    }

    /// The same user resting once the cursor is inside `fraction` of the target's radius (default 0.5;
    /// 0 never rests).
    pub fn resting_inside(mut self, fraction: f64) -> TaskUser {
        self.rest_fraction = fraction.max(0.0);
        self
    }

    /// Where the eyes rest.
    pub fn fixations(&self) -> Fixations {
        self.fixations
    }

    /// A screen from the referee (in sample order).
    pub fn observe(&mut self, state: &TaskState) {
        if self
            .states
            .back()
            .is_some_and(|b| b.end_sample >= state.end_sample)
        {
            return; // a repeat (a restarted referee) or out of order: the first one counts
        }
        self.states.push_back(state.clone());
    }

    /// The screen seen at `sample`, if known: the newest one stamped at or before `sample - lag` (the
    /// first screen before that), known once a screen stamped at or after `sample - lag` arrived.
    pub fn screen_at(&mut self, sample: u64) -> Option<&TaskState> {
        let when = sample.saturating_sub(self.lag_samples);
        if self.states.back()?.end_sample < when && sample >= self.released_until {
            return None;
        }
        // drop what can no longer be seen
        while self.states.len() > 1 && self.states[1].end_sample <= when {
            self.states.pop_front();
        }
        self.states.front()
    }

    /// What the user does at `sample`; `rng` draws its errors.
    pub fn act(&mut self, rng: &mut impl Rng, sample: u64) -> Seen {
        let Some(s) = self.screen_at(sample).cloned() else {
            return Seen::NotYet;
        };
        if s.done {
            return Seen::Done;
        }
        let on_cursor = self.fixations.on_cursor(sample);
        let gaze = match s.target {
            Some(_) if on_cursor && s.task != task_kind::OPEN_LOOP => *s.cursor,
            Some(t) => *t,
            None => [0.0, 0.0],
        };
        let class = match s.task {
            // the cursor's tasks and the arm's (its end effector is the cursor of the operator's view)
            task_kind::CENTER_OUT | task_kind::ROBOT_PAIRED | task_kind::ROBOT_SEQUENCE => match s
                .target
            {
                Some(t) => {
                    let d = ((t[0] - s.cursor[0]).powi(2) + (t[1] - s.cursor[1]).powi(2)).sqrt();
                    if d < self.rest_fraction * s.target_diameter / 2.0 {
                        MotorClass::Rest
                    } else {
                        let clearance = self.clearance * s.target_diameter / 2.0;
                        let avoid: Vec<[f64; 2]> = s.avoid.iter().map(|a| **a).collect();
                        let aim = steer::aim(*s.cursor, *t, &avoid, clearance);
                        self.policy.step(rng, sample, *s.cursor, aim)
                    }
                }
                None => MotorClass::Rest,
            },
            // prompted tasks: the prompted action, wherever the box is
            _ => s
                .prompted
                .map_or(MotorClass::Rest, |p| ACTION_CLASSES[p as usize % 4]),
        };
        Seen::Act(Intent {
            class,
            gaze_au: gaze,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use aibmi_proto::Screen;
    use rand::SeedableRng;

    fn state(end: u64, cursor: [f64; 2], done: bool) -> TaskState {
        TaskState {
            end_sample: end,
            task: task_kind::CENTER_OUT,
            trial: 0,
            cursor: cursor.into(),
            target: Some(Screen::new(0.7, 0.0)),
            target_diameter: 0.6,
            avoid: Vec::new(),
            prompted: None,
            rest: false,
            adapt: false,
            trial_end: false,
            sync: false,
            done,
        }
    }

    /// What `user` imagines at sample 0 with `screen` the only screen seen.
    fn first_class(
        mut user: TaskUser,
        screen: &TaskState,
        rng: &mut rand_chacha::ChaCha8Rng,
    ) -> MotorClass {
        user.observe(screen);
        match user.act(rng, 0) {
            Seen::Act(i) => i.class,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn the_user_sees_the_screen_a_lag_late_and_waits_for_it() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut u = TaskUser::new(350, 0.0, 1000, Fixations::default());
        assert_eq!(u.act(&mut rng, 0), Seen::NotYet);
        u.observe(&state(1000, [0.0, 0.0], false));
        // before the first screen's stamp + lag, the first screen is what is seen
        assert!(matches!(u.act(&mut rng, 1000), Seen::Act(i) if i.class == MotorClass::RightHand));
        assert_eq!(
            u.act(&mut rng, 1400),
            Seen::NotYet,
            "needs the screen of 1050"
        );
        u.observe(&state(1050, [0.9, 0.0], false));
        // the cursor passed the target: go left, looking at the target
        match u.act(&mut rng, 1400) {
            Seen::Act(i) => {
                assert_eq!(i.class, MotorClass::LeftHand);
                assert_eq!(i.gaze_au, [0.7, 0.0]);
            }
            other => panic!("{other:?}"),
        }
        u.observe(&state(1100, [0.7, 0.0], false));
        assert!(matches!(u.act(&mut rng, 1450), Seen::Act(i) if i.class == MotorClass::Rest));
        u.observe(&state(1150, [0.7, 0.0], true));
        assert!(
            matches!(u.act(&mut rng, 1480), Seen::Act(_)),
            "not seen yet"
        );
        assert_eq!(u.act(&mut rng, 1500), Seen::Done);
    }

    #[test]
    fn a_released_user_acts_on_the_last_screen_until_the_release_ends_then_waits_again() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut u = TaskUser::new(350, 0.0, 1000, Fixations::default());
        u.observe(&state(1000, [0.0, 0.0], false));
        assert_eq!(
            u.act(&mut rng, 1400),
            Seen::NotYet,
            "needs a screen of 1050"
        );
        // the loop lost its screens: 1200 more samples on the screen of 1000
        u.release(1400 + 1200);
        assert!(matches!(u.act(&mut rng, 1400), Seen::Act(i) if i.class == MotorClass::RightHand));
        assert!(matches!(u.act(&mut rng, 2599), Seen::Act(_)));
        assert_eq!(u.act(&mut rng, 2600), Seen::NotYet, "the release is over");
        // a new screen ends the wait as usual
        u.observe(&state(2300, [0.0, 0.0], false));
        assert!(matches!(u.act(&mut rng, 2600), Seen::Act(_)));
    }

    #[test]
    fn a_user_resting_inside_zero_keeps_steering_at_the_centre() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        // 0.05 past the target's centre, well inside its 0.3 radius
        let s = state(0, [0.75, 0.0], false);
        let class = |u: TaskUser, rng: &mut rand_chacha::ChaCha8Rng| first_class(u, &s, rng);
        let user = TaskUser::new(350, 0.0, 1000, Fixations::default());
        assert_eq!(class(user.clone(), &mut rng), MotorClass::Rest);
        assert_eq!(
            class(user.clone().resting_inside(0.1), &mut rng),
            MotorClass::LeftHand,
            "0.05 is outside a tenth of the radius"
        );
        assert_eq!(
            class(user.resting_inside(0.0), &mut rng),
            MotorClass::LeftHand
        );
    }

    #[test]
    fn the_eyes_dwell_on_the_target_and_glance_at_the_cursor() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let fixations = Fixations {
            target_samples: 600,
            cursor_samples: 200,
        };
        assert_eq!(fixations.samples_to_switch(0), 600);
        assert_eq!(fixations.samples_to_switch(650), 150);
        assert_eq!(fixations.samples_to_switch(799), 1);
        let mut u = TaskUser::new(350, 0.0, 1000, fixations);
        u.observe(&state(0, [0.2, 0.1], false));
        u.observe(&state(1000, [0.2, 0.1], false));
        let gaze = |u: &mut TaskUser, rng: &mut rand_chacha::ChaCha8Rng, t| match u.act(rng, t) {
            Seen::Act(i) => i.gaze_au,
            other => panic!("{other:?}"),
        };
        assert_eq!(gaze(&mut u, &mut rng, 100), [0.7, 0.0]);
        assert_eq!(gaze(&mut u, &mut rng, 599), [0.7, 0.0]);
        assert_eq!(gaze(&mut u, &mut rng, 600), [0.2, 0.1]);
        assert_eq!(gaze(&mut u, &mut rng, 799), [0.2, 0.1]);
        assert_eq!(gaze(&mut u, &mut rng, 800), [0.7, 0.0]);
    }

    #[test]
    fn prompted_tasks_follow_the_prompt() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut u = TaskUser::new(350, 0.5, 1000, Fixations::default());
        let mut s = state(0, [0.0, 0.0], false);
        s.task = task_kind::DECORRELATED;
        s.prompted = Some(2);
        s.target = Some(Screen::new(0.0, -0.8));
        u.observe(&s);
        for t in 0..300 {
            match u.act(&mut rng, t) {
                Seen::Act(i) => {
                    assert_eq!(i.class, MotorClass::BothHands, "no errors on a prompt");
                    assert_eq!(i.gaze_au, [0.0, -0.8], "the eyes follow the box");
                }
                other => panic!("{other:?}"),
            }
        }
    }

    #[test]
    fn a_user_steering_clear_goes_around_a_cube_in_the_way() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut s = state(0, [0.25, 0.0], false);
        s.task = task_kind::ROBOT_SEQUENCE;
        s.target_diameter = 0.15;
        s.avoid = vec![Screen::new(0.35, 0.0)];
        let class = |u: TaskUser, rng: &mut rand_chacha::ChaCha8Rng| first_class(u, &s, rng);
        let straight = TaskUser::new(350, 0.0, 1000, Fixations::default());
        assert_eq!(class(straight.clone(), &mut rng), MotorClass::RightHand);
        // the cube 0.1 ahead, inside 2 radii of the way: up and past it first
        let clear = straight.steering_clear(2.0);
        assert_eq!(class(clear, &mut rng), MotorClass::BothHands);
    }
}
