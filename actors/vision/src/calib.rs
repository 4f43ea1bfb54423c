//! Calibration (SPEC 9): four marked table points give the pixel -> table homography. The calibration
//! file names each marker's table position and roughly where it appears in the image (clicked once
//! when the camera is mounted, or, in simulation, where the planned rig would see it); the markers'
//! centres are then found in the image itself, so a camera that moved a little is still calibrated.
//!
//! ```toml
//! search_px = 60          # how far from `pixel` a marker may be found
//! [[markers]]
//! table = [0.27, -0.38]   # m, robot base frame
//! pixel = [1116.6, 698.6] # px, a first guess
//! ```

use std::path::Path;

use opencv::core::{self, Mat, Point2f, Rect, Vector};
use opencv::imgproc;
use opencv::prelude::*;
use serde::{Deserialize, Serialize};

use crate::camera::CameraModel;
use crate::error::VisionError;
use crate::render::MARKERS;

/// One marked table point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Marker {
    /// Where it is on the table (m, base frame).
    pub table: [f64; 2],
    /// Where it appears in the image (px): a first guess to search around.
    pub pixel: [f64; 2],
}

/// A calibration file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationConfig {
    /// Search radius around each marker's guessed pixel (px); 0 takes the guesses as exact.
    #[serde(default = "default_search")]
    pub search_px: f64,
    /// The four (or more) marked points.
    pub markers: Vec<Marker>,
}

fn default_search() -> f64 {
    60.0
}

impl CalibrationConfig {
    /// The calibration of a camera mounted as `model` plans: the markers of [`MARKERS`] where that rig
    /// sees them.
    pub fn for_camera(model: &CameraModel) -> CalibrationConfig {
        let markers = MARKERS
            .iter()
            .map(|&table| Marker {
                table,
                pixel: model.project_table(table).unwrap_or([0.0, 0.0]),
            })
            .collect();
        CalibrationConfig {
            search_px: default_search(),
            markers,
        }
    }

    /// Reads a calibration file (TOML).
    pub fn load(path: &Path) -> Result<CalibrationConfig, VisionError> {
        let err = |message: String| VisionError::File {
            path: path.to_owned(),
            message,
        };
        let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
        toml::from_str(&text).map_err(|e| err(e.to_string()))
    }

    /// Writes it (TOML).
    pub fn save(&self, path: &Path) -> Result<(), VisionError> {
        let text = toml::to_string(self).map_err(|e| VisionError::Calibration(e.to_string()))?;
        std::fs::write(path, text).map_err(|e| VisionError::File {
            path: path.to_owned(),
            message: e.to_string(),
        })
    }

    /// The homography from the markers: found in `image` near their guesses when `search_px` > 0 and an
    /// image is given, else at the guesses.
    pub fn solve(&self, image: Option<&Mat>) -> Result<Homography, VisionError> {
        if self.markers.len() < 4 {
            return Err(VisionError::Calibration(format!(
                "{} marked points; a homography needs 4",
                self.markers.len()
            )));
        }
        let mut pixels = Vec::with_capacity(self.markers.len());
        for m in &self.markers {
            let p = match image {
                Some(img) if self.search_px > 0.0 => find_marker(img, m.pixel, self.search_px)?,
                _ => m.pixel,
            };
            pixels.push(p);
        }
        let tables: Vec<[f64; 2]> = self.markers.iter().map(|m| m.table).collect();
        Homography::fit(&pixels, &tables)
    }
}

/// A plane-to-plane map, pixel -> table (m), and its inverse.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Homography {
    /// Pixel -> table, row-major.
    pub to_table: [[f64; 3]; 3],
    /// Table -> pixel, row-major.
    pub to_pixel: [[f64; 3]; 3],
    /// Where the markers were found (px).
    pub marker_pixels: [[f64; 2]; 4],
}

impl Homography {
    /// The least-squares homography taking `pixels` to `tables`.
    pub fn fit(pixels: &[[f64; 2]], tables: &[[f64; 2]]) -> Result<Homography, VisionError> {
        let pts = |v: &[[f64; 2]]| -> Vector<Point2f> {
            v.iter()
                .map(|p| Point2f::new(p[0] as f32, p[1] as f32))
                .collect()
        };
        let h =
            |src: &Vector<Point2f>, dst: &Vector<Point2f>| -> Result<[[f64; 3]; 3], VisionError> {
                let m = opencv::calib3d::find_homography(src, dst, &mut Mat::default(), 0, 3.0)?;
                if m.rows() != 3 || m.cols() != 3 {
                    return Err(VisionError::Calibration(
                        "the marked points are degenerate (three on a line?)".into(),
                    ));
                }
                let mut out = [[0.0; 3]; 3];
                for (i, row) in out.iter_mut().enumerate() {
                    for (j, v) in row.iter_mut().enumerate() {
                        *v = *m.at_2d::<f64>(i as i32, j as i32)?;
                    }
                }
                Ok(out)
            };
        let (p, t) = (pts(pixels), pts(tables));
        let mut marker_pixels = [[0.0; 2]; 4];
        marker_pixels.copy_from_slice(&pixels[..4]);
        Ok(Homography {
            to_table: h(&p, &t)?,
            to_pixel: h(&t, &p)?,
            marker_pixels,
        })
    }

    /// A pixel's table position (m).
    pub fn table(&self, px: [f64; 2]) -> [f64; 2] {
        apply(&self.to_table, px)
    }

    /// A table position's pixel.
    pub fn pixel(&self, table: [f64; 2]) -> [f64; 2] {
        apply(&self.to_pixel, table)
    }

    /// Pixels per metre on the table around `table` (the mean of the two axes).
    pub fn px_per_m(&self, table: [f64; 2]) -> f64 {
        let d = 0.01;
        let c = self.pixel(table);
        let ax = self.pixel([table[0] + d, table[1]]);
        let ay = self.pixel([table[0], table[1] + d]);
        let len = |a: [f64; 2]| (a[0] - c[0]).hypot(a[1] - c[1]);
        (len(ax) + len(ay)) / (2.0 * d)
    }
}

fn apply(h: &[[f64; 3]; 3], p: [f64; 2]) -> [f64; 2] {
    let w = h[2][0] * p[0] + h[2][1] * p[1] + h[2][2];
    [
        (h[0][0] * p[0] + h[0][1] * p[1] + h[0][2]) / w,
        (h[1][0] * p[0] + h[1][1] * p[1] + h[1][2]) / w,
    ]
}

/// The centre of the dark disc nearest `guess` within `radius` px (Otsu's threshold on that patch).
fn find_marker(image: &Mat, guess: [f64; 2], radius: f64) -> Result<[f64; 2], VisionError> {
    let r = radius.round() as i32;
    let (gx, gy) = (guess[0].round() as i32, guess[1].round() as i32);
    let x0 = (gx - r).max(0);
    let y0 = (gy - r).max(0);
    let x1 = (gx + r).min(image.cols());
    let y1 = (gy + r).min(image.rows());
    if x1 - x0 < 8 || y1 - y0 < 8 {
        return Err(VisionError::Calibration(format!(
            "marker guess ({:.0}, {:.0}) is outside the {}x{} image",
            guess[0],
            guess[1],
            image.cols(),
            image.rows()
        )));
    }
    let patch = image.roi(Rect::new(x0, y0, x1 - x0, y1 - y0))?;
    let mut gray = Mat::default();
    if patch.channels() == 3 {
        imgproc::cvt_color(&patch, &mut gray, imgproc::COLOR_BGR2GRAY, 0)?;
    } else {
        patch.copy_to(&mut gray)?;
    }
    let mut dark = Mat::default();
    imgproc::threshold(
        &gray,
        &mut dark,
        0.0,
        255.0,
        imgproc::THRESH_BINARY_INV | imgproc::THRESH_OTSU,
    )?;
    let mut contours = Vector::<Vector<core::Point>>::new();
    imgproc::find_contours(
        &dark,
        &mut contours,
        imgproc::RETR_EXTERNAL,
        imgproc::CHAIN_APPROX_SIMPLE,
        core::Point::new(0, 0),
    )?;
    let mut best: Option<([f64; 2], f64)> = None;
    for c in contours.iter() {
        let m = imgproc::moments(&c, false)?;
        if m.m00 < 20.0 {
            continue;
        }
        let centre = [m.m10 / m.m00 + x0 as f64, m.m01 / m.m00 + y0 as f64];
        let d = (centre[0] - guess[0]).hypot(centre[1] - guess[1]);
        // a disc: as compact as a circle (area over the enclosing circle's)
        let (_, enclosing) = enclosing_circle(&c)?;
        let round = m.m00 / (std::f64::consts::PI * enclosing * enclosing);
        if round > 0.6 && d <= radius && best.is_none_or(|(_, bd)| d < bd) {
            best = Some((centre, d));
        }
    }
    best.map(|(c, _)| c).ok_or_else(|| {
        VisionError::Calibration(format!(
            "no marker disc within {radius:.0} px of ({:.0}, {:.0})",
            guess[0], guess[1]
        ))
    })
}

fn enclosing_circle(c: &Vector<core::Point>) -> Result<(Point2f, f64), VisionError> {
    let mut centre = Point2f::default();
    let mut radius = 0f32;
    imgproc::min_enclosing_circle(c, &mut centre, &mut radius)?;
    Ok((centre, radius as f64))
}
