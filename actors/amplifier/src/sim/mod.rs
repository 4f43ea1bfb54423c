//! The simulated participant of SPEC section 10.

pub mod intent;
pub mod noise;
pub mod participant;
pub mod profile;
pub mod steer;
pub mod task_user;

pub use intent::{CursorPolicy, Intent, MotorClass, OpenLoopSchedule};
pub use participant::{SIM_RATE_HZ, SimParticipant};
pub use profile::{Profile, ProfileError};
pub use task_user::{Fixations, Seen, TaskUser};
