//! The vision actor's settings (the manifest's `[actors.vision.config]`).

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::detect::{ColourShapeConfig, ColourShapeDetector, Detector};
use crate::error::VisionError;
use crate::onnx::{OnnxDetector, OnnxDetectorConfig};
use crate::source::CameraConfig;
use crate::track::TrackConfig;

/// The vision actor's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VisionConfig {
    /// The camera.
    pub camera: CameraConfig,
    /// The calibration file (four marked table points); none: the simulated rig's planned one.
    pub calibration: Option<PathBuf>,
    /// The detector: the OpenCV colour-and-shape one, or a lab's ONNX model.
    pub detector: DetectorConfig,
    /// Tracking.
    pub track: TrackConfig,
    /// A frame is detected every this many closed-loop ticks (3: 6.7 Hz; the study's detector ran at
    /// 2.5-3 Hz). Tracking follows the hand every tick.
    pub frame_every_ticks: u64,
    /// Every this many detected frames, one goes to the viewer (JPEG, at half size).
    pub preview_every_frames: u64,
    /// Samples per closed-loop tick, when restated: vision ticks on the session clock, and a value that
    /// differs from it is refused.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tick_samples: Option<u64>,
}

impl Default for VisionConfig {
    fn default() -> Self {
        VisionConfig {
            camera: CameraConfig::default(),
            calibration: None,
            detector: DetectorConfig::default(),
            track: TrackConfig::default(),
            frame_every_ticks: 3,
            preview_every_frames: 10,
            tick_samples: None,
        }
    }
}

/// Which detector, and its settings (`detector = { kind = "colour_shape" }` or `{ kind = "onnx", path
/// = "M.onnx", input_size = [640, 400], labels = [...] }`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum DetectorConfig {
    /// The OpenCV colour-and-shape detector.
    ColourShape(ColourShapeConfig),
    /// An ONNX model served by tract ([`crate::onnx`]).
    Onnx(OnnxDetectorConfig),
}

impl Default for DetectorConfig {
    fn default() -> Self {
        DetectorConfig::ColourShape(ColourShapeConfig::default())
    }
}

impl DetectorConfig {
    /// The detector these settings describe (an ONNX model is loaded and checked here).
    pub fn build(&self) -> Result<Box<dyn Detector>, VisionError> {
        Ok(match self {
            DetectorConfig::ColourShape(c) => Box::new(ColourShapeDetector::new(*c)),
            DetectorConfig::Onnx(c) => Box::new(OnnxDetector::load(c)?),
        })
    }
}
