//! The robot arm (SPEC 6 and 9). Safety outranks everything, so the envelope ([`envelope`]) sits inside
//! the driver ([`driver`]) and every backend, simulated ([`sim`]) or real, only ever receives what the
//! envelope let through: a 2-D endpoint velocity inside the workspace polygon (`aibmi_table`), at most
//! 5 cm/s, a height on the z law ([`zlaw`]), and a stop when commands go stale (the deadman).
//!
//! Everything but [`actor`] is plain logic with no Zenoh or ractor; [`actor`] is the shell: commands in
//! over Zenoh, the arm's status (and the simulated table's truth) out.

pub mod actor;
pub mod config;
pub mod driver;
pub mod envelope;
#[cfg(feature = "franka")]
pub mod franka;
pub mod kind;
mod real;
pub mod saved;
pub mod sim;
pub mod zlaw;

pub use actor::ArmNode;
pub use aibmi_table::{Layout, Polygon, Vec2, layout, workspace};
pub use config::{ArmConfig, BackendKind};
pub use driver::{ArmBackend, ArmDriver, ArmState, Gripper};
pub use envelope::{Envelope, EnvelopeConfig, Limit, Limited};
pub use kind::ArmKind;
