//! Vision (SPEC 9): the overhead camera and what it sees. Plain modules with no Zenoh or ractor, and
//! [`actor`], the shell:
//!
//! - [`palette`]: the objects' colours and shapes.
//! - [`scene`]: the table's truth in simulation (objects, arm).
//! - [`camera`]: the pinhole geometry of the overhead rig.
//! - [`render`]: the simulated camera (OpenCV drawing, perspective, lighting, noise, occlusion).
//! - [`calib`]: the pixel -> table homography from four marked table points.
//! - [`detect`]: the [`Detector`] interface and the OpenCV colour-and-shape detector.
//! - [`onnx`]: a lab's ONNX detector behind the same interface, served by tract.
//! - [`track`]: identities over frames: held, placed, which cross is occupied.
//! - [`source`]: frames from the simulated camera or a real one (VideoCapture).
//! - [`bench`]: the detector scored on random rendered scenes.
//! - [`actor`]: frames in, tracked objects out on `vision/detections`, JPEG previews on `vision/frame`.
#![deny(missing_docs)]

pub mod actor;
pub mod bench;
pub mod calib;
pub mod camera;
pub mod config;
pub mod detect;
pub mod error;
pub mod kind;
pub mod onnx;
pub mod palette;
pub mod render;
pub mod scene;
pub mod source;
pub mod track;

pub use actor::VisionNode;
pub use calib::{CalibrationConfig, Homography};
pub use camera::CameraModel;
pub use config::{DetectorConfig, VisionConfig};
pub use detect::{ColourShapeConfig, ColourShapeDetector, Detection, Detector};
pub use error::VisionError;
pub use kind::VisionKind;
pub use onnx::{OnnxDetector, OnnxDetectorConfig};
pub use palette::{Class, Colour};
pub use render::{RenderConfig, Rendered, SimCamera};
pub use scene::{ArmPose, Object, Scene};
pub use track::{Hand, Track, TrackConfig, Tracker};
