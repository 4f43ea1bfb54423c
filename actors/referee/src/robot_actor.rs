//! The robot referee shell. Each decoder output starts a tick: the task turns its velocity into an
//! [`aibmi_proto::ArmCommand`]. The arm answers with its status, vision with what it tracks after
//! that move; with both, the task judges the tick and the screen goes out on `task/state` (which the
//! lock-stepped decoder and the simulated participant wait for). Finished trials are appended to the
//! trial file as they end.

use std::sync::Arc;

use aibmi_proto::keys::{ARM_COMMAND, TASK_STATE};
use aibmi_proto::{AnyMessage, ArmCommand, ArmStatus, Clock};
use aibmi_runtime::{
    BuildError, Flow, Node, NodeContext, NodeError, NodeFactory, Outbox, Received,
};

use crate::config::{RefereeConfig, TaskConfig};
use crate::robot::{RobotKind, RobotTask};
use crate::trial_file::TrialFile;

/// The robot referee node.
pub struct RobotRefereeNode {
    name: String,
    config: RefereeConfig,
    task: RobotTask,
    file: TrialFile,
    last_tick: u64,
    arm: Option<ArmStatus>,
    /// A restarted referee's first screen answers this tick.
    resume_at: Option<u64>,
    /// Raw samples per tick (the session clock's).
    tick_samples: u64,
    /// The last screen published, shown again when the loop resumes after a lost host.
    last_state: Option<aibmi_proto::TaskState>,
    /// The arm command of the tick not yet judged, sent again when the loop resumes after a lost host
    /// (the arm answers a command it already took with its first answer).
    pending: Option<ArmCommand>,
}

impl RobotRefereeNode {
    /// A robot referee for `config` (a robot task) on `clock` in life `part`; its trial file is created
    /// now ([`TrialFile::create`]).
    pub fn new(
        name: &str,
        config: &RefereeConfig,
        clock: &Clock,
        part: u32,
    ) -> Result<RobotRefereeNode, BuildError> {
        let (kind, task) = match &config.task {
            TaskConfig::RobotPaired(c) => (RobotKind::Paired, c),
            TaskConfig::RobotSequence(c) => (RobotKind::Sequence, c),
            other => return Err(BuildError(format!("{} is not a robot task", other.name()))),
        };
        Ok(RobotRefereeNode {
            name: name.to_owned(),
            task: RobotTask::new(kind, task, clock.tick_s(), clock.raw_rate_hz, config.seed),
            tick_samples: clock.tick_samples,
            file: TrialFile::create(config.trials_path.as_deref(), part)?,
            config: config.clone(),
            last_tick: 0,
            arm: None,
            resume_at: None,
            last_state: None,
            pending: None,
        })
    }

    /// As [`crate::actor::RefereeNode::resuming_at`]: a restarted robot referee's first screen
    /// answers the tick its last life may have died on.
    pub fn resuming_at(mut self, last: Option<u64>) -> RobotRefereeNode {
        self.resume_at = last;
        self
    }

    /// Factory for the runtime. A restarted robot referee starts its block over, in a trial file of
    /// its own.
    pub fn factory(config: RefereeConfig) -> NodeFactory {
        Arc::new(move |ctx: &NodeContext, _| {
            let node = RobotRefereeNode::new(&ctx.name, &config, &ctx.clock, ctx.epoch)?
                .resuming_at(ctx.last_sample);
            Ok(Box::new(node) as Box<dyn Node>)
        })
    }
}

impl RobotRefereeNode {
    /// The last tick whose screen went out.
    fn judged(&self) -> u64 {
        self.last_state.as_ref().map_or(0, |s| s.end_sample)
    }
}

impl Node for RobotRefereeNode {
    fn wait_for(&self) -> Vec<String> {
        self.config.wait_for.clone()
    }

    fn start(&mut self, out: &mut Outbox) -> Result<Flow, NodeError> {
        let tick_samples = self.tick_samples;
        let at = match self.resume_at {
            Some(last) => {
                self.last_tick = last;
                last
            }
            None => self.config.warmup_samples.saturating_sub(tick_samples),
        };
        let state = self.task.initial(at);
        out.publish(&TASK_STATE, at, &state);
        self.last_state = Some(state);
        Ok(Flow::Wait)
    }

    fn on_resume(
        &mut self,
        _resume: &aibmi_proto::Resume,
        out: &mut Outbox,
    ) -> Result<Flow, NodeError> {
        match &self.pending {
            Some(cmd) => {
                tracing::warn!(actor = %self.name, sample = cmd.end_sample, "the loop resumes: the tick's arm command sent again");
                out.publish(&ARM_COMMAND, cmd.end_sample, cmd);
            }
            None => crate::actor::show_again(self.last_state.as_ref(), out),
        }
        Ok(Flow::Wait)
    }

    fn on_message(&mut self, input: &Received<'_>, out: &mut Outbox) -> Result<Flow, NodeError> {
        match &input.message.body {
            AnyMessage::DecoderOutput(o) => {
                if self.task.done() || o.end_sample <= self.last_tick {
                    return Ok(Flow::Wait);
                }
                if !o.velocity.iter().all(|v| v.is_finite()) {
                    return Err(NodeError::Rejected(format!(
                        "non-finite velocity at sample {}",
                        o.end_sample
                    )));
                }
                self.last_tick = o.end_sample;
                let cmd = self.task.command(o.end_sample, o.velocity);
                out.publish(&ARM_COMMAND, o.end_sample, &cmd);
                self.pending = Some(cmd);
            }
            // a tick judged already: the answers to a command sent again when the loop resumed
            AnyMessage::ArmStatus(s) if s.end_sample <= self.judged() => {}
            AnyMessage::Detections(d) if d.end_sample <= self.judged() => {}
            AnyMessage::ArmStatus(s) => self.arm = Some(s.clone()),
            AnyMessage::Detections(d) => {
                let Some(arm) = self.arm.take().filter(|a| a.end_sample == d.end_sample) else {
                    return Err(NodeError::Rejected(format!(
                        "detections at sample {} without the arm's status of that tick",
                        d.end_sample
                    )));
                };
                let state = self.task.observe(&arm, d);
                out.publish(&TASK_STATE, state.end_sample, &state);
                self.last_state = Some(state.clone());
                self.pending = None;
                if state.trial_end || state.done {
                    self.file
                        .append(self.task.records())
                        .map_err(|e| NodeError::Fatal(e.to_string()))?;
                }
                if state.done {
                    tracing::info!(actor = %self.name, trials = self.task.records().len(), "robot block finished");
                }
            }
            AnyMessage::EndOfStream(_) => return Ok(Flow::Done),
            other => return Err(NodeError::Rejected(format!("unexpected message {other:?}"))),
        }
        Ok(Flow::Wait)
    }

    fn finish(&mut self, _out: &mut Outbox) -> Result<(), NodeError> {
        self.file
            .append(self.task.records())
            .map_err(|e| NodeError::Fatal(e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use aibmi_proto::keys::{ARM_STATUS, DECODER_OUTPUT, VISION_DETECTIONS};
    use aibmi_proto::{DecoderOutput, Detections, Resume, Screen, Table};
    use aibmi_runtime::deliver;

    fn referee() -> RobotRefereeNode {
        let config = RefereeConfig {
            task: TaskConfig::RobotSequence(crate::robot::RobotTaskConfig::default()),
            ..RefereeConfig::default()
        };
        RobotRefereeNode::new("referee", &config, &Clock::default(), 0).unwrap()
    }

    fn output(end_sample: u64) -> DecoderOutput {
        DecoderOutput {
            end_sample,
            logits: vec![0.0; 4],
            hidden: vec![],
            state: [0.0; 7],
            cursor: Screen::new(0.0, 0.0),
            velocity: Screen::new(0.3, 0.0),
            params_version: 0,
            bad_channels: vec![],
            latency_ns: 0,
        }
    }

    fn status(end_sample: u64) -> ArmStatus {
        ArmStatus {
            end_sample,
            position: [0.3, -0.021, 0.081],
            velocity: Table([0.0, 0.0]),
            gripper_closed: false,
            holding: false,
            busy: false,
            limits: 0,
            refused: None,
        }
    }

    fn detections(end_sample: u64) -> Detections {
        Detections {
            end_sample,
            fresh: true,
            detector: "test".into(),
            objects: vec![],
            boxes: vec![],
            detect_ms: 0.0,
        }
    }

    /// The topics `out` holds, in order.
    fn topics(out: &Outbox) -> Vec<&'static str> {
        out.decoded().unwrap().iter().map(|(t, _)| *t).collect()
    }

    /// What `r` publishes when the loop resumes after robot-pc was lost.
    fn resume(r: &mut RobotRefereeNode) -> Outbox {
        let mut out = Outbox::default();
        let again = Resume {
            host: "robot-pc".into(),
            ahead_samples: 0,
        };
        r.on_resume(&again, &mut out).unwrap();
        out
    }

    #[test]
    fn a_resume_sends_the_unjudged_tick_s_command_again_and_its_answers_are_judged_once() {
        let mut r = referee();
        let mut out = Outbox::default();
        r.start(&mut out).unwrap();
        let (_, out) = deliver(&mut r, &DECODER_OUTPUT, 1000, &output(1000)).unwrap();
        assert_eq!(topics(&out), ["arm/command"]);
        // robot-pc was lost before it answered: the resume sends the same command again
        let again = resume(&mut r);
        assert_eq!(topics(&again), ["arm/command"]);
        assert_eq!(
            again.decoded().unwrap()[0].1.body,
            out.decoded().unwrap()[0].1.body
        );
        let judge = |r: &mut RobotRefereeNode| {
            let (_, a) = deliver(r, &ARM_STATUS, 1000, &status(1000)).unwrap();
            let (_, d) = deliver(r, &VISION_DETECTIONS, 1000, &detections(1000)).unwrap();
            [topics(&a), topics(&d)].concat()
        };
        assert_eq!(judge(&mut r), ["task/state"], "judged");
        assert_eq!(
            judge(&mut r),
            Vec::<&str>::new(),
            "answers sent again are not judged twice"
        );
        // with nothing pending, a resume shows the last screen again
        assert_eq!(topics(&resume(&mut r)), ["task/state"]);
    }
}
