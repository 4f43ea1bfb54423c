//! The robot table's geometry (SPEC 6), shared by the arm driver, the referee, vision and the view: the
//! workspace polygon ([`workspace`]), where the cubes and crosses lie ([`layout`]) and the arm's home pose.
//! Every point is in metres in the robot base frame, on the table plane. It knows nothing of the arm's
//! backends, the task or the camera.
#![deny(missing_docs)]

pub mod layout;
pub mod workspace;

pub use layout::{HOME, Layout};
pub use workspace::Polygon;

/// A point or a velocity on the table plane (m, m/s; robot base frame).
pub type Vec2 = [f64; 2];
