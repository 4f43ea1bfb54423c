//! The study as a library. It knows every actor kind ([`kinds`]), reads and checks manifests
//! ([`manifest`]), and runs a study day from its plan ([`plan`]): each block is written as a manifest,
//! loaded back through the same loader and run from it ([`block`]), with the trainings between blocks, the
//! multi-day arms ([`session`]), the robot blocks ([`robot`]) and the report ([`report`]). The `aibmi`
//! binary is command-line glue around it.

pub mod acl;
pub mod agent;
pub mod block;
pub mod block_watch;
pub mod certs;
pub mod chaos;
pub mod coordinator;
pub mod error;
pub mod job;
pub mod kinds;
pub mod lab;
pub mod latency;
pub mod manifest;
pub mod plan;
pub mod refused;
pub mod report;
pub mod resume;
pub mod robot;
pub mod session;
pub mod stall;

pub use error::{Result, StudyError};
pub use manifest::{ActorConfig, Manifest, ManifestFile};
pub use plan::SessionPlan;
pub use session::{DayTask, SessionOptions};
