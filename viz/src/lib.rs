//! AI-BMI live view (issue 4): a sink actor that subscribes to the session over Zenoh and logs it to
//! rerun, live to a viewer (spawned or connected) or to a `.rrd` file. The timeline is `sample`, the
//! amplifier's sample index that every message carries.
//!
//! - [`screen`]: pure bookkeeping of what is on the screen (cursor trail, the velocity the referee
//!   applied, trial events) from the referee's [`aibmi_proto::TaskState`].
//! - [`eeg`]: which raw channels are shown and how they are thinned out.
//! - [`paths`]: the entity paths, in one place.
//! - [`logger`]: the only module that speaks rerun's archetypes for the session (screen, EEG,
//!   decoder, Kalman filter).
//! - [`panda`]: the Franka Panda's kinematics (forward, and inverse with the gripper down), pure.
//! - [`robot`]: the only module that logs the robot scene (arm, gripper, blocks, crosses, workspace,
//!   the scene camera and its detections).
//! - [`robot_feed`]: the arm's, the simulated table's and vision's messages as that view's scene.
//! - [`target`]: where the log goes (spawn, connect, save).
//! - [`rrd`]: reads a `.rrd` back (what entities it holds), for tests and `aibmi viz inspect`.
//! - [`actor`]: the runtime shell.
#![deny(missing_docs)]

pub mod actor;
pub mod config;
pub mod eeg;
pub mod kind;
pub mod logger;
pub mod panda;
pub mod paths;
pub mod robot;
pub mod robot_feed;
pub mod rrd;
pub mod screen;
pub mod target;

pub use actor::VizNode;
pub use config::VizConfig;
pub use kind::VizKind;
pub use logger::VizLogger;
pub use target::{RerunTarget, VizError};

/// rerun's application id for every AI-BMI recording.
pub const APP_ID: &str = "aibmi";

/// The viewer version that reads what this crate writes (`pip install rerun-sdk==0.36.3`).
pub const RERUN_VERSION: &str = "0.36.3";
