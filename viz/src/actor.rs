//! The viz actor shell: the session's messages into a [`VizLogger`].

use std::sync::Arc;
use std::time::Duration;

use aibmi_proto::AnyMessage;
use aibmi_runtime::{
    Checkpoint, EndWatch, Flow, Node, NodeContext, NodeError, NodeFactory, Outbox, Received,
    next_part, part_path,
};

use crate::eeg::EegPicker;
use crate::robot::RobotView;
use crate::robot_feed::RobotFeed;
use crate::screen::ScreenTracker;
use crate::{RerunTarget, VizConfig, VizLogger};

/// How long to wait for the other ends of stream after the first.
const END_GRACE: Duration = Duration::from_secs(3);

/// The viz node.
pub struct VizNode {
    config: VizConfig,
    logger: VizLogger,
    screen: ScreenTracker,
    eeg: Option<EegPicker>,
    last_sample: u64,
    ends: EndWatch,
    part: u32,
    robot: RobotFeed,
    view: RobotView,
    workspace: Vec<[f64; 2]>,
}

impl VizNode {
    /// Factory for the runtime.
    pub fn factory(config: VizConfig) -> NodeFactory {
        Arc::new(move |ctx: &NodeContext, cp: Option<Checkpoint>| {
            // a restarted view never truncates what its previous life saved
            let part = next_part(cp);
            let target = match &config.target {
                RerunTarget::Save { path } => RerunTarget::Save {
                    path: part_path(path, part),
                },
                other => other.clone(),
            };
            let recording = config.recording.clone().unwrap_or(ctx.session.clone());
            let rec = target.open(&recording).map_err(|e| e.to_string())?;
            tracing::info!(actor = %ctx.name, ?target, %recording, "viz: logging to rerun");
            Ok(Box::new(VizNode {
                logger: VizLogger::new(rec, config.arrow_s),
                screen: ScreenTracker::new(config.trail_ticks, 1000.0),
                eeg: None,
                last_sample: 0,
                ends: EndWatch::new(config.end_topics.clone(), END_GRACE),
                part,
                robot: RobotFeed::default(),
                view: RobotView::new(),
                workspace: aibmi_table::Polygon::spec().vertices().to_vec(),
                config: config.clone(),
            }) as Box<dyn Node>)
        })
    }
}

impl Node for VizNode {
    fn on_message(&mut self, input: &Received<'_>, _out: &mut Outbox) -> Result<Flow, NodeError> {
        self.last_sample = self.last_sample.max(input.message.header.sample_index);
        match &input.message.body {
            AnyMessage::StreamInfo(info) => {
                if self.eeg.is_none() {
                    self.screen = ScreenTracker::new(self.config.trail_ticks, info.rate_hz);
                }
                self.eeg = Some(EegPicker::new(
                    info,
                    &self.config.eeg_channels,
                    self.config.eeg_decimate,
                ));
            }
            AnyMessage::RawChunk(chunk) => {
                if let Some(picker) = &self.eeg {
                    let series = picker.pick(chunk);
                    self.logger.eeg(&series);
                }
            }
            AnyMessage::TaskState(state) => {
                if let Some(frame) = self.screen.update(state) {
                    self.logger.frame(&frame);
                }
            }
            AnyMessage::DecoderOutput(o) => self.logger.decoder(o),
            AnyMessage::SimWorld(w) => {
                let scene = self.robot.scene_of_world(w, &self.workspace);
                self.logger.robot(w.end_sample, &mut self.view, &scene);
            }
            AnyMessage::Detections(d) => {
                if let Some(boxes) = self.robot.detections(d) {
                    self.logger.detections(d.end_sample, &boxes);
                }
            }
            AnyMessage::CameraFrame(f) => {
                let rescaled = self.robot.frame(f);
                self.logger.camera(f.end_sample, f.jpeg.clone());
                if let Some(boxes) = rescaled {
                    self.logger.detections(f.end_sample, &boxes);
                }
            }
            AnyMessage::DecoderParams(p) => self.logger.params(self.last_sample, p),
            AnyMessage::EndOfStream(_) if self.ends.seen(input.topic.suffix) => {
                return Ok(Flow::Done);
            }
            _ => {}
        }
        Ok(if self.ends.started() {
            Flow::After(END_GRACE)
        } else {
            Flow::Wait
        })
    }

    fn tick(&mut self, _out: &mut Outbox) -> Result<Flow, NodeError> {
        Ok(if self.ends.expired() {
            Flow::Done
        } else if self.ends.started() {
            Flow::After(END_GRACE)
        } else {
            Flow::Wait
        })
    }

    fn checkpoint(&self) -> Option<Checkpoint> {
        Some(Arc::new(self.part))
    }

    fn finish(&mut self, _out: &mut Outbox) -> Result<(), NodeError> {
        self.logger.flush();
        if self.logger.failures() > 0 {
            tracing::warn!(
                failures = self.logger.failures(),
                "viz: rerun refused some log calls"
            );
        }
        Ok(())
    }
}
