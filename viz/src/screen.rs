//! What is on the screen, tick by tick, from the referee's task state: the cursor and its trail, the
//! target, the velocity the referee applied, and the events worth a line in the log. Pure: no rerun.

use std::collections::VecDeque;

use aibmi_proto::{TaskState, task_kind};

/// A target on the screen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetView {
    /// Centre (a.u.).
    pub centre: [f32; 2],
    /// Radius (a.u.).
    pub radius: f32,
}

/// One tick of the screen.
#[derive(Debug, Clone, PartialEq)]
pub struct ScreenFrame {
    /// Sample index of the tick.
    pub sample: u64,
    /// Cursor position (a.u.); `None` in the open-loop task (no cursor).
    pub cursor: Option<[f32; 2]>,
    /// The target, if one is shown.
    pub target: Option<TargetView>,
    /// The cursor's recent path, oldest first.
    pub trail: Vec<[f32; 2]>,
    /// What the cursor moved since the previous tick of the same trial, per second (a.u./s).
    pub blended_velocity: Option<[f32; 2]>,
    /// Events of this tick, one line each.
    pub events: Vec<String>,
}

/// Follows the referee's states and keeps the trail.
#[derive(Debug, Clone)]
pub struct ScreenTracker {
    trail: VecDeque<[f32; 2]>,
    trail_ticks: usize,
    rate_hz: f64,
    last: Option<TaskState>,
}

fn task_name(task: u8) -> &'static str {
    match task {
        task_kind::OPEN_LOOP => "open loop",
        task_kind::DECORRELATED => "decorrelated",
        task_kind::CENTER_OUT => "center-out",
        task_kind::ROBOT_PAIRED => "robot, paired pick-and-place",
        task_kind::ROBOT_SEQUENCE => "robot, sequence pick-and-place",
        _ => "unknown task",
    }
}

impl ScreenTracker {
    /// A tracker keeping `trail_ticks` cursor positions, for a stream of `rate_hz` samples per second.
    pub fn new(trail_ticks: usize, rate_hz: f64) -> ScreenTracker {
        ScreenTracker {
            trail: VecDeque::with_capacity(trail_ticks + 1),
            trail_ticks,
            rate_hz,
            last: None,
        }
    }

    /// The frame of `s` (states in sample order; a repeat or an older state gives `None`).
    pub fn update(&mut self, s: &TaskState) -> Option<ScreenFrame> {
        if self
            .last
            .as_ref()
            .is_some_and(|l| l.end_sample >= s.end_sample)
        {
            return None;
        }
        let mut events = Vec::new();
        let previous = self.last.take();
        let new_trial = previous.as_ref().is_none_or(|p| p.trial != s.trial);
        if previous.is_none() {
            events.push(format!("{} block", task_name(s.task)));
        }
        let target_changed = previous.as_ref().is_none_or(|p| p.target != s.target);
        if new_trial || target_changed {
            match s.target {
                Some(t) => events.push(format!(
                    "trial {}: target at ({:.2}, {:.2}), diameter {:.2}{}",
                    s.trial,
                    t[0],
                    t[1],
                    s.target_diameter,
                    s.prompted
                        .map(|p| format!(", prompt {}", crate::paths::CLASS_NAMES[p as usize % 4]))
                        .unwrap_or_default()
                )),
                None if s.rest => events.push(format!("trial {}: rest", s.trial)),
                None => {}
            }
        }
        if s.trial_end {
            events.push(format!("trial {} ended", s.trial));
        }
        if s.sync {
            events.push("decoder parameters synced".into());
        }
        if s.done {
            events.push("block done".into());
        }
        let has_cursor = s.task != task_kind::OPEN_LOOP;
        let cursor = has_cursor.then(|| [s.cursor[0] as f32, s.cursor[1] as f32]);
        let blended_velocity = match (&previous, cursor) {
            (Some(p), Some(_)) if p.trial == s.trial && !new_trial => {
                let dt = (s.end_sample - p.end_sample) as f64 / self.rate_hz;
                Some([
                    ((s.cursor[0] - p.cursor[0]) / dt) as f32,
                    ((s.cursor[1] - p.cursor[1]) / dt) as f32,
                ])
            }
            _ => None,
        };
        if new_trial {
            self.trail.clear();
        }
        if let Some(c) = cursor {
            self.trail.push_back(c);
            while self.trail.len() > self.trail_ticks.max(1) {
                self.trail.pop_front();
            }
        }
        let frame = ScreenFrame {
            sample: s.end_sample,
            cursor,
            target: s.target.map(|t| TargetView {
                centre: [t[0] as f32, t[1] as f32],
                radius: (s.target_diameter / 2.0) as f32,
            }),
            trail: self.trail.iter().copied().collect(),
            blended_velocity,
            events,
        };
        self.last = Some(s.clone());
        Some(frame)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use aibmi_proto::Screen;

    fn state(end: u64, trial: u32, cursor: [f64; 2], target: Option<[f64; 2]>) -> TaskState {
        TaskState {
            end_sample: end,
            task: task_kind::CENTER_OUT,
            trial,
            cursor: cursor.into(),
            target: target.map(Screen),
            target_diameter: 0.6,
            avoid: Vec::new(),
            prompted: None,
            rest: false,
            adapt: false,
            trial_end: false,
            sync: false,
            done: false,
        }
    }

    #[test]
    fn the_trail_velocity_and_events_follow_the_states() {
        let mut t = ScreenTracker::new(3, 1000.0);
        let f = t
            .update(&state(1000, 0, [0.0, 0.0], Some([0.7, 0.0])))
            .unwrap();
        assert_eq!(
            f.events,
            [
                "center-out block",
                "trial 0: target at (0.70, 0.00), diameter 0.60"
            ]
        );
        assert_eq!(f.blended_velocity, None, "no previous tick");
        assert_eq!(
            f.target,
            Some(TargetView {
                centre: [0.7, 0.0],
                radius: 0.3
            })
        );
        // 0.05 a.u. in 50 ms: 1 a.u./s
        let f = t
            .update(&state(1050, 0, [0.05, 0.0], Some([0.7, 0.0])))
            .unwrap();
        assert!(f.events.is_empty());
        let v = f.blended_velocity.unwrap();
        assert!((v[0] - 1.0).abs() < 1e-5 && v[1].abs() < 1e-6, "{v:?}");
        assert!(
            t.update(&state(1050, 0, [0.5, 0.0], None)).is_none(),
            "a repeat"
        );
        t.update(&state(1100, 0, [0.1, 0.0], Some([0.7, 0.0])))
            .unwrap();
        let f = t
            .update(&state(1150, 0, [0.15, 0.0], Some([0.7, 0.0])))
            .unwrap();
        assert_eq!(
            f.trail,
            [[0.05, 0.0], [0.1, 0.0], [0.15, 0.0]],
            "three ticks kept"
        );
        let mut end = state(1200, 0, [0.2, 0.0], Some([0.7, 0.0]));
        end.trial_end = true;
        assert_eq!(t.update(&end).unwrap().events, ["trial 0 ended"]);
        // the next trial starts a new trail and has no velocity across the reset
        let f = t
            .update(&state(1250, 1, [0.0, 0.0], Some([0.0, 0.0])))
            .unwrap();
        assert_eq!(f.trail, [[0.0, 0.0]]);
        assert_eq!(f.blended_velocity, None);
        assert_eq!(f.events, ["trial 1: target at (0.00, 0.00), diameter 0.60"]);
    }

    #[test]
    fn open_loop_has_no_cursor() {
        let mut t = ScreenTracker::new(3, 1000.0);
        let mut s = state(10, 0, [0.0, 0.0], Some([0.0, 0.8]));
        s.task = task_kind::OPEN_LOOP;
        s.prompted = Some(2);
        let f = t.update(&s).unwrap();
        assert_eq!(f.cursor, None);
        assert!(f.trail.is_empty());
        assert_eq!(
            f.events[1],
            "trial 0: target at (0.00, 0.80), diameter 0.60, prompt up"
        );
    }
}
