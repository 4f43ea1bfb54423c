//! What the arm node keeps after every command, so that a driver started again goes on where the arm
//! stood: after a supervisor's restart (in memory) and after its host's process died and came back (in
//! the arm's state file). A real arm is where it stands, so only the last answer is kept for it; the
//! simulated arm is the table's truth, so its whole driver is kept too (position, gripper, blocks, a
//! grasp half-done, the envelope's last command).
//!
//! The last answer makes a command idempotent by its sample index: a command sent again (the referee
//! does that when the loop resumes after a lost host) gets the answer it got the first time, and the
//! arm does not move twice for one tick.

use std::path::Path;

use aibmi_proto::{ArmStatus, FileError, SimWorld};
use serde::{Deserialize, Serialize};

use crate::driver::ArmDriver;
use crate::sim::SimPanda;

/// The answer to one command: what the arm published for it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Answer {
    /// The command's sample index.
    pub end_sample: u64,
    /// The arm's status after it.
    pub status: ArmStatus,
    /// The simulated table's truth after it (simulated arm only).
    pub world: Option<SimWorld>,
}

/// The arm node's state between commands.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SavedArm {
    /// The simulated arm's driver and table; `None` for a real arm.
    pub sim: Option<ArmDriver<SimPanda>>,
    /// The crosses of the simulated table (the last reset's).
    pub crosses: Vec<[f64; 2]>,
    /// The last command answered, if any.
    pub answer: Option<Answer>,
}

impl SavedArm {
    /// Reads a state file written by [`SavedArm::save`].
    pub fn load(path: &Path) -> Result<SavedArm, FileError> {
        let text = aibmi_proto::files::read_text(path)?;
        serde_json::from_str(&text).map_err(|e| FileError {
            path: path.display().to_string(),
            reason: format!("not an arm state file: {e}"),
        })
    }

    /// Writes the state file at `path` whole or not at all (a process killed mid-write leaves the
    /// previous one).
    pub fn save(&self, path: &Path) -> Result<(), FileError> {
        let text = serde_json::to_vec(self).map_err(|e| FileError {
            path: path.display().to_string(),
            reason: format!("the arm's state as JSON: {e}"),
        })?;
        aibmi_proto::files::replace(path, text)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::driver::ArmBackend;
    use crate::envelope::EnvelopeConfig;
    use crate::sim::SimConfig;

    #[test]
    fn a_saved_simulated_arm_comes_back_where_it_stood_half_way_through_a_grasp() {
        let cubes = crate::layout::Layout::paired().cubes;
        let mut d = ArmDriver::new(
            EnvelopeConfig::default(),
            SimPanda::new(SimConfig::default(), cubes.clone()),
        );
        // fly to the first cube and start grasping it
        d.pick(cubes[0]).unwrap();
        let mut t = 0.0;
        while !d.backend().state().busy {
            d.tick(t, 0.05).unwrap();
            t += 0.05;
        }
        d.tick(t, 0.05).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("arm.json");
        let saved = SavedArm {
            sim: Some(d.clone()),
            crosses: vec![[0.1, 0.2]],
            answer: None,
        };
        saved.save(&path).unwrap();
        let mut back = SavedArm::load(&path).unwrap().sim.unwrap();
        assert_eq!(back.backend().state(), d.backend().state());
        // both finish the grasp the same way, tick for tick
        for _ in 0..60 {
            t += 0.05;
            d.tick(t, 0.05).unwrap();
            back.tick(t, 0.05).unwrap();
            assert_eq!(back.backend().state(), d.backend().state());
        }
        assert!(back.backend().state().holding, "the grasp caught the cube");
        assert_eq!(back.backend().blocks(), d.backend().blocks());
    }

    #[test]
    fn a_state_file_that_is_not_one_is_named_and_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("arm.json");
        std::fs::write(&path, "{\"sim\": 3").unwrap();
        let e = SavedArm::load(&path).unwrap_err().to_string();
        assert!(
            e.contains("arm.json") && e.contains("not an arm state file"),
            "{e}"
        );
    }
}
