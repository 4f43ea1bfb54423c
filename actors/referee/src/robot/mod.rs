//! The robot arm tasks (SPEC 6): paired and sequence pick-and-place. Plain modules:
//!
//! - [`config`]: the tasks' constants (40 s budgets, 5 s cooldown, hover 6 cm / 4 s, copilot 2.54 cm).
//! - [`view`]: the operator's top-down view: table <-> screen, and the velocity mapping that rotates
//!   with it.
//! - [`seen`]: what vision tracks, as the rules ask it (which cube is held, which cross is free).
//! - [`trigger`]: when a pick or place starts: hover (stay 4 s within 6 cm) or the vision copilot
//!   (enter 2.54 cm of a detected object).
//! - [`task`]: the state machine of both tasks: trials, goals, budgets, scoring of every pick and place.
//! - [`record`]: what a trial leaves and SPEC 7's robot metrics.
//!
//! The shell is [`crate::robot_actor`].

pub mod config;
pub mod record;
pub mod seen;
pub mod task;
pub mod trigger;
pub mod view;

pub use config::{RobotCopilot, RobotTaskConfig};
pub use record::{RobotMetrics, RobotTrial};
pub use task::{RobotKind, RobotTask};
