//! The simulated camera: renders a [`Scene`] as the overhead RGB view of SPEC 9 with OpenCV, through a
//! [`CameraModel`]'s perspective. The table has uneven lighting (a random gradient and a vignette) and
//! the sensor adds noise; the arm is drawn over what lies under it, so it hides objects as a real arm
//! does. Beside the image it keeps which pixels each object kept after the arm was drawn, so a
//! benchmark can tell a missed object from a hidden one.

use opencv::core::{self, Mat, Point, Scalar, Vector};
use opencv::imgproc;
use opencv::prelude::*;
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::camera::{CameraModel, HEIGHT, WIDTH};
use crate::error::VisionError;
use crate::palette::Class;
use crate::scene::{CROSS_BAR, CROSS_SIZE, CUBE_SIZE, Object, Scene, TABLE_Z};

/// The four marked table points (m): black discs just outside the workspace's corners.
pub const MARKERS: [[f64; 2]; 4] = [[0.27, -0.38], [0.78, -0.38], [0.78, 0.38], [0.27, 0.38]];
/// Radius of a marker disc (m).
pub const MARKER_RADIUS: f64 = 0.012;

/// Lighting and sensor settings of the simulated camera.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RenderConfig {
    /// Largest brightness change across the image from the lighting gradient (fraction).
    pub gradient: f64,
    /// Darkening at the corners (fraction).
    pub vignette: f64,
    /// Overall brightness drawn from this range.
    pub brightness: [f64; 2],
    /// Sensor noise, standard deviation per channel (0-255 levels).
    pub noise_sd: f64,
}

impl Default for RenderConfig {
    fn default() -> Self {
        RenderConfig {
            gradient: 0.35,
            vignette: 0.25,
            brightness: [0.75, 1.1],
            noise_sd: 6.0,
        }
    }
}

/// A rendered frame.
pub struct Rendered {
    /// The image (BGR, 8 bits, 1280 x 800).
    pub image: Mat,
    /// Fraction of each scene object's pixels left visible (the arm hides the rest), in scene order.
    pub visible: Vec<f64>,
}

const TABLE_BGR: [f64; 3] = [150.0, 158.0, 166.0];
const ARM_BGR: [f64; 3] = [215.0, 215.0, 220.0];
const HAND_BGR: [f64; 3] = [60.0, 60.0, 64.0];
const ARM_LABEL: f64 = 255.0;
const SHIFT: i32 = 4;

/// Sensor noise frames drawn once per camera; each rendered frame takes one at a random row offset.
const NOISE_FRAMES: usize = 3;

/// The simulated camera.
#[derive(Debug, Clone)]
pub struct SimCamera {
    /// Its geometry.
    pub model: CameraModel,
    /// Its lighting and noise.
    pub config: RenderConfig,
    noise: std::sync::OnceLock<Vec<Vec<i8>>>,
}

impl SimCamera {
    /// A camera with this geometry and these settings.
    pub fn new(model: CameraModel, config: RenderConfig) -> SimCamera {
        SimCamera {
            model,
            config,
            noise: std::sync::OnceLock::new(),
        }
    }

    /// Renders `scene` and measures how much of each object the arm leaves visible; `rng` draws this
    /// frame's lighting and noise.
    pub fn render(&self, scene: &Scene, rng: &mut impl Rng) -> Result<Rendered, VisionError> {
        self.draw(scene, rng, true)
    }

    /// Renders `scene` only (what a live session needs: no visibility bookkeeping).
    pub fn frame(&self, scene: &Scene, rng: &mut impl Rng) -> Result<Mat, VisionError> {
        Ok(self.draw(scene, rng, false)?.image)
    }

    fn draw(
        &self,
        scene: &Scene,
        rng: &mut impl Rng,
        visibility: bool,
    ) -> Result<Rendered, VisionError> {
        let mut image =
            Mat::new_rows_cols_with_default(HEIGHT, WIDTH, core::CV_8UC3, bgr(TABLE_BGR))?;
        let mut labels = if visibility {
            Mat::new_rows_cols_with_default(HEIGHT, WIDTH, core::CV_8UC1, Scalar::all(0.0))?
        } else {
            Mat::default()
        };
        let mut canvas = Canvas {
            cam: &self.model,
            image: &mut image,
            labels: visibility.then_some(&mut labels),
        };
        for m in MARKERS {
            canvas.disc(m, MARKER_RADIUS, [25.0, 25.0, 25.0])?;
        }
        let mut drawn = vec![0i32; scene.objects.len()];
        let order = draw_order(scene);
        for &i in &order.before_arm {
            canvas.object(&scene.objects[i], label(i))?;
            drawn[i] = canvas.count(label(i))?;
        }
        if let Some(arm) = &scene.arm {
            canvas.arm(arm.ee)?;
            for &i in &order.held {
                canvas.object(&scene.objects[i], label(i))?;
                drawn[i] = canvas.count(label(i))?;
            }
            canvas.hand(arm.ee, arm.gripper_closed)?;
        }
        let mut visible = Vec::with_capacity(drawn.len());
        for (i, &d) in drawn.iter().enumerate() {
            let left = canvas.count(label(i))?;
            visible.push(if d > 0 { left as f64 / d as f64 } else { 0.0 });
        }
        self.expose(&mut image, rng)?;
        Ok(Rendered { image, visible })
    }

    /// The noise frames (drawn on first use, the same for every frame of this camera).
    fn noise(&self) -> Result<&Vec<Vec<i8>>, VisionError> {
        if let Some(n) = self.noise.get() {
            return Ok(n);
        }
        let mut frames = Vec::with_capacity(NOISE_FRAMES);
        let mut cv_rng = core::RNG::new(0x5eed_0fca_3e7a)?;
        for _ in 0..NOISE_FRAMES {
            let mut m =
                Mat::new_rows_cols_with_default(HEIGHT, WIDTH, core::CV_8SC3, Scalar::all(0.0))?;
            cv_rng.fill(
                &mut m,
                core::RNG_NORMAL,
                &Scalar::all(0.0),
                &Scalar::all(self.config.noise_sd),
                true,
            )?;
            frames.push(m.data_bytes()?.iter().map(|&b| b as i8).collect());
        }
        Ok(self.noise.get_or_init(|| frames))
    }

    /// Lighting (gradient, vignette, brightness) and sensor noise (one of the noise frames, shifted by
    /// a random number of rows).
    fn expose(&self, image: &mut Mat, rng: &mut impl Rng) -> Result<(), VisionError> {
        let c = &self.config;
        let angle = rng.gen_range(0.0..std::f64::consts::TAU);
        let (gx, gy) = (
            (c.gradient * angle.cos()) as f32,
            (c.gradient * angle.sin()) as f32,
        );
        let level = rng.gen_range(c.brightness[0]..=c.brightness[1]) as f32;
        let vig = 2.0 * c.vignette as f32;
        let bank = self.noise()?;
        let noise = &bank[rng.gen_range(0..bank.len())];
        let (w, h) = (WIDTH as usize, HEIGHT as usize);
        let shift = rng.gen_range(0..h);
        let pixels = image.data_bytes_mut()?;
        let us: Vec<(f32, f32)> = (0..w)
            .map(|x| {
                let u = x as f32 / w as f32 - 0.5;
                (gx * u, vig * u * u)
            })
            .collect();
        for y in 0..h {
            let v = y as f32 / h as f32 - 0.5;
            let (a, b) = (1.0 + gy * v, 1.0 - vig * v * v);
            let row = &mut pixels[y * w * 3..(y + 1) * w * 3];
            let ny = (y + shift) % h;
            let nrow = &noise[ny * w * 3..(ny + 1) * w * 3];
            for (x, (px, nz)) in row
                .chunks_exact_mut(3)
                .zip(nrow.chunks_exact(3))
                .enumerate()
            {
                let (gu, vu) = us[x];
                let gain = level * (a + gu) * (b - vu);
                for (p, &n) in px.iter_mut().zip(nz) {
                    *p = (*p as f32 * gain + n as f32).round().clamp(0.0, 255.0) as u8;
                }
            }
        }
        Ok(())
    }
}

fn label(i: usize) -> u8 {
    (i + 1) as u8
}

fn bgr(c: [f64; 3]) -> Scalar {
    Scalar::new(c[0], c[1], c[2], 0.0)
}

fn object_bgr(o: &Object, shade: f64) -> [f64; 3] {
    let [r, g, b] = o.colour.rgb().map(|v| v as f64 * shade);
    [b, g, r]
}

struct DrawOrder {
    before_arm: Vec<usize>,
    held: Vec<usize>,
}

/// Crosses first (flat on the table), then cubes lying on the table; lifted cubes are in the hand.
fn draw_order(scene: &Scene) -> DrawOrder {
    let idx = |f: &dyn Fn(&Object) -> bool| -> Vec<usize> {
        (0..scene.objects.len())
            .filter(|&i| f(&scene.objects[i]))
            .collect()
    };
    let mut before_arm = idx(&|o| o.class == Class::Cross);
    before_arm.extend(idx(&|o| o.class == Class::Cube && o.lift <= 0.0));
    let held = idx(&|o| o.class == Class::Cube && o.lift > 0.0);
    DrawOrder { before_arm, held }
}

struct Canvas<'a> {
    cam: &'a CameraModel,
    image: &'a mut Mat,
    /// Which object drew each pixel (for the visibility bookkeeping), when kept.
    labels: Option<&'a mut Mat>,
}

impl Canvas<'_> {
    fn px(&self, p: [f64; 3]) -> Point {
        let q = self.cam.project(p).unwrap_or([-1e4, -1e4]);
        let s = (1 << SHIFT) as f64;
        Point::new((q[0] * s).round() as i32, (q[1] * s).round() as i32)
    }

    fn fill(&mut self, pts: &[[f64; 3]], colour: [f64; 3], label: f64) -> Result<(), VisionError> {
        let poly: Vector<Point> = pts.iter().map(|&p| self.px(p)).collect();
        let mut hull = Vector::<Point>::new();
        imgproc::convex_hull(&poly, &mut hull, false, true)?;
        imgproc::fill_convex_poly(self.image, &hull, bgr(colour), imgproc::LINE_AA, SHIFT)?;
        if let Some(labels) = self.labels.as_deref_mut() {
            imgproc::fill_convex_poly(labels, &hull, Scalar::all(label), imgproc::LINE_8, SHIFT)?;
        }
        Ok(())
    }

    /// Pixels object `label` holds (0 without the bookkeeping).
    fn count(&self, label: u8) -> Result<i32, VisionError> {
        let Some(labels) = self.labels.as_deref() else {
            return Ok(0);
        };
        let mut eq = Mat::default();
        core::compare(labels, &Scalar::all(label as f64), &mut eq, core::CMP_EQ)?;
        Ok(core::count_non_zero(&eq)?)
    }

    fn disc(&mut self, at: [f64; 2], radius: f64, colour: [f64; 3]) -> Result<(), VisionError> {
        let pts: Vec<[f64; 3]> = (0..32)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 32.0;
                [at[0] + radius * a.cos(), at[1] + radius * a.sin(), TABLE_Z]
            })
            .collect();
        self.fill(&pts, colour, 0.0)
    }

    fn object(&mut self, o: &Object, label: u8) -> Result<(), VisionError> {
        let z0 = TABLE_Z + o.lift;
        match o.class {
            Class::Cube => {
                let h = CUBE_SIZE / 2.0;
                let base = square(o.position, h, h, o.yaw);
                let at =
                    |z: f64| -> Vec<[f64; 3]> { base.iter().map(|p| [p[0], p[1], z]).collect() };
                let mut all = at(z0);
                all.extend(at(z0 + CUBE_SIZE));
                self.fill(&all, object_bgr(o, 0.6), label as f64)?;
                self.fill(&at(z0 + CUBE_SIZE), object_bgr(o, 1.0), label as f64)
            }
            Class::Cross => {
                let z = z0 + 0.001;
                for yaw in [o.yaw, o.yaw + std::f64::consts::FRAC_PI_2] {
                    let bar = square(o.position, CROSS_SIZE / 2.0, CROSS_BAR / 2.0, yaw);
                    let bar: Vec<[f64; 3]> = bar.iter().map(|p| [p[0], p[1], z]).collect();
                    self.fill(&bar, object_bgr(o, 1.0), label as f64)?;
                }
                Ok(())
            }
        }
    }

    /// The arm's last links: from the shoulder, off the image's bottom edge, to the wrist above the
    /// end effector, 6 cm wide.
    fn arm(&mut self, ee: [f64; 3]) -> Result<(), VisionError> {
        let wrist = [ee[0], ee[1], ee[2] + 0.10];
        let shoulder = [0.05, 0.0, TABLE_Z + 0.45];
        let (dx, dy) = (wrist[0] - shoulder[0], wrist[1] - shoulder[1]);
        let n = dx.hypot(dy).max(1e-9);
        let (px, py) = (-dy / n * 0.03, dx / n * 0.03);
        let quad = [
            [shoulder[0] + px, shoulder[1] + py, shoulder[2]],
            [shoulder[0] - px, shoulder[1] - py, shoulder[2]],
            [wrist[0] - px, wrist[1] - py, wrist[2]],
            [wrist[0] + px, wrist[1] + py, wrist[2]],
        ];
        self.fill(&quad, ARM_BGR, ARM_LABEL)?;
        let flange = square([ee[0], ee[1]], 0.035, 0.035, 0.0);
        let flange: Vec<[f64; 3]> = flange.iter().map(|p| [p[0], p[1], wrist[2]]).collect();
        self.fill(&flange, ARM_BGR, ARM_LABEL)
    }

    /// The hand: a dark bar across y with the two fingers, narrower when closed.
    fn hand(&mut self, ee: [f64; 3], closed: bool) -> Result<(), VisionError> {
        let z = ee[2] + 0.05;
        let bar = square([ee[0], ee[1]], 0.012, 0.05, 0.0);
        let bar: Vec<[f64; 3]> = bar.iter().map(|p| [p[0], p[1], z]).collect();
        self.fill(&bar, HAND_BGR, ARM_LABEL)?;
        let gap = if closed { CUBE_SIZE / 2.0 } else { 0.04 };
        for side in [-1.0, 1.0] {
            let finger = square([ee[0], ee[1] + side * (gap + 0.004)], 0.01, 0.004, 0.0);
            let finger: Vec<[f64; 3]> = finger.iter().map(|p| [p[0], p[1], ee[2]]).collect();
            self.fill(&finger, HAND_BGR, ARM_LABEL)?;
        }
        Ok(())
    }
}

/// The corners of a rectangle of half-sizes `hx`, `hy` centred at `c`, rotated by `yaw`.
fn square(c: [f64; 2], hx: f64, hy: f64, yaw: f64) -> [[f64; 2]; 4] {
    let (s, co) = yaw.sin_cos();
    [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(a, b)| {
        [
            c[0] + a * hx * co - b * hy * s,
            c[1] + a * hx * s + b * hy * co,
        ]
    })
}
