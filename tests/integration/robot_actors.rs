//! The robot actors over Zenoh: the robot referee, the arm driver (simulated Panda), vision (rendered
//! camera, detector, tracker) and the rerun view saving a `.rrd`, with a scripted pilot in the
//! decoder's place who steers at the shown goal and answers each screen with the next tick. A paired
//! set of 8 runs to its end; the view's file holds the arm, blocks, crosses, camera and detections.

use std::sync::Arc;
use std::time::Duration;

use aibmi_arm::{ArmConfig, ArmNode};
use aibmi_proto::keys::{DECODER_OUTPUT, DSP_END, TASK_STATE};
use aibmi_proto::{AnyMessage, DecoderOutput, EndOfStream, SessionKeys, Topic};
use aibmi_referee::actor::RefereeNode;
use aibmi_referee::robot::{RobotTaskConfig, RobotTrial};
use aibmi_referee::{RefereeConfig, TaskConfig};
use aibmi_runtime::{
    Flow, Inputs, Node, NodeError, NodeSpec, Outbox, Received, RestartPolicy, ZenohConfig,
    open_session, run_nodes,
};
use aibmi_vision::{VisionConfig, VisionNode};
use aibmi_viz::{RerunTarget, VizConfig, VizNode};

use super::robot::steer;

/// The decoder's stand-in: one output per screen, toward the goal.
struct Pilot;

impl Node for Pilot {
    fn inputs(&self) -> Inputs {
        Inputs::Topics(vec![TASK_STATE])
    }
    fn outputs(&self) -> Vec<Topic> {
        vec![DECODER_OUTPUT, DSP_END]
    }
    fn on_message(&mut self, input: &Received<'_>, out: &mut Outbox) -> Result<Flow, NodeError> {
        let AnyMessage::TaskState(s) = &input.message.body else {
            return Ok(Flow::Wait);
        };
        let next = s.end_sample + 50;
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
            velocity: steer(s, 0.3),
            params_version: 0,
            bad_channels: vec![],
            latency_ns: 0,
        };
        out.publish(&DECODER_OUTPUT, next, &o);
        Ok(Flow::Wait)
    }
}

#[test]
fn a_paired_set_runs_over_zenoh_and_the_view_holds_the_robot_scene() {
    let dir = tempfile::tempdir().unwrap();
    let trials_path = dir.path().join("robot.trials.jsonl");
    let rrd = dir.path().join("robot.rrd");
    let referee = RefereeConfig {
        task: TaskConfig::RobotPaired(RobotTaskConfig::default()),
        seed: 3,
        trials_path: Some(trials_path.clone()),
        wait_for: vec!["pilot".into(), "arm".into(), "vision".into(), "viz".into()],
        ..RefereeConfig::default()
    };
    let viz = VizConfig {
        end_topics: vec!["dsp/end".into()],
        ..VizConfig::new(RerunTarget::Save { path: rrd.clone() })
    };
    let specs = vec![
        NodeSpec {
            name: "pilot".into(),
            factory: Arc::new(|_, _| Ok(Box::new(Pilot) as Box<dyn Node>)),
            fault_at_sample: None,
        },
        NodeSpec {
            name: "referee".into(),
            factory: RefereeNode::factory(referee),
            fault_at_sample: None,
        },
        NodeSpec {
            name: "arm".into(),
            factory: ArmNode::factory(ArmConfig::default()),
            fault_at_sample: None,
        },
        NodeSpec {
            name: "vision".into(),
            factory: VisionNode::factory(VisionConfig::default()),
            fault_at_sample: None,
        },
        NodeSpec {
            name: "viz".into(),
            factory: VizNode::factory(viz),
            fault_at_sample: None,
        },
    ];
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let keys = SessionKeys::new("robot-actors").unwrap();
    let report = rt
        .block_on(async {
            let session = open_session(&ZenohConfig::default()).await.unwrap();
            let run = tokio::spawn(async move {
                run_nodes(&session, &keys, specs, RestartPolicy::default()).await
            });
            tokio::time::timeout(Duration::from_secs(600), run).await
        })
        .expect("timed out")
        .unwrap()
        .unwrap();
    assert!(report.gave_up.is_none(), "{report:?}");
    let trials: Vec<RobotTrial> = std::fs::read_to_string(&trials_path)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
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
