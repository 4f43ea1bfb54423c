//! The trial files a block leaves (`NAME.trials.jsonl`), read back for the session's metrics: cursor
//! trials and robot trials. Seeds: the trial files of a short simulated session.

use crate::{Door, fuzz_door};
use aibmi_referee::TrialRecord;
use aibmi_referee::robot::RobotTrial;

const TRIALS: Door = Door::new("trials");

fn promise(door: &Door, input: &[u8]) {
    let _ = door.open_file(
        input,
        "b.trials.jsonl",
        aibmi_study::block::read_trials::<TrialRecord>,
    );
    let _ = door.open_file(
        input,
        "b.trials.jsonl",
        aibmi_study::block::read_trials::<RobotTrial>,
    );
}

fuzz_door!(TRIALS, trials, trials_mutated, promise);
