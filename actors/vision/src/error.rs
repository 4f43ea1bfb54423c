//! What goes wrong in vision.

/// A vision error.
#[derive(Debug, thiserror::Error)]
pub enum VisionError {
    /// OpenCV failed.
    #[error("OpenCV: {0}")]
    OpenCv(#[from] opencv::Error),
    /// A calibration that cannot be used.
    #[error("calibration: {0}")]
    Calibration(String),
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    File {
        /// The file.
        path: std::path::PathBuf,
        /// What failed.
        message: String,
    },
    /// An image of the wrong shape or type.
    #[error("image: {0}")]
    Image(String),
    /// A camera that gave no frame.
    #[error("camera: {0}")]
    Camera(String),
}
