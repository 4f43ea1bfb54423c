//! Detection: from one camera frame to the cubes and crosses in table coordinates. [`Detector`] is the
//! pluggable interface (the OpenCV colour-and-shape detector here, or an ONNX model a lab brings,
//! [`crate::onnx::OnnxDetector`]); every detector gets the frame and the calibration and returns table positions.

use opencv::core::{self, Mat, Point, Scalar, Size, Vector};
use opencv::imgproc;
use opencv::prelude::*;
use serde::{Deserialize, Serialize};

use crate::calib::Homography;
use crate::error::VisionError;
use crate::palette::{CROSS_COLOURS, CUBE_COLOURS, Class, Colour};
use aibmi_table::Polygon;

/// One detected object.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    /// Cube or cross.
    pub class: Class,
    /// Its colour.
    pub colour: Colour,
    /// Centre on the table (m, base frame).
    pub table: [f64; 2],
    /// Centre in the image (px).
    pub pixel: [f64; 2],
    /// Width and height of its bounding box in the image (px).
    pub size_px: [f64; 2],
    /// Its visible area on the table (cm^2).
    pub area_cm2: f64,
    /// How sure the detector is (0-1).
    pub score: f64,
}

/// A detector of cubes and crosses.
pub trait Detector: Send {
    /// A short name for logs and reports.
    fn name(&self) -> &str;
    /// The objects in `image` (BGR, 8 bits), positioned with `calib`, inside `workspace`.
    fn detect(
        &mut self,
        image: &Mat,
        calib: &Homography,
        workspace: &Polygon,
    ) -> Result<Vec<Detection>, VisionError>;
}

/// Settings of the colour-and-shape detector.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ColourShapeConfig {
    /// The frame is shrunk by this factor first (area averaging: less noise, less work).
    pub scale: f64,
    /// Least saturation of an object's pixel (0-255): the table, the arm and the markers are grey.
    pub min_saturation: u8,
    /// Least brightness of an object's pixel (0-255).
    pub min_value: u8,
    /// Smallest visible area of an object (cm^2): a cube's top is 8.4, a cross 13.2.
    pub min_area_cm2: f64,
    /// Largest (cm^2).
    pub max_area_cm2: f64,
    /// Solidity (area over convex hull) that separates a cube (above) from a cross (below, ~0.62).
    pub solidity_split: f64,
    /// How far outside the workspace polygon an object's pixels may lie (m).
    pub mask_margin_m: f64,
}

impl Default for ColourShapeConfig {
    fn default() -> Self {
        ColourShapeConfig {
            scale: 0.5,
            min_saturation: 110,
            min_value: 35,
            min_area_cm2: 2.5,
            max_area_cm2: 40.0,
            solidity_split: 0.8,
            mask_margin_m: 0.04,
        }
    }
}

/// The OpenCV detector, on the shrunk frame: pixels saturated and bright enough inside the workspace
/// mask are "coloured"; a lookup table turns each one's hue into a colour; each blob of one colour is
/// one object (a cube on a cross of another colour stays two), whose class is its colour's (or, for a
/// colour cubes and crosses share, the blob's solidity).
pub struct ColourShapeDetector {
    cfg: ColourShapeConfig,
    mask: Option<(MaskKey, Mat)>,
    hue_lut: Mat,
    small: Mat,
    hsv: Mat,
    coloured: Mat,
    masked: Mat,
    hue: Mat,
    labels: Mat,
    band: Mat,
}

/// What the cached workspace mask was made from.
#[derive(Debug, Clone, Copy, PartialEq)]
struct MaskKey {
    to_pixel: [[f64; 3]; 3],
    size: (i32, i32),
}

impl ColourShapeDetector {
    /// A detector with these settings.
    pub fn new(cfg: ColourShapeConfig) -> ColourShapeDetector {
        let mut table = [0u8; 256];
        for (id, colour) in Colour::ALL.iter().enumerate() {
            for &(lo, hi) in colour.hue_bands() {
                for t in &mut table[lo as usize..=hi as usize] {
                    *t = id as u8 + 1;
                }
            }
        }
        let hue_lut = Mat::from_slice(&table)
            .and_then(|m| m.try_clone())
            .expect("a 256-entry table");
        ColourShapeDetector {
            cfg,
            mask: None,
            hue_lut,
            small: Mat::default(),
            hsv: Mat::default(),
            coloured: Mat::default(),
            masked: Mat::default(),
            hue: Mat::default(),
            labels: Mat::default(),
            band: Mat::default(),
        }
    }

    /// The workspace mask at the working scale, made once per calibration.
    fn ensure_mask(
        &mut self,
        calib: &Homography,
        workspace: &Polygon,
        size: (i32, i32),
    ) -> Result<(), VisionError> {
        let key = MaskKey {
            to_pixel: calib.to_pixel,
            size,
        };
        if self.mask.as_ref().is_some_and(|(k, _)| *k == key) {
            return Ok(());
        }
        let s = self.cfg.scale;
        let pts: Vector<Point> = grown(workspace.vertices(), self.cfg.mask_margin_m)
            .iter()
            .map(|&v| {
                let p = calib.pixel(v);
                Point::new((p[0] * s).round() as i32, (p[1] * s).round() as i32)
            })
            .collect();
        let mut grown =
            Mat::new_rows_cols_with_default(size.1, size.0, core::CV_8UC1, Scalar::all(0.0))?;
        imgproc::fill_convex_poly(&mut grown, &pts, Scalar::all(255.0), imgproc::LINE_8, 0)?;
        self.mask = Some((key, grown));
        Ok(())
    }
}

/// A convex polygon (counter-clockwise) moved outward by `margin` (m): each edge shifted along its
/// outer normal, the new corners where neighbouring shifted edges meet.
fn grown(v: &[[f64; 2]], margin: f64) -> Vec<[f64; 2]> {
    let n = v.len();
    let normal = |i: usize| {
        let (a, b) = (v[i], v[(i + 1) % n]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let l = dx.hypot(dy);
        [dy / l, -dx / l]
    };
    (0..n)
        .map(|i| {
            let (n0, n1) = (normal((i + n - 1) % n), normal(i));
            // the corner moves along the bisector, far enough that both edges move by `margin`
            let b = [n0[0] + n1[0], n0[1] + n1[1]];
            let k = margin / (1.0 + n0[0] * n1[0] + n0[1] * n1[1]);
            [v[i][0] + k * b[0], v[i][1] + k * b[1]]
        })
        .collect()
}

impl Detector for ColourShapeDetector {
    fn name(&self) -> &str {
        "colour-shape"
    }

    fn detect(
        &mut self,
        image: &Mat,
        calib: &Homography,
        workspace: &Polygon,
    ) -> Result<Vec<Detection>, VisionError> {
        if image.typ() != core::CV_8UC3 {
            return Err(VisionError::Image(format!(
                "expected an 8-bit BGR image, got OpenCV type {}",
                image.typ()
            )));
        }
        let s = self.cfg.scale;
        let size = Size::new(
            (image.cols() as f64 * s).round() as i32,
            (image.rows() as f64 * s).round() as i32,
        );
        imgproc::resize(image, &mut self.small, size, 0.0, 0.0, imgproc::INTER_AREA)?;
        imgproc::cvt_color(&self.small, &mut self.hsv, imgproc::COLOR_BGR2HSV, 0)?;
        self.ensure_mask(calib, workspace, (size.width, size.height))?;
        let mask = &self.mask.as_ref().expect("made above").1;
        let (sat, val) = (self.cfg.min_saturation as f64, self.cfg.min_value as f64);
        core::in_range(
            &self.hsv,
            &Scalar::new(0.0, sat, val, 0.0),
            &Scalar::new(180.0, 255.0, 255.0, 0.0),
            &mut self.coloured,
        )?;
        core::bitwise_and(&self.coloured, mask, &mut self.masked, &core::no_array())?;
        core::extract_channel(&self.hsv, &mut self.hue, 0)?;
        core::lut(&self.hue, &self.hue_lut, &mut self.labels)?;
        // colour ids where a pixel is coloured inside the mask, 0 elsewhere
        let labels = std::mem::take(&mut self.labels);
        core::bitwise_and(&labels, &self.masked, &mut self.labels, &core::no_array())?;
        let mut out = Vec::new();
        // one colour at a time: a cube lying on a cross of another colour stays two objects
        for (id, colour) in Colour::ALL.iter().enumerate() {
            core::compare(
                &self.labels,
                &Scalar::all((id + 1) as f64),
                &mut self.band,
                core::CMP_EQ,
            )?;
            let mut contours = Vector::<Vector<Point>>::new();
            imgproc::find_contours(
                &self.band,
                &mut contours,
                imgproc::RETR_EXTERNAL,
                imgproc::CHAIN_APPROX_SIMPLE,
                Point::new(0, 0),
            )?;
            for c in contours.iter() {
                if let Some(d) = self.judge(&c, *colour, calib)? {
                    out.push(d);
                }
            }
        }
        Ok(out)
    }
}

impl ColourShapeDetector {
    /// One contour: big enough, which shape, where.
    fn judge(
        &self,
        c: &Vector<Point>,
        colour: Colour,
        calib: &Homography,
    ) -> Result<Option<Detection>, VisionError> {
        let m = imgproc::moments(c, false)?;
        if m.m00 <= 0.0 {
            return Ok(None);
        }
        let s = self.cfg.scale;
        // the centre at full resolution (pixel centres: a shrunk pixel k covers k/s .. (k+1)/s)
        let pixel = [
            (m.m10 / m.m00 + 0.5) / s - 0.5,
            (m.m01 / m.m00 + 0.5) / s - 0.5,
        ];
        let table = calib.table(pixel);
        let ppm = calib.px_per_m(table) * s;
        let area_cm2 = m.m00 / (ppm * ppm) * 1e4;
        if area_cm2 < self.cfg.min_area_cm2 || area_cm2 > self.cfg.max_area_cm2 {
            return Ok(None);
        }
        let mut hull = Vector::<Point>::new();
        imgproc::convex_hull(c, &mut hull, false, true)?;
        let hull_area = imgproc::contour_area(&hull, false)?.max(1e-9);
        let solidity = (imgproc::contour_area(c, false)? / hull_area).min(1.0);
        let rect = imgproc::bounding_rect(c)?;
        // a colour only cubes (or only crosses) have settles the class; a shared one (yellow, blue)
        // is told by shape
        let (cube_colour, cross_colour) = (
            CUBE_COLOURS.contains(&colour),
            CROSS_COLOURS.contains(&colour),
        );
        let class = match (cube_colour, cross_colour) {
            (true, false) => Class::Cube,
            (false, true) => Class::Cross,
            _ if solidity >= self.cfg.solidity_split => Class::Cube,
            _ => Class::Cross,
        };
        let split = self.cfg.solidity_split;
        let score = match class {
            Class::Cube => ((solidity - split) / (1.0 - split)).clamp(0.0, 1.0),
            Class::Cross => ((split - solidity) / (split - 0.6)).clamp(0.0, 1.0),
        };
        Ok(Some(Detection {
            class,
            colour,
            table,
            pixel,
            size_px: [rect.width as f64 / s, rect.height as f64 / s],
            area_cm2,
            score: 0.5 + 0.5 * score,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grown_polygon_keeps_its_edges_at_the_margin() {
        let ws = Polygon::spec();
        let g = grown(ws.vertices(), 0.04);
        let out = Polygon::new(g.clone()).unwrap();
        for &v in ws.vertices() {
            // every old corner is inside, 4 cm from the new edges it faces
            assert!(out.contains(v, 0.0));
        }
        // the straight edge x = 0.3 moved to x = 0.26, the edge x = 0.75 to 0.79
        assert!(g.iter().any(|p| (p[0] - 0.26).abs() < 1e-12));
        assert!(g.iter().any(|p| (p[0] - 0.79).abs() < 1e-12));
    }
}
