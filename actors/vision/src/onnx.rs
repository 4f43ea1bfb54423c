//! A detector a lab brings as an ONNX model (an open-vocabulary detector exported with its text
//! prompts, a YOLO fine-tuned on the blocks), served by tract behind the same [`Detector`] interface.
//!
//! The contract: one input `images` [1, 3, H, W] float32 (the frame resized to W x H, channels in
//! `channel_order`, each value `pixel * scale`); outputs `boxes` [N, 4] (x0, y0, x1, y1 in the input's
//! pixels), `scores` [N] and `labels` [N] (an index into the configured `labels`, as float or int). N
//! may vary from frame to frame. Outputs are found by name. Each label names a class and a colour;
//! of the boxes above `min_score`, the best one of each (class, colour) is kept (the table holds one
//! of each), its centre goes through the calibration to the table, and one outside the workspace
//! (with `mask_margin_m`) is dropped.

use std::path::{Path, PathBuf};

use opencv::core::{self, Mat, Size};
use opencv::imgproc;
use opencv::prelude::*;
use serde::{Deserialize, Serialize};
use tract_onnx::prelude::*;

use crate::calib::Homography;
use crate::detect::{Detection, Detector};
use crate::error::VisionError;
use crate::palette::{Class, Colour};
use aibmi_table::Polygon;

/// Input name of the contract.
pub const INPUT: &str = "images";
/// Output names of the contract, in the order they are read.
pub const OUTPUTS: [&str; 3] = ["boxes", "scores", "labels"];

/// Which channel comes first in the model's input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ChannelOrder {
    /// Red, green, blue (most exported models).
    #[default]
    Rgb,
    /// Blue, green, red (OpenCV's own order).
    Bgr,
}

/// What one of the model's labels is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Label {
    /// Cube or cross.
    pub class: Class,
    /// Its colour.
    pub colour: Colour,
}

/// Settings of an ONNX detector (the vision actor's `detector = { kind = "onnx", ... }`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OnnxDetectorConfig {
    /// The model file.
    pub path: PathBuf,
    /// The model's input size, width and height (px): the frame is resized to it.
    pub input_size: [usize; 2],
    /// Channel order of the input.
    #[serde(default)]
    pub channel_order: ChannelOrder,
    /// Input value per pixel value (1/255: inputs in 0..1).
    #[serde(default = "default_scale")]
    pub scale: f32,
    /// Boxes scoring less are dropped.
    #[serde(default = "default_min_score")]
    pub min_score: f32,
    /// The model's labels in its output order.
    pub labels: Vec<Label>,
    /// How far outside the workspace polygon a box's centre may lie (m).
    #[serde(default = "default_margin")]
    pub mask_margin_m: f64,
}

fn default_scale() -> f32 {
    1.0 / 255.0
}
fn default_min_score() -> f32 {
    0.5
}
fn default_margin() -> f64 {
    0.04
}

/// An ONNX detector, loaded and optimised for its input size.
pub struct OnnxDetector {
    cfg: OnnxDetectorConfig,
    name: String,
    model: TypedSimpleState,
    resized: Mat,
}

impl std::fmt::Debug for OnnxDetector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OnnxDetector")
            .field("name", &self.name)
            .field("input_size", &self.cfg.input_size)
            .finish()
    }
}

fn model_err(path: &Path) -> impl Fn(TractError) -> VisionError + '_ {
    move |e| VisionError::File {
        path: path.to_owned(),
        message: format!("ONNX detector: {e}"),
    }
}

impl OnnxDetector {
    /// Loads the model of `cfg`; checks it against the contract.
    pub fn load(cfg: &OnnxDetectorConfig) -> Result<OnnxDetector, VisionError> {
        aibmi_proto::files::without_panic(|| Self::load_unguarded(cfg)).unwrap_or_else(|panic| {
            Err(VisionError::File {
                path: cfg.path.clone(),
                message: format!("ONNX detector: a malformed model (tract failed on it: {panic})"),
            })
        })
    }

    fn load_unguarded(cfg: &OnnxDetectorConfig) -> Result<OnnxDetector, VisionError> {
        let path = cfg.path.as_path();
        let err = model_err(path);
        let contract = |message: String| VisionError::File {
            path: path.to_owned(),
            message: format!("ONNX detector: {message}"),
        };
        let [w, h] = cfg.input_size;
        if w == 0 || h == 0 {
            return Err(contract("input_size must be positive".into()));
        }
        if cfg.labels.is_empty() {
            return Err(contract(
                "no labels: say what each of the model's labels is".into(),
            ));
        }
        let mut model = tract_onnx::onnx().model_for_path(path).map_err(&err)?;
        let inputs: Vec<String> = model
            .inputs
            .iter()
            .map(|o| model.node(o.node).name.clone())
            .collect();
        if inputs != [INPUT] {
            return Err(contract(format!(
                "inputs {inputs:?}, the contract has exactly [{INPUT:?}]"
            )));
        }
        let names: Vec<String> = model
            .outputs
            .iter()
            .map(|o| {
                model
                    .outlet_label(*o)
                    .map_or_else(|| model.node(o.node).name.clone(), str::to_owned)
            })
            .collect();
        let outlets = OUTPUTS
            .iter()
            .map(|want| {
                names
                    .iter()
                    .position(|n| n == want)
                    .map(|i| model.outputs[i])
                    .ok_or_else(|| {
                        contract(format!(
                            "no output `{want}` (the model has {names:?}; the contract is {OUTPUTS:?})"
                        ))
                    })
            })
            .collect::<Result<Vec<_>, _>>()?;
        model.select_output_outlets(&outlets).map_err(&err)?;
        let model = model
            .with_input_fact(0, f32::fact([1, 3, h, w]).into())
            .map_err(&err)?
            .into_optimized()
            .map_err(&err)?
            .into_runnable()
            .map_err(&err)?
            .spawn()
            .map_err(&err)?;
        let name = format!(
            "onnx:{}",
            path.file_name().map_or_else(
                || path.display().to_string(),
                |n| n.to_string_lossy().into_owned()
            )
        );
        Ok(OnnxDetector {
            cfg: cfg.clone(),
            name,
            model,
            resized: Mat::default(),
        })
    }

    /// The frame as the model's input tensor.
    fn input(&mut self, image: &Mat) -> Result<Tensor, VisionError> {
        let [w, h] = self.cfg.input_size;
        imgproc::resize(
            image,
            &mut self.resized,
            Size::new(w as i32, h as i32),
            0.0,
            0.0,
            imgproc::INTER_AREA,
        )?;
        let bytes = self.resized.data_bytes()?;
        let plane = w * h;
        let mut data = vec![0f32; 3 * plane];
        let order = match self.cfg.channel_order {
            ChannelOrder::Rgb => [2, 1, 0],
            ChannelOrder::Bgr => [0, 1, 2],
        };
        for (i, px) in bytes.chunks_exact(3).enumerate() {
            for (c, &src) in order.iter().enumerate() {
                data[c * plane + i] = px[src] as f32 * self.cfg.scale;
            }
        }
        Tensor::from_shape(&[1, 3, h, w], &data).map_err(|e| VisionError::Image(e.to_string()))
    }
}

/// One output as f32 values, whatever its numeric type.
fn values(t: &Tensor) -> Result<Vec<f32>, VisionError> {
    let t = t
        .cast_to::<f32>()
        .map_err(|e| VisionError::Image(format!("ONNX detector output: {e}")))?;
    Ok(t.to_plain_array_view::<f32>()
        .map_err(|e| VisionError::Image(format!("ONNX detector output: {e}")))?
        .iter()
        .copied()
        .collect())
}

impl Detector for OnnxDetector {
    fn name(&self) -> &str {
        &self.name
    }

    fn detect(
        &mut self,
        image: &Mat,
        calib: &Homography,
        workspace: &Polygon,
    ) -> Result<Vec<Detection>, VisionError> {
        if image.typ() != core::CV_8UC3 || !image.is_continuous() {
            return Err(VisionError::Image(format!(
                "expected a continuous 8-bit BGR image, got OpenCV type {}",
                image.typ()
            )));
        }
        let (full_w, full_h) = (image.cols() as f64, image.rows() as f64);
        let input = self.input(image)?;
        let out = self
            .model
            .run(tvec!(input.into()))
            .map_err(|e| VisionError::Image(format!("ONNX detector: {e}")))?;
        let (boxes, scores, labels) = (values(&out[0])?, values(&out[1])?, values(&out[2])?);
        let n = scores.len();
        if boxes.len() != 4 * n || labels.len() != n {
            return Err(VisionError::Image(format!(
                "ONNX detector: {} box values, {n} scores and {} labels (the contract is [N, 4], [N], [N])",
                boxes.len(),
                labels.len()
            )));
        }
        let [w, h] = self.cfg.input_size;
        let (sx, sy) = (full_w / w as f64, full_h / h as f64);
        let mut best: Vec<Detection> = Vec::new();
        for i in 0..n {
            let score = scores[i];
            if !score.is_finite() || score < self.cfg.min_score {
                continue;
            }
            let l = labels[i];
            let Some(label) = (l >= 0.0 && l.fract() == 0.0)
                .then(|| self.cfg.labels.get(l as usize))
                .flatten()
            else {
                tracing::warn!(
                    label = l,
                    "the ONNX detector gave a label it has no name for"
                );
                continue;
            };
            let b = &boxes[4 * i..4 * i + 4];
            if b.iter().any(|v| !v.is_finite()) || b[2] <= b[0] || b[3] <= b[1] {
                continue;
            }
            // input pixel edges to full-frame pixel centres
            let x0 = b[0] as f64 * sx - 0.5;
            let y0 = b[1] as f64 * sy - 0.5;
            let x1 = b[2] as f64 * sx - 0.5;
            let y1 = b[3] as f64 * sy - 0.5;
            let pixel = [(x0 + x1) / 2.0, (y0 + y1) / 2.0];
            let table = calib.table(pixel);
            if !workspace.contains(table, self.cfg.mask_margin_m) {
                continue;
            }
            let ppm = calib.px_per_m(table);
            let size_px = [x1 - x0, y1 - y0];
            let det = Detection {
                class: label.class,
                colour: label.colour,
                table,
                pixel,
                size_px,
                area_cm2: size_px[0] * size_px[1] / (ppm * ppm) * 1e4,
                score: score as f64,
            };
            match best
                .iter_mut()
                .find(|d| d.class == det.class && d.colour == det.colour)
            {
                Some(d) if d.score < det.score => *d = det,
                Some(_) => {}
                None => best.push(det),
            }
        }
        Ok(best)
    }
}
