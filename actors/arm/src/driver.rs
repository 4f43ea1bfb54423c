//! The arm driver: the one place commands reach an arm. Every tick it asks the envelope what velocity
//! is allowed, puts the height on the z law, and hands only that to its backend ([`ArmBackend`]: the
//! simulated Panda in [`crate::sim`], or a real arm). Picks and places first fly to their spot through
//! the same envelope, then run the backend's grasp motion.

use serde::{Deserialize, Serialize};

use crate::Vec2;
use crate::envelope::{Envelope, EnvelopeConfig, Limit, Limited};

/// The gripper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Gripper {
    /// Open.
    Open,
    /// Closed (on a block or on nothing).
    Closed,
}

/// What a backend reports.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmState {
    /// End-effector position (m, base frame).
    pub position: [f64; 3],
    /// The gripper.
    pub gripper: Gripper,
    /// A grasp motion (lower, close or open, rise) is running; it ignores velocity commands.
    pub busy: bool,
    /// The gripper holds a block (a grasp that closed on one; a grasp over nothing opens again).
    pub holding: bool,
}

/// Why an arm command failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ArmError {
    /// The backend (a real arm's controller) reported an error.
    #[error("arm backend: {0}")]
    Backend(String),
    /// A pick or place was asked while another runs.
    #[error("the arm is busy with a {0}")]
    Busy(&'static str),
    /// A pick or place spot that is not finite.
    #[error("a {0} at a non-finite position")]
    NotFinite(&'static str),
    /// A real arm could not be connected (its configuration, the network, the robot's answer).
    #[error("cannot connect the arm: {0}")]
    Connect(String),
}

/// An arm the driver can run. Implementations get only enveloped commands.
pub trait ArmBackend {
    /// Its state now.
    fn state(&self) -> ArmState;
    /// Move for `dt` s at the 2-D endpoint `velocity` (m/s) with the height going to `z` (m); a grasp
    /// motion in progress continues instead.
    fn step(&mut self, velocity: Vec2, z: f64, dt: f64) -> Result<(), ArmError>;
    /// Start a grasp motion here: lower, close, rise.
    fn grasp(&mut self) -> Result<(), ArmError>;
    /// Start a release motion here: lower, open, rise.
    fn release(&mut self) -> Result<(), ArmError>;
    /// Put the arm at `home` and the blocks at `blocks` at once, if this backend can (a simulation);
    /// `Ok(false)`: it cannot, the driver flies home and a person resets the table.
    fn reset(&mut self, home: [f64; 3], blocks: &[Vec2]) -> Result<bool, ArmError> {
        let _ = (home, blocks);
        Ok(false)
    }
}

/// What follows a flight.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
enum Then {
    Pick,
    Place,
    Nothing,
}

/// A pick or a place the driver is carrying out.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
enum Task {
    Fly { to: Vec2, then: Then },
    Grasping,
}

/// The driver. A simulated arm's driver is saved whole ([`crate::saved`]): the simulation is the
/// table's truth.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ArmDriver<B: ArmBackend> {
    envelope: Envelope,
    backend: B,
    eligible: Vec<Vec2>,
    task: Option<Task>,
}

impl<B: ArmBackend> ArmDriver<B> {
    /// A driver for `backend` within `cfg`'s limits.
    pub fn new(cfg: EnvelopeConfig, backend: B) -> ArmDriver<B> {
        ArmDriver {
            envelope: Envelope::new(cfg),
            backend,
            eligible: Vec::new(),
            task: None,
        }
    }

    /// The backend (for its state and, in simulation, the scene).
    pub fn backend(&self) -> &B {
        &self.backend
    }

    /// The envelope's limits.
    pub fn limits(&self) -> &EnvelopeConfig {
        self.envelope.config()
    }

    /// A velocity command (m/s) received at `now_s`; a non-finite one is refused.
    pub fn command(&mut self, now_s: f64, velocity: Vec2) -> Result<(), Limit> {
        self.envelope.command(now_s, velocity)
    }

    /// The positions the z law descends to (the blocks that may be picked, or the crosses a held block
    /// may go to).
    pub fn set_eligible(&mut self, objects: Vec<Vec2>) {
        self.eligible = objects;
    }

    /// Pick at `at` (fly there, then grasp).
    pub fn pick(&mut self, at: Vec2) -> Result<(), ArmError> {
        self.start(at, Then::Pick)
    }

    /// Place at `at` (fly there, then release).
    pub fn place(&mut self, at: Vec2) -> Result<(), ArmError> {
        self.start(at, Then::Place)
    }

    /// The reset between trials: the backend puts arm and blocks back at once if it can (simulation);
    /// otherwise the arm flies home through the envelope and the operator resets the table.
    pub fn reset(&mut self, home: [f64; 3], blocks: &[Vec2]) -> Result<(), ArmError> {
        if home
            .iter()
            .chain(blocks.iter().flatten())
            .any(|v| !v.is_finite())
        {
            return Err(ArmError::NotFinite("reset"));
        }
        if self.busy() {
            return Err(ArmError::Busy("reset"));
        }
        self.envelope.stop();
        if self.backend.reset(home, blocks)? {
            return Ok(());
        }
        self.start([home[0], home[1]], Then::Nothing)
    }

    fn start(&mut self, at: Vec2, then: Then) -> Result<(), ArmError> {
        let what = match then {
            Then::Pick => "pick",
            Then::Place => "place",
            Then::Nothing => "reset",
        };
        if !(at[0].is_finite() && at[1].is_finite()) {
            return Err(ArmError::NotFinite(what));
        }
        if self.busy() {
            return Err(ArmError::Busy(what));
        }
        let to = self.envelope.config().workspace.clamp(at);
        self.task = Some(Task::Fly { to, then });
        Ok(())
    }

    /// A pick or place is being carried out.
    pub fn busy(&self) -> bool {
        self.task.is_some() || self.backend.state().busy
    }

    /// One control interval of `dt` s from `now_s`; returns what the envelope allowed.
    pub fn tick(&mut self, now_s: f64, dt: f64) -> Result<Limited, ArmError> {
        let state = self.backend.state();
        let xy = [state.position[0], state.position[1]];
        if state.busy {
            self.backend.step([0.0, 0.0], state.position[2], dt)?;
            return Ok(Limited {
                velocity: [0.0, 0.0],
                limits: Vec::new(),
            });
        }
        if self.task == Some(Task::Grasping) {
            self.task = None;
        }
        let limited = match self.task {
            Some(Task::Fly { to, then }) => {
                let (dx, dy) = (to[0] - xy[0], to[1] - xy[1]);
                let d = dx.hypot(dy);
                if d < 1e-4 {
                    self.task = Some(Task::Grasping);
                    self.envelope.stop();
                    match then {
                        Then::Pick => self.backend.grasp()?,
                        Then::Place => self.backend.release()?,
                        Then::Nothing => {}
                    }
                    return self.tick(now_s, dt);
                }
                // the driver's own flight goes through the same limits as anyone's command
                let speed = (d / dt).min(self.envelope.config().max_speed);
                self.envelope
                    .limit([dx / d * speed, dy / d * speed], xy, dt)
            }
            _ => self.envelope.velocity(now_s, xy, dt),
        };
        let next = [
            xy[0] + limited.velocity[0] * dt,
            xy[1] + limited.velocity[1] * dt,
        ];
        let z = self.envelope.z_at(next, &self.eligible);
        self.backend.step(limited.velocity, z, dt)?;
        Ok(limited)
    }
}
