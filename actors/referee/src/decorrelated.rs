//! The decorrelated closed-loop task (SPEC 6): a prompt in a box at one of 8 angles, independent of the
//! prompt; the decoded velocity is rotated so the prompted action points at the box and projected onto
//! the centre-box segment (the opposite action moves back). The cursor moves only in the last
//! `moving_s` seconds; boxes are not selectable, so every trial lasts `shown_s`.

use crate::config::DecorrelatedConfig;
use crate::geometry::{Vec2, angle, dot, on_circle, rotate};
use crate::schedule::balanced;
use crate::task::{Adaptation, Flags, Screen, Task, Tick, task_state};
use crate::trial::{TrialKind, TrialRecord};
use aibmi_proto::{TaskState, task_kind};
use rand::SeedableRng;

/// Screen direction of each action in the CNN's output order (left, right, up, down).
pub const ACTION_DIRECTIONS: [Vec2; 4] = [[-1.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, -1.0]];

/// The decorrelated task's state.
pub struct Decorrelated {
    cfg: DecorrelatedConfig,
    adaptation: Adaptation,
    dt: f64,
    angles: Vec<usize>,
    prompts: Vec<usize>,
    trial: usize,
    /// Ticks into the current trial.
    ticks: u64,
    /// Position along the centre-box segment (a.u.).
    along: f64,
    record: TrialRecord,
    records: Vec<TrialRecord>,
    tick_samples: u64,
}

impl Decorrelated {
    /// A block of `cfg` with ticks of `dt` seconds (`tick_samples` raw samples), orders from `seed`.
    pub fn new(
        cfg: &DecorrelatedConfig,
        adaptation: Adaptation,
        dt: f64,
        tick_samples: u64,
        seed: u64,
    ) -> Decorrelated {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let angles = balanced(&mut rng, 8, cfg.trials);
        let prompts = balanced(&mut rng, 4, cfg.trials);
        let mut task = Decorrelated {
            cfg: cfg.clone(),
            adaptation,
            dt,
            angles,
            prompts,
            trial: 0,
            ticks: 0,
            along: 0.0,
            record: TrialRecord::open(0, TrialKind::Decorrelated, 0, [0.0, 0.0]),
            records: Vec::new(),
            tick_samples,
        };
        task.open_trial(0);
        task
    }

    fn target(&self) -> Option<Vec2> {
        self.angles
            .get(self.trial)
            .map(|&a| on_circle(self.cfg.radius, 45.0 * a as f64))
    }

    fn open_trial(&mut self, start_sample: u64) {
        self.ticks = 0;
        self.along = 0.0;
        let mut r = TrialRecord::open(
            self.trial as u32,
            TrialKind::Decorrelated,
            start_sample,
            [0.0, 0.0],
        );
        r.target_index = self.angles.get(self.trial).map(|a| *a as u8);
        r.target = self.target();
        r.diameter = self.cfg.width;
        r.prompted = self.prompts.get(self.trial).map(|p| *p as u8);
        self.record = r;
    }

    fn cursor(&self) -> Vec2 {
        match self.angles.get(self.trial) {
            Some(&a) => on_circle(self.along, 45.0 * a as f64),
            None => [0.0, 0.0],
        }
    }

    fn screen(&self) -> Screen {
        Screen {
            cursor: self.cursor(),
            target: self.target(),
            diameter: if self.done() { 0.0 } else { self.cfg.width },
            prompted: self.prompts.get(self.trial).map(|p| *p as u8),
            rest: false,
        }
    }
}

impl Task for Decorrelated {
    fn kind(&self) -> u8 {
        task_kind::DECORRELATED
    }

    fn tick_samples(&self) -> u64 {
        self.tick_samples
    }

    fn initial(&self, end_sample: u64) -> TaskState {
        task_state(self.kind(), end_sample, 0, self.screen(), Flags::default())
    }

    fn step(&mut self, tick: Tick) -> TaskState {
        if self.done() {
            let flags = Flags::DONE;
            return task_state(
                self.kind(),
                tick.end_sample,
                self.trial as u32,
                self.screen(),
                flags,
            );
        }
        if self.ticks == 0 {
            self.record.start_sample = tick.end_sample - self.tick_samples;
        }
        self.ticks += 1;
        let t = self.ticks as f64 * self.dt;
        let moving = t - self.dt >= self.cfg.shown_s - self.cfg.moving_s - 1e-9;
        let target = self.target().expect("a trial is running");
        if moving {
            let v = tick.velocity.unwrap_or([0.0, 0.0]);
            let prompt = ACTION_DIRECTIONS[self.prompts[self.trial]];
            let toward = angle(target) - angle(prompt);
            let u = [target[0] / self.cfg.radius, target[1] / self.cfg.radius];
            let before = self.along;
            self.along =
                (self.along + dot(rotate(v, toward), u) * self.dt).clamp(0.0, self.cfg.radius);
            self.record.path_length += (self.along - before).abs();
        }
        let c = self.cursor();
        self.record
            .distance
            .push(crate::geometry::distance(c, target) as f32);
        let trial_end = t >= self.cfg.shown_s - 1e-9;
        let flags = self.adaptation.flags(t, trial_end);
        if trial_end {
            let mut r = self.record.clone();
            r.end_sample = tick.end_sample;
            r.duration_s = t;
            r.success = true;
            r.progress = Some(self.along / self.cfg.radius);
            self.records.push(r);
            self.trial += 1;
            self.open_trial(tick.end_sample);
        }
        let flags = Flags {
            done: self.done(),
            ..flags
        };
        task_state(
            self.kind(),
            tick.end_sample,
            self.trial as u32,
            self.screen(),
            flags,
        )
    }

    fn done(&self) -> bool {
        self.trial >= self.angles.len()
    }

    fn records(&self) -> &[TrialRecord] {
        &self.records
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn task(adapt: bool) -> Decorrelated {
        let cfg = DecorrelatedConfig {
            trials: 16,
            ..DecorrelatedConfig::default()
        };
        let adaptation = Adaptation {
            enabled: adapt,
            after_s: 1.0,
        };
        Decorrelated::new(&cfg, adaptation, 0.05, 50, 9)
    }

    #[test]
    fn the_prompted_action_moves_toward_the_box_only_in_the_last_five_seconds() {
        let mut t = task(true);
        let first = t.initial(1000);
        let target = *first.target.unwrap();
        let prompt = first.prompted.unwrap() as usize;
        // decode exactly the prompted action at full speed, 0.5 a.u./s
        let v = ACTION_DIRECTIONS[prompt].map(|x| x * 0.5);
        let mut e = 1000;
        let mut states = Vec::new();
        for _ in 0..140 {
            e += 50;
            states.push(t.step(Tick {
                end_sample: e,
                velocity: Some(v),
            }));
        }
        // frozen for the first 2 s (40 ticks)
        assert_eq!(states[39].cursor, [0.0, 0.0]);
        // then along the segment toward the box: 0.5 a.u./s for 5 s would be 2.5 a.u., clamped at 0.8
        let moved = *states[60].cursor;
        let d0 = crate::geometry::distance([0.0, 0.0], target);
        let d1 = crate::geometry::distance(moved, target);
        assert!(d1 < d0 - 0.4, "moved toward the box: {d0} -> {d1}");
        let r = &t.records()[0];
        assert!(
            (r.progress.unwrap() - 1.0).abs() < 1e-9,
            "reached the box end: {r:?}"
        );
        assert!(
            (r.duration_s - 7.0).abs() < 1e-9,
            "not selectable: the full 7 s"
        );
        assert!(states[139].trial_end && states[139].sync && !states[139].adapt);
        assert!(
            !states[19].adapt && states[20].adapt,
            "adapting from 1 s into the trial"
        );
        assert_eq!(
            states[139].cursor,
            [0.0, 0.0],
            "the next trial starts at the centre"
        );
    }

    #[test]
    fn the_opposite_action_moves_away_and_orders_are_balanced() {
        let mut t = task(false);
        let prompt = t.initial(1000).prompted.unwrap() as usize;
        let opposite = [1, 0, 3, 2][prompt];
        let v = ACTION_DIRECTIONS[opposite].map(|x| x * 0.5);
        let mut e = 1000;
        while !t.done() {
            e += 50;
            let s = t.step(Tick {
                end_sample: e,
                velocity: Some(v),
            });
            assert!(!s.adapt && !s.sync, "no adaptation in this block");
        }
        assert_eq!(t.records().len(), 16);
        assert!(
            t.records()[0].progress.unwrap() == 0.0,
            "the cursor cannot pass behind the centre"
        );
        let mut per_angle = [0; 8];
        let mut per_prompt = [0; 4];
        for r in t.records() {
            per_angle[r.target_index.unwrap() as usize] += 1;
            per_prompt[r.prompted.unwrap() as usize] += 1;
        }
        assert_eq!(per_angle, [2; 8]);
        assert_eq!(per_prompt, [4; 4]);
    }
}
