//! Where frames come from: the simulated camera rendering the table's truth, or a real camera through
//! OpenCV's VideoCapture (a device index, a file or a stream URL).

use opencv::core::Mat;
use opencv::prelude::*;
use opencv::videoio::{self, VideoCapture};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::camera::CameraModel;
use crate::error::VisionError;
use crate::render::{RenderConfig, SimCamera};
use crate::scene::Scene;

/// Which camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum CameraConfig {
    /// The rendered overhead view of the simulated table.
    Sim {
        /// Lighting and noise.
        #[serde(default)]
        render: RenderConfig,
        /// The rig as mounted: the planned one unless given.
        #[serde(default = "CameraModel::nominal")]
        model: CameraModel,
        /// Seed of the lighting and noise (frame k draws from seed and its sample index).
        #[serde(default)]
        seed: u64,
    },
    /// A real camera: OpenCV's VideoCapture on a device index (`"0"`), a file or a stream URL.
    Capture {
        /// What to open.
        device: String,
    },
}

/// Whether this host has what `device` names: `/dev/videoN` for a device index, the file for a path;
/// a stream URL (`rtsp://...`) is taken as it is, its server being another host's.
pub fn check_device(device: &str) -> Result<(), String> {
    if device.contains("://") {
        return Ok(());
    }
    let path = match device.parse::<u32>() {
        Ok(index) => std::path::PathBuf::from(format!("/dev/video{index}")),
        Err(_) => std::path::PathBuf::from(device),
    };
    if path.exists() {
        Ok(())
    } else {
        Err(format!(
            "camera {device:?}: {} is not on this host",
            path.display()
        ))
    }
}

impl Default for CameraConfig {
    fn default() -> Self {
        CameraConfig::Sim {
            render: RenderConfig::default(),
            model: CameraModel::nominal(),
            seed: 0,
        }
    }
}

/// An open camera.
pub enum FrameSource {
    /// The simulated camera.
    Sim {
        /// The renderer.
        camera: SimCamera,
        /// The noise seed.
        seed: u64,
    },
    /// A real one.
    Capture(VideoCapture),
}

impl FrameSource {
    /// Opens the camera `cfg` names.
    pub fn open(cfg: &CameraConfig) -> Result<FrameSource, VisionError> {
        match cfg {
            CameraConfig::Sim {
                render,
                model,
                seed,
            } => Ok(FrameSource::Sim {
                camera: SimCamera::new(*model, *render),
                seed: *seed,
            }),
            CameraConfig::Capture { device } => {
                let cap = match device.parse::<i32>() {
                    Ok(index) => VideoCapture::new(index, videoio::CAP_ANY)?,
                    Err(_) => VideoCapture::from_file(device, videoio::CAP_ANY)?,
                };
                if !cap.is_opened()? {
                    return Err(VisionError::Camera(format!(
                        "cannot open camera {device:?}"
                    )));
                }
                Ok(FrameSource::Capture(cap))
            }
        }
    }

    /// A frame at `sample`: rendered from `truth` (the simulation's table, needed by the simulated
    /// camera) or grabbed from the real camera.
    pub fn frame(&mut self, truth: Option<&Scene>, sample: u64) -> Result<Mat, VisionError> {
        match self {
            FrameSource::Sim { camera, seed } => {
                let scene = truth.ok_or_else(|| {
                    VisionError::Camera("the simulated camera has no table to render yet".into())
                })?;
                let mut rng =
                    ChaCha8Rng::seed_from_u64(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ sample);
                camera.frame(scene, &mut rng)
            }
            FrameSource::Capture(cap) => {
                let mut frame = Mat::default();
                if !cap.read(&mut frame)? || frame.empty() {
                    return Err(VisionError::Camera("the camera gave no frame".into()));
                }
                Ok(frame)
            }
        }
    }

    /// The planned rig of a simulated camera (its calibration's first guesses).
    pub fn planned_model(&self) -> Option<CameraModel> {
        match self {
            FrameSource::Sim { .. } => Some(CameraModel::nominal()),
            FrameSource::Capture(_) => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::check_device;

    #[test]
    fn a_camera_the_host_does_not_have_is_named() {
        let e = check_device("97").unwrap_err();
        assert!(e.contains("/dev/video97 is not on this host"), "{e}");
        let e = check_device("/no/such/clip.mp4").unwrap_err();
        assert!(e.contains("/no/such/clip.mp4 is not on this host"), "{e}");
        let file = tempfile::NamedTempFile::new().unwrap();
        assert_eq!(check_device(file.path().to_str().unwrap()), Ok(()));
        assert_eq!(check_device("rtsp://10.0.0.9/cam"), Ok(()));
    }
}
