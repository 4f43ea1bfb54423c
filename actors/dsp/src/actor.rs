//! The DSP actor shell: raw chunks in, decoder windows, artefact flags and gap marks out.

use crate::{Chain, DspConfig};
use aibmi_proto::keys::{DSP_ARTEFACTS, DSP_END, DSP_GAP, DSP_INFO, DSP_WINDOW};
use aibmi_proto::{AnyMessage, EndOfStream, StreamInfo};
use aibmi_runtime::{
    Checkpoint, Flow, Node, NodeContext, NodeError, NodeFactory, Outbox, Received,
};
use std::sync::Arc;

/// What a restarted DSP goes on from: the stream it was processing and its chain as it stood after the
/// last chunk (filters, normaliser, window), so that the windows go on as if it had not failed.
#[derive(Debug, Clone)]
struct DspCheckpoint {
    info: Arc<StreamInfo>,
    chain: Chain,
}

/// The DSP node.
pub struct DspNode {
    name: String,
    config: DspConfig,
    info: Option<Arc<StreamInfo>>,
    chain: Option<Chain>,
    /// A share a lab's coordinator restarted ([`NodeContext::resumed_share`]): its first chunk is
    /// marked as a gap caused by a restart, whatever sample it starts at.
    restarted_share: bool,
}

impl DspNode {
    /// Factory for the runtime.
    pub fn factory(config: DspConfig) -> NodeFactory {
        Arc::new(move |ctx: &NodeContext, cp: Option<Checkpoint>| {
            let mut node = DspNode {
                name: ctx.name.clone(),
                config: config.clone(),
                info: None,
                chain: None,
                restarted_share: ctx.resumed_share,
            };
            if let Some(cp) = cp.and_then(|c| c.downcast_ref::<DspCheckpoint>().cloned()) {
                tracing::warn!(actor = %ctx.name, resume_at = ?cp.chain.expected_next(), "DSP restarted from its checkpoint");
                node.chain = Some(cp.chain);
                node.info = Some(cp.info);
            }
            Ok(Box::new(node) as Box<dyn Node>)
        })
    }

    fn build(&mut self, info: Arc<StreamInfo>) -> Result<(), NodeError> {
        let chain = Chain::new(&self.config, &info.channels, info.rate_hz, true).map_err(|e| {
            NodeError::Rejected(format!("stream {} cannot be processed: {e}", info.source))
        })?;
        for skipped in &chain.design().skipped {
            tracing::warn!(actor = %self.name, "{skipped}");
        }
        let unplaced = chain.unplaced_channels();
        if !unplaced.is_empty() {
            tracing::warn!(actor = %self.name, "no 10-10 position (Laplacian leaves them as they are): {unplaced:?}");
        }
        self.chain = Some(chain);
        self.info = Some(info);
        Ok(())
    }
}

impl Node for DspNode {
    fn on_message(&mut self, input: &Received<'_>, out: &mut Outbox) -> Result<Flow, NodeError> {
        match &input.message.body {
            AnyMessage::StreamInfo(info) => {
                if self.info.as_deref() != Some(info) {
                    self.build(Arc::new(info.clone()))?;
                }
                // re-announced with every stream info (once a second), for late and restarted receivers
                if let Some(chain) = &self.chain {
                    out.publish(&DSP_INFO, input.message.header.sample_index, &chain.info());
                }
                Ok(Flow::Wait)
            }
            AnyMessage::RawChunk(chunk) => {
                let (Some(chain), Some(info)) = (self.chain.as_mut(), self.info.as_ref()) else {
                    return Err(NodeError::Rejected(
                        "raw chunk before any stream info".into(),
                    ));
                };
                if chunk.n_channels as usize != info.channels.len() {
                    return Err(NodeError::Rejected(format!(
                        "chunk has {} channels, the stream {}",
                        chunk.n_channels,
                        info.channels.len()
                    )));
                }
                if std::mem::take(&mut self.restarted_share) {
                    chain.resume_after_restart(chunk.first_sample);
                }
                let output = chain
                    .push(chunk.first_sample, &chunk.samples)
                    .map_err(|e| NodeError::Rejected(e.to_string()))?;
                if let Some(gap) = &output.gap {
                    tracing::warn!(actor = %self.name, from = gap.from_sample, to = gap.to_sample, reason = ?gap.reason, "gap in the DSP output");
                    out.publish(&DSP_GAP, gap.to_sample, gap);
                }
                if let Some(a) = &output.artefacts {
                    out.publish(&DSP_ARTEFACTS, a.first_sample, a);
                }
                for w in &output.windows {
                    out.publish(&DSP_WINDOW, w.end_sample, w);
                }
                Ok(Flow::Wait)
            }
            AnyMessage::EndOfStream(end) => {
                out.publish(
                    &DSP_END,
                    end.end_sample,
                    &EndOfStream {
                        end_sample: end.end_sample,
                        source: self.name.clone(),
                    },
                );
                Ok(Flow::Done)
            }
            other => Err(NodeError::Rejected(format!("unexpected message {other:?}"))),
        }
    }

    fn checkpoint(&self) -> Option<Checkpoint> {
        Some(Arc::new(DspCheckpoint {
            info: self.info.clone()?,
            chain: self.chain.clone()?,
        }))
    }
}
