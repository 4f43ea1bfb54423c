//! The robot arm (SPEC 6 and 9). Safety outranks everything, so the envelope ([`envelope`]) sits inside
//! the driver ([`driver`]) and every backend, simulated ([`sim`]) or real, only ever receives what the
//! envelope let through: a 2-D endpoint velocity inside the workspace polygon ([`workspace`]), at most
//! 5 cm/s, a height on the z law ([`zlaw`]), and a stop when commands go stale (the deadman).
//!
//! Everything here is plain logic with no Zenoh or ractor; the actor shell comes on top.

pub mod driver;
pub mod envelope;
pub mod sim;
pub mod workspace;
pub mod zlaw;

pub use driver::{ArmBackend, ArmDriver, ArmState, Gripper};
pub use envelope::{Envelope, EnvelopeConfig, Limit, Limited};
pub use workspace::Polygon;

/// A point or a velocity on the table plane (m, m/s; robot base frame).
pub type Vec2 = [f64; 2];
