//! The detector scored on random rendered scenes (issue 6's acceptance): each scene has its own
//! random layout, arm position, lighting, noise and a camera mounted slightly off its plan; the
//! calibration is solved from that rig's image of the table with the arm out of view (as a lab
//! calibrates once the camera is mounted); every object the arm leaves at least half visible must be
//! found at its true place.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::calib::CalibrationConfig;
use crate::camera::CameraModel;
use crate::detect::{Detection, Detector};
use crate::error::VisionError;
use crate::render::{RenderConfig, SimCamera};
use crate::scene::{ArmPose, Object, Scene, dist};
use aibmi_table::Polygon;

/// How the benchmark's scenes are drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BenchConfig {
    /// Number of scenes.
    pub scenes: usize,
    /// Seed of the first scene (scene k uses seed + k).
    pub seed: u64,
    /// Camera mounting error: shift (m) and tilt (rad) per axis, at most.
    pub mount_error: (f64, f64),
    /// Lighting and noise.
    pub render: RenderConfig,
    /// A detection this close (m) to an object of its class and colour finds it.
    pub match_radius: f64,
    /// An object counts as visible when at least this fraction of it is not under the arm.
    pub min_visible: f64,
}

impl Default for BenchConfig {
    fn default() -> Self {
        BenchConfig {
            scenes: 200,
            seed: 1,
            mount_error: (0.01, 1.0f64.to_radians()),
            render: RenderConfig::default(),
            match_radius: 0.02,
            min_visible: 0.5,
        }
    }
}

/// What the benchmark measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchReport {
    /// Scenes rendered.
    pub scenes: usize,
    /// Objects in them.
    pub objects: usize,
    /// Objects the arm left at least `min_visible` visible.
    pub visible: usize,
    /// Visible objects found.
    pub found: usize,
    /// found / visible (%).
    pub found_pct: f64,
    /// Objects found among the ones the arm hid (of `objects - visible`).
    pub found_hidden: usize,
    /// Median distance between a found object's detection and its true centre (cm).
    pub median_error_cm: f64,
    /// 95th percentile of that distance (cm).
    pub p95_error_cm: f64,
    /// Detections that matched no object (wrong class or colour, or nowhere near).
    pub false_detections: usize,
    /// Detection time per 1280 x 800 frame: median (ms).
    pub detect_ms_p50: f64,
    /// 95th percentile (ms).
    pub detect_ms_p95: f64,
    /// Slowest (ms).
    pub detect_ms_max: f64,
    /// A full-frame BGR -> HSV conversion, timed alongside as the reference (ms, median).
    pub reference_ms_p50: f64,
    /// Calibration from the markers, median (ms).
    pub calibrate_ms_p50: f64,
    /// Marker-based calibration's largest error over the scene's objects that the nominal rig's
    /// homography would have made (cm): what calibrating saved.
    pub uncalibrated_error_cm: f64,
}

/// Runs the benchmark with `detector`.
pub fn run(cfg: &BenchConfig, detector: &mut dyn Detector) -> Result<BenchReport, VisionError> {
    let workspace = Polygon::spec();
    let nominal = CameraModel::nominal();
    let calib = CalibrationConfig::for_camera(&nominal);
    let uncalibrated = calib.solve(None)?;
    let mut errors = Vec::new();
    let (mut detect_ms, mut reference_ms, mut calib_ms) = (Vec::new(), Vec::new(), Vec::new());
    let (mut objects, mut visible, mut found, mut found_hidden, mut false_detections) =
        (0, 0, 0, 0, 0);
    let mut worst_uncalibrated: f64 = 0.0;
    for k in 0..cfg.scenes {
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed.wrapping_add(k as u64));
        let mut scene = Scene::random(&mut rng, &workspace, 0.02, 0.06);
        scene.arm = Some(random_arm(&mut rng, &workspace));
        let camera = SimCamera::new(
            CameraModel::jittered(&mut rng, cfg.mount_error.0, cfg.mount_error.1),
            cfg.render,
        );
        // calibrated as a lab does, once the rig is mounted, with the arm out of view
        let bare = Scene {
            arm: None,
            ..scene.clone()
        };
        let calib_frame = camera.frame(&bare, &mut rng)?;
        let t = Instant::now();
        let h = calib.solve(Some(&calib_frame))?;
        calib_ms.push(ms(t));
        let frame = camera.render(&scene, &mut rng)?;
        let t = Instant::now();
        let detections = detector.detect(&frame.image, &h, &workspace)?;
        detect_ms.push(ms(t));
        reference_ms.push(reference(&frame.image)?);
        let mut used = vec![false; detections.len()];
        for (o, &vis) in scene.objects.iter().zip(&frame.visible) {
            objects += 1;
            let shown = vis >= cfg.min_visible;
            visible += shown as usize;
            // what the planned rig's homography would say of this object, against the truth
            let at = camera.model.project_table(o.position).unwrap_or([0.0; 2]);
            worst_uncalibrated = worst_uncalibrated.max(dist(uncalibrated.table(at), o.position));
            match best_match(o, &detections, cfg.match_radius) {
                Some(i) => {
                    used[i] = true;
                    if shown {
                        found += 1;
                        errors.push(dist(detections[i].table, o.position) * 100.0);
                    } else {
                        found_hidden += 1;
                    }
                }
                None if shown => {}
                None => {}
            }
        }
        false_detections += used.iter().filter(|u| !**u).count();
    }
    Ok(BenchReport {
        scenes: cfg.scenes,
        objects,
        visible,
        found,
        found_pct: 100.0 * found as f64 / visible.max(1) as f64,
        found_hidden,
        median_error_cm: quantile(&mut errors, 0.5),
        p95_error_cm: quantile(&mut errors, 0.95),
        false_detections,
        detect_ms_p50: quantile(&mut detect_ms, 0.5),
        detect_ms_p95: quantile(&mut detect_ms, 0.95),
        detect_ms_max: quantile(&mut detect_ms, 1.0),
        reference_ms_p50: quantile(&mut reference_ms, 0.5),
        calibrate_ms_p50: quantile(&mut calib_ms, 0.5),
        uncalibrated_error_cm: worst_uncalibrated * 100.0,
    })
}

/// The arm somewhere over the workspace, at a height on its range, gripper open or closed.
fn random_arm(rng: &mut impl Rng, workspace: &Polygon) -> ArmPose {
    let p = loop {
        let p = [rng.gen_range(0.3..0.75), rng.gen_range(-0.31..0.31)];
        if workspace.contains(p, 0.0) {
            break p;
        }
    };
    ArmPose {
        ee: [p[0], p[1], rng.gen_range(-0.03..0.081)],
        gripper_closed: rng.gen_bool(0.5),
    }
}

/// The nearest detection of the object's class and colour within `radius`.
fn best_match(o: &Object, detections: &[Detection], radius: f64) -> Option<usize> {
    detections
        .iter()
        .enumerate()
        .filter(|(_, d)| d.class == o.class && d.colour == o.colour)
        .map(|(i, d)| (i, dist(d.table, o.position)))
        .filter(|&(_, e)| e <= radius)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

fn reference(image: &opencv::core::Mat) -> Result<f64, VisionError> {
    let t = Instant::now();
    let mut hsv = opencv::core::Mat::default();
    opencv::imgproc::cvt_color(image, &mut hsv, opencv::imgproc::COLOR_BGR2HSV, 0)?;
    Ok(ms(t))
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// The q-quantile (nearest rank) of `v` (sorts it); NaN when empty.
fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}
