//! The one module that speaks rerun's archetypes: screen frames, EEG, decoder outputs and Kalman gains
//! become entities on the `sample` timeline. A failed log call is a warning (the view is never worth
//! stopping a session for).

use aibmi_proto::{DecoderOutput, DecoderParams};
use rerun::{RecordingStream, TimeColumn};

use crate::eeg::ChannelSeries;
use crate::paths;
use crate::robot::{Detection2D, RobotScene, RobotView};
use crate::screen::ScreenFrame;

/// The timeline every entity is on: the amplifier's sample index.
pub const TIMELINE: &str = "sample";

const CURSOR_RADIUS: f32 = 0.03;
const CURSOR: [u8; 3] = [240, 240, 240];
const TARGET: [u8; 3] = [60, 180, 75];
const TRAIL: [u8; 3] = [120, 120, 160];
const DECODED: [u8; 3] = [255, 140, 0];
const BLENDED: [u8; 3] = [0, 160, 255];

fn color([r, g, b]: [u8; 3]) -> rerun::Color {
    rerun::Color::from_rgb(r, g, b)
}

/// Logs AI-BMI messages to one rerun recording.
pub struct VizLogger {
    rec: RecordingStream,
    arrow_s: f32,
    failures: u64,
}

impl VizLogger {
    /// A logger on `rec`; velocity arrows are drawn `arrow_s` seconds long. Logs the static screen
    /// border.
    pub fn new(rec: RecordingStream, arrow_s: f64) -> VizLogger {
        let mut logger = VizLogger {
            rec,
            arrow_s: arrow_s as f32,
            failures: 0,
        };
        let border = rerun::LineStrips2D::new([[
            [-1.0f32, -1.0],
            [1.0, -1.0],
            [1.0, 1.0],
            [-1.0, 1.0],
            [-1.0, -1.0],
        ]]);
        let r = logger.rec.log_static(paths::SCREEN_BOUNDS, &border);
        logger.check(r);
        logger
    }

    fn check<E: std::fmt::Display>(&mut self, r: Result<(), E>) {
        if let Err(e) = r {
            self.failures += 1;
            if self.failures == 1 {
                tracing::warn!("viz: rerun refused a log call: {e} (further failures are counted)");
            }
        }
    }

    /// Log calls rerun refused so far.
    pub fn failures(&self) -> u64 {
        self.failures
    }

    fn at(&self, sample: u64) {
        self.rec.set_time_sequence(TIMELINE, sample as i64);
    }

    /// One tick of the screen.
    pub fn frame(&mut self, f: &ScreenFrame) {
        self.at(f.sample);
        let r = match f.target {
            Some(t) => self.rec.log(
                paths::TARGET,
                &rerun::Points2D::new([t.centre])
                    .with_radii([t.radius])
                    .with_colors([color(TARGET)]),
            ),
            None => self.rec.log(paths::TARGET, &rerun::Clear::flat()),
        };
        self.check(r);
        if let Some(c) = f.cursor {
            let r = self.rec.log(
                paths::CURSOR,
                &rerun::Points2D::new([c])
                    .with_radii([CURSOR_RADIUS])
                    .with_colors([color(CURSOR)]),
            );
            self.check(r);
            let r = self.rec.log(
                paths::TRAIL,
                &rerun::LineStrips2D::new([f.trail.clone()]).with_colors([color(TRAIL)]),
            );
            self.check(r);
            if let Some(v) = f.blended_velocity {
                let r = self.rec.log(
                    paths::VELOCITY_BLENDED,
                    &rerun::Arrows2D::from_vectors([[v[0] * self.arrow_s, v[1] * self.arrow_s]])
                        .with_origins([c])
                        .with_colors([color(BLENDED)]),
                );
                self.check(r);
            }
        }
        for e in &f.events {
            let r = self
                .rec
                .log(paths::EVENTS, &rerun::TextLog::new(e.as_str()));
            self.check(r);
        }
    }

    /// A decoder tick: the decoded velocity from the cursor, logits, hidden state, latency.
    pub fn decoder(&mut self, o: &DecoderOutput) {
        self.at(o.end_sample);
        let (v, c) = (o.velocity, o.cursor);
        let r = self.rec.log(
            paths::VELOCITY_DECODED,
            &rerun::Arrows2D::from_vectors([[
                v[0] as f32 * self.arrow_s,
                v[1] as f32 * self.arrow_s,
            ]])
            .with_origins([[c[0] as f32, c[1] as f32]])
            .with_colors([color(DECODED)]),
        );
        self.check(r);
        for (axis, value) in ["x", "y"].iter().zip(v) {
            let r = self.rec.log(
                format!("{}/{axis}", paths::VELOCITY_SERIES),
                &rerun::Scalars::new([value]),
            );
            self.check(r);
        }
        let r = self
            .rec
            .log(paths::LOGITS, &rerun::BarChart::new(o.logits.as_slice()));
        self.check(r);
        for (i, value) in o.logits.iter().enumerate() {
            let name = paths::CLASS_NAMES.get(i).copied().unwrap_or("other");
            let r = self.rec.log(
                format!("{}/{name}", paths::LOGIT_SERIES),
                &rerun::Scalars::new([f64::from(*value)]),
            );
            self.check(r);
        }
        let r = self
            .rec
            .log(paths::HIDDEN, &rerun::BarChart::new(o.hidden.as_slice()));
        self.check(r);
        let r = self.rec.log(
            paths::LATENCY,
            &rerun::Scalars::new([o.latency_ns as f64 / 1e6]),
        );
        self.check(r);
    }

    /// Raw EEG of one chunk, as columns (one call per channel).
    pub fn eeg(&mut self, series: &[ChannelSeries]) {
        for s in series.iter().filter(|s| !s.samples.is_empty()) {
            let times = TimeColumn::new_sequence(TIMELINE, s.samples.iter().copied());
            match rerun::Scalars::new(s.values.iter().copied()).columns_of_unit_batches() {
                Ok(cols) => {
                    let r =
                        self.rec
                            .send_columns(format!("{}/{}", paths::EEG, s.label), [times], cols);
                    self.check(r);
                }
                Err(e) => self.check(Err(e)),
            }
        }
    }

    /// A CLDA sync: the Kalman gain and the norms of its velocity rows.
    pub fn params(&mut self, sample: u64, p: &DecoderParams) {
        self.at(sample);
        let m = p.n_obs as usize;
        let gain: Vec<f32> = p.k.iter().map(|k| *k as f32).collect();
        let r = self.rec.log(
            paths::KF_GAIN,
            &rerun::Tensor::new(rerun::datatypes::TensorData::new(
                vec![7, m as u64],
                rerun::datatypes::TensorBuffer::F32(gain.into()),
            ))
            .with_dim_names(["state", "observation"]),
        );
        self.check(r);
        // state order [p_x, p_y, v+x, v-x, v+y, v-y, 1]: the velocity rows are 2..6 (right, left, up, down)
        for (row, name) in (2..6).zip(["right", "left", "up", "down"]) {
            let norm = p.k[row * m..(row + 1) * m]
                .iter()
                .map(|k| k * k)
                .sum::<f64>()
                .sqrt();
            let r = self.rec.log(
                format!("{}/{name}", paths::KF_GAIN_NORM),
                &rerun::Scalars::new([norm]),
            );
            self.check(r);
        }
        let r = self.rec.log(
            paths::EVENTS,
            &rerun::TextLog::new(format!("CLDA parameters version {}", p.version)),
        );
        self.check(r);
    }

    /// The robot scene at `sample` (the arm solved for its end effector, blocks, crosses).
    pub fn robot(&mut self, sample: u64, view: &mut RobotView, scene: &RobotScene) {
        self.at(sample);
        let r = view.log(&self.rec, scene);
        self.check(r);
    }

    /// A fresh frame's detection boxes (in the camera panel's pixels).
    pub fn detections(&mut self, sample: u64, boxes: &[Detection2D]) {
        self.at(sample);
        let r = crate::robot::log_detections(&self.rec, boxes);
        self.check(r);
    }

    /// A camera frame (JPEG).
    pub fn camera(&mut self, sample: u64, jpeg: Vec<u8>) {
        self.at(sample);
        let r = crate::robot::log_camera_jpeg(&self.rec, jpeg);
        self.check(r);
    }

    /// Waits until everything logged so far is written or sent.
    pub fn flush(&mut self) {
        let r = self.rec.flush_blocking();
        self.check(r);
    }
}
