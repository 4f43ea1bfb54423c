//! AI-BMI task referee (SPEC sections 6 and 7).
//!
//! The three cursor tasks are plain state machines behind one [`task::Task`] trait: [`open_loop`] (text
//! prompts at 100 Hz ticks), [`decorrelated`] (rotated and projected cursor, targets not selectable) and
//! [`center_out`] (center-out 8 with holds and timeouts). They own the cursor and say, tick by tick,
//! what is on the screen ([`aibmi_proto::TaskState`]). [`metrics`] turns their trial records into SPEC 7's
//! figures; [`difficulty`] is the target-size rule between blocks. [`actor`] is the shell that runs a task
//! on the runtime.
#![deny(missing_docs)]

pub mod actor;
pub mod center_out;
pub mod config;
pub mod decorrelated;
pub mod difficulty;
pub mod geometry;
pub mod kind;
pub mod metrics;
pub mod open_loop;
pub mod robot;
pub mod robot_actor;
pub mod schedule;
pub mod task;
pub mod trial;
pub mod trial_file;

pub use config::{
    CenterOutConfig, DecorrelatedConfig, OpenLoopConfig, RefereeConfig, TaskConfig, VelocityFrom,
};
pub use kind::RefereeKind;
pub use metrics::{BlockMetrics, SetMetrics};
pub use task::Task;
pub use trial::TrialRecord;
