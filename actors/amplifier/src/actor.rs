//! The amplifier actor shell: a [`Source`] published as raw chunks on `eeg/raw`, its description on
//! `eeg/info` (before the first chunk and every second), and the end of the stream on `eeg/end`.

use crate::config::{AmplifierConfig, SourceConfig, Speed};
use crate::edf::EdfSource;
use crate::lsl::LslSource;
use crate::sim::Profile;
use crate::sim_source::SimSource;
use crate::source::{ReadOutcome, Source, SourceError};
use aibmi_proto::keys::{EEG_END, EEG_INFO, EEG_RAW};
use aibmi_proto::{AnyMessage, EndOfStream, RawChunk};
use aibmi_runtime::{BuildError, Checkpoint, Flow, Node, NodeContext, NodeError, Outbox, Received};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How long a live source waits before asking again when nothing was available.
const LIVE_POLL: Duration = Duration::from_millis(2);

/// Builds the configured source.
pub fn open_source(config: &SourceConfig) -> Result<Box<dyn Source>, SourceError> {
    Ok(match config {
        SourceConfig::Sim {
            profile,
            seed,
            day,
            line_hz,
            duration_s,
            follow_task,
            block,
        } => {
            let profile = Profile::resolve(profile)?;
            let source = if *follow_task {
                SimSource::following_task(profile, *seed, *day, *line_hz, *duration_s)
            } else {
                SimSource::new(profile, *seed, *day, *line_hz, *duration_s)
            };
            Box::new(source.with_block(*block))
        }
        SourceConfig::Edf { path } => Box::new(EdfSource::open(path)?),
        SourceConfig::Lsl {
            name,
            library,
            resolve_timeout_s,
        } => Box::new(LslSource::open(
            name,
            library.as_deref(),
            *resolve_timeout_s,
        )?),
    })
}

/// The amplifier node.
pub struct AmplifierNode {
    name: String,
    config: AmplifierConfig,
    source: Box<dyn Source>,
    chunk_frames: usize,
    next_sample: u64,
    next_info: u64,
    started: Option<(Instant, u64)>,
    buffer: Vec<f32>,
}

/// What a life of the amplifier leaves the next: where the stream stands and, for a source that can be
/// copied, the source itself.
struct Saved {
    next_sample: u64,
    source: Option<std::sync::Mutex<Box<dyn Source>>>,
}

impl AmplifierNode {
    /// A node for `config`. After a restart (`resume_at` from the checkpoint) a replayable source is
    /// fast-forwarded (regenerated or re-read, which takes time proportional to the position) to the sample
    /// where the previous life stopped, so the stream continues without repeating samples; a live source
    /// continues its numbering there (what the device sent meanwhile is lost to the inlet).
    pub fn new(
        ctx: &NodeContext,
        config: AmplifierConfig,
        resume_at: Option<u64>,
    ) -> Result<AmplifierNode, SourceError> {
        Self::resumed(ctx, config, resume_at, None)
    }

    /// A node for `config` that goes on from `saved`, the previous life's source as it stood at
    /// `resume_at` ([`Source::snapshot`]); without one, as [`AmplifierNode::new`].
    fn resumed(
        ctx: &NodeContext,
        config: AmplifierConfig,
        resume_at: Option<u64>,
        saved: Option<Box<dyn Source>>,
    ) -> Result<AmplifierNode, SourceError> {
        let chunk_of = |source: &dyn Source| {
            let chunk_ms = config.chunk_ms.unwrap_or_else(|| ctx.clock.tick_ms());
            ((chunk_ms * source.info().rate_hz / 1000.0).round() as usize).max(1)
        };
        if let (Some(source), Some(at)) = (saved, resume_at) {
            // a copy of the last life's source: the stream goes on bit for bit, at once
            tracing::warn!(actor = %ctx.name, resumed_at = at, "amplifier restarted on its source's saved state");
            return Ok(AmplifierNode {
                name: ctx.name.clone(),
                chunk_frames: chunk_of(source.as_ref()),
                config,
                source,
                next_sample: at,
                next_info: at,
                started: None,
                buffer: Vec::new(),
            });
        }
        let mut source = open_source(&config.source)?;
        let chunk_frames = chunk_of(source.as_ref());
        let mut next_sample = 0;
        if let Some(at) = resume_at {
            if source.is_live() {
                // a live device cannot be replayed: the clock goes on where it stopped
                next_sample = at;
            }
            let mut scratch = Vec::new();
            while next_sample < at {
                scratch.clear();
                let want = ((at - next_sample) as usize).min(chunk_frames * 20);
                match source.read(want, &mut scratch)? {
                    ReadOutcome::Frames(n) => next_sample += n as u64,
                    ReadOutcome::Pending | ReadOutcome::End => break,
                }
            }
            tracing::warn!(actor = %ctx.name, resumed_at = next_sample, "amplifier restarted");
        }
        Ok(AmplifierNode {
            name: ctx.name.clone(),
            config,
            source,
            chunk_frames,
            next_sample,
            next_info: next_sample,
            started: None,
            buffer: Vec::new(),
        })
    }

    /// Factory for the runtime.
    pub fn factory(config: AmplifierConfig) -> aibmi_runtime::NodeFactory {
        Arc::new(move |ctx: &NodeContext, cp: Option<Checkpoint>| {
            let saved = cp.as_ref().and_then(|c| c.downcast_ref::<Saved>());
            let resume = saved.map(|s| s.next_sample);
            let source = saved.and_then(|s| {
                s.source
                    .as_ref()
                    .and_then(|m| m.lock().unwrap_or_else(|p| p.into_inner()).snapshot())
            });
            let node = AmplifierNode::resumed(ctx, config.clone(), resume, source)
                .map_err(|e| BuildError(e.to_string()))?;
            Ok(Box::new(node) as Box<dyn Node>)
        })
    }
}

impl AmplifierNode {
    /// Publishes the end of the stream at the current sample and finishes.
    fn end_stream(&self, out: &mut Outbox, why: &str) -> Flow {
        let end = EndOfStream {
            end_sample: self.next_sample,
            source: self.name.clone(),
        };
        out.publish(&EEG_END, self.next_sample, &end);
        tracing::info!(actor = %self.name, samples = self.next_sample, "{why}");
        Flow::Done
    }
}

impl Node for AmplifierNode {
    fn wait_for(&self) -> Vec<String> {
        self.config.wait_for.clone()
    }

    fn start(&mut self, _out: &mut Outbox) -> Result<Flow, NodeError> {
        self.started = Some((Instant::now(), self.next_sample));
        tracing::info!(actor = %self.name, source = %self.source.info().source, "streaming");
        Ok(Flow::Continue)
    }

    fn on_message(&mut self, input: &Received<'_>, _out: &mut Outbox) -> Result<Flow, NodeError> {
        match &input.message.body {
            AnyMessage::TaskState(s) => {
                self.source.observe(s);
                Ok(Flow::Continue)
            }
            _ => Ok(Flow::Wait),
        }
    }

    fn on_resume(
        &mut self,
        resume: &aibmi_proto::Resume,
        _out: &mut Outbox,
    ) -> Result<Flow, NodeError> {
        // a restarted DSP needs the stream's description before its first chunk
        self.next_info = self.next_sample;
        if !self.source.follows_task() {
            // a live or recorded stream never waited for the loop
            return Ok(Flow::Wait);
        }
        self.source.release(resume.ahead_samples);
        tracing::warn!(actor = %self.name, at = self.next_sample, ahead = resume.ahead_samples, host = %resume.host, "running ahead on the last screen after a lost host");
        Ok(Flow::Continue)
    }

    fn on_stop(&mut self, out: &mut Outbox) -> Result<Flow, NodeError> {
        Ok(self.end_stream(out, "stream ended by the operator"))
    }

    fn tick(&mut self, out: &mut Outbox) -> Result<Flow, NodeError> {
        let rate = self.source.info().rate_hz;
        if self.next_sample >= self.next_info {
            out.publish(&EEG_INFO, self.next_sample, self.source.info());
            self.next_info = self.next_sample + rate.round() as u64;
        }
        self.buffer.clear();
        let outcome = self
            .source
            .read(self.chunk_frames, &mut self.buffer)
            .map_err(|e| NodeError::Fatal(e.to_string()))?;
        match outcome {
            ReadOutcome::End => Ok(self.end_stream(out, "end of stream")),
            ReadOutcome::Pending if self.source.is_live() => Ok(Flow::After(LIVE_POLL)),
            // waiting for the task's screen: the next task state ticks again
            ReadOutcome::Pending => Ok(Flow::Wait),
            ReadOutcome::Frames(n) => {
                let chunk = RawChunk {
                    first_sample: self.next_sample,
                    n_channels: self.source.info().channels.len() as u16,
                    samples: std::mem::take(&mut self.buffer),
                };
                out.publish(&EEG_RAW, self.next_sample, &chunk);
                self.buffer = chunk.samples;
                self.next_sample += n as u64;
                if self.source.is_live() || self.config.speed == Speed::Fast {
                    return Ok(Flow::Continue);
                }
                let (t0, s0) = self.started.unwrap_or((Instant::now(), 0));
                let due = t0 + Duration::from_secs_f64((self.next_sample - s0) as f64 / rate);
                Ok(match due.checked_duration_since(Instant::now()) {
                    Some(wait) if !wait.is_zero() => Flow::After(wait),
                    _ => Flow::Continue,
                })
            }
        }
    }

    fn checkpoint(&self) -> Option<Checkpoint> {
        Some(Arc::new(Saved {
            next_sample: self.next_sample,
            source: self.source.snapshot().map(std::sync::Mutex::new),
        }))
    }

    fn position(&self) -> Option<u64> {
        Some(self.next_sample)
    }
}
