//! The referee actor shell: runs one block's task. In open loop the task ticks on the amplifier's clock
//! (every raw chunk); in closed loop each decoder output is one tick, its velocity moves the cursor. Every
//! tick's screen goes out on `task/state`; finished trials are appended to a JSON-lines file as they end,
//! so a crash loses none.

use std::sync::Arc;

use aibmi_proto::keys::TASK_STATE;
use aibmi_proto::{AnyMessage, Clock, TaskState};
use aibmi_runtime::{
    BuildError, Flow, Node, NodeContext, NodeError, NodeFactory, Outbox, Received,
};

use crate::center_out::CenterOut;
use crate::config::{RefereeConfig, TaskConfig};
use crate::decorrelated::Decorrelated;
use crate::open_loop::OpenLoop;
use crate::robot_actor::RobotRefereeNode;
use crate::task::{Adaptation, Task, Tick};
use crate::trial_file::TrialFile;

/// Builds the cursor task of `config` on `clock` (the robot tasks run in [`crate::robot_actor`]).
pub fn build_task(config: &RefereeConfig, clock: &Clock) -> Result<Box<dyn Task>, BuildError> {
    let adaptation = Adaptation {
        enabled: config.adapt,
        after_s: config.adapt_after_s,
    };
    let (tick_s, tick_samples) = (clock.tick_s(), clock.tick_samples);
    Ok(match &config.task {
        TaskConfig::OpenLoop(c) => Box::new(OpenLoop::new(c, clock.raw_rate_hz, config.seed)),
        TaskConfig::Decorrelated(c) => Box::new(Decorrelated::new(
            c,
            adaptation,
            tick_s,
            tick_samples,
            config.seed,
        )),
        TaskConfig::CenterOut(c) => Box::new(CenterOut::new(
            c,
            adaptation,
            tick_s,
            tick_samples,
            config.seed,
        )),
        TaskConfig::RobotPaired(_) | TaskConfig::RobotSequence(_) => {
            return Err(BuildError(format!(
                "{} is a robot task: RobotRefereeNode runs it",
                config.task.name()
            )));
        }
    })
}

/// Publishes the last screen again, stamped as it was: the restarted actors of a lost host see where the
/// cursor is (its repeat answers nothing, and the participant counts the first one).
pub(crate) fn show_again(last: Option<&TaskState>, out: &mut Outbox) {
    if let Some(state) = last {
        out.publish(&TASK_STATE, state.end_sample, state);
    }
}

/// The referee node.
pub struct RefereeNode {
    name: String,
    config: RefereeConfig,
    task: Box<dyn Task>,
    open_loop: bool,
    file: TrialFile,
    last_tick: u64,
    /// A restarted referee's first screen answers this tick (see [`RefereeNode::resuming_at`]).
    resume_at: Option<u64>,
    /// The last screen published, shown again when the loop resumes after a lost host.
    last_state: Option<TaskState>,
}

impl RefereeNode {
    /// A referee for `config` on `clock` in life `part` (0 first, +1 per restart); its trial file is
    /// created now ([`TrialFile::create`]).
    pub fn new(
        name: &str,
        config: &RefereeConfig,
        clock: &Clock,
        part: u32,
    ) -> Result<RefereeNode, BuildError> {
        let file = TrialFile::create(config.trials_path.as_deref(), part)?;
        Ok(RefereeNode {
            name: name.to_string(),
            open_loop: matches!(config.task, TaskConfig::OpenLoop(_)),
            task: build_task(config, clock)?,
            config: config.clone(),
            file,
            last_tick: 0,
            resume_at: None,
            last_state: None,
        })
    }

    /// A restarted referee whose last life began a message stamped `last` and may have died on it
    /// (a decoder's output the lock-stepped decoder now waits on the answer to): its first screen,
    /// the block begun over, is stamped `last` so the loop goes on, and later ticks follow it.
    pub fn resuming_at(mut self, last: Option<u64>) -> RefereeNode {
        self.resume_at = last;
        self
    }

    /// Factory for the runtime: the cursor tasks' referee, or the robot tasks' ([`RobotRefereeNode`]).
    /// A restarted referee starts its block over, in a trial file of its own (`NAME.partN.jsonl`, N
    /// its restart epoch).
    pub fn factory(config: RefereeConfig) -> NodeFactory {
        Arc::new(move |ctx: &NodeContext, _| {
            if config.task.is_robot() {
                let node = RobotRefereeNode::new(&ctx.name, &config, &ctx.clock, ctx.epoch)?
                    .resuming_at(ctx.last_sample);
                return Ok(Box::new(node) as Box<dyn Node>);
            }
            let node = RefereeNode::new(&ctx.name, &config, &ctx.clock, ctx.epoch)?
                .resuming_at(ctx.last_sample);
            Ok(Box::new(node) as Box<dyn Node>)
        })
    }

    fn write_new_records(&mut self) -> Result<(), NodeError> {
        self.file
            .append(self.task.records())
            .map_err(|e| NodeError::Fatal(e.to_string()))
    }

    fn tick(&mut self, tick: Tick, out: &mut Outbox) -> Result<TaskState, NodeError> {
        let state = self.task.step(tick);
        out.publish(&TASK_STATE, state.end_sample, &state);
        self.last_state = Some(state.clone());
        if state.trial_end || state.done {
            self.write_new_records()?;
        }
        if state.done {
            tracing::info!(actor = %self.name, trials = self.task.records().len(), "block finished");
        }
        Ok(state)
    }
}

impl RefereeNode {
    /// One closed-loop tick moved by `velocity` (the decoder's or the copilot's).
    fn closed_loop_tick(
        &mut self,
        end_sample: u64,
        velocity: [f64; 2],
        out: &mut Outbox,
    ) -> Result<Flow, NodeError> {
        if self.task.done() || end_sample <= self.last_tick {
            return Ok(Flow::Wait);
        }
        if !velocity.iter().all(|v| v.is_finite()) {
            return Err(NodeError::Rejected(format!(
                "non-finite velocity at sample {end_sample}"
            )));
        }
        self.last_tick = end_sample;
        self.tick(
            Tick {
                end_sample,
                velocity: Some(velocity),
            },
            out,
        )?;
        Ok(Flow::Wait)
    }
}

impl Node for RefereeNode {
    fn wait_for(&self) -> Vec<String> {
        self.config.wait_for.clone()
    }

    fn start(&mut self, out: &mut Outbox) -> Result<Flow, NodeError> {
        // the screen before the first tick, stamped one tick before it (never the stamp of an answer);
        // after a restart, the answer to the tick the last life may have died on
        let at = if let Some(last) = self.resume_at {
            self.last_tick = last;
            last
        } else if self.open_loop {
            0
        } else {
            self.config
                .warmup_samples
                .saturating_sub(self.task.tick_samples())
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
        show_again(self.last_state.as_ref(), out);
        Ok(Flow::Wait)
    }

    fn on_message(&mut self, input: &Received<'_>, out: &mut Outbox) -> Result<Flow, NodeError> {
        match &input.message.body {
            AnyMessage::RawChunk(c) if self.open_loop => {
                let frames = (c.samples.len() / usize::from(c.n_channels.max(1))) as u64;
                let step = self.task.tick_samples();
                let mut e = (c.first_sample / step + 1) * step;
                while e <= c.first_sample + frames && !self.task.done() {
                    if e > self.last_tick {
                        self.last_tick = e;
                        self.tick(
                            Tick {
                                end_sample: e,
                                velocity: None,
                            },
                            out,
                        )?;
                    }
                    e += step;
                }
                Ok(Flow::Wait)
            }
            AnyMessage::DecoderOutput(o) if !self.open_loop => {
                self.closed_loop_tick(o.end_sample, *o.velocity, out)
            }
            AnyMessage::CopilotOutput(o) if !self.open_loop => {
                self.closed_loop_tick(o.end_sample, *o.velocity, out)
            }
            AnyMessage::EndOfStream(_) => Ok(Flow::Done),
            other => Err(NodeError::Rejected(format!("unexpected message {other:?}"))),
        }
    }

    fn finish(&mut self, _out: &mut Outbox) -> Result<(), NodeError> {
        self.write_new_records()
    }
}
