//! The robot actors over Zenoh: the robot referee, the arm driver (simulated Panda), vision (rendered
//! camera, detector, tracker) and the rerun view saving a `.rrd`, with a scripted pilot in the
//! decoder's place who steers at the shown goal and answers each screen with the next tick. A paired
//! set of 8 runs to its end; the view's file holds the arm, blocks, crosses, camera and detections.

use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use aibmi_arm::{ArmConfig, ArmKind};
use aibmi_proto::keys::{DECODER_OUTPUT, DSP_END, TASK_STATE};
use aibmi_proto::{AnyMessage, DecoderOutput, EndOfStream};
use aibmi_referee::robot::{RobotTaskConfig, RobotTrial};
use aibmi_referee::{RefereeConfig, RefereeKind, TaskConfig};
use aibmi_runtime::{ActorKind, Flow, Node, NodeError, NodeSpec, Outbox, Ports, Received};
use aibmi_vision::{VisionConfig, VisionKind};
use aibmi_viz::{RerunTarget, VizConfig, VizKind};

use super::robot::steer;
use crate::support::run_in_process;

/// The decoder's stand-in, lock-stepped as the decoder is: one output toward the goal for the first
/// screen, then one for each screen that answers its last output (others are ignored).
#[derive(Default)]
pub struct Pilot {
    last: Option<u64>,
}

impl Node for Pilot {
    fn on_message(&mut self, input: &Received<'_>, out: &mut Outbox) -> Result<Flow, NodeError> {
        let AnyMessage::TaskState(s) = &input.message.body else {
            return Ok(Flow::Wait);
        };
        if self.last.is_some_and(|l| l != s.end_sample) {
            return Ok(Flow::Wait); // not the answer it waits for
        }
        let next = s.end_sample + 50;
        self.last = Some(next);
        if s.done {
            let end = EndOfStream {
                end_sample: next,
                source: "pilot".into(),
            };
            out.publish(&DSP_END, next, &end);
            return Ok(Flow::Done);
        }
        let o = DecoderOutput {
            end_sample: next,
            logits: vec![0.0; 4],
            hidden: vec![0.0; 16],
            state: [0.0; 7],
            cursor: s.cursor,
            velocity: steer(s, 0.3).into(),
            params_version: 0,
            bad_channels: vec![],
            latency_ns: 0,
        };
        out.publish(&DECODER_OUTPUT, next, &o);
        Ok(Flow::Wait)
    }
}

/// The pilot as the runtime runs it: it watches the screen and publishes in the decoder's place.
pub fn pilot_spec() -> NodeSpec {
    NodeSpec {
        name: "pilot".into(),
        kind: "test".into(),
        ports: Ports::new(&[TASK_STATE], &[DECODER_OUTPUT, DSP_END]),
        factory: Arc::new(|_, _| Ok(Box::new(Pilot::default()) as Box<dyn Node>)),
        fault_at_sample: None,
        hang_at_sample: None,
        first_epoch: 0,
        remote_faults: false,
    }
}

/// Runs a paired set of 8 over Zenoh, the referee writing its trials to `trials_path`, with the view
/// saving `rrd` if given and the referee panicking once at `fault_at` if given.
fn run_paired_set(trials_path: &Path, rrd: Option<&Path>, fault_at: Option<u64>) {
    let mut wait_for = vec!["pilot".into(), "arm".into(), "vision".into()];
    wait_for.extend(rrd.map(|_| "viz".to_string()));
    let referee = RefereeConfig {
        task: TaskConfig::RobotPaired(RobotTaskConfig::default()),
        seed: 3,
        trials_path: Some(trials_path.to_owned()),
        wait_for,
        ..RefereeConfig::default()
    };
    let mut specs = vec![
        pilot_spec(),
        RefereeKind::spec("referee", referee, fault_at),
        ArmKind::spec("arm", ArmConfig::default(), None),
        VisionKind::spec("vision", VisionConfig::default(), None),
    ];
    if let Some(rrd) = rrd {
        let viz = VizConfig {
            end_topics: vec!["dsp/end".into()],
            ..VizConfig::new(RerunTarget::Save {
                path: rrd.to_owned(),
            })
        };
        specs.push(VizKind::spec("viz", viz, None));
    }
    // a session of its own per run: tests run side by side in one process
    let name = if fault_at.is_some() {
        "robot-actors-restart"
    } else {
        "robot-actors"
    };
    run_in_process(name, specs, 2, Duration::from_secs(180));
}

fn read_trials(path: &Path) -> Vec<RobotTrial> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn a_paired_set_runs_over_zenoh_and_the_view_holds_the_robot_scene() {
    let dir = tempfile::tempdir().unwrap();
    let trials_path = dir.path().join("robot.trials.jsonl");
    let rrd = dir.path().join("robot.rrd");
    run_paired_set(&trials_path, Some(&rrd), None);
    let trials = read_trials(&trials_path);
    assert_eq!(trials.len(), 8);
    let vision_ok = trials
        .iter()
        .filter(|t| t.copilot == "vision" && t.success)
        .count();
    assert_eq!(vision_ok, 4, "{trials:#?}");
    let summary = aibmi_viz::rrd::summarize(&rrd).unwrap();
    for entity in [
        "robot/arm",
        "robot/ee",
        "robot/blocks",
        "robot/crosses",
        "robot/workspace",
        "robot/camera/image",
        "robot/camera/detections",
    ] {
        assert!(
            summary.rows(entity) > 0,
            "{entity} missing: {:?}",
            summary.entities
        );
    }
    // one arm pose per tick the arm reported (minus the ticks before the view subscribed)
    let ticks = trials.last().unwrap().end_sample / 50;
    assert!(
        summary.rows("robot/arm") * 10 >= ticks * 9,
        "{} rows for {ticks} ticks",
        summary.rows("robot/arm")
    );
}

#[test]
fn a_restarted_robot_referee_runs_its_block_over_and_keeps_what_it_had_written() {
    let dir = tempfile::tempdir().unwrap();
    let trials_path = dir.path().join("robot.trials.jsonl");
    run_paired_set(&trials_path, None, Some(60_000));
    // the first life's trials stay where they were written; the second ran all 8 again
    let first = read_trials(&trials_path);
    assert!(!first.is_empty(), "a trial ended before the fault");
    assert!(first.iter().all(|t| t.end_sample < 60_000), "{first:?}");
    let newest = aibmi_runtime::newest_part(&trials_path);
    assert_eq!(newest, dir.path().join("robot.trials.part1.jsonl"));
    let second = read_trials(&newest);
    assert_eq!(second.len(), 8);
    let (end, start) = (first.last().unwrap().end_sample, second[0].start_sample);
    assert!(start > end, "the block began again at {start}, after {end}");
    let vision_ok = second
        .iter()
        .filter(|t| t.copilot == "vision" && t.success)
        .count();
    assert_eq!(vision_ok, 4, "{second:#?}");
}
