//! Center-out 8 (SPEC 6): eight radial targets every 45 deg, each followed by the centre target. A target
//! is acquired when the cursor's centre stays inside it for `hold_s` contiguously; a trial not acquired
//! within `timeout_s` fails, and a centre target that times out resets the cursor to the centre.

use crate::config::CenterOutConfig;
use crate::geometry::{Vec2, clamp_square, distance, on_circle};
use crate::schedule::balanced;
use crate::task::{Adaptation, Flags, Screen, Task, Tick, task_state};
use crate::trial::{TrialKind, TrialRecord};
use aibmi_proto::{TaskState, task_kind};
use rand::SeedableRng;

/// The center-out task's state.
pub struct CenterOut {
    cfg: CenterOutConfig,
    adaptation: Adaptation,
    dt: f64,
    tick_samples: u64,
    radial: Vec<usize>,
    /// Radial trials started so far.
    radial_done: usize,
    /// The current trial aims at the centre.
    at_centre: bool,
    trial: u32,
    cursor: Vec2,
    ticks: u64,
    hold_since: Option<f64>,
    record: TrialRecord,
    records: Vec<TrialRecord>,
    finished: bool,
}

impl CenterOut {
    /// A block of `cfg` with ticks of `dt` seconds (`tick_samples` raw samples), target order from `seed`.
    pub fn new(
        cfg: &CenterOutConfig,
        adaptation: Adaptation,
        dt: f64,
        tick_samples: u64,
        seed: u64,
    ) -> CenterOut {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut task = CenterOut {
            cfg: cfg.clone(),
            adaptation,
            dt,
            tick_samples,
            radial: balanced(&mut rng, 8, cfg.radial_trials),
            radial_done: 0,
            at_centre: false,
            trial: 0,
            cursor: [0.0, 0.0],
            ticks: 0,
            hold_since: None,
            record: TrialRecord::open(0, TrialKind::Radial, 0, [0.0, 0.0]),
            records: Vec::new(),
            finished: cfg.radial_trials == 0,
        };
        task.open_trial(0);
        task
    }

    fn target(&self) -> Vec2 {
        if self.at_centre {
            [0.0, 0.0]
        } else {
            on_circle(self.cfg.radius, 45.0 * self.radial[self.radial_done] as f64)
        }
    }

    fn open_trial(&mut self, start_sample: u64) {
        self.ticks = 0;
        self.hold_since = None;
        let kind = if self.at_centre {
            TrialKind::Centre
        } else {
            TrialKind::Radial
        };
        let mut r = TrialRecord::open(self.trial, kind, start_sample, self.cursor);
        if !self.finished {
            r.target = Some(self.target());
            r.target_index = (!self.at_centre).then(|| self.radial[self.radial_done] as u8);
        }
        r.diameter = self.cfg.diameter;
        self.record = r;
    }

    fn screen(&self) -> Screen {
        Screen {
            cursor: self.cursor,
            target: (!self.finished).then(|| self.target()),
            diameter: if self.finished {
                0.0
            } else {
                self.cfg.diameter
            },
            prompted: None,
            rest: self.finished,
        }
    }

    fn close_trial(&mut self, end_sample: u64, t: f64, success: bool) {
        let mut r = std::mem::replace(
            &mut self.record,
            TrialRecord::open(0, TrialKind::Radial, 0, [0.0, 0.0]),
        );
        r.end_sample = end_sample;
        r.duration_s = t;
        r.success = success;
        self.records.push(r);
        if self.at_centre {
            if !success {
                self.cursor = [0.0, 0.0];
            }
            self.at_centre = false;
        } else {
            self.radial_done += 1;
            self.at_centre = true;
            // the block ends with its last radial trial
            self.finished = self.radial_done >= self.radial.len();
        }
        self.trial += 1;
        self.open_trial(end_sample);
    }
}

impl Task for CenterOut {
    fn kind(&self) -> u8 {
        task_kind::CENTER_OUT
    }

    fn tick_samples(&self) -> u64 {
        self.tick_samples
    }

    fn initial(&self, end_sample: u64) -> TaskState {
        task_state(self.kind(), end_sample, 0, self.screen(), Flags::default())
    }

    fn step(&mut self, tick: Tick) -> TaskState {
        if self.finished {
            let flags = Flags::DONE;
            return task_state(
                self.kind(),
                tick.end_sample,
                self.trial,
                self.screen(),
                flags,
            );
        }
        if self.ticks == 0 {
            self.record.start_sample = tick.end_sample - self.tick_samples;
            self.record.start_cursor = self.cursor;
        }
        self.ticks += 1;
        let t = self.ticks as f64 * self.dt;
        let v = tick.velocity.unwrap_or([0.0, 0.0]);
        let before = self.cursor;
        self.cursor = clamp_square(
            [before[0] + v[0] * self.dt, before[1] + v[1] * self.dt],
            self.cfg.bound,
        );
        self.record.path_length += distance(before, self.cursor);
        let target = self.target();
        let d = distance(self.cursor, target);
        self.record.distance.push(d as f32);
        // a tolerance for the sum of many float steps landing exactly on the edge
        let inside = d <= self.cfg.diameter / 2.0 + 1e-9;
        let mut outcome = None;
        if inside {
            let since = *self.hold_since.get_or_insert(t);
            self.record.first_touch_s.get_or_insert(t);
            if t - since >= self.cfg.hold_s - 1e-9 {
                self.record.acquire_start_s = Some(since);
                outcome = Some(true);
            }
        } else {
            self.hold_since = None;
        }
        if outcome.is_none() && t >= self.cfg.timeout_s - 1e-9 {
            outcome = Some(false);
        }
        let trial_end = outcome.is_some();
        let flags = self.adaptation.flags(t, trial_end);
        if let Some(success) = outcome {
            self.close_trial(tick.end_sample, t, success);
        }
        let flags = Flags {
            done: self.finished,
            ..flags
        };
        task_state(
            self.kind(),
            tick.end_sample,
            self.trial,
            self.screen(),
            flags,
        )
    }

    fn done(&self) -> bool {
        self.finished
    }

    fn records(&self) -> &[TrialRecord] {
        &self.records
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn task(trials: usize) -> CenterOut {
        let cfg = CenterOutConfig {
            radial_trials: trials,
            ..CenterOutConfig::default()
        };
        let adaptation = Adaptation {
            enabled: true,
            after_s: 1.0,
        };
        CenterOut::new(&cfg, adaptation, 0.05, 50, 2)
    }

    /// Steps with a velocity of `speed` a.u./s straight at the current target; returns the states.
    fn drive(t: &mut CenterOut, speed: f64, ticks: usize) -> Vec<TaskState> {
        let mut e = 1000;
        (0..ticks)
            .map(|_| {
                e += 50;
                let s = t.screen();
                let v = match s.target {
                    Some(g) => {
                        let d = distance(s.cursor, g);
                        let step = (speed * 0.05).min(d);
                        if d < 1e-12 {
                            [0.0, 0.0]
                        } else {
                            [
                                (g[0] - s.cursor[0]) / d * step / 0.05,
                                (g[1] - s.cursor[1]) / d * step / 0.05,
                            ]
                        }
                    }
                    None => [0.0, 0.0],
                };
                t.step(Tick {
                    end_sample: e,
                    velocity: Some(v),
                })
            })
            .collect()
    }

    #[test]
    fn a_held_target_is_acquired_after_500_ms_and_the_centre_follows() {
        let mut t = task(8);
        let states = drive(&mut t, 0.5, 200);
        let first = &t.records()[0];
        assert_eq!(first.kind, TrialKind::Radial);
        assert!(first.success);
        // the edge of a 0.6 target at 0.7 is 0.4 away: 0.8 s at 0.5 a.u./s, then the 0.5 s hold
        assert!(
            (first.first_touch_s.unwrap() - 0.8).abs() < 1e-9,
            "{first:?}"
        );
        assert!((first.duration_s - 1.3).abs() < 1e-9);
        assert_eq!(first.dial_in_s(), Some(0.0), "the first touch was held");
        // a straight line: 26 ticks of 0.025 a.u.
        assert!(
            (first.path_length - 0.65).abs() < 1e-9,
            "{}",
            first.path_length
        );
        assert_eq!(t.records()[1].kind, TrialKind::Centre);
        assert_eq!(t.records()[1].target, Some([0.0, 0.0]));
        let ends: Vec<&TaskState> = states.iter().filter(|s| s.trial_end).collect();
        assert!(ends.iter().all(|s| s.sync && !s.adapt));
    }

    #[test]
    fn timeouts_fail_and_a_timed_out_centre_resets_the_cursor() {
        let mut t = task(8);
        let mut e = 1000;
        // no movement: the radial target times out after 24 s (480 ticks)
        for _ in 0..480 {
            e += 50;
            t.step(Tick {
                end_sample: e,
                velocity: Some([0.0, 0.0]),
            });
        }
        let r = &t.records()[0];
        assert!(!r.success && (r.duration_s - 24.0).abs() < 1e-9);
        assert_eq!(r.first_touch_s, None);
        // the centre target: move away and stay out until it times out
        for _ in 0..480 {
            e += 50;
            t.step(Tick {
                end_sample: e,
                velocity: Some([0.5, 0.5]),
            });
        }
        assert_eq!(t.records().len(), 2);
        assert!(!t.records()[1].success);
        assert_eq!(
            t.screen().cursor,
            [0.0, 0.0],
            "reset after a centre timeout"
        );
    }

    #[test]
    fn leaving_the_target_restarts_the_hold_and_counts_as_dial_in() {
        let mut t = task(8);
        let target = t.screen().target.unwrap();
        let mut e = 1000;
        let mut step = |t: &mut CenterOut, v: Vec2| {
            e += 50;
            t.step(Tick {
                end_sample: e,
                velocity: Some(v),
            })
        };
        let u = [target[0] / 0.7, target[1] / 0.7];
        // 0.8 s to the edge, 0.2 s inside, out again, back in and hold
        for _ in 0..18 {
            step(&mut t, [u[0] * 0.5, u[1] * 0.5]);
        }
        for _ in 0..4 {
            step(&mut t, [-u[0] * 0.5, -u[1] * 0.5]);
        }
        for _ in 0..4 {
            step(&mut t, [u[0] * 0.5, u[1] * 0.5]);
        }
        for _ in 0..20 {
            step(&mut t, [0.0, 0.0]);
        }
        let r = &t.records()[0];
        assert!(r.success);
        assert!((r.first_touch_s.unwrap() - 0.8).abs() < 1e-9);
        assert!(r.dial_in_s().unwrap() > 0.3, "{r:?}");
    }

    #[test]
    fn the_cursor_stays_in_bounds_and_the_block_ends_with_its_last_radial_trial() {
        let mut t = task(16);
        drive(&mut t, 0.5, 4000);
        assert!(t.done());
        let radial = t
            .records()
            .iter()
            .filter(|r| r.kind == TrialKind::Radial)
            .count();
        assert_eq!(radial, 16);
        assert_eq!(t.records().len(), 31, "no trailing centre trial");
        let mut per_target = [0; 8];
        for r in t.records().iter().filter(|r| r.kind == TrialKind::Radial) {
            per_target[r.target_index.unwrap() as usize] += 1;
        }
        assert_eq!(per_target, [2; 8]);
        let mut far = task(8);
        let mut e = 1000;
        for _ in 0..200 {
            e += 50;
            let s = far.step(Tick {
                end_sample: e,
                velocity: Some([0.5, 0.5]),
            });
            assert!(s.cursor[0] <= 1.0 && s.cursor[1] <= 1.0);
        }
    }
}
