//! A cursor referee that panics mid-block over Zenoh, lock-stepped with a pilot that answers only the
//! screen of its last output (as the decoder does): the new life answers the tick the last one died
//! on, runs the block over in a trial file of its own, and the first life's trials stay in place.

use std::path::{Path, PathBuf};
use std::time::Duration;

use aibmi_referee::{CenterOutConfig, RefereeConfig, RefereeKind, TaskConfig};
use aibmi_runtime::ActorKind;

use super::robot_actors::pilot_spec;
use crate::support::run_in_process;

fn samples(path: &std::path::Path) -> Vec<(u64, u64)> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            (
                v["start_sample"].as_u64().unwrap(),
                v["end_sample"].as_u64().unwrap(),
            )
        })
        .collect()
}

/// Runs a center-out block of 8 radial trials with the strict pilot, the referee panicking once at
/// `fault_at` if given; the referee's trial file.
fn run_block(dir: &Path, fault_at: Option<u64>) -> PathBuf {
    let trials_path = dir.join("co.trials.jsonl");
    let referee = RefereeConfig {
        task: TaskConfig::CenterOut(CenterOutConfig {
            radial_trials: 8,
            ..CenterOutConfig::default()
        }),
        seed: 2,
        trials_path: Some(trials_path.clone()),
        wait_for: vec!["pilot".into()],
        ..RefereeConfig::default()
    };
    let specs = vec![
        pilot_spec(),
        RefereeKind::spec("referee", referee, fault_at),
    ];
    // a session of its own per run: tests run side by side in one process
    let name = if fault_at.is_some() {
        "referee-restart"
    } else {
        "referee-plain"
    };
    run_in_process(name, specs, 2, Duration::from_secs(120));
    trials_path
}

#[test]
fn a_restarted_cursor_referee_answers_the_lost_tick_and_runs_its_block_over() {
    let plain_dir = tempfile::tempdir().unwrap();
    let plain = samples(&run_block(plain_dir.path(), None));
    let dir = tempfile::tempdir().unwrap();
    let fault_at = 15_000;
    let trials_path = run_block(dir.path(), Some(fault_at));
    let first = samples(&trials_path);
    assert!(!first.is_empty(), "trials ended before the fault");
    assert!(first.iter().all(|&(_, e)| e < fault_at), "{first:?}");
    let newest = aibmi_runtime::newest_part(&trials_path);
    assert_eq!(newest, dir.path().join("co.trials.part1.jsonl"));
    let second = samples(&newest);
    assert!(second[0].0 >= fault_at - 50, "{second:?} after {first:?}");
    // the block over again, trial for trial as long as a block that never failed
    let lengths = |t: &[(u64, u64)]| t.iter().map(|&(s, e)| e - s).collect::<Vec<_>>();
    assert_eq!(lengths(&second), lengths(&plain));
    assert_eq!(first, plain[..first.len()].to_vec());
}
