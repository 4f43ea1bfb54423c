//! The pure part of the Franka backend: what the 1 kHz loop computes each cycle from the measured pose,
//! the latest command and its age. No robot, no clock, no threads: [`Sequencer::tick`] is a plain
//! function of its inputs, so the z P-control, the staleness ramp and the grasp sequence's phases are
//! tested here without a Panda.
//!
//! Each cycle: the phase gives a target velocity (following the command, or the grasp sequence's own
//! vertical motion), a stale command replaces it with zero (the backend's own deadman), and the
//! velocity actually sent moves toward the target at no more than `max_accel` ([`slew`]), so it ramps
//! rather than jumps; libfranka's low-pass filter and rate limiter act after that.

use crate::driver::Gripper;

/// The constants of the loop, in SI units (from [`super::FrankaConfig`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// Scale on the commanded 2-D velocity (1 = as commanded).
    pub xy_gain: f64,
    /// Proportional gain of the height control (1/s).
    pub z_gain: f64,
    /// Speed cap of the horizontal velocity (its norm) and of the vertical one (m/s).
    pub max_speed: f64,
    /// Largest change of the sent velocity per second (m/s²).
    pub max_accel: f64,
    /// Height the grasp sequence lowers to (m, table frame).
    pub grasp_z: f64,
    /// A height is reached within this (m).
    pub z_tolerance: f64,
    /// A command older than this is stale (s).
    pub stale_after_s: f64,
}

/// The height's P-control: the vertical velocity toward `target` from `measured` (m), `gain` (1/s),
/// clamped to ±`max_speed` (m/s). Zero if anything is not finite.
pub fn z_velocity(target: f64, measured: f64, gain: f64, max_speed: f64) -> f64 {
    let v = gain * (target - measured);
    if v.is_finite() && max_speed.is_finite() {
        let max = max_speed.max(0.0);
        v.clamp(-max, max)
    } else {
        0.0
    }
}

/// `v` scaled down to a norm of at most `max` (zero if not finite).
pub fn clamp_norm(v: [f64; 2], max: f64) -> [f64; 2] {
    let n = v[0].hypot(v[1]);
    if !n.is_finite() {
        [0.0, 0.0]
    } else if n > max {
        let k = max.max(0.0) / n;
        [v[0] * k, v[1] * k]
    } else {
        v
    }
}

/// A command `age_s` old is still valid (at most `stale_after_s`; a NaN age is stale).
pub fn is_fresh(age_s: f64, stale_after_s: f64) -> bool {
    age_s <= stale_after_s
}

/// `current` moved toward `target` by at most `max_step` (vector norm), reaching it exactly when it is
/// that close: the acceleration limit, one cycle at a time.
pub fn slew(current: [f64; 3], target: [f64; 3], max_step: f64) -> [f64; 3] {
    let d = [
        target[0] - current[0],
        target[1] - current[1],
        target[2] - current[2],
    ];
    let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    if !n.is_finite() {
        return current;
    }
    if n <= max_step {
        target
    } else {
        let k = max_step.max(0.0) / n;
        [
            current[0] + d[0] * k,
            current[1] + d[1] * k,
            current[2] + d[2] * k,
        ]
    }
}

/// Which grasp motion.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Motion {
    /// Lower, close, rise.
    Pick,
    /// Lower, open, rise.
    Place,
}

/// What the gripper is asked to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GripperOp {
    /// Close on the configured width.
    Grasp,
    /// Open to the configured width.
    Open,
}

/// How a gripper command ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum GripperDone {
    /// Closed on an object within the width's tolerance.
    Grasped,
    /// Closed on nothing (or on something of the wrong width).
    Missed,
    /// Opened.
    Opened,
    /// libfranka or the gripper reported an error (its message).
    Failed(String),
}

/// Where the sequencer is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Phase {
    /// No grasp motion: follow the command.
    Follow,
    /// A grasp motion begins: ramp to a standstill first.
    Stop {
        /// Pick or place.
        motion: Motion,
        /// The height to rise back to (m, table frame).
        z_up: f64,
    },
    /// Lower to the grasp height.
    Lower {
        /// Pick or place.
        motion: Motion,
        /// The height to rise back to (m, table frame).
        z_up: f64,
    },
    /// Hold still while the gripper works.
    Gripper {
        /// What the gripper is (to be) doing.
        op: GripperOp,
        /// The request went out; waiting for its end.
        sent: bool,
        /// The height to rise back to (m, table frame).
        z_up: f64,
    },
    /// Rise back.
    Rise {
        /// The height to rise to (m, table frame).
        z_up: f64,
    },
}

/// One cycle's inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct Tick {
    /// Measured end-effector position (m; base frame x, y, table-frame z).
    pub position: [f64; 3],
    /// The latest command: 2-D velocity (m/s) and target height (m, table frame).
    pub command: [f64; 3],
    /// How old that command is (s; infinite if there was none).
    pub age_s: f64,
    /// Time since the previous cycle (s; zero on the first).
    pub dt: f64,
    /// A grasp motion was asked for since the last cycle.
    pub start: Option<Motion>,
    /// A gripper command ended since the last cycle.
    pub gripper: Option<GripperDone>,
}

/// One cycle's outputs.
#[derive(Debug, Clone, PartialEq)]
pub struct Out {
    /// Translational velocity to send (m/s, base frame).
    pub velocity: [f64; 3],
    /// A gripper command to start now.
    pub request: Option<GripperOp>,
    /// The gripper's new state, when a gripper command ended.
    pub gripper: Option<Gripper>,
    /// A gripper command failed (its message).
    pub error: Option<String>,
}

/// The loop's state: the phase and the velocity sent last.
#[derive(Debug, Clone, PartialEq)]
pub struct Sequencer {
    phase: Phase,
    velocity: [f64; 3],
}

impl Default for Sequencer {
    fn default() -> Self {
        Sequencer::new()
    }
}

impl Sequencer {
    /// At rest, following commands.
    pub fn new() -> Sequencer {
        Sequencer {
            phase: Phase::Follow,
            velocity: [0.0; 3],
        }
    }

    /// The phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// The velocity sent last (m/s).
    pub fn velocity(&self) -> [f64; 3] {
        self.velocity
    }

    /// A grasp motion is running.
    pub fn busy(&self) -> bool {
        self.phase != Phase::Follow
    }

    /// The velocity sent last is exactly zero.
    pub fn at_rest(&self) -> bool {
        self.velocity == [0.0; 3]
    }

    /// One cycle.
    pub fn tick(&mut self, p: &Params, t: Tick) -> Out {
        let mut out = Out {
            velocity: [0.0; 3],
            request: None,
            gripper: None,
            error: None,
        };
        // a gripper command's end is taken in any case: it changes no motion by itself
        if let (
            Some(done),
            Phase::Gripper {
                sent: true, z_up, ..
            },
        ) = (t.gripper, self.phase)
        {
            self.phase = match done {
                GripperDone::Grasped => {
                    out.gripper = Some(Gripper::Closed);
                    Phase::Rise { z_up }
                }
                // closed on nothing: open again, then rise (as the simulation does)
                GripperDone::Missed => {
                    out.gripper = Some(Gripper::Closed);
                    Phase::Gripper {
                        op: GripperOp::Open,
                        sent: false,
                        z_up,
                    }
                }
                GripperDone::Opened => {
                    out.gripper = Some(Gripper::Open);
                    Phase::Rise { z_up }
                }
                // the gripper's state is unknown; the arm still rises out of the way
                GripperDone::Failed(e) => {
                    out.error = Some(e);
                    Phase::Rise { z_up }
                }
            };
        }
        if let (Some(motion), Phase::Follow) = (t.start, self.phase) {
            self.phase = Phase::Stop {
                motion,
                z_up: t.position[2].max(p.grasp_z),
            };
        }
        let fresh = is_fresh(t.age_s, p.stale_after_s);
        let z = t.position[2];
        let vz = |to: f64| [0.0, 0.0, z_velocity(to, z, p.z_gain, p.max_speed)];
        let target = if !fresh {
            [0.0; 3]
        } else {
            match self.phase {
                Phase::Follow => {
                    let xy = clamp_norm(
                        [t.command[0] * p.xy_gain, t.command[1] * p.xy_gain],
                        p.max_speed,
                    );
                    [xy[0], xy[1], vz(t.command[2])[2]]
                }
                Phase::Stop { .. } | Phase::Gripper { .. } => [0.0; 3],
                Phase::Lower { .. } => vz(p.grasp_z),
                Phase::Rise { z_up } => vz(z_up),
            }
        };
        let dt = if t.dt.is_finite() { t.dt.max(0.0) } else { 0.0 };
        self.velocity = slew(self.velocity, target, p.max_accel * dt);
        out.velocity = self.velocity;
        if !fresh {
            // stale: everything holds where it is until a fresh command comes
            return out;
        }
        let reached = |to: f64| (z - to).abs() <= p.z_tolerance;
        match self.phase {
            Phase::Stop { motion, z_up } if self.at_rest() => {
                self.phase = Phase::Lower { motion, z_up };
            }
            Phase::Lower { motion, z_up } if reached(p.grasp_z) => {
                let op = match motion {
                    Motion::Pick => GripperOp::Grasp,
                    Motion::Place => GripperOp::Open,
                };
                self.phase = Phase::Gripper {
                    op,
                    sent: false,
                    z_up,
                };
            }
            Phase::Gripper {
                op,
                sent: false,
                z_up,
            } if self.at_rest() => {
                out.request = Some(op);
                self.phase = Phase::Gripper {
                    op,
                    sent: true,
                    z_up,
                };
            }
            Phase::Rise { z_up } if reached(z_up) => self.phase = Phase::Follow,
            _ => {}
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.001;

    fn params() -> Params {
        Params {
            xy_gain: 1.0,
            z_gain: 4.0,
            max_speed: 0.05,
            max_accel: 0.5,
            grasp_z: -0.045,
            z_tolerance: 0.001,
            stale_after_s: 0.1,
        }
    }

    fn norm(v: [f64; 3]) -> f64 {
        (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
    }

    fn tick(position: [f64; 3], command: [f64; 3], age_s: f64) -> Tick {
        Tick {
            position,
            command,
            age_s,
            dt: DT,
            start: None,
            gripper: None,
        }
    }

    #[test]
    fn the_z_p_control_is_proportional_and_clamped_to_five_centimetres_per_second() {
        assert!((z_velocity(0.01, 0.0, 4.0, 0.05) - 0.04).abs() < 1e-12);
        assert!((z_velocity(0.0, 0.01, 4.0, 0.05) + 0.04).abs() < 1e-12);
        assert_eq!(z_velocity(0.081, -0.045, 4.0, 0.05), 0.05);
        assert_eq!(z_velocity(-0.045, 0.081, 4.0, 0.05), -0.05);
        assert_eq!(z_velocity(0.02, 0.02, 4.0, 0.05), 0.0);
        assert_eq!(z_velocity(f64::NAN, 0.0, 4.0, 0.05), 0.0);
        assert_eq!(z_velocity(0.0, f64::INFINITY, 4.0, 0.05), 0.0);
        let c = clamp_norm([0.3, 0.4], 0.05);
        assert!(
            (c[0] - 0.03).abs() < 1e-15 && (c[1] - 0.04).abs() < 1e-15,
            "{c:?}"
        );
        assert_eq!(clamp_norm([0.01, 0.0], 0.05), [0.01, 0.0]);
        assert_eq!(clamp_norm([f64::NAN, 0.0], 0.05), [0.0, 0.0]);
    }

    #[test]
    fn following_applies_the_gains_and_the_speed_cap() {
        let p = params();
        let mut s = Sequencer::new();
        let mut v = [0.0; 3];
        // 10 cm/s asked: capped to 5 cm/s; 2 cm above: the P-law's 8 cm/s capped to 5 cm/s
        for _ in 0..1000 {
            v = s
                .tick(&p, tick([0.4, 0.0, 0.0], [0.1, 0.0, 0.02], 0.0))
                .velocity;
        }
        assert!((v[0] - 0.05).abs() < 1e-12 && v[1] == 0.0, "{v:?}");
        assert!((v[2] - 0.05).abs() < 1e-12, "{v:?}");
        // 5 mm above: 2 cm/s up
        for _ in 0..1000 {
            v = s
                .tick(&p, tick([0.4, 0.0, 0.0], [0.0, 0.01, 0.005], 0.0))
                .velocity;
        }
        assert!(v[0].abs() < 1e-12 && (v[1] - 0.01).abs() < 1e-12, "{v:?}");
        assert!((v[2] - 0.02).abs() < 1e-12, "{v:?}");
    }

    #[test]
    fn the_sent_velocity_ramps_within_the_acceleration_limit() {
        let p = params();
        let mut s = Sequencer::new();
        let mut last = [0.0; 3];
        let mut last_a = 0.0;
        let mut n = 0;
        while s.velocity() != [0.05, 0.0, 0.0] {
            let v = s
                .tick(&p, tick([0.4, 0.0, 0.0], [0.05, 0.0, 0.0], 0.0))
                .velocity;
            let a = (v[0] - last[0]) / DT;
            assert!(a <= p.max_accel + 1e-9, "{a} m/s²");
            // libfranka: 13 m/s² and 6500 m/s³ translational
            assert!(((a - last_a) / DT).abs() <= 6500.0);
            (last, last_a) = (v, a);
            n += 1;
            assert!(n < 1000);
        }
        // 5 cm/s at 0.5 m/s²: 100 ms
        assert!((99..=101).contains(&n), "{n} cycles");
    }

    #[test]
    fn a_stale_command_ramps_the_velocity_to_zero_and_a_fresh_one_resumes() {
        let p = params();
        let mut s = Sequencer::new();
        let cmd = [0.03, -0.04, 0.0];
        for _ in 0..200 {
            s.tick(&p, tick([0.4, 0.0, 0.0], cmd, 0.0));
        }
        assert!((norm(s.velocity()) - 0.05).abs() < 1e-12);
        // 100 ms old: still valid
        let v = s.tick(&p, tick([0.4, 0.0, 0.0], cmd, 0.1)).velocity;
        assert!((norm(v) - 0.05).abs() < 1e-12);
        // older: down to zero at the acceleration limit, not at once
        let mut speeds = Vec::new();
        for i in 0..200 {
            let v = s
                .tick(&p, tick([0.4, 0.0, 0.0], cmd, 0.101 + i as f64 * DT))
                .velocity;
            speeds.push(norm(v));
        }
        assert!((speeds[0] - (0.05 - p.max_accel * DT)).abs() < 1e-12);
        assert!(speeds.windows(2).all(|w| w[1] <= w[0]));
        let stopped = speeds.iter().position(|&v| v == 0.0).unwrap();
        assert!(
            (98..=100).contains(&stopped),
            "stopped after {stopped} cycles"
        );
        assert!(s.at_rest());
        // no command at all (infinite age) holds still; NaN age counts as stale
        assert!(
            s.tick(&p, tick([0.4, 0.0, 0.0], cmd, f64::INFINITY))
                .velocity
                == [0.0; 3]
        );
        assert!(s.tick(&p, tick([0.4, 0.0, 0.0], cmd, f64::NAN)).velocity == [0.0; 3]);
        // a fresh command again: ramps back up
        let v = s.tick(&p, tick([0.4, 0.0, 0.0], cmd, 0.0)).velocity;
        assert!((norm(v) - p.max_accel * DT).abs() < 1e-12);
    }

    /// A Panda that follows the sent velocity exactly, and a gripper that answers after `gripper_ms`.
    struct Plant {
        p: Params,
        s: Sequencer,
        position: [f64; 3],
        gripper: Gripper,
        pending: Option<(usize, GripperOp)>,
        answer: fn(GripperOp) -> GripperDone,
        requests: Vec<(GripperOp, [f64; 3], [f64; 3])>,
        errors: Vec<String>,
        t_ms: usize,
        min_z: f64,
    }

    impl Plant {
        fn new(answer: fn(GripperOp) -> GripperDone) -> Plant {
            Plant {
                p: params(),
                s: Sequencer::new(),
                position: [0.45, 0.05, 0.081],
                gripper: Gripper::Open,
                pending: None,
                answer,
                requests: Vec::new(),
                errors: Vec::new(),
                t_ms: 0,
                min_z: f64::INFINITY,
            }
        }

        /// One cycle; the driver keeps sending the current height while busy.
        fn cycle(&mut self, start: Option<Motion>, age_s: f64) {
            let done = match self.pending {
                Some((at, op)) if at <= self.t_ms => {
                    self.pending = None;
                    Some((self.answer)(op))
                }
                _ => None,
            };
            let out = self.s.tick(
                &self.p,
                Tick {
                    position: self.position,
                    command: [0.0, 0.0, self.position[2]],
                    age_s,
                    dt: DT,
                    start,
                    gripper: done,
                },
            );
            if let Some(op) = out.request {
                assert!(self.pending.is_none(), "one gripper command at a time");
                self.requests.push((op, self.position, out.velocity));
                self.pending = Some((self.t_ms + 500, op));
            }
            if let Some(g) = out.gripper {
                self.gripper = g;
            }
            self.errors.extend(out.error);
            for (x, v) in self.position.iter_mut().zip(out.velocity) {
                *x += v * DT;
            }
            self.min_z = self.min_z.min(self.position[2]);
            self.t_ms += 1;
        }

        fn run(&mut self, motion: Motion) {
            self.cycle(Some(motion), 0.0);
            assert!(self.s.busy());
            while self.s.busy() {
                self.cycle(None, 0.0);
                assert!(self.t_ms < 20_000, "stuck in {:?}", self.s.phase());
            }
        }
    }

    fn answer_ok(op: GripperOp) -> GripperDone {
        match op {
            GripperOp::Grasp => GripperDone::Grasped,
            GripperOp::Open => GripperDone::Opened,
        }
    }

    #[test]
    fn a_pick_stops_lowers_closes_at_the_grasp_height_and_rises_back() {
        let mut a = Plant::new(answer_ok);
        a.run(Motion::Pick);
        assert_eq!(a.requests.len(), 1);
        let (op, at, v) = a.requests[0];
        assert_eq!(op, GripperOp::Grasp);
        assert!((at[2] + 0.045).abs() <= 0.001, "closed at z = {}", at[2]);
        assert_eq!(v, [0.0; 3], "the gripper works only at a standstill");
        assert!(a.min_z >= -0.045 - 0.001, "went down to {}", a.min_z);
        assert!((a.position[2] - 0.081).abs() <= 0.001);
        assert!((a.position[0] - 0.45).abs() < 1e-12 && (a.position[1] - 0.05).abs() < 1e-12);
        assert_eq!(a.gripper, Gripper::Closed);
        assert!(a.errors.is_empty());
        // 12.6 cm down and up at 5 cm/s (2.5 s each, plus the P-law's tail), 0.5 s of gripper
        let s = a.t_ms as f64 * DT;
        assert!((5.5..7.5).contains(&s), "took {s} s");
        // then it follows commands again
        a.cycle(None, 0.0);
        assert_eq!(a.s.phase(), Phase::Follow);
    }

    #[test]
    fn a_pick_over_nothing_opens_again_and_a_place_opens() {
        let mut a = Plant::new(|op| match op {
            GripperOp::Grasp => GripperDone::Missed,
            GripperOp::Open => GripperDone::Opened,
        });
        a.run(Motion::Pick);
        let ops: Vec<GripperOp> = a.requests.iter().map(|r| r.0).collect();
        assert_eq!(ops, vec![GripperOp::Grasp, GripperOp::Open]);
        assert_eq!(a.gripper, Gripper::Open);
        let mut a = Plant::new(answer_ok);
        a.gripper = Gripper::Closed;
        a.run(Motion::Place);
        let ops: Vec<GripperOp> = a.requests.iter().map(|r| r.0).collect();
        assert_eq!(ops, vec![GripperOp::Open]);
        assert_eq!(a.gripper, Gripper::Open);
        assert!((a.position[2] - 0.081).abs() <= 0.001);
    }

    #[test]
    fn a_gripper_failure_is_reported_and_the_arm_still_rises() {
        let mut a = Plant::new(|_| GripperDone::Failed("gripper: timeout".into()));
        a.run(Motion::Pick);
        assert_eq!(a.errors, vec!["gripper: timeout".to_string()]);
        assert_eq!(a.gripper, Gripper::Open, "unchanged");
        assert!((a.position[2] - 0.081).abs() <= 0.001);
    }

    #[test]
    fn a_stale_command_freezes_the_grasp_sequence_until_fresh_again() {
        let mut a = Plant::new(answer_ok);
        a.cycle(Some(Motion::Pick), 0.0);
        for _ in 0..1000 {
            a.cycle(None, 0.0);
        }
        assert!(matches!(a.s.phase(), Phase::Lower { .. }));
        let z = a.position[2];
        for i in 0..2000 {
            a.cycle(None, 0.2 + i as f64 * DT);
        }
        assert!(a.s.at_rest(), "{:?}", a.s.velocity());
        assert!(matches!(a.s.phase(), Phase::Lower { .. }));
        // the ramp down moved it 2.5 mm at most (5 cm/s to 0 at 0.5 m/s²)
        assert!(
            (a.position[2] - z).abs() < 0.003,
            "{} -> {}",
            z,
            a.position[2]
        );
        assert!(a.requests.is_empty());
        while a.s.busy() {
            a.cycle(None, 0.0);
            assert!(a.t_ms < 20_000);
        }
        assert_eq!(a.gripper, Gripper::Closed);
        assert!((a.position[2] - 0.081).abs() <= 0.001);
    }

    #[test]
    fn a_start_while_busy_and_a_stray_gripper_answer_are_ignored() {
        let p = params();
        let mut s = Sequencer::new();
        let here = [0.4, 0.0, 0.05];
        let mut t = tick(here, [0.0, 0.0, 0.05], 0.0);
        t.gripper = Some(GripperDone::Grasped);
        let out = s.tick(&p, t);
        assert_eq!(out.gripper, None);
        assert_eq!(s.phase(), Phase::Follow);
        let mut t = tick(here, [0.0, 0.0, 0.05], 0.0);
        t.start = Some(Motion::Place);
        s.tick(&p, t);
        // at rest already: straight from the stop to lowering
        let lowering = Phase::Lower {
            motion: Motion::Place,
            z_up: 0.05,
        };
        assert_eq!(s.phase(), lowering);
        let mut t = tick(here, [0.0, 0.0, 0.05], 0.0);
        t.start = Some(Motion::Pick);
        s.tick(&p, t);
        assert_eq!(s.phase(), lowering, "a start while busy is ignored");
    }
}
