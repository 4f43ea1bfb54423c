//! The copilot actor shell: each decoder output becomes one copilot output (the velocity the referee
//! applies). In lock-step it handles a decoder output only once the referee answered the previous one,
//! so the trial boundaries it sees (and the LSTM resets) are exact and a seed replays bit for bit.

use std::sync::Arc;
use std::time::Instant;

use aibmi_proto::keys::COPILOT_OUTPUT;
use aibmi_proto::{AnyMessage, Clock, CopilotOutput, DecoderOutput};
use aibmi_runtime::{
    BuildError, Flow, LockStep, Node, NodeContext, NodeError, NodeFactory, Outbox, Received,
};

use crate::assist::Assist;
use crate::config::CopilotConfig;
use crate::copilot::Observation;

/// The copilot node.
pub struct CopilotNode {
    name: String,
    assist: Assist,
    gate: LockStep<DecoderOutput>,
    /// The next tick starts a trial.
    reset_next: bool,
    failures: u64,
}

impl CopilotNode {
    /// A copilot node for `config` on `clock` (the model is loaded now: a bad file fails here, clearly).
    pub fn new(
        name: &str,
        config: &CopilotConfig,
        clock: &Clock,
    ) -> Result<CopilotNode, BuildError> {
        let assist = config.build(clock).map_err(|e| format!("{name}: {e}"))?;
        tracing::info!(actor = %name, copilot = %assist.name(), "copilot ready");
        Ok(CopilotNode {
            name: name.to_owned(),
            assist,
            gate: LockStep::new(config.lockstep),
            reset_next: true,
            failures: 0,
        })
    }

    /// Factory for the runtime. A restarted copilot starts with a fresh LSTM state.
    pub fn factory(config: CopilotConfig) -> NodeFactory {
        Arc::new(move |ctx: &NodeContext, _| {
            Ok(Box::new(CopilotNode::new(&ctx.name, &config, &ctx.clock)?) as Box<dyn Node>)
        })
    }

    fn drain(&mut self, out: &mut Outbox) {
        while let Some(o) = self.gate.next(true) {
            let reset = std::mem::take(&mut self.reset_next);
            if reset {
                self.assist.reset();
            }
            let started = Instant::now();
            let obs = Observation {
                cursor: *o.cursor,
                decoded: *o.velocity,
            };
            let (field_velocity, velocity, charges) = match self.assist.step(obs) {
                Ok(a) => (a.field_velocity, a.velocity, a.charges),
                Err(e) => {
                    // the loop goes on with the decoded velocity alone; the failure is logged
                    self.failures += 1;
                    if self.failures.is_power_of_two() {
                        tracing::warn!(actor = %self.name, count = self.failures, "copilot failed, decoded velocity used: {e}");
                    }
                    ([0.0, 0.0], *o.velocity, Vec::new())
                }
            };
            // no copilot, or a failed one: no charges on any goal
            let charges = if charges.is_empty() {
                vec![0.0; self.assist.goals().len()]
            } else {
                charges
            };
            let msg = CopilotOutput {
                end_sample: o.end_sample,
                cursor: o.cursor,
                decoded: o.velocity,
                field_velocity: field_velocity.into(),
                velocity: velocity.into(),
                goals: self.assist.goals().iter().map(|&g| g.into()).collect(),
                charges,
                reset,
                latency_ns: started.elapsed().as_nanos() as u64,
            };
            out.publish(&COPILOT_OUTPUT, o.end_sample, &msg);
            self.gate.sent(o.end_sample);
        }
    }
}

impl Node for CopilotNode {
    fn on_message(&mut self, input: &Received<'_>, out: &mut Outbox) -> Result<Flow, NodeError> {
        match &input.message.body {
            AnyMessage::DecoderOutput(o) => {
                self.gate.push(o.clone());
            }
            AnyMessage::TaskState(t) => {
                self.gate.answered(t.end_sample);
                if t.trial_end {
                    self.reset_next = true;
                }
            }
            AnyMessage::EndOfStream(_) => return Ok(Flow::Done),
            other => {
                return Err(NodeError::Rejected(format!("unexpected message {other:?}")));
            }
        }
        self.drain(out);
        Ok(Flow::Wait)
    }
}
