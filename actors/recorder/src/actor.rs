//! The recorder actor shell: every message of the session into the MCAP sink.

use crate::{McapSink, RecorderConfig};
use aibmi_proto::{AnyMessage, Topic};
use aibmi_runtime::{
    Checkpoint, Flow, Inputs, Node, NodeContext, NodeError, NodeFactory, Outbox, Received,
};
use std::collections::BTreeSet;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The recorder node.
pub struct RecorderNode {
    name: String,
    config: RecorderConfig,
    sink: McapSink,
    part: u32,
    ended: BTreeSet<String>,
    first_end: Option<Instant>,
    finished: bool,
}

/// The file a recorder writes in its `part`th life (0: the configured path).
pub fn part_path(path: &std::path::Path, part: u32) -> PathBuf {
    if part == 0 {
        return path.to_owned();
    }
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "recording".into());
    path.with_file_name(format!("{stem}.part{part}.mcap"))
}

impl RecorderNode {
    /// Factory for the runtime. A restarted recorder never touches the file of its previous life (which
    /// holds everything up to its last flush); it continues in the next part file.
    pub fn factory(config: RecorderConfig) -> NodeFactory {
        Arc::new(move |ctx: &NodeContext, cp: Option<Checkpoint>| {
            let part = cp
                .and_then(|c| c.downcast_ref::<u32>().copied())
                .map_or(0, |p| p + 1);
            let path = part_path(&config.path, part);
            let sink = McapSink::create(&path).map_err(|e| e.to_string())?;
            tracing::info!(actor = %ctx.name, path = %path.display(), "recording");
            Ok(Box::new(RecorderNode {
                name: ctx.name.clone(),
                config: config.clone(),
                sink,
                part,
                ended: BTreeSet::new(),
                first_end: None,
                finished: false,
            }) as Box<dyn Node>)
        })
    }

    fn flush_every(&self) -> Duration {
        Duration::from_millis(self.config.flush_ms.clamp(1, 1000))
    }
}

impl Node for RecorderNode {
    fn inputs(&self) -> Inputs {
        Inputs::Everything
    }

    fn outputs(&self) -> Vec<Topic> {
        Vec::new()
    }

    fn start(&mut self, _out: &mut Outbox) -> Result<Flow, NodeError> {
        Ok(Flow::After(self.flush_every()))
    }

    fn on_message(&mut self, input: &Received<'_>, _out: &mut Outbox) -> Result<Flow, NodeError> {
        if self.finished {
            tracing::warn!(actor = %self.name, key = input.key, "message after the recording was finished: not recorded");
            return Ok(Flow::Done);
        }
        self.sink
            .write(input.key, &input.message.header, input.bytes)
            .map_err(|e| NodeError::Fatal(e.to_string()))?;
        self.sink
            .flush_if_due(self.flush_every())
            .map_err(|e| NodeError::Fatal(e.to_string()))?;
        if let AnyMessage::EndOfStream(_) = &input.message.body {
            self.ended.insert(input.topic.suffix.to_owned());
            self.first_end.get_or_insert_with(Instant::now);
            if self
                .config
                .end_topics
                .iter()
                .all(|t| self.ended.contains(t))
            {
                return Ok(Flow::Done);
            }
        }
        Ok(Flow::Wait)
    }

    fn tick(&mut self, _out: &mut Outbox) -> Result<Flow, NodeError> {
        self.sink
            .flush_if_due(self.flush_every())
            .map_err(|e| NodeError::Fatal(e.to_string()))?;
        if let Some(t) = self.first_end
            && t.elapsed().as_secs_f64() > self.config.end_grace_s
        {
            let missing: Vec<&String> = self
                .config
                .end_topics
                .iter()
                .filter(|t| !self.ended.contains(*t))
                .collect();
            tracing::warn!(actor = %self.name, "no end of stream on {missing:?} within {} s: stopping", self.config.end_grace_s);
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
