//! The simulated Panda: endpoint velocity control integrated on a 1 kHz internal loop, a gripper, grasp
//! and release motions that take time (lower, close or open, rise), and blocks that move with the
//! gripper while held and stay where they are dropped.

use serde::{Deserialize, Serialize};

use crate::Vec2;
use crate::driver::{ArmBackend, ArmError, ArmState, Gripper};

/// The simulation's constants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimConfig {
    /// Internal control rate (Hz).
    pub loop_hz: f64,
    /// A block whose centre is this close to the gripper when it closes is caught (m).
    pub grasp_radius: f64,
    /// Height of the end effector when grasping or releasing (m).
    pub z_grasp: f64,
    /// Vertical speed of grasp motions (m/s).
    pub z_speed: f64,
    /// Time the gripper takes to close or open (s).
    pub gripper_s: f64,
    /// Where the end effector starts (m; SPEC 6's reset).
    pub home: [f64; 3],
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            loop_hz: 1000.0,
            grasp_radius: 0.02,
            z_grasp: -0.045,
            z_speed: 0.05,
            gripper_s: 0.5,
            home: [0.3, -0.021, 0.081],
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
enum Phase {
    Down,
    Gripper { left_s: f64, close: bool },
    Up,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Motion {
    pick: bool,
    phase: Phase,
    z_up: f64,
}

/// The simulated arm and its blocks.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SimPanda {
    cfg: SimConfig,
    position: [f64; 3],
    gripper: Gripper,
    blocks: Vec<Vec2>,
    held: Option<usize>,
    motion: Option<Motion>,
}

impl SimPanda {
    /// An arm at its home position over a table with `blocks`.
    pub fn new(cfg: SimConfig, blocks: Vec<Vec2>) -> SimPanda {
        SimPanda {
            position: cfg.home,
            cfg,
            gripper: Gripper::Open,
            blocks,
            held: None,
            motion: None,
        }
    }

    /// The blocks' positions (a held one moves with the gripper).
    pub fn blocks(&self) -> &[Vec2] {
        &self.blocks
    }

    /// The block in the gripper.
    pub fn held(&self) -> Option<usize> {
        self.held
    }

    /// How high a held block's bottom is above where it was lifted from (m): 0 when none is held.
    pub fn lift(&self) -> f64 {
        match self.held {
            Some(_) => (self.position[2] - self.cfg.z_grasp).max(0.0),
            None => 0.0,
        }
    }

    fn substep(&mut self, velocity: Vec2, z_to: f64, h: f64, left: f64) {
        match self.motion {
            None => {
                self.position[0] += velocity[0] * h;
                self.position[1] += velocity[1] * h;
                // the height reaches its target at the end of the interval, linearly
                let frac = (h / left.max(h)).min(1.0);
                self.position[2] += (z_to - self.position[2]) * frac;
            }
            Some(mut m) => {
                let dz = self.cfg.z_speed * h;
                match m.phase {
                    Phase::Down => {
                        self.position[2] = (self.position[2] - dz).max(self.cfg.z_grasp);
                        if self.position[2] <= self.cfg.z_grasp {
                            m.phase = Phase::Gripper {
                                left_s: self.cfg.gripper_s,
                                close: m.pick,
                            };
                        }
                    }
                    Phase::Gripper { left_s, close } => {
                        let left_s = left_s - h;
                        if left_s > 0.0 {
                            m.phase = Phase::Gripper { left_s, close };
                        } else if close {
                            self.gripper = Gripper::Closed;
                            self.held = self.block_under();
                            m.phase = if self.held.is_some() {
                                Phase::Up
                            } else {
                                // over nothing: open again, then rise
                                Phase::Gripper {
                                    left_s: self.cfg.gripper_s,
                                    close: false,
                                }
                            };
                        } else {
                            self.gripper = Gripper::Open;
                            self.held = None;
                            m.phase = Phase::Up;
                        }
                    }
                    Phase::Up => {
                        self.position[2] = (self.position[2] + dz).min(m.z_up);
                        if self.position[2] >= m.z_up {
                            self.motion = None;
                            return self.carry();
                        }
                    }
                }
                self.motion = Some(m);
            }
        }
        self.carry();
    }

    fn carry(&mut self) {
        if let Some(b) = self.held {
            self.blocks[b] = [self.position[0], self.position[1]];
        }
    }

    fn block_under(&self) -> Option<usize> {
        let p = self.position;
        self.blocks
            .iter()
            .enumerate()
            .map(|(i, b)| (i, (b[0] - p[0]).hypot(b[1] - p[1])))
            .filter(|(_, d)| *d <= self.cfg.grasp_radius)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    }

    fn begin(&mut self, pick: bool) -> Result<(), ArmError> {
        if self.motion.is_some() {
            return Err(ArmError::Busy(if pick { "pick" } else { "place" }));
        }
        self.motion = Some(Motion {
            pick,
            phase: Phase::Down,
            z_up: self.position[2].max(self.cfg.z_grasp),
        });
        Ok(())
    }
}

impl ArmBackend for SimPanda {
    fn state(&self) -> ArmState {
        ArmState {
            position: self.position,
            gripper: self.gripper,
            busy: self.motion.is_some(),
            holding: self.held.is_some(),
        }
    }

    fn step(&mut self, velocity: Vec2, z: f64, dt: f64) -> Result<(), ArmError> {
        let h = 1.0 / self.cfg.loop_hz.max(1.0);
        let n = (dt / h).round().max(1.0) as usize;
        for i in 0..n {
            let left = (n - i) as f64 * h;
            self.substep(velocity, z, h, left);
        }
        Ok(())
    }

    fn grasp(&mut self) -> Result<(), ArmError> {
        self.begin(true)
    }

    fn release(&mut self) -> Result<(), ArmError> {
        self.begin(false)
    }

    fn reset(&mut self, home: [f64; 3], blocks: &[Vec2]) -> Result<bool, ArmError> {
        self.position = home;
        self.gripper = Gripper::Open;
        self.held = None;
        self.motion = None;
        self.blocks = blocks.to_vec();
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::driver::ArmDriver;
    use crate::envelope::EnvelopeConfig;

    #[test]
    fn a_pick_flies_grasps_and_carries_the_block_and_a_place_drops_it() {
        let block = [0.45, 0.05];
        let arm = SimPanda::new(SimConfig::default(), vec![block, [0.6, -0.2]]);
        let mut d = ArmDriver::new(EnvelopeConfig::default(), arm);
        d.pick([0.45, 0.2]).unwrap();
        let dt = 0.05;
        let mut t = 0.0;
        while d.busy() && t < 30.0 {
            d.tick(t, dt).unwrap();
            t += dt;
        }
        // 26 cm at 5 cm/s (5.2 s), down 12.6 cm (2.5 s), close and open (1 s), up (2.5 s)
        assert!((10.5..11.8).contains(&t), "pick took {t} s");
        assert_eq!(d.backend().held(), None);
        assert_eq!(
            d.backend().state().gripper,
            Gripper::Open,
            "a pick over nothing opens again"
        );
        d.pick(block).unwrap();
        while d.busy() {
            d.tick(t, dt).unwrap();
            t += dt;
        }
        assert_eq!(d.backend().held(), Some(0));
        assert_eq!(d.backend().state().gripper, Gripper::Closed);
        d.place([0.4, -0.1]).unwrap();
        assert!(d.pick([0.5, 0.0]).is_err(), "busy");
        while d.busy() {
            d.tick(t, dt).unwrap();
            t += dt;
        }
        assert_eq!(d.backend().held(), None);
        let b = d.backend().blocks()[0];
        assert!(
            (b[0] - 0.4).abs() < 1e-3 && (b[1] + 0.1).abs() < 1e-3,
            "{b:?}"
        );
        assert_eq!(d.backend().blocks()[1], [0.6, -0.2]);
    }
}
