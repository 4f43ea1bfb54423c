//! The open-loop text task (SPEC 6): a prompt for `trial_s` seconds, then `rest_s` of rest, at 100 Hz
//! ticks, prompts in shuffled groups of four. No cursor.

use crate::config::OpenLoopConfig;
use crate::schedule::balanced;
use crate::task::{Flags, Screen, Task, Tick, task_state};
use crate::trial::{TrialKind, TrialRecord};
use aibmi_proto::{TaskState, task_kind};
use rand::SeedableRng;

/// The open-loop task's state.
pub struct OpenLoop {
    prompts: Vec<usize>,
    trial_ticks: u64,
    rest_ticks: u64,
    tick_samples: u64,
    tick_hz: f64,
    /// Ticks stepped so far.
    ticks: u64,
    start_sample: Option<u64>,
    records: Vec<TrialRecord>,
}

impl OpenLoop {
    /// A block for `config` at `raw_rate_hz`, prompts drawn from `seed`.
    pub fn new(config: &OpenLoopConfig, raw_rate_hz: f64, seed: u64) -> OpenLoop {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        OpenLoop {
            prompts: balanced(&mut rng, 4, config.trials),
            trial_ticks: (config.trial_s * config.tick_hz).round() as u64,
            rest_ticks: (config.rest_s * config.tick_hz).round() as u64,
            tick_samples: (raw_rate_hz / config.tick_hz).round().max(1.0) as u64,
            tick_hz: config.tick_hz,
            ticks: 0,
            start_sample: None,
            records: Vec::new(),
        }
    }

    fn period(&self) -> u64 {
        self.trial_ticks + self.rest_ticks
    }

    /// The screen for tick index `k` (0-based) of the block.
    fn screen(&self, k: u64) -> (u32, Screen) {
        let trial = (k / self.period()) as usize;
        let in_trial = k % self.period() < self.trial_ticks;
        let prompted = self
            .prompts
            .get(trial)
            .filter(|_| in_trial)
            .map(|p| *p as u8);
        let screen = Screen {
            prompted,
            rest: prompted.is_none(),
            ..Screen::default()
        };
        (trial.min(self.prompts.len()) as u32, screen)
    }
}

impl Task for OpenLoop {
    fn kind(&self) -> u8 {
        task_kind::OPEN_LOOP
    }

    fn tick_samples(&self) -> u64 {
        self.tick_samples
    }

    fn initial(&self, end_sample: u64) -> TaskState {
        let (trial, screen) = self.screen(0);
        task_state(self.kind(), end_sample, trial, screen, Flags::default())
    }

    fn step(&mut self, tick: Tick) -> TaskState {
        let start = *self
            .start_sample
            .get_or_insert(tick.end_sample - self.tick_samples);
        self.ticks += 1;
        let k = self.ticks;
        let total = self.prompts.len() as u64 * self.period();
        // the tick that closes a trial's prompt period
        let trial_end = k % self.period() == self.trial_ticks && k <= total;
        if trial_end {
            let trial = ((k - 1) / self.period()) as u32;
            let mut r = TrialRecord::open(
                trial,
                TrialKind::Prompt,
                start + (k - self.trial_ticks) * self.tick_samples,
                [0.0, 0.0],
            );
            r.end_sample = tick.end_sample;
            r.prompted = Some(self.prompts[trial as usize] as u8);
            r.success = true;
            r.duration_s = self.trial_ticks as f64 / self.tick_hz;
            self.records.push(r);
        }
        let done = k >= total;
        let (trial, screen) = self.screen(k);
        let flags = Flags {
            trial_end,
            done,
            ..Flags::default()
        };
        task_state(self.kind(), tick.end_sample, trial, screen, flags)
    }

    fn done(&self) -> bool {
        self.ticks >= self.prompts.len() as u64 * self.period()
    }

    fn records(&self) -> &[TrialRecord] {
        &self.records
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prompts_rest_and_block_length_follow_the_config() {
        let cfg = OpenLoopConfig {
            trials: 8,
            trial_s: 2.0,
            rest_s: 0.5,
            tick_hz: 100.0,
        };
        let mut task = OpenLoop::new(&cfg, 1000.0, 3);
        assert_eq!(task.tick_samples(), 10);
        let first = task.initial(0);
        assert!(first.prompted.is_some() && !first.rest);
        let mut states = Vec::new();
        let mut e = 0;
        while !task.done() {
            e += 10;
            states.push(task.step(Tick {
                end_sample: e,
                velocity: None,
            }));
        }
        // 8 trials of 250 ticks
        assert_eq!(states.len(), 2000);
        assert_eq!(task.records().len(), 8);
        assert!(states.last().unwrap().done);
        // prompt for 200 ticks (the initial screen and 199 steps), rest for 50
        assert!(states[198].prompted.is_some());
        assert!(states[199].trial_end && states[199].rest && states[199].prompted.is_none());
        assert!(states[248].rest);
        assert!(states[249].prompted.is_some(), "the next prompt is shown");
        let mut classes: Vec<u8> = task.records()[..4]
            .iter()
            .map(|r| r.prompted.unwrap())
            .collect();
        classes.sort_unstable();
        assert_eq!(classes, vec![0, 1, 2, 3], "prompts in groups of four");
        assert_eq!(task.records()[1].start_sample, 2500);
        assert_eq!(task.records()[1].end_sample, 4500);
        assert!(states.iter().all(|s| !s.adapt && !s.sync));
    }
}
