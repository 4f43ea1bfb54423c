//! The recorder actor shell: every message of the session into the MCAP sink.

use crate::{McapSink, RecorderConfig};
use aibmi_proto::AnyMessage;
use aibmi_runtime::{
    Checkpoint, EndWatch, Flow, Node, NodeContext, NodeError, NodeFactory, Outbox, Received,
    next_part, part_path,
};
use std::sync::Arc;
use std::time::Duration;

/// The recorder node.
pub struct RecorderNode {
    name: String,
    config: RecorderConfig,
    sink: McapSink,
    part: u32,
    ends: EndWatch,
    finished: bool,
}

impl RecorderNode {
    /// Factory for the runtime. A restarted recorder never touches the file of its previous life (which
    /// holds everything up to its last flush); it continues in the next part file.
    pub fn factory(config: RecorderConfig) -> NodeFactory {
        Arc::new(move |ctx: &NodeContext, cp: Option<Checkpoint>| {
            let part = next_part(cp);
            let path = part_path(&config.path, part);
            let sink = McapSink::create(&path).map_err(|e| e.to_string())?;
            tracing::info!(actor = %ctx.name, path = %path.display(), "recording");
            Ok(Box::new(RecorderNode {
                name: ctx.name.clone(),
                config: config.clone(),
                sink,
                part,
                ends: EndWatch::new(
                    config.end_topics.clone(),
                    Duration::from_secs_f64(config.end_grace_s.max(0.0)),
                ),
                finished: false,
            }) as Box<dyn Node>)
        })
    }

    fn flush_every(&self) -> Duration {
        Duration::from_millis(self.config.flush_ms.clamp(1, 1000))
    }
}

impl Node for RecorderNode {
    fn start(&mut self, _out: &mut Outbox) -> Result<Flow, NodeError> {
        Ok(Flow::After(self.flush_every()))
    }

    fn on_message(&mut self, input: &Received<'_>, _out: &mut Outbox) -> Result<Flow, NodeError> {
        if self.finished {
            tracing::warn!(actor = %self.name, key = input.key, "message after the recording was finished: not recorded");
            return Ok(Flow::Done);
        }
        if !self
            .config
            .skip_topics
            .iter()
            .any(|t| t == input.topic.suffix)
        {
            self.sink
                .write(input.key, &input.message.header, input.bytes)
                .map_err(|e| NodeError::Fatal(e.to_string()))?;
        }
        self.sink
            .flush_if_due(self.flush_every())
            .map_err(|e| NodeError::Fatal(e.to_string()))?;
        if let AnyMessage::EndOfStream(_) = &input.message.body
            && self.ends.seen(input.topic.suffix)
        {
            return Ok(Flow::Done);
        }
        Ok(Flow::Wait)
    }

    fn tick(&mut self, _out: &mut Outbox) -> Result<Flow, NodeError> {
        self.sink
            .flush_if_due(self.flush_every())
            .map_err(|e| NodeError::Fatal(e.to_string()))?;
        if self.ends.expired() {
            tracing::warn!(actor = %self.name, "no end of stream on {:?} within {} s: stopping", self.ends.missing(), self.config.end_grace_s);
            return Ok(Flow::Done);
        }
        Ok(Flow::After(self.flush_every()))
    }

    fn checkpoint(&self) -> Option<Checkpoint> {
        Some(Arc::new(self.part))
    }

    fn finish(&mut self, _out: &mut Outbox) -> Result<(), NodeError> {
        self.finished = true;
        self.sink
            .finish()
            .map_err(|e| NodeError::Fatal(e.to_string()))?;
        tracing::info!(actor = %self.name, messages = self.sink.messages(), path = %self.sink.path().display(), "recording finished");
        Ok(())
    }
}
