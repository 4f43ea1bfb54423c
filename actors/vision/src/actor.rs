//! The vision actor shell: each arm status is one tick. On a frame tick it takes a frame (rendered
//! from the table's truth on `sim/world`, or from the real camera), detects and tracks; on every tick
//! the tracks follow the hand. It publishes what it tracks on `vision/detections` every tick (so the
//! referee, lock-stepped on it, replays bit for bit) and now and then a JPEG for the viewer.

use std::sync::Arc;
use std::time::Instant;

use opencv::core::{Mat, Size, Vector};
use opencv::imgcodecs;
use opencv::imgproc;
use opencv::prelude::*;

use aibmi_proto::keys::{VISION_DETECTIONS, VISION_FRAME};
use aibmi_proto::{
    AnyMessage, ArmStatus, CameraFrame, DetectionBox, Detections, Pixels, SimWorld, Table,
    TrackedObject,
};
use aibmi_runtime::{
    BuildError, Checkpoint, Flow, Node, NodeContext, NodeError, NodeFactory, Outbox, Received,
};
use aibmi_table::Polygon;

use crate::calib::{CalibrationConfig, Homography};
use crate::config::VisionConfig;
use crate::detect::{Detection, Detector};
use crate::error::VisionError;
use crate::palette::{Class, Colour};
use crate::scene::{ArmPose, Object, Scene};
use crate::source::FrameSource;
use crate::track::{Hand, Tracker};

/// The vision node.
pub struct VisionNode {
    name: String,
    cfg: VisionConfig,
    source: FrameSource,
    calibration: CalibrationConfig,
    homography: Option<Homography>,
    detector: Box<dyn Detector>,
    tracker: Tracker,
    workspace: Polygon,
    truth: Option<Scene>,
    boxes: Vec<DetectionBox>,
    detect_ms: f32,
    frames: u64,
    /// The last detections published: an arm status sent again (the loop resumed after a lost host)
    /// gets them again, and the tracker does not see one tick twice.
    last: Option<Detections>,
    /// Raw samples per closed-loop tick (the session clock's).
    tick_samples: u64,
}

impl VisionNode {
    /// A vision node for `cfg`, ticking every `tick_samples` raw samples (the camera is opened and the
    /// calibration read now).
    pub fn new(
        name: &str,
        cfg: &VisionConfig,
        tick_samples: u64,
    ) -> Result<VisionNode, BuildError> {
        let err = |e: VisionError| format!("{name}: {e}");
        let source = FrameSource::open(&cfg.camera).map_err(err)?;
        let calibration = match (&cfg.calibration, source.planned_model()) {
            (Some(path), _) => CalibrationConfig::load(path).map_err(err)?,
            (None, Some(model)) => CalibrationConfig::for_camera(&model),
            (None, None) => {
                return Err(BuildError(format!(
                    "{name}: a real camera needs a calibration file (calibration = \"C.toml\")"
                )));
            }
        };
        let detector = cfg.detector.build().map_err(err)?;
        Ok(VisionNode {
            name: name.to_owned(),
            cfg: cfg.clone(),
            source,
            calibration,
            homography: None,
            detector,
            tracker: Tracker::new(cfg.track),
            workspace: Polygon::spec(),
            truth: None,
            tick_samples: tick_samples.max(1),
            boxes: Vec::new(),
            detect_ms: 0.0,
            frames: 0,
            last: None,
        })
    }

    /// Factory for the runtime. A restarted vision actor goes on from its last life's calibration,
    /// tracks and table ([`Saved`]): the same identities, and detections from its first tick.
    pub fn factory(cfg: VisionConfig) -> NodeFactory {
        Arc::new(move |ctx: &NodeContext, cp: Option<Checkpoint>| {
            let mut node = VisionNode::new(&ctx.name, &cfg, ctx.clock.tick_samples)?;
            if let Some(saved) = cp.as_ref().and_then(|c| c.downcast_ref::<Saved>()) {
                tracing::warn!(actor = %ctx.name, tracks = saved.tracker.tracks().len(), "vision restarted on its calibration and tracks");
                node.homography = saved.homography;
                node.tracker = saved.tracker.clone();
                node.truth = saved.truth.clone();
                node.last = saved.last.clone();
                node.frames = saved.frames;
            }
            Ok(Box::new(node) as Box<dyn Node>)
        })
    }

    fn frame(&mut self, sample: u64, out: &mut Outbox) -> Result<Vec<Detection>, VisionError> {
        let image = self.source.frame(self.truth.as_ref(), sample)?;
        let h = match self.homography {
            Some(h) => h,
            None => {
                let h = self.calibration.solve(Some(&image))?;
                tracing::info!(actor = %self.name, markers = ?h.marker_pixels, "calibrated");
                *self.homography.insert(h)
            }
        };
        let started = Instant::now();
        let dets = self.detector.detect(&image, &h, &self.workspace)?;
        self.detect_ms = started.elapsed().as_secs_f32() * 1e3;
        self.boxes = boxes(&dets);
        self.frames += 1;
        if self.cfg.preview_every_frames > 0
            && (self.frames - 1).is_multiple_of(self.cfg.preview_every_frames)
        {
            out.publish(&VISION_FRAME, sample, &preview(&image, sample)?);
        }
        Ok(dets)
    }

    fn tick(&mut self, s: &ArmStatus, out: &mut Outbox) {
        let tick = s.end_sample / self.tick_samples;
        let due = tick.is_multiple_of(self.cfg.frame_every_ticks.max(1));
        let dets = if due {
            match self.frame(s.end_sample, out) {
                Ok(d) => Some(d),
                Err(e) => {
                    // tracking goes on from the hand; the referee sees `fresh = false`
                    tracing::warn!(actor = %self.name, sample = s.end_sample, "no detections this frame: {e}");
                    None
                }
            }
        } else {
            None
        };
        let hand = Hand {
            position: [s.position[0], s.position[1]],
            holding: s.holding,
        };
        let fresh = dets.is_some();
        self.tracker.update(hand, dets.as_deref());
        let objects = tracked(&self.tracker);
        let msg = Detections {
            end_sample: s.end_sample,
            fresh,
            detector: self.detector.name().to_owned(),
            objects,
            boxes: if fresh {
                self.boxes.clone()
            } else {
                Vec::new()
            },
            detect_ms: self.detect_ms,
        };
        out.publish(&VISION_DETECTIONS, s.end_sample, &msg);
        self.last = Some(msg);
    }
}

/// The tracker's objects as the wire has them.
pub fn tracked(tracker: &Tracker) -> Vec<TrackedObject> {
    tracker
        .tracks()
        .iter()
        .map(|t| TrackedObject {
            class: class_index(t.class),
            colour: colour_index(t.colour),
            position: t.position.into(),
            seen: t.seen,
            held: t.held,
            origin: t.origin.map(Table),
            on: t.on.map(|i| i as u8),
        })
        .collect()
}

/// The boxes of `dets` as the wire has them.
pub fn boxes(dets: &[Detection]) -> Vec<DetectionBox> {
    dets.iter()
        .map(|d| DetectionBox {
            class: class_index(d.class),
            colour: colour_index(d.colour),
            centre: Pixels::new(d.pixel[0] as f32, d.pixel[1] as f32),
            size: Pixels::new(d.size_px[0] as f32, d.size_px[1] as f32),
        })
        .collect()
}

/// A half-size JPEG of `image` for the viewer.
fn preview(image: &Mat, sample: u64) -> Result<CameraFrame, VisionError> {
    let mut small = Mat::default();
    let size = Size::new(image.cols() / 2, image.rows() / 2);
    imgproc::resize(image, &mut small, size, 0.0, 0.0, imgproc::INTER_AREA)?;
    let mut jpeg = Vector::<u8>::new();
    let params = Vector::from_slice(&[imgcodecs::IMWRITE_JPEG_QUALITY, 80]);
    imgcodecs::imencode(".jpg", &small, &mut jpeg, &params)?;
    Ok(CameraFrame {
        end_sample: sample,
        width: image.cols() as u32,
        height: image.rows() as u32,
        jpeg: jpeg.to_vec(),
    })
}

/// aibmi_proto's class index.
pub fn class_index(c: Class) -> u8 {
    match c {
        Class::Cube => 0,
        Class::Cross => 1,
    }
}

/// aibmi_proto's colour index (the same order as [`Colour::ALL`]).
pub fn colour_index(c: Colour) -> u8 {
    Colour::ALL.iter().position(|x| *x == c).unwrap_or(0) as u8
}

/// The scene a [`SimWorld`] describes.
pub fn scene_of(w: &SimWorld) -> Scene {
    Scene {
        objects: w
            .objects
            .iter()
            .map(|o| Object {
                class: if o.class == 0 {
                    Class::Cube
                } else {
                    Class::Cross
                },
                colour: Colour::ALL[o.colour as usize % Colour::ALL.len()],
                position: *o.position,
                yaw: 0.0,
                lift: o.lift,
            })
            .collect(),
        arm: Some(ArmPose {
            ee: w.ee,
            gripper_closed: w.gripper_closed,
        }),
    }
}

/// What a life of the vision actor leaves the next.
struct Saved {
    homography: Option<Homography>,
    tracker: Tracker,
    truth: Option<Scene>,
    last: Option<Detections>,
    frames: u64,
}

impl Node for VisionNode {
    fn checkpoint(&self) -> Option<Checkpoint> {
        Some(Arc::new(Saved {
            homography: self.homography,
            tracker: self.tracker.clone(),
            truth: self.truth.clone(),
            last: self.last.clone(),
            frames: self.frames,
        }))
    }

    fn on_message(&mut self, input: &Received<'_>, out: &mut Outbox) -> Result<Flow, NodeError> {
        match &input.message.body {
            AnyMessage::SimWorld(w) => {
                if w.end_sample == 0 || self.truth.is_none() {
                    self.tracker.clear();
                }
                self.truth = Some(scene_of(w));
            }
            AnyMessage::ArmStatus(s) => match &self.last {
                Some(last) if last.end_sample == s.end_sample => {
                    tracing::info!(actor = %self.name, sample = s.end_sample, "an arm status sent again gets its first detections");
                    out.publish(&VISION_DETECTIONS, s.end_sample, last);
                }
                Some(last) if last.end_sample > s.end_sample => {
                    return Err(NodeError::Rejected(format!(
                        "an arm status for sample {} after the one for {}",
                        s.end_sample, last.end_sample
                    )));
                }
                _ => self.tick(s, out),
            },
            AnyMessage::EndOfStream(_) => return Ok(Flow::Done),
            other => return Err(NodeError::Rejected(format!("unexpected message {other:?}"))),
        }
        Ok(Flow::Wait)
    }
}
